//! Fits the one parameter of the fixed-distance ramps (`[ramps] distance_m`) to thesis Table 10,
//! which is the specification of the synthetic profiles P1-P4, and compares with the
//! constant-acceleration reading.
//!
//! Criterion: the ramp distance (on a 2 m grid) that minimises the largest relative duration
//! error over the four profiles on `routes/nagoya.gpx`. Prints durations and idle shares.
//!
//! Usage: `cargo run --release --example profile_ramp_fit`

use routes2report::profile::{ProfileSpec, RampMode, build};
use routes2report::route::Route;

/// Thesis Table 10: duration, s, and idle share, %.
const TABLE_10: [(&str, f64, f64); 4] =
    [("p1", 879.0, 15.9), ("p2", 1351.0, 42.3), ("p3", 652.0, 19.0), ("p4", 1271.0, 11.2)];

fn durations(route: &Route, set: impl Fn(&mut ProfileSpec)) -> Result<Vec<(f64, f64)>, Box<dyn std::error::Error>> {
    let mut out = Vec::new();
    for (name, _, _) in TABLE_10 {
        let mut spec = ProfileSpec::resolve(name)?;
        set(&mut spec);
        let built = build(route, &spec, 1)?;
        out.push((built.key_data.duration_s, built.key_data.idle_share * 100.0));
    }
    Ok(out)
}

fn worst_error(result: &[(f64, f64)]) -> f64 {
    result.iter().zip(TABLE_10).map(|((d, _), (_, t, _))| (d / t - 1.0).abs()).fold(0.0, f64::max)
}

fn print(label: &str, result: &[(f64, f64)]) {
    print!("{label:<34}");
    for ((d, idle), (_, t, ti)) in result.iter().zip(TABLE_10) {
        print!("  {d:>5.0} s ({:+5.1} %) idle {idle:>4.1} % ({:+4.1})", (d / t - 1.0) * 100.0, idle - ti);
    }
    println!();
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let route = Route::load(std::path::Path::new("routes/nagoya.gpx"))?;
    print("Table 10", &TABLE_10.iter().map(|(_, d, i)| (*d, *i)).collect::<Vec<_>>());
    let constant = durations(&route, |s| {
        s.ramps.mode = RampMode::Limited;
        s.ramps.accel_mps2 = 1.5;
        s.ramps.decel_mps2 = 2.0;
    })?;
    print("constant accel 1.5 / 2.0 m/s²", &constant);
    let mut best = (f64::INFINITY, 0.0);
    for step in 1..=150 {
        let ramp_m = step as f64 * 2.0;
        let result = durations(&route, |s| {
            s.ramps.mode = RampMode::Distance;
            s.ramps.distance_m = ramp_m;
        })?;
        if step % 10 == 0 {
            print(&format!("distance ramps, L = {ramp_m} m"), &result);
        }
        let worst = worst_error(&result);
        if worst < best.0 {
            best = (worst, ramp_m);
        }
    }
    let result = durations(&route, |s| {
        s.ramps.mode = RampMode::Distance;
        s.ramps.distance_m = best.1;
    })?;
    print(&format!("best: L = {} m", best.1), &result);
    println!("largest duration error at L = {} m: {:.1} %", best.1, best.0 * 100.0);
    Ok(())
}
