//! What each reading of the power split (section 3.2.4) does to the Table 13 and Table 23 cells
//! this project can compute (JC08 stand-in, NEDC, SDP1; SDP3; the Vienna drive RWD is not
//! available). Conditions as the `modes` and `recuperation` studies: SoC0 100 %, test-cycle
//! loads on JC08/NEDC, real-drive loads on SDP1/SDP3.
//!
//! Readings: `thesis` (the defaults: threshold from the initial SoC, engine charging up to the
//! 90 % ceiling, one battery charging limit), `held-threshold` (threshold from min(SoC0, 90 %)),
//! `charge-below-hold` (engine charges only below the held SoC), `engine-limit-20kw` (the engine
//! charges with its own 20 kW limit whatever the battery's limit), and `previous` (all three, the
//! rules before issue 22).
//!
//! Usage: `cargo run --release --example power_split_readings`

use std::path::Path;

use routes2report::cycle::{Cycle, DriveKind};
use routes2report::drive::{self, DriveOptions, ProfileChoice};
use routes2report::model::avm::simulate;
use routes2report::model::{Mode, SimOptions};
use routes2report::scenario::{Scenario, ThresholdReference};
use routes2report::vehicle::Vehicle;

const JC08: &str = "../shared/reference/measured/anl_d3/2013_nissan_leaf/61403100_jc08_time_speed_kmh.csv";

type Reading = (&'static str, fn(&mut Vehicle, &mut Scenario));

const READINGS: [Reading; 5] = [
    ("thesis", |_, _| {}),
    ("held-threshold", |_, s| s.hybrid.threshold_reference = ThresholdReference::Held),
    ("charge-below-hold", |_, s| s.hybrid.charge_only_below_hold = true),
    ("engine-limit-20kw", |v, _| v.max_engine_charging_power_kw = Some(20.0)),
    ("previous", |v, s| {
        s.hybrid.threshold_reference = ThresholdReference::Held;
        s.hybrid.charge_only_below_hold = true;
        v.max_engine_charging_power_kw = Some(20.0);
    }),
];

fn sdp(profile: &str) -> Result<Cycle, Box<dyn std::error::Error>> {
    let options = DriveOptions { profiles: ProfileChoice::Named(vec![profile.into()]), ..Default::default() };
    Ok(drive::first_cycle("nagoya", &options)?)
}

/// EC rate, kWh/100 km (thesis-tables.md: battery plus fuel energy per distance).
fn ec_rate(vehicle: &Vehicle, scenario: &Scenario, mode: Mode, cycle: &Cycle) -> String {
    match simulate(vehicle, scenario, mode, cycle, &SimOptions::default()) {
        Ok((r, _)) => format!("{:.2}{}", r.kwh_per_100km, if r.completed { "" } else { "*" }),
        Err(e) => format!("error: {e}"),
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut drives: Vec<(&str, Cycle, Scenario)> = Vec::new();
    match Cycle::from_csv_path(Path::new(JC08), DriveKind::StandardCycle) {
        Ok(c) => drives.push(("JC08", c, Scenario::test_cycle())),
        Err(e) => eprintln!("JC08 stand-in skipped: {e}"),
    }
    drives.push(("NEDC", Cycle::nedc(), Scenario::test_cycle()));
    drives.push(("SDP1", sdp("p1")?, Scenario::real_drive()));
    let base = Vehicle::resolve("x5-40e")?;
    println!("Table 13 (kWh/100 km; * = battery emptied)");
    for (label, apply) in READINGS {
        for mode in [Mode::Electric, Mode::Plugin, Mode::Hybrid, Mode::Ice] {
            print!("{label:<18} {:<9}", mode.as_str());
            for (name, cycle, scenario) in &drives {
                let (mut vehicle, mut scenario) = (base.clone(), scenario.clone());
                apply(&mut vehicle, &mut scenario);
                print!("  {name} {:>6}", ec_rate(&vehicle, &scenario, mode, cycle));
            }
            println!();
        }
    }
    println!("Table 23, plug-in mode (kWh/100 km at 0/20/40/60/80 kW battery charging power)");
    let mut t23: Vec<(&str, Cycle, Scenario)> = drives.iter().filter(|d| d.0 == "JC08").cloned().collect();
    t23.push(("SDP3", sdp("p3")?, Scenario::real_drive()));
    for (label, apply) in READINGS {
        for (name, cycle, scenario) in &t23 {
            print!("{label:<18} {name:<5}");
            for kw in [0.0, 20.0, 40.0, 60.0, 80.0] {
                let (mut vehicle, mut scenario) = (base.clone(), scenario.clone());
                vehicle.max_recuperation_power_kw = kw;
                apply(&mut vehicle, &mut scenario);
                print!("  {kw:>2} kW {:>6}", ec_rate(&vehicle, &scenario, Mode::Plugin, cycle));
            }
            println!();
        }
    }
    Ok(())
}
