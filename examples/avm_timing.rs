//! Times the AVM on one cycle for the side-by-side comparison with FASTSim
//! (`bench/fastsim_speed.py` runs it). Prints one JSON line per vehicle x mode with the median
//! wall time of a run and per 0.1 s step.
//!
//! Usage: `cargo run --release --example avm_timing -- CYCLE.csv [REPEATS]`

use std::time::Instant;

use routes2report::cycle::Cycle;
use routes2report::model::Mode;
use routes2report::model::avm::{NoRecord, Prepared, PreparedDrive, run};
use routes2report::scenario::Scenario;
use routes2report::vehicle::Vehicle;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let cycle_arg = args.next().ok_or("usage: avm_timing CYCLE.csv [REPEATS]")?;
    let repeats: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(200);
    let cycle = Cycle::resolve(&cycle_arg)?;
    for (vehicle_name, mode) in [
        ("x5-40e", Mode::Ice),
        ("x5-40e", Mode::Hybrid),
        ("x5-40e", Mode::Plugin),
        ("x5-40e", Mode::Electric),
        ("leaf-ze0", Mode::Electric),
    ] {
        let vehicle = Vehicle::resolve(vehicle_name)?;
        let scenario = Scenario { initial_soc_pct: 80.0, ..Scenario::test_cycle() };
        let prepared = Prepared::new(&vehicle, &scenario);
        let drive = PreparedDrive::new(&cycle, 0.1);
        let steps = drive.target_mps.len() - 1;
        let mut times_ns = Vec::with_capacity(repeats);
        let mut completed = true;
        for _ in 0..repeats {
            let start = Instant::now();
            let totals = run(&prepared, &scenario, mode, std::hint::black_box(&drive), &mut NoRecord);
            times_ns.push(start.elapsed().as_nanos() as f64);
            completed &= totals.completed;
        }
        times_ns.sort_by(f64::total_cmp);
        let median = times_ns[times_ns.len() / 2];
        println!(
            "{{\"tool\": \"routes2report\", \"vehicle\": \"{vehicle_name}\", \"mode\": \"{mode}\", \"steps\": {steps}, \"completed\": {completed}, \"median_run_ms\": {:.4}, \"ns_per_step\": {:.2}}}",
            median / 1e6,
            median / steps as f64
        );
    }
    Ok(())
}
