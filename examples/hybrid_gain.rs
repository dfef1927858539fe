//! Chooses the threshold's lift gain (m/s per SoC point above the initial SoC, both hybrid
//! modes) by the criterion stated in ARCHITECTURE.md: the smallest gain of the candidate set
//! with which hybrid mode ends no drive of the set more than 3 points above its initial SoC
//! (section 3.2.4: the threshold is lifted above the initial SoC "to save fuel"; the drift the
//! lift answers is the engine's charging, upwards), from SoC0 = 30, 50, 70 and 90 %, with the
//! lowering gain (below the initial SoC) at its default, the base threshold over
//! the recuperation reserve between 100 % and the 90 % ceiling (issue 30). The set:
//! NEDC, the JC08 stand-in (when the reference data exist), the four Nagoya profiles and the
//! timed car drives of the GPX reference corpus (their recorded speed). From SoC0 = 100 % the
//! engine cannot charge (ceiling 90 %), so those runs are printed, not judged. Timed drives
//! that are not car drives (hikes, rides) are printed as well, with why they cannot be held.
//! A small gain switches the engine smoothly; a large one makes the threshold a bang-bang switch.
//!
//! Usage: `cargo run --release --example hybrid_gain [-- GAIN ...]`
//! (`HYBRID_GAIN_VERBOSE=1` prints every run)

use std::path::Path;

use routes2report::cycle::{Cycle, DriveKind};
use routes2report::drive::{self, DriveOptions};
use routes2report::model::Mode;
use routes2report::model::NoRecord;
use routes2report::model::avm::{Prepared, PreparedDrive, run};
use routes2report::scenario::Scenario;
use routes2report::vehicle::Vehicle;

const JC08: &str = "../shared/reference/measured/anl_d3/2013_nissan_leaf/61403100_jc08_time_speed_kmh.csv";
const GPX: &str = "../shared/reference/gpx";
/// The corpus's car drives with timestamps (its README's car list, minus the two without time).
const CAR_DRIVES: [&str; 4] = [
    "gpxpy__around-visnjan-with-car.gpx",
    "gpsbabel__f90g-sample.gpx",
    "graphhopper__test1.gpx",
    "gpsbabel__sbn-v13.gpx",
];
const SOC0_PCT: [f64; 4] = [30.0, 50.0, 70.0, 90.0];
const TOLERANCE_PCT: f64 = 3.0;

struct Case {
    name: String,
    drive: PreparedDrive,
    scenario: Scenario,
    judged: bool,
    km: f64,
    climb_m: f64,
}

fn case(name: String, cycle: &Cycle, scenario: Scenario, judged: bool) -> Case {
    let km = cycle.key_data().distance_m / 1e3;
    let climb_m = cycle
        .grade
        .as_ref()
        .map_or(0.0, |g| g.distance_m.windows(2).zip(&g.grade).map(|(d, s)| (d[1] - d[0]) * s.max(0.0)).sum());
    Case { name, drive: PreparedDrive::new(cycle, 0.1), scenario, judged, km, climb_m }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut cases = vec![case("NEDC".into(), &Cycle::nedc(), Scenario::test_cycle(), true)];
    match Cycle::from_csv_path(Path::new(JC08), DriveKind::StandardCycle) {
        Ok(cycle) => cases.push(case("JC08 stand-in".into(), &cycle, Scenario::test_cycle(), true)),
        Err(e) => eprintln!("JC08 stand-in skipped: {e}"),
    }
    for preset in ["p1", "p2", "p3", "p4"] {
        let options = DriveOptions { profiles: drive::ProfileChoice::Named(vec![preset.into()]), ..Default::default() };
        let cycle = drive::first_cycle("nagoya", &options)?;
        cases.push(case(format!("Nagoya {preset}"), &cycle, Scenario::real_drive(), true));
    }
    let mut files: Vec<_> = std::fs::read_dir(GPX).map(|d| d.flatten().map(|e| e.path()).collect()).unwrap_or_default();
    files.sort();
    for path in files.iter().filter(|p| p.extension().is_some_and(|e| e == "gpx")) {
        let file = path.file_name().unwrap_or_default().to_string_lossy().to_string();
        let Ok(input) = drive::load(path, &DriveOptions::default()) else { continue };
        for (i, d) in input.drives.iter().enumerate() {
            if !matches!(d.trace, drive::Trace::Plain(_)) || d.cycle().key_data().distance_m < 500.0 {
                continue; // synthetic profiles of untimed files; GPS jitter at one place
            }
            let car = CAR_DRIVES.contains(&file.as_str());
            cases.push(case(format!("{file}#{i}"), d.cycle(), Scenario::real_drive(), car));
        }
    }
    let gains: Vec<f64> = {
        let args: Vec<f64> = std::env::args().skip(1).map(|a| a.parse()).collect::<Result<_, _>>()?;
        if args.is_empty() { vec![0.5, 1.0, 2.0, 3.0, 5.0, 10.0, 20.0] } else { args }
    };
    let verbose = std::env::var_os("HYBRID_GAIN_VERBOSE").is_some();
    let vehicle = Vehicle::resolve("x5-40e")?;
    println!(
        "judged drives: {}",
        cases.iter().filter(|c| c.judged).map(|c| c.name.as_str()).collect::<Vec<_>>().join(", ")
    );
    println!("lift_gain_mps_per_pct  worst_rise_pts  worst_case  |  worst_fall_pts  worst_case");
    let mut chosen = None;
    for &gain in &gains {
        let mut worst = (0.0f64, String::new());
        let mut fall = (0.0f64, String::new());
        for c in &cases {
            for soc0 in SOC0_PCT.iter().copied().chain([100.0]) {
                let mut scenario = Scenario { initial_soc_pct: soc0, ..c.scenario.clone() };
                scenario.hybrid.lift_gain_mps_per_pct = gain;
                let totals = run(&Prepared::new(&vehicle, &scenario), &scenario, Mode::Hybrid, &c.drive, &mut NoRecord);
                let dev = totals.soc_end * 100.0 - soc0;
                if verbose {
                    println!(
                        "    gain {gain} {} ({:.1} km, {:.0} h, climb {:.0} m{}) SoC0 {soc0}: {dev:+.2}",
                        c.name,
                        c.km,
                        totals.duration_s / 3600.0,
                        c.climb_m,
                        if c.judged { "" } else { ", not judged" }
                    );
                }
                if c.judged && soc0 < 100.0 && dev > worst.0 {
                    worst = (dev, format!("{}, SoC0 {soc0} %", c.name));
                }
                if c.judged && soc0 < 100.0 && dev < fall.0 {
                    fall = (dev, format!("{}, SoC0 {soc0} %", c.name));
                }
            }
        }
        println!("{gain:>21}  {:>+14.2}  {}  |  {:>+14.2}  {}", worst.0, worst.1, fall.0, fall.1);
        if chosen.is_none() && worst.0 <= TOLERANCE_PCT {
            chosen = Some(gain);
        }
    }
    match chosen {
        Some(g) => println!("smallest lift gain with no rise above {TOLERANCE_PCT} points: {g} m/s per %"),
        None => println!("no gain of the set keeps the rise within {TOLERANCE_PCT} points"),
    }
    Ok(())
}
