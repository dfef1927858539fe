//! Times the AVM on one cycle for the side-by-side comparison with FASTSim
//! (`bench/fastsim_speed.py` runs it). Prints one JSON line per vehicle x mode x recording with
//! the median wall time of a run and per 0.1 s step. Recordings, interleaved run by run so that
//! load on a shared machine hits all alike:
//!
//! - `none`: nothing recorded (the results only), like FASTSim with `save_interval` None;
//! - `chart`: the report's chart trace (per-bucket min/max, bounded memory);
//! - `full`: every step's signals kept, like FASTSim's default per-step history.
//!
//! Usage: `cargo run --release --example avm_timing -- CYCLE.csv [REPEATS]`

use std::time::Instant;

use routes2report::cycle::Cycle;
use routes2report::model::NoRecord;
use routes2report::model::avm::{Prepared, PreparedDrive, TraceRecorder, run};
use routes2report::model::{CHART_BUCKETS, ChartRecorder, Mode};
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
        let n = drive.target_mps.len();
        let steps = n - 1;
        let mut times_ns = [const { Vec::new() }; 3];
        let mut completed = true;
        for _ in 0..repeats {
            let start = Instant::now();
            let totals = run(&prepared, &scenario, mode, std::hint::black_box(&drive), &mut NoRecord);
            times_ns[0].push(start.elapsed().as_nanos() as f64);
            completed &= totals.completed;

            let start = Instant::now();
            let mut chart = ChartRecorder::new(n, CHART_BUCKETS, false);
            run(&prepared, &scenario, mode, std::hint::black_box(&drive), &mut chart);
            std::hint::black_box(chart.finish());
            times_ns[1].push(start.elapsed().as_nanos() as f64);

            let start = Instant::now();
            let mut full = TraceRecorder::new(n, 1);
            run(&prepared, &scenario, mode, std::hint::black_box(&drive), &mut full);
            std::hint::black_box(full.trace);
            times_ns[2].push(start.elapsed().as_nanos() as f64);
        }
        for (recording, times) in ["none", "chart", "full"].iter().zip(&mut times_ns) {
            times.sort_by(f64::total_cmp);
            let median = times[times.len() / 2];
            println!(
                "{{\"tool\": \"routes2report\", \"vehicle\": \"{vehicle_name}\", \"mode\": \"{mode}\", \"recording\": \"{recording}\", \"steps\": {steps}, \"completed\": {completed}, \"median_run_ms\": {:.4}, \"ns_per_step\": {:.2}}}",
                median / 1e6,
                median / steps as f64
            );
        }
    }
    Ok(())
}
