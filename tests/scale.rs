//! Scale: chart traces bounded whatever the drive's length, results exact whatever the
//! recording, and the main job on a long measured drive read in one streaming pass.

use std::io::Write as _;

use routes2report::cycle::{Cycle, DriveKind};
use routes2report::model::{CHART_BUCKETS, Mode, SimOptions, avm, ltm};
use routes2report::scenario::Scenario;
use routes2report::vehicle::Vehicle;

use crate::util::{run, stderr};

/// NEDC repeated `times` times (a long drive, 11,800 steps per repeat).
fn repeated_nedc(times: usize) -> Cycle {
    let nedc = Cycle::nedc();
    let period = nedc.duration_s() + 1.0;
    let mut time_s = Vec::new();
    let mut speed_mps = Vec::new();
    for rep in 0..times {
        time_s.extend(nedc.time_s.iter().map(|t| t + rep as f64 * period));
        speed_mps.extend_from_slice(&nedc.speed_mps);
    }
    Cycle::new("nedc-long", "test", DriveKind::StandardCycle, time_s, speed_mps).unwrap()
}

#[test]
fn chart_traces_are_bounded_and_keep_the_extremes_while_results_stay_exact() {
    let cycle = repeated_nedc(10);
    let mut scenario = Scenario::test_cycle();
    for (vehicle, mode, soc) in [("x5-40e", Mode::Hybrid, 60.0), ("leaf-ze0", Mode::Electric, 100.0)] {
        scenario.initial_soc_pct = soc;
        let vehicle = Vehicle::resolve(vehicle).unwrap();
        let full = SimOptions { keep_trace: true, ..SimOptions::default() };
        let (result_full, full) = avm::simulate(&vehicle, &scenario, mode, &cycle, &full).unwrap();
        let (result_chart, chart) =
            avm::simulate(&vehicle, &scenario, mode, &cycle, &SimOptions::for_charts(0.1)).unwrap();
        let (result_none, none) = avm::simulate(&vehicle, &scenario, mode, &cycle, &SimOptions::default()).unwrap();
        assert!(none.is_none());
        assert_eq!(result_full, result_chart, "recording changed the result");
        assert_eq!(result_full, result_none, "recording changed the result");
        let (full, chart) = (full.unwrap(), chart.unwrap());
        assert!(result_full.completed && full.len() > 100_000, "{} samples", full.len());
        assert!(chart.len() <= 2 * CHART_BUCKETS, "{} samples", chart.len());
        let max = |v: &[f64]| v.iter().copied().fold(f64::MIN, f64::max);
        let min = |v: &[f64]| v.iter().copied().fold(f64::MAX, f64::min);
        for (name, a, b) in [
            ("wheel power", &full.wheel_power_w, &chart.wheel_power_w),
            ("battery power", &full.battery_power_w, &chart.battery_power_w),
            ("speed error", &full.speed_error_mps, &chart.speed_error_mps),
            ("soc", &full.soc, &chart.soc),
        ] {
            assert_eq!(max(a), max(b), "{name}: peak lost");
            assert_eq!(min(a), min(b), "{name}: trough lost");
        }
        assert_eq!(full.time_s.last(), chart.time_s.last());
        assert_eq!(full.battery_energy_j.last(), chart.battery_energy_j.last());
    }
    let leaf = Vehicle::resolve("leaf-ze0").unwrap();
    let (_, chart) = ltm::simulate(&leaf, &scenario, Mode::Electric, &cycle, &SimOptions::for_charts(0.1)).unwrap();
    let chart = chart.unwrap();
    assert!(chart.len() <= 2 * CHART_BUCKETS && chart.motor_torque_nm.len() == chart.len());
}

