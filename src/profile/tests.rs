//! Unit tests of the profile stage.
use super::*;
use crate::cycle::GradeProfile;
use crate::route::{ClassRange, ClassSource, RouteTotals};

fn straight_route(ranges: &[(f64, f64, &str)]) -> Route {
    let length = ranges.last().unwrap().1;
    Route {
        name: "test".into(),
        source: "test.gpx".into(),
        reader: "streaming GPX reader".into(),
        region: None,
        note: None,
        lat_deg: vec![0.0, 0.0],
        lon_deg: vec![0.0, 1.0],
        elevation_m: vec![0.0, 0.0],
        distance_m: vec![0.0, length],
        elevation_clean_m: vec![0.0, 0.0],
        grade: GradeProfile { distance_m: vec![0.0, length], grade: vec![0.0, 0.0] },
        has_elevation: false,
        classes: ranges.iter().map(|&(a, b, c)| ClassRange { start_m: a, end_m: b, class: c.into() }).collect(),
        class_source: ClassSource::Default,
        class_definitions: Vec::new(),
        totals: RouteTotals {
            length_m: length,
            ascent_m: 0.0,
            descent_m: 0.0,
            height_difference_m: 0.0,
            min_elevation_m: 0.0,
            max_elevation_m: 0.0,
            start_elevation_m: 0.0,
            end_elevation_m: 0.0,
        },
        warnings: Vec::new(),
        road: None,
    }
}

#[test]
fn presets_are_table_9() {
    let p2 = ProfileSpec::preset("p2").unwrap();
    let main = p2.classes.iter().find(|c| c.name == "main").unwrap();
    assert_eq!((main.speed_kmh, main.stop_spacing_m, main.stop_duration_s), (50.0, Some(300.0), 40.0));
    let p3 = ProfileSpec::preset("P3").unwrap();
    let speeds: Vec<f64> = p3.classes.iter().map(|c| c.speed_kmh).collect();
    assert_eq!(speeds, vec![50.0, 70.0, 110.0]);
    assert_eq!(ProfileSpec::preset("p4-random").unwrap().stops, StopMode::Random);
    assert!(ProfileSpec::resolve("p9").is_err());
}

#[test]
fn distance_ramps_take_the_ramp_distance_at_any_speed() {
    // One stop in the middle of a 4 km stretch, for three class speeds: a ramp at the
    // acceleration a = v² / (2 L) bounded to [lo, hi] costs v / (2 a) of driving time beyond
    // cruising (= L / v when unbounded), four ramps (start, stop, restart, finish) plus
    // the dwell; the largest acceleration is a.
    let bounds = [(0.05, 50.0), ORDINARY_ACCEL_BOUNDS_MPS2];
    for (lo, hi) in bounds {
        for speed_kmh in [30.0, 50.0, 80.0] {
            let mut spec = ProfileSpec::preset("p1").unwrap();
            spec.ramps = Ramps {
                mode: RampMode::Distance,
                distance_m: 60.0,
                min_accel_mps2: lo,
                accel_mps2: hi,
                decel_mps2: hi,
                ..Ramps::default()
            };
            spec.classes = vec![StreetClass {
                name: "main".into(),
                speed_kmh,
                stop_spacing_m: Some(4000.0),
                stop_duration_s: 10.0,
            }];
            let route = straight_route(&[(0.0, 4000.0, "main")]);
            let profile = build(&route, &spec, 1).unwrap();
            let v = kmh_to_mps(speed_kmh);
            let a = (v * v / 120.0).clamp(lo, hi);
            let expected_s = 4000.0 / v + 4.0 * v / (2.0 * a) + 10.0;
            let got = profile.key_data.duration_s;
            let what = format!("{speed_kmh} km/h, bounds {lo}-{hi}");
            assert!((got - expected_s).abs() < 0.002 * expected_s, "{what}: {got} s vs {expected_s} s");
            let (t, s) = (&profile.cycle.time_s, &profile.cycle.speed_mps);
            let max_a = (1..t.len()).map(|k| (s[k] - s[k - 1]) / (t[k] - t[k - 1])).fold(0.0, f64::max);
            assert!(max_a <= a * (1.0 + 1e-6) && max_a > 0.98 * a, "{what}: {max_a} m/s² vs {a}");
        }
    }
}

