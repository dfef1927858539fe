//! Chooses the hybrid threshold gain by the criterion stated in ARCHITECTURE.md: the smallest
//! gain (m/s of threshold per SoC point) with which hybrid mode holds the SoC to hold
//! (start SoC, at most the charging ceiling) within ±3 points at the end of every drive of the
//! set: NEDC, the JC08 stand-in (when the reference data exist) and the four Nagoya profiles,
//! from SoC0 = 30, 50, 70, 90 and 100 % (from 100 % the SoC to hold is the ceiling, so the
//! threshold must let the battery run down to it). A small gain switches the engine smoothly; a large one
//! makes the threshold a bang-bang switch.
//!
//! Usage: `cargo run --release --example hybrid_gain [-- GAIN ...]`

use routes2report::cycle::{Cycle, DriveKind};
use routes2report::model::Mode;
use routes2report::model::avm::{NoRecord, Prepared, PreparedDrive, run};
use routes2report::profile::{ProfileSpec, build};
use routes2report::route::Route;
use routes2report::scenario::Scenario;
use routes2report::vehicle::Vehicle;

const JC08: &str = "../shared/reference/measured/anl_d3/2013_nissan_leaf/61403100_jc08_time_speed_kmh.csv";
const SOC0_PCT: [f64; 5] = [30.0, 50.0, 70.0, 90.0, 100.0];
const TOLERANCE_PCT: f64 = 3.0;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut drives: Vec<(String, Cycle, Scenario)> = vec![("NEDC".into(), Cycle::nedc(), Scenario::test_cycle())];
    match Cycle::from_csv_path(std::path::Path::new(JC08), DriveKind::StandardCycle) {
        Ok(cycle) => drives.push(("JC08 stand-in".into(), cycle, Scenario::test_cycle())),
        Err(e) => eprintln!("JC08 stand-in skipped: {e}"),
    }
    let route = Route::load(std::path::Path::new("routes/nagoya.gpx"))?;
    for preset in ["p1", "p2", "p3", "p4"] {
        let profile = build(&route, &ProfileSpec::resolve(preset)?, 1)?;
        drives.push((format!("Nagoya {preset}"), profile.cycle, Scenario::real_drive()));
    }
    let gains: Vec<f64> = {
        let args: Vec<f64> = std::env::args().skip(1).map(|a| a.parse()).collect::<Result<_, _>>()?;
        if args.is_empty() { vec![0.5, 1.0, 2.0, 3.0, 5.0, 10.0, 20.0] } else { args }
    };
    let vehicle = Vehicle::resolve("x5-40e")?;
    println!("gain_mps_per_pct  worst_soc_deviation_pts  worst_case");
    let mut chosen = None;
    for &gain in &gains {
        let mut worst = (0.0f64, String::new());
        for (name, cycle, base) in &drives {
            for soc0 in SOC0_PCT {
                let mut scenario = Scenario { initial_soc_pct: soc0, ..base.clone() };
                scenario.hybrid.gain_mps_per_pct = gain;
                let hold_pct = soc0.min(scenario.hybrid.charge_ceiling_soc_pct);
                let drive = PreparedDrive::new(cycle, 0.1);
                let totals = run(&Prepared::new(&vehicle, &scenario), &scenario, Mode::Hybrid, &drive, &mut NoRecord);
                let dev = totals.soc_end * 100.0 - hold_pct;
                if std::env::var_os("HYBRID_GAIN_VERBOSE").is_some() {
                    println!("    {gain} {name} soc0 {soc0}: {dev:+.2}");
                }
                if dev.abs() > worst.0.abs() {
                    worst = (dev, format!("{name}, SoC0 {soc0} %"));
                }
            }
        }
        println!("{gain:>16}  {:>+23.2}  {}", worst.0, worst.1);
        if chosen.is_none() && worst.0.abs() <= TOLERANCE_PCT {
            chosen = Some(gain);
        }
    }
    match chosen {
        Some(g) => println!("smallest gain holding ±{TOLERANCE_PCT} points: {g} m/s per %"),
        None => println!("no gain of the set holds ±{TOLERANCE_PCT} points"),
    }
    Ok(())
}
