//! What the hybrid threshold's gain does to the Table 13 / 14 cells this project can compute
//! (X5, SoC0 100 %, test-cycle loads on the JC08 stand-in and NEDC, real-drive loads on SDP1;
//! the `modes` study's conditions) and to the SoC at the end, with the fuel corrected for the
//! battery's net change beside the raw figures (issue 30).
//!
//! Per gain and drive: EC rate (kWh/100 km), CO2 with the Austrian / Japanese mix (kg/100 km,
//! the study's cells), SoC at the end, the friction brakes' share of the braking energy, and
//! the SoC-corrected EC rate and l/100 km.
//!
//! Usage: `cargo run --release --example hybrid_cells [-- GAIN ...]` (default 1 2 5 10 20)

use std::path::Path;

use routes2report::cycle::{Cycle, DriveKind};
use routes2report::drive::{self, DriveOptions, ProfileChoice};
use routes2report::model::avm::simulate;
use routes2report::model::{Mode, SimOptions};
use routes2report::scenario::{Grid, Scenario};
use routes2report::vehicle::Vehicle;

const JC08: &str = "../shared/reference/measured/anl_d3/2013_nissan_leaf/61403100_jc08_time_speed_kmh.csv";

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut drives: Vec<(&str, Cycle, Scenario)> = Vec::new();
    match Cycle::from_csv_path(Path::new(JC08), DriveKind::StandardCycle) {
        Ok(c) => drives.push(("JC08", c, Scenario::test_cycle())),
        Err(e) => eprintln!("JC08 stand-in skipped: {e}"),
    }
    drives.push(("NEDC", Cycle::nedc(), Scenario::test_cycle()));
    let options = DriveOptions { profiles: ProfileChoice::Named(vec!["p1".into()]), ..Default::default() };
    drives.push(("SDP1", drive::first_cycle("nagoya", &options)?, Scenario::real_drive()));
    let gains: Vec<f64> = {
        let args: Vec<f64> = std::env::args().skip(1).map(|a| a.parse()).collect::<Result<_, _>>()?;
        if args.is_empty() { vec![1.0, 2.0, 5.0, 10.0, 20.0] } else { args }
    };
    let vehicle = Vehicle::resolve("x5-40e")?;
    println!(
        "gain  drive  mode     EC      CO2 AT / JP (kg/100 km)  SoC end  friction  EC corr  l/100km  l/100km corr"
    );
    for &gain in &gains {
        for (name, cycle, scenario) in &drives {
            for mode in [Mode::Plugin, Mode::Hybrid] {
                let mut scenario = scenario.clone();
                scenario.hybrid.gain_mps_per_pct = gain;
                let (r, _) = simulate(&vehicle, &scenario, mode, cycle, &SimOptions::default())?;
                let per_100 = |kg: f64| kg / r.distance_km * 100.0;
                let friction = r.energy.friction_brake_kwh / r.energy.wheel_braking_kwh * 100.0;
                println!(
                    "{gain:>4}  {name:<5}  {:<7} {:>6.2}  {:>7.3} / {:>7.3}            {:>6.2}  {:>6.1} %  {:>7.2}  {:>7.2}  {:>7.2}",
                    mode.as_str(),
                    r.kwh_per_100km,
                    per_100(r.co2_kg.for_grid(Grid::Austria)),
                    per_100(r.co2_kg.for_grid(Grid::Japan)),
                    r.soc_end_pct,
                    friction,
                    r.kwh_per_100km_soc_corrected,
                    r.l_per_100km,
                    r.l_per_100km_soc_corrected,
                );
            }
        }
    }
    Ok(())
}