#[test]
fn ramps_respect_the_limits_and_the_distance_is_kept() {
    let route = straight_route(&[(0.0, 1000.0, "small"), (1000.0, 5000.0, "main"), (5000.0, 9000.0, "highway")]);
    let mut spec = ProfileSpec::preset("p1").unwrap();
    spec.ramps = Ramps { mode: RampMode::Limited, accel_mps2: 1.5, decel_mps2: 2.0, ..Ramps::default() };
    let profile = build(&route, &spec, 1).unwrap();
    let (t, v) = (&profile.cycle.time_s, &profile.cycle.speed_mps);
    let mut max_a = 0.0f64;
    let mut max_d = 0.0f64;
    for k in 1..t.len() {
        let a = (v[k] - v[k - 1]) / (t[k] - t[k - 1]);
        max_a = max_a.max(a);
        max_d = max_d.max(-a);
    }
    assert!(max_a <= spec.ramps.accel_mps2 + 1e-6, "{max_a}");
    assert!(max_d <= spec.ramps.decel_mps2 + 1e-6, "{max_d}");
    assert!(max_a > 0.9 * spec.ramps.accel_mps2, "ramps are used: {max_a}");
    assert!((profile.key_data.distance_m - 9000.0).abs() < 5.0, "{}", profile.key_data.distance_m);
    assert!((profile.key_data.max_speed_kmh - 80.0).abs() < 1e-6);
    assert_eq!(*profile.cycle.speed_mps.last().unwrap(), 0.0);
    // Classes per sample follow the ranges.
    let k = profile.distance_m.iter().position(|&d| d > 6000.0).unwrap();
    assert_eq!(profile.class_at(k), "highway");
}

#[test]
fn stop_count_matches_the_spacing() {
    let route = straight_route(&[(0.0, 1100.0, "small"), (1100.0, 5200.0, "main"), (5200.0, 10200.0, "highway")]);
    for (name, main_stops) in [("p1", 6), ("p2", 14)] {
        let spec = ProfileSpec::preset(name).unwrap();
        let profile = build(&route, &spec, 1).unwrap();
        let count = |c: &str| profile.stops.iter().filter(|s| s.class == c).count();
        assert_eq!(count("small"), 11, "{name}");
        assert_eq!(count("main"), main_stops, "{name}");
        assert_eq!(count("highway"), 0, "{name}");
        // Each stop is idle for its duration in the time trace.
        let idle_s = profile.key_data.idle_share * profile.key_data.duration_s;
        // (sampling at 0.1 s can cut up to one step per stop)
        let slack = 0.1 * profile.stops.len() as f64;
        assert!(idle_s >= profile.stop_time_s() - slack, "{idle_s} vs {}", profile.stop_time_s());
        assert!(idle_s <= profile.stop_time_s() + slack, "{idle_s} vs {}", profile.stop_time_s());
    }
}

#[test]
fn random_stops_are_reproducible_and_seed_dependent() {
    let route = straight_route(&[(0.0, 2000.0, "small"), (2000.0, 9000.0, "main")]);
    let spec = ProfileSpec::preset("p2-random").unwrap();
    let a = build(&route, &spec, 42).unwrap();
    let b = build(&route, &spec, 42).unwrap();
    let c = build(&route, &spec, 43).unwrap();
    assert_eq!(a.stops, b.stops);
    assert_eq!(a.cycle.speed_mps, b.cycle.speed_mps);
    assert_ne!(a.stops, c.stops);
    // 7000 m of `main` at a mean spacing of 300 m: 23.3 stops expected; seed 42 draws 21
    // (ChaCha8: the same on every platform). The statistics are checked below.
    let main = a.stops.iter().filter(|s| s.class == "main").count();
    assert_eq!(main, 21, "seed 42");
}