/// Runs the main job on `path` (a drive CSV) into `reports/` beside it; it must succeed.
/// Returns the page, results.csv and stderr; the page must stay small (charts and views are
/// bounded whatever the drive's length).
fn bounded_report(path: &std::path::Path) -> (String, String, String) {
    let out = path.parent().unwrap().join("reports");
    let output = run(&[path.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    let folder = out.join(path.file_stem().unwrap());
    let page = std::fs::read_to_string(folder.join("index.html")).unwrap();
    assert!(page.len() < 3_000_000, "page of {} bytes", page.len());
    let csv = std::fs::read_to_string(folder.join("results.csv")).unwrap();
    (page, csv, stderr(&output))
}

#[test]
fn main_job_streams_a_long_measured_drive_into_a_small_page() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("long_drive.csv");
    let mut file = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
    // A byte-order mark, 10 Hz for about 8.3 h, with a standstill gap and a repeated time.
    file.write_all(b"\xEF\xBB\xBFtime_s,speed_kmh,lat,lon,elevation_m\n").unwrap();
    let rows = 300_000;
    for k in 0..rows {
        let phase = (k % 3000) as f64 / 3000.0;
        let v = if phase < 0.8 { 60.0 * (phase * std::f64::consts::PI / 0.8).sin() } else { 0.0 };
        let t = k as f64 / 10.0 + if k >= 2950 { 20.0 } else { 0.0 };
        let a = k as f64 * 1e-5;
        writeln!(file, "{t:.1},{v:.2},{:.6},{:.6},{:.1}", 48.2 + 0.01 * a.sin(), 16.3 + 0.01 * a.cos(), 200.0 + a)
            .unwrap();
        if k == 1000 {
            writeln!(file, "{t:.1},{v:.2},,,").unwrap();
        }
    }
    drop(file);
    let (page, csv, warnings) = bounded_report(&path);
    assert!(page.contains("RWD"));
    assert!(warnings.contains("bridged at standstill") && warnings.contains("merged"), "{warnings}");
    // One row per vehicle x mode of the default run (the Leaf electric, the X5 in its four modes)
    // and the LTM comparison pair, in that order, all on the one measured drive.
    let mut reader = csv::Reader::from_reader(csv.as_bytes());
    let header = reader.headers().unwrap().clone();
    let column = |name: &str| header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"));
    let (drive, scenario, model, vehicle, mode, status) =
        (column("drive"), column("scenario"), column("model"), column("vehicle"), column("mode"), column("status"));
    let (distance, duration) = (column("distance_km"), column("duration_s"));
    let rows: Vec<csv::StringRecord> = reader.records().map(|r| r.unwrap()).collect();
    let got: Vec<[&str; 6]> =
        rows.iter().map(|r| [&r[drive], &r[scenario], &r[model], &r[vehicle], &r[mode], &r[status]]).collect();
    assert_eq!(
        got,
        [
            ["RWD", "real-drive", "avm", "leaf-ze0", "electric", "incomplete"],
            ["RWD", "real-drive", "avm", "x5-40e", "electric", "incomplete"],
            ["RWD", "real-drive", "avm", "x5-40e", "plugin", "ok"],
            ["RWD", "real-drive", "avm", "x5-40e", "hybrid", "ok"],
            ["RWD", "real-drive", "avm", "x5-40e", "ice", "ok"],
            ["RWD", "real-drive", "ltm", "leaf-ze0", "electric", "incomplete"],
            ["RWD", "real-drive+ltm-aux-loads", "ltm", "leaf-ze0", "electric", "incomplete"],
        ],
        "{csv}"
    );
    // The runs that finish drive the whole trace: 100 lobes of 60 km/h x sin over 240 s, each
    // (60 / 3.6) x (2 / pi) x 240 = 2546.48 m, in 29,999.9 s plus the 20 s standstill gap.
    for row in rows.iter().filter(|r| &r[status] == "ok") {
        let (km, s): (f64, f64) = (row[distance].parse().unwrap(), row[duration].parse().unwrap());
        assert!((km - 254.648).abs() < 0.01 && (s - 30_019.9).abs() < 1e-6, "{km} km, {s} s");
    }
}

#[test]
fn a_drive_of_several_days_runs_end_to_end_in_a_bounded_page() {
    // 1 Hz for 60 h (beyond the former 48 h limit), semicolon-separated with decimal commas,
    // moving along a line with a hill: the streamed reader, the raised limits, the thinned map
    // and profile, and the charts' envelopes in one run.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("three_days.csv");
    let mut file = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
    file.write_all(b"Time [s];Speed [km/h];Latitude;Longitude;Altitude [m]\n").unwrap();
    let rows = 60 * 3600;
    let mut distance_m = 0.0;
    for k in 0..rows {
        let phase = (k % 600) as f64 / 600.0;
        let v_kmh = if phase < 0.85 { 70.0 * (phase * std::f64::consts::PI / 0.85).sin() } else { 0.0 };
        distance_m += v_kmh / 3.6;
        let lat = 47.0 + distance_m / 111_000.0 * 0.01;
        let ele = 300.0 + 40.0 * (distance_m / 20_000.0).sin();
        writeln!(
            file,
            "{k};{};{};16,5;{}",
            format!("{v_kmh:.2}").replace('.', ","),
            format!("{lat:.6}").replace('.', ","),
            format!("{ele:.1}").replace('.', ",")
        )
        .unwrap();
    }
    drop(file);
    let (page, csv, _) = bounded_report(&path);
    assert!(page.contains("<svg"), "no charts");
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "distance_km").expect("distance_km column");
    let ice = csv.lines().find(|l| l.contains(",ice,")).expect("an ICE row");
    let km: f64 = ice.split(',').nth(col).unwrap().parse().unwrap();
    // The drive's own distance (the ICE run follows the whole trace).
    assert!((km - distance_m / 1000.0).abs() < 0.02 * distance_m / 1000.0, "{km} km vs {} km", distance_m / 1000.0);
}
