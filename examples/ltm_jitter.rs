//! The look-up-table model's sensitivity to speed jitter (issue 22, item 6).
//!
//! The measured 10 Hz Argonne JC08 run (a driven trace with driver-tolerance wobble and dyno
//! noise) against its 1 Hz block means, and NEDC (a clean 1 Hz schedule) against the same
//! schedule with a deterministic ±0.15 km/h 10 Hz jitter, both in the LTM for several
//! feed-forward preview windows (`Scenario::ltm_feed_forward_window_s`; 0.1 s = one step, the
//! plain derivative of the target) and in the AVM (no feed-forward). Prints km/kWh.
//!
//! Usage: `cargo run --release --example ltm_jitter`

use std::path::Path;

use routes2report::cycle::{Cycle, DriveKind};
use routes2report::model::{Mode, SimOptions, avm, ltm};
use routes2report::scenario::Scenario;
use routes2report::vehicle::Vehicle;

const JC08: &str = "../shared/reference/measured/anl_d3/2013_nissan_leaf/61403100_jc08_time_speed_kmh.csv";
const WINDOWS_S: [f64; 6] = [0.1, 0.3, 0.5, 1.0, 2.0, 3.0];

/// 1 Hz block means of a trace (the mean of the samples in [s, s + 1)).
fn block_means(cycle: &Cycle) -> Cycle {
    let (t, v) = (&cycle.time_s, &cycle.speed_mps);
    let end = t.last().copied().unwrap_or(0.0).floor() as usize;
    let (mut time_s, mut speed) = (Vec::new(), Vec::new());
    for s in 0..end {
        let (lo, hi) = (s as f64, s as f64 + 1.0);
        let in_block: Vec<f64> = t.iter().zip(v).filter(|(tk, _)| **tk >= lo && **tk < hi).map(|(_, vk)| *vk).collect();
        if !in_block.is_empty() {
            time_s.push(lo);
            speed.push(in_block.iter().sum::<f64>() / in_block.len() as f64);
        }
    }
    Cycle::new("1 Hz block means", "example", DriveKind::StandardCycle, time_s, speed).expect("cycle")
}

/// The cycle on a 10 Hz grid with a deterministic jitter of ±`amplitude_kmh` (zero at standstill).
fn jittered(cycle: &Cycle, amplitude_kmh: f64) -> Cycle {
    let speed_10hz = cycle.resample(0.1);
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    let speed: Vec<f64> = speed_10hz
        .iter()
        .map(|&v| {
            state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            let unit = (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
            if v > 0.0 { (v + unit * amplitude_kmh / 3.6).max(0.0) } else { 0.0 }
        })
        .collect();
    let time_s = (0..speed.len()).map(|k| k as f64 * 0.1).collect();
    Cycle::new("jittered", "example", DriveKind::StandardCycle, time_s, speed).expect("cycle")
}

fn km_per_kwh(vehicle: &Vehicle, scenario: &Scenario, cycle: &Cycle, ltm_model: bool) -> f64 {
    let options = SimOptions::default();
    let result = if ltm_model {
        ltm::simulate(vehicle, scenario, Mode::Electric, cycle, &options)
    } else {
        avm::simulate(vehicle, scenario, Mode::Electric, cycle, &options)
    };
    result.expect("run").0.km_per_kwh
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let vehicle = Vehicle::resolve("leaf-ze0")?;
    let mut pairs = Vec::new();
    match Cycle::from_csv_path(Path::new(JC08), DriveKind::StandardCycle) {
        Ok(measured) => {
            let means = block_means(&measured);
            pairs.push(("JC08 10 Hz measured vs its 1 Hz block means", measured, means));
        }
        Err(e) => eprintln!("JC08 stand-in skipped: {e}"),
    }
    let nedc = Cycle::nedc();
    pairs.push(("NEDC + 0.15 km/h 10 Hz jitter vs NEDC", jittered(&nedc, 0.15), nedc));
    for (label, noisy, smooth) in &pairs {
        println!("{label}");
        let scenario = Scenario::test_cycle();
        let (a, b) = (km_per_kwh(&vehicle, &scenario, noisy, false), km_per_kwh(&vehicle, &scenario, smooth, false));
        println!("  AVM                     {a:>6.3} vs {b:>6.3} km/kWh ({:+.2} %)", (a / b - 1.0) * 100.0);
        for window in WINDOWS_S {
            let scenario = Scenario { ltm_feed_forward_window_s: window, ..Scenario::test_cycle() };
            let (a, b) = (km_per_kwh(&vehicle, &scenario, noisy, true), km_per_kwh(&vehicle, &scenario, smooth, true));
            println!(
                "  LTM preview {window:>4.1} s      {a:>6.3} vs {b:>6.3} km/kWh ({:+.2} %)",
                (a / b - 1.0) * 100.0
            );
        }
    }
    Ok(())
}