/// Random stops are a Poisson process: the count on 7000 m of `main` at 300 m mean spacing
/// is Poisson with λ = 23.33, mean and variance λ. Over S = 400 seeds the mean count has a
/// standard deviation of sqrt(λ / S) = 0.24 and the sample variance one of about
/// sqrt((λ + 2 λ²) / S) = 1.67 (a Poisson's fourth central moment is λ + 3 λ²); both must be
/// within 5 of their standard deviations. Fixed stops (variance 0) or a spacing off by 5 %
/// (mean off by 1.2) fail it.
#[test]
fn random_stop_counts_have_the_poisson_mean_and_variance() {
    let route = straight_route(&[(0.0, 2000.0, "small"), (2000.0, 9000.0, "main")]);
    let spec = ProfileSpec::preset("p2-random").unwrap();
    let (_, ranges) = class_table(&route, &spec).unwrap();
    let seeds = 400u64;
    let main_stops =
        |seed| place_stops(&ranges, StopMode::Random, seed).iter().filter(|s| s.class == "main").count();
    let counts: Vec<f64> = (0..seeds).map(|seed| main_stops(seed) as f64).collect();
    let lambda = 7000.0 / 300.0;
    let n = seeds as f64;
    let mean = counts.iter().sum::<f64>() / n;
    let variance = counts.iter().map(|c| (c - mean).powi(2)).sum::<f64>() / (n - 1.0);
    assert!((mean - lambda).abs() < 5.0 * (lambda / n).sqrt(), "mean {mean}, λ {lambda}");
    let variance_sd = ((lambda + 2.0 * lambda * lambda) / n).sqrt();
    assert!((variance - lambda).abs() < 5.0 * variance_sd, "variance {variance}, λ {lambda}");
}

#[test]
fn driver_mode_leaves_ramps_to_the_model() {
    let route = straight_route(&[(0.0, 3000.0, "main")]);
    let mut spec = ProfileSpec::preset("p1").unwrap();
    spec.ramps.mode = RampMode::Driver;
    let profile = build(&route, &spec, 1).unwrap();
    let limited = build(&route, &ProfileSpec::preset("p1").unwrap(), 1).unwrap();
    assert!(profile.key_data.duration_s < limited.key_data.duration_s);
    let max_jump = profile.cycle.speed_mps.windows(2).map(|w| (w[1] - w[0]).abs()).fold(0.0, f64::max);
    assert!(max_jump / spec.step_s > 10.0, "{max_jump}");
}

#[test]
fn bends_of_an_untagged_route_are_taken_at_the_lateral_acceleration_bound() {
    // 1 km east, a right-angle corner, 1 km north (a point every 10 m), no stops.
    let m_per_deg = 111_195.0;
    let (mut lat, mut lon) = (Vec::new(), Vec::new());
    for k in 0..=100 {
        lat.push(0.0);
        lon.push(k as f64 * 10.0 / m_per_deg);
    }
    for k in 1..=100 {
        lat.push(k as f64 * 10.0 / m_per_deg);
        lon.push(1000.0 / m_per_deg);
    }
    let mut route = straight_route(&[(0.0, 2000.0, "highway")]);
    route.distance_m = crate::route::cumulative_distance(&lat, &lon);
    (route.lat_deg, route.lon_deg) = (lat, lon);
    let profile = build(&route, &ProfileSpec::preset("p1").unwrap(), 1).unwrap();
    let near = |d: f64| profile.distance_m.iter().position(|&x| x >= d).unwrap();
    // The chord of ±50 m across the corner gives R = 35 m: sqrt(3 x 35) = 10.3 m/s at the
    // corner's node (the 0.1 s samples around it, on ramps over 24 m, read up to 0.5 more).
    let corner = profile.cycle.speed_mps[near(990.0)..near(1010.0)].iter().copied().fold(f64::MAX, f64::min);
    assert!(corner < 10.9 && corner > 9.5, "{corner}");
    let straight = profile.cycle.speed_mps[near(400.0)];
    assert!((straight - kmh_to_mps(80.0)).abs() < 0.1, "the straight keeps the class speed: {straight}");
    assert!(profile.curve_limited > 0);
    // A sidecar's route keeps the thesis's profile.
    route.class_source = ClassSource::Sidecar("x.toml".into());
    let thesis = build(&route, &ProfileSpec::preset("p1").unwrap(), 1).unwrap();
    assert_eq!(thesis.curve_limited, 0);
}

#[test]
fn unknown_class_is_an_input_error() {
    let route = straight_route(&[(0.0, 1000.0, "gravel")]);
    let err = build(&route, &ProfileSpec::preset("p1").unwrap(), 1).unwrap_err().to_string();
    assert!(err.contains("test.gpx") && err.contains("gravel"), "{err}");
}
