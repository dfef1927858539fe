//! Recordings of a known drive, made as a phone makes them (issue 21): the drive is WLTC class
//! 3b laid along a winding road with hills (at most about 7.5 % grade), exact at 1 Hz; a
//! recording adds 3 m horizontal and 5 m vertical noise correlated over 20 s (first-order
//! Gauss-Markov), white 1 m on top, five multipath jumps of 20-60 m lasting 1-4 s and three
//! dropouts of 6-15 s, and may log only every 5 or 10 s. Seeded (ChaCha8), so deterministic.
//!
//! Shared by the test `drives::noisy_recordings` and the parameter scan
//! `examples/noisy_scan.rs` (which includes this file by path).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use routes2report::cycle::{Cycle, DriveKind, GradeProfile};
use routes2report::model::{Mode, SimOptions, avm};
use routes2report::scenario::Scenario;
use routes2report::vehicle::Vehicle;

const R: f64 = routes2report::units::EARTH_RADIUS_M;
const LAT0: f64 = 47.3;
const LON0: f64 = 11.4;

fn height(s: f64) -> f64 {
    600.0 + 20.0 * (std::f64::consts::TAU * s / 2500.0).sin() + 4.0 * (std::f64::consts::TAU * s / 1000.0 + 0.5).sin()
}

fn heading(s: f64) -> f64 {
    0.8 * (std::f64::consts::TAU * s / 2000.0).sin() + 0.25 * (std::f64::consts::TAU * s / 600.0 + 1.0).sin()
}

/// The road: position (east, north) per metre of distance.
fn road(length_m: f64) -> Vec<(f64, f64)> {
    let n = length_m.ceil() as usize + 2;
    let mut out = Vec::with_capacity(n);
    let (mut x, mut y) = (0.0, 0.0);
    for k in 0..n {
        out.push((x, y));
        let th = heading(k as f64 + 0.5);
        x += th.sin();
        y += th.cos();
    }
    out
}

fn at(road: &[(f64, f64)], s: f64) -> (f64, f64) {
    let k = (s.floor() as usize).min(road.len() - 2);
    let w = s - k as f64;
    (road[k].0 + w * (road[k + 1].0 - road[k].0), road[k].1 + w * (road[k + 1].1 - road[k].1))
}

pub struct Truth {
    pub cycle: Cycle,
    time_s: Vec<f64>,
    distance_m: Vec<f64>,
    pub max_grade: f64,
}

pub fn truth() -> Truth {
    let wltc = Cycle::built_in("wltc").expect("built-in WLTC 3b");
    let mut distance_m = vec![0.0];
    for k in 1..wltc.time_s.len() {
        let ds = 0.5 * (wltc.speed_mps[k] + wltc.speed_mps[k - 1]) * (wltc.time_s[k] - wltc.time_s[k - 1]);
        distance_m.push(distance_m[k - 1] + ds);
    }
    let length = *distance_m.last().unwrap();
    let grid: Vec<f64> = (0..=(length / 5.0).ceil() as usize).map(|k| k as f64 * 5.0).collect();
    let grade: Vec<f64> = grid
        .iter()
        .map(|&s| {
            let tan = (height(s + 0.5) - height(s - 0.5)) / 1.0;
            tan / (1.0 + tan * tan).sqrt()
        })
        .collect();
    let max_grade = grade.iter().fold(0.0f64, |m, g| m.max(g.abs()));
    let cycle = Cycle::new("wltc-road", "test", DriveKind::MeasuredDrive, wltc.time_s.clone(), wltc.speed_mps.clone())
        .unwrap()
        .with_grade(GradeProfile { distance_m: grid, grade });
    Truth { time_s: wltc.time_s.clone(), distance_m, cycle, max_grade }
}

/// First-order Gauss-Markov noise at 1 Hz: sigma, correlation time tau.
fn markov(rng: &mut ChaCha8Rng, n: usize, sigma: f64, tau_s: f64) -> Vec<f64> {
    let phi = (-1.0 / tau_s).exp();
    let normal = Normal::new(0.0, 1.0).unwrap();
    let mut v = sigma * normal.sample(rng);
    (0..n)
        .map(|_| {
            v = phi * v + (1.0 - phi * phi).sqrt() * sigma * normal.sample(rng);
            v
        })
        .collect()
}

pub fn recording(truth: &Truth, seed: u64, every_s: usize) -> String {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = truth.time_s.len();
    let road = road(*truth.distance_m.last().unwrap());
    let (nx, ny, nz) = (markov(&mut rng, n, 3.0, 20.0), markov(&mut rng, n, 3.0, 20.0), markov(&mut rng, n, 5.0, 20.0));
    let white = Normal::new(0.0, 1.0).unwrap();
    let mut jump = vec![(0.0, 0.0); n];
    for _ in 0..5 {
        let (start, len) = (rng.random_range(100..n - 100), rng.random_range(1..=4));
        let (size, dir) = (rng.random_range(20.0..60.0), rng.random_range(0.0..std::f64::consts::TAU));
        for j in jump.iter_mut().skip(start).take(len) {
            *j = (size * dir.sin(), size * dir.cos());
        }
    }
    let mut dropped = vec![false; n];
    for _ in 0..3 {
        let (start, len) = (rng.random_range(100..n - 100), rng.random_range(6..=15));
        dropped.iter_mut().skip(start).take(len).for_each(|d| *d = true);
    }
    let mut xml = String::from(
        r#"<?xml version="1.0"?><gpx version="1.1" creator="test" xmlns="http://www.topografix.com/GPX/1/1"><trk><name>wltc</name><trkseg>"#,
    );
    for k in 0..n {
        if (dropped[k] || k % every_s != 0) && k + 1 != n {
            continue;
        }
        let (x, y) = at(&road, truth.distance_m[k]);
        let x = x + nx[k] + jump[k].0 + white.sample(&mut rng);
        let y = y + ny[k] + jump[k].1 + white.sample(&mut rng);
        let ele = height(truth.distance_m[k]) + nz[k] + white.sample(&mut rng);
        let lat = LAT0 + (y / R).to_degrees();
        let lon = LON0 + (x / (R * LAT0.to_radians().cos())).to_degrees();
        let t = time::OffsetDateTime::from_unix_timestamp(1_700_000_000 + truth.time_s[k] as i64).unwrap();
        let stamp = t.format(&time::format_description::well_known::Rfc3339).unwrap();
        xml.push_str(&format!(
            r#"<trkpt lat="{lat:.7}" lon="{lon:.7}"><ele>{ele:.1}</ele><time>{stamp}</time></trkpt>"#
        ));
    }
    xml.push_str("</trkseg></trk></gpx>");
    xml
}

pub fn energies(cycle: &Cycle) -> (f64, f64, f64) {
    let scenario = Scenario::real_drive();
    let options = SimOptions::default();
    let vehicles = Vehicle::built_ins();
    let leaf = vehicles.iter().find(|v| v.name == "leaf-ze0").unwrap();
    let x5 = vehicles.iter().find(|v| v.name == "x5-40e").unwrap();
    let (ev, _) = avm::simulate(leaf, &scenario, Mode::Electric, cycle, &options).unwrap();
    let (ice, _) = avm::simulate(x5, &scenario, Mode::Ice, cycle, &options).unwrap();
    assert!(ev.completed && ice.completed);
    (ev.energy_kwh, ice.fuel_l, ev.distance_km)
}
