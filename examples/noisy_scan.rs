//! How the GPS filter's defaults were chosen (issue 21): a parameter scan over eight recordings
//! of a known drive (`tests/noisy_drive.rs`): the height smoothing window x grade baseline, then
//! the jerk spectral density x fix sigma x speed-bias correction; per recording the energy
//! (Leaf, electric) / fuel (X5, ICE) / distance error in %, and the worst of each. A tool, not a
//! test: it prints a table and asserts nothing (the chosen defaults are held by the test
//! `drives::noisy_recordings`).
//!
//! Usage: `cargo run --release --example noisy_scan`

#[path = "../tests/noisy_drive.rs"]
mod noisy_drive;

use noisy_drive::{energies, recording, truth};

fn main() {
    let truth = truth();
    let (ev_true, fuel_true, km_true) = energies(&truth.cycle);
    let recs: Vec<_> = [(1u64, 1usize), (2, 1), (3, 1), (4, 5), (5, 10), (6, 1), (7, 5), (8, 3)]
        .iter()
        .map(|&(s, e)| routes2report::ingest::gpx::parse_gpx(recording(&truth, s, e).as_bytes(), "t.gpx", "t").unwrap())
        .collect();
    for window in [200.0, 300.0, 400.0, 600.0] {
        for baseline in [50.0, 200.0, 400.0] {
            let mut o = routes2report::drive::recorded::RecordedOptions::default();
            o.heights.smoothing_window_m = window;
            o.heights.grade_baseline_m = baseline;
            let mut worst = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
            let mut line = String::new();
            for gpx in &recs {
                let (c, _) = routes2report::drive::recorded::recorded_cycle(gpx, &o).unwrap();
                let (ev, fuel, km) = energies(&c);
                let (e, f, d) = (ev / ev_true - 1.0, fuel / fuel_true - 1.0, km / km_true - 1.0);
                let g = c.grade.as_ref().map(|g| g.grade.iter().fold(0.0f64, |m, x| m.max(x.abs()))).unwrap_or(0.0);
                worst = (worst.0.max(e.abs()), worst.1.max(f.abs()), worst.2.max(d.abs()), worst.3.max(g));
                line.push_str(&format!(" {:+.1}/{:+.1}", e * 100.0, f * 100.0));
            }
            println!(
                "heights window {window} baseline {baseline}: worst energy {:.2} fuel {:.2} distance {:.2} grade {:.2} (road {:.2}) |{line}",
                worst.0 * 100.0,
                worst.1 * 100.0,
                worst.2 * 100.0,
                worst.3 * 100.0,
                truth.max_grade * 100.0
            );
        }
    }
    for q in [0.1, 0.2, 0.5, 1.0] {
        for sigma in [3.0, 4.0, 6.0] {
            for bias in [false, true] {
                let mut o = routes2report::drive::recorded::RecordedOptions::default();
                o.filter.jerk_psd = q;
                o.filter.position_sigma_m = sigma;
                o.filter.speed_bias_correction = bias;
                let mut worst = (0.0f64, 0.0f64, 0.0f64);
                let mut line = String::new();
                for gpx in &recs {
                    let (c, _) = routes2report::drive::recorded::recorded_cycle(gpx, &o).unwrap();
                    let (ev, fuel, km) = energies(&c);
                    let (e, f, d) = (ev / ev_true - 1.0, fuel / fuel_true - 1.0, km / km_true - 1.0);
                    worst = (worst.0.max(e.abs()), worst.1.max(f.abs()), worst.2.max(d.abs()));
                    line.push_str(&format!(" {:+.1}/{:+.1}/{:+.1}", e * 100.0, f * 100.0, d * 100.0));
                }
                println!(
                    "q {q} sigma {sigma} bias {bias}: worst {:.2} {:.2} {:.2} |{line}",
                    worst.0 * 100.0,
                    worst.1 * 100.0,
                    worst.2 * 100.0
                );
            }
        }
    }
}
