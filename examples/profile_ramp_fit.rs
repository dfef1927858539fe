//! Fits the synthetic profiles' ramps to thesis Table 10 (the specification of P1-P4) within
//! accelerations a car drives (addendum to section 5.1: "about 1-3 m/s²",
//! `profile::ORDINARY_ACCEL_BOUNDS_MPS2`), and prints the readings that do not fit.
//!
//! The default rule (`[ramps] mode = "distance"`): a ramp towards a class speed v takes the
//! acceleration v² / (2 L), bounded to [1, 3] m/s², at stops and at street-class changes alike.
//! Criterion: the ramp length L (1 m grid, 4-150 m) that minimises the root mean square of the
//! four profiles' relative duration errors on `routes/nagoya.gpx`. Also prints the constant
//! accelerations (`mode = "limited"`, 0.1 m/s² grid within the bounds) that minimise the
//! largest error, the bounds' extremes (the shortest and longest profiles plausible ramps give:
//! no ramp within the bounds is faster than 3 m/s², so a profile longer than Table 10 at
//! 3 / -3 m/s² cannot be met), the earlier unbounded 24 m ramps and the largest target
//! acceleration of each.
//!
//! Usage: `cargo run --release --example profile_ramp_fit`

use routes2report::cycle::Cycle;
use routes2report::profile::{ProfileSpec, RampMode, build};
use routes2report::route::Route;

/// Thesis Table 10: duration, s, and idle share, %.
const TABLE_10: [(&str, f64, f64); 4] =
    [("p1", 879.0, 15.9), ("p2", 1351.0, 42.3), ("p3", 652.0, 19.0), ("p4", 1271.0, 11.2)];
/// Plausible ramps, m/s² (addendum to section 5.1).
const BOUNDS: (f64, f64) = (1.0, 3.0);

/// (duration s, idle %, largest target acceleration m/s², largest deceleration m/s²) per profile.
type Row = Vec<(f64, f64, f64, f64)>;

fn profiles(route: &Route, set: impl Fn(&mut ProfileSpec)) -> Result<Row, Box<dyn std::error::Error>> {
    let mut out = Vec::new();
    for (name, _, _) in TABLE_10 {
        let mut spec = ProfileSpec::resolve(name)?;
        set(&mut spec);
        let built = build(route, &spec, 1)?;
        let (t, v) = (&built.cycle.time_s, &built.cycle.speed_mps);
        let a = (1..t.len()).map(|k| (v[k] - v[k - 1]) / (t[k] - t[k - 1]));
        let (max_a, max_d) = a.fold((0.0f64, 0.0f64), |(p, n), a| (p.max(a), n.max(-a)));
        out.push((built.key_data.duration_s, built.key_data.idle_share * 100.0, max_a, max_d));
    }
    Ok(out)
}

fn rms_error(result: &Row) -> f64 {
    let sum: f64 = result.iter().zip(TABLE_10).map(|((d, ..), (_, t, _))| (d / t - 1.0).powi(2)).sum();
    (sum / result.len() as f64).sqrt()
}

fn bounded_distance(length_m: f64) -> impl Fn(&mut ProfileSpec) {
    move |s: &mut ProfileSpec| {
        s.ramps.mode = RampMode::Distance;
        s.ramps.distance_m = length_m;
        s.ramps.min_accel_mps2 = BOUNDS.0;
        s.ramps.accel_mps2 = BOUNDS.1;
        s.ramps.decel_mps2 = BOUNDS.1;
    }
}

fn worst_error(result: &Row) -> f64 {
    result.iter().zip(TABLE_10).map(|((d, ..), (_, t, _))| (d / t - 1.0).abs()).fold(0.0, f64::max)
}

fn print(label: &str, result: &Row) {
    print!("{label:<36}");
    for ((d, idle, a, dec), (_, t, ti)) in result.iter().zip(TABLE_10) {
        print!(
            "  {d:>5.0} s ({:+5.1} %) idle {idle:>4.1} % ({:+4.1}) a {a:.2}/-{dec:.2}",
            (d / t - 1.0) * 100.0,
            idle - ti
        );
    }
    println!();
}

fn limited(accel: f64, decel: f64) -> impl Fn(&mut ProfileSpec) {
    move |s: &mut ProfileSpec| {
        s.ramps.mode = RampMode::Limited;
        s.ramps.accel_mps2 = accel;
        s.ramps.decel_mps2 = decel;
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // The standard cycles' largest accelerations (1 Hz schedules), for the bounds' context.
    for name in Cycle::built_in_names() {
        let Some(cycle) = Cycle::built_in(name) else { continue };
        let (t, v) = (&cycle.time_s, &cycle.speed_mps);
        let a = (1..t.len()).filter(|&k| t[k] > t[k - 1]).map(|k| (v[k] - v[k - 1]) / (t[k] - t[k - 1]));
        let (max_a, max_d) = a.fold((0.0f64, 0.0f64), |(p, n), a| (p.max(a), n.max(-a)));
        println!("{name:<8} largest acceleration {max_a:.2} m/s², deceleration {max_d:.2} m/s²");
    }
    let route = Route::load(std::path::Path::new("routes/nagoya.gpx"))?;
    print("Table 10", &TABLE_10.iter().map(|(_, d, i)| (*d, *i, 0.0, 0.0)).collect());
    print(
        "unbounded 24 m ramps (before)",
        &profiles(&route, |s| {
            s.ramps.mode = RampMode::Distance;
            s.ramps.distance_m = 24.0;
            s.ramps.min_accel_mps2 = 0.05;
            s.ramps.accel_mps2 = 50.0;
            s.ramps.decel_mps2 = 50.0;
        })?,
    );
    print("ramps left to the driver (jumps)", &profiles(&route, |s| s.ramps.mode = RampMode::Driver)?);
    print(
        &format!("fastest plausible: {} / -{} m/s²", BOUNDS.1, BOUNDS.1),
        &profiles(&route, limited(BOUNDS.1, BOUNDS.1))?,
    );
    print(
        &format!("slowest plausible: {} / -{} m/s²", BOUNDS.0, BOUNDS.0),
        &profiles(&route, limited(BOUNDS.0, BOUNDS.0))?,
    );
    let steps = ((BOUNDS.1 - BOUNDS.0) / 0.1).round() as usize;
    let mut best = (f64::INFINITY, 0.0, 0.0);
    for i in 0..=steps {
        for j in 0..=steps {
            let (a, d) = (BOUNDS.0 + 0.1 * i as f64, BOUNDS.0 + 0.1 * j as f64);
            let worst = worst_error(&profiles(&route, limited(a, d))?);
            if worst < best.0 - 1e-12 {
                best = (worst, a, d);
            }
        }
    }
    let (_, a, d) = best;
    print(&format!("best: {a:.1} / -{d:.1} m/s²"), &profiles(&route, limited(a, d))?);
    println!("largest duration error at {a:.1} / -{d:.1} m/s²: {:.1} %", best.0 * 100.0);
    let mut best_l = (f64::INFINITY, 0.0);
    for l in 4..=150 {
        let rms = rms_error(&profiles(&route, bounded_distance(l as f64))?);
        if rms < best_l.0 - 1e-12 {
            best_l = (rms, l as f64);
        }
    }
    let (rms, l) = best_l;
    let fitted = profiles(&route, bounded_distance(l))?;
    print(&format!("bounded distance, best L = {l} m"), &fitted);
    println!(
        "bounded distance ramps, L = {l} m: rms duration error {:.1} %, largest {:.1} %",
        rms * 100.0,
        worst_error(&fitted) * 100.0
    );
    Ok(())
}
