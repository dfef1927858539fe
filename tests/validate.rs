//! `validate` (issue 8): the D3 reader on the self-made fixtures, the command end to end, bad
//! input, and the shared Argonne D3 tests of the 2013 Leaf (skipped when absent).

use std::path::Path;
use std::process::Command;

use routes2report::validate::d3;

const BIN: &str = env!("CARGO_BIN_EXE_routes2report");
const FIXTURES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/d3");
const SHARED_D3: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/reference/measured/anl_d3/2013_nissan_leaf");
const SHARED_SUMMARY: &str =
    concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/reference/measured/anl_d3/d3_selected_tests_summary.csv");

const REQUIRED_COLUMNS: [&str; 8] = [
    "test",
    "cycle",
    "distance_km",
    "measured_wh_per_km",
    "avm_wh_per_km",
    "avm_error_pct",
    "ltm_wh_per_km",
    "ltm_error_pct",
];

fn run_validate(d3_dir: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    Command::new(BIN)
        .arg("validate")
        .arg("--d3")
        .arg(d3_dir)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .expect("binary runs")
}

/// validation.csv as a header and rows of named fields.
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut reader = csv::Reader::from_path(path).unwrap();
    let header = reader.headers().unwrap().iter().map(str::to_string).collect();
    let rows = reader.records().map(|r| r.unwrap().iter().map(str::to_string).collect()).collect();
    (header, rows)
}

fn field<'a>(header: &[String], row: &'a [String], name: &str) -> &'a str {
    let idx = header.iter().position(|h| h == name).unwrap_or_else(|| panic!("column {name} missing"));
    &row[idx]
}

#[test]
fn d3_reader_on_fixture_matches_hand_calculation() {
    let test = d3::read_d3_file(&Path::new(FIXTURES).join("90000001_udds_test_data.txt")).unwrap();
    assert_eq!(test.id, "90000001");
    assert_eq!(test.cycle, "UDDS");
    assert_eq!(test.columns.speed, "Dyno_Speed[mph]");
    assert_eq!(test.columns.voltage, "HV_Battery_Voltage[V]");
    assert_eq!(test.columns.current, "HV_Battery_Current[A]");
    // The two t < 0 rows are dropped.
    assert_eq!(test.time_s.len(), 11);
    assert_eq!(test.initial_soc_pct, Some(75.0));
    // Hand calculation (fixtures/d3/README.md): 400 V x trapezoid of the current
    // 0,0,10,10,10,10,10,10,-10,-10,0 A at 0.1 s = 400 x (0.5 + 5 x 1 + 0 - 1 - 0.5) = 1600 J.
    assert!((test.dc_energy_j() - 1600.0).abs() < 1e-9, "{}", test.dc_energy_j());
    // 5.2 mph·s x 0.44704 m/s per mph.
    assert!((test.distance_m() - 2.324608).abs() < 1e-9, "{}", test.distance_m());
}

#[test]
fn validate_on_fixtures_writes_csv_and_page() {
    let out = tempfile::tempdir().unwrap();
    let fastsim = out.path().join("fastsim.csv");
    std::fs::write(&fastsim, "test,cycle,fastsim_wh,fastsim_vehicle\n90000002,HWFET,30.5,Made-up <BEV>\n").unwrap();
    // A plain folder name: written as a whole (temporary folder, then rename), twice over.
    let folder = out.path().join("validation");
    std::fs::create_dir_all(&folder).unwrap();
    std::fs::write(folder.join("stale.txt"), "old report").unwrap();
    let output = run_validate(Path::new(FIXTURES), &folder, &["--fastsim", fastsim.to_str().unwrap()]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    assert!(!folder.join("stale.txt").exists(), "the folder is replaced as a whole");
    let copied = std::fs::read_to_string(folder.join("fastsim.csv")).unwrap();
    assert!(copied.contains("fastsim_wh"));
    let out = tempfile::TempDir::new().unwrap();
    for name in ["validation.csv", "index.html", "calibrated-vehicle.toml"] {
        std::fs::copy(folder.join(name), out.path().join(name)).unwrap();
    }
    let (header, rows) = read_csv(&out.path().join("validation.csv"));
    for column in REQUIRED_COLUMNS {
        assert!(header.iter().any(|h| h == column), "column {column} missing in {header:?}");
    }
    assert_eq!(rows.len(), 3);
    let cycles: Vec<&str> = rows.iter().map(|r| field(&header, r, "cycle")).collect();
    assert_eq!(cycles, ["UDDS", "HWFET", "JC08"]);
    for row in &rows {
        for column in ["avm_error_pct", "ltm_error_pct", "avm_cal_error_pct"] {
            let value: f64 = field(&header, row, column).parse().unwrap_or(f64::NAN);
            assert!(value.is_finite(), "{column} = {}", field(&header, row, column));
        }
    }
    assert_eq!(field(&header, &rows[0], "role"), "fit");
    assert_eq!(field(&header, &rows[2], "role"), "holdout");
    // FASTSim only for the test it has; its Wh/km is per measured km.
    let hwy_km: f64 = field(&header, &rows[1], "distance_km").parse().unwrap();
    let fs: f64 = field(&header, &rows[1], "fastsim_wh_per_km").parse().unwrap();
    assert!((fs - 30.5 / hwy_km).abs() < 0.01 * fs, "{fs}");
    assert_eq!(field(&header, &rows[0], "fastsim_wh_per_km"), "not available");
    let html = std::fs::read_to_string(out.path().join("index.html")).unwrap();
    assert!(html.contains("Downloadable Dynamometer Database"));
    assert!(html.contains("mean absolute error"));
    assert!(html.contains("<svg"));
    // User text is escaped and the page loads nothing from outside.
    assert!(html.contains("Made-up &lt;BEV&gt;") && !html.contains("<BEV>"));
    assert!(!html.contains("<script") && !html.contains("src=\"http"));
    let toml = std::fs::read_to_string(out.path().join("calibrated-vehicle.toml")).unwrap();
    assert!(toml.contains("leaf-2013-d3-calibrated"), "{toml}");
}

#[test]
fn vehicle_without_ltm_data_says_not_available() {
    let out = tempfile::tempdir().unwrap();
    let output = run_validate(Path::new(FIXTURES), out.path(), &["--vehicle", "x5-40e", "--ltm-aux", "off"]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let (header, rows) = read_csv(&out.path().join("validation.csv"));
    for row in &rows {
        assert_eq!(field(&header, row, "ltm_wh_per_km"), "not available");
        assert_eq!(field(&header, row, "ltm_error_pct"), "not available");
        assert_eq!(field(&header, row, "fastsim_wh_per_km"), "not available");
    }
    let html = std::fs::read_to_string(out.path().join("index.html")).unwrap();
    assert!(html.contains("no LTM drivetrain data") && html.contains("FASTSim not run"));
}

#[test]
fn bad_d3_input_exits_2_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let good = std::fs::read_to_string(Path::new(FIXTURES).join("90000001_udds_test_data.txt")).unwrap();
    let bad = good.replacen("\n0.100\t0.000", "\n0.100\tfast", 1);
    let file = dir.path().join("5_udds_test_data.txt");
    std::fs::write(&file, bad).unwrap();
    let output = run_validate(dir.path(), &dir.path().join("out"), &[]);
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "{stderr}");
    assert!(
        lines[0].contains("5_udds_test_data.txt") && lines[0].contains("line 5") && lines[0].contains("Dyno_Speed"),
        "{stderr}"
    );
    assert!(!dir.path().join("out/validation.csv").exists());

    let empty = tempfile::tempdir().unwrap();
    let output = run_validate(empty.path(), &empty.path().join("out"), &[]);
    assert_eq!(output.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&output.stderr).contains("_test_data.txt"));
}

#[test]
#[ignore = "needs ../shared/reference"]
fn validate_on_shared_anl_d3_tests() {
    assert!(Path::new(SHARED_D3).is_dir(), "{SHARED_D3} not found (shared reference data absent): this test needs it");
    let out = tempfile::tempdir().unwrap();
    let output = run_validate(Path::new(SHARED_D3), out.path(), &[]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let (header, rows) = read_csv(&out.path().join("validation.csv"));
    for column in REQUIRED_COLUMNS {
        assert!(header.iter().any(|h| h == column), "column {column} missing");
    }
    assert_eq!(rows.len(), 4);
    let cycles: Vec<&str> = rows.iter().map(|r| field(&header, r, "cycle")).collect();
    assert_eq!(cycles, ["UDDS", "HWFET", "JC08", "NEDC"]);
    for row in &rows {
        for column in [
            "avm_error_pct",
            "avm_cal_error_pct",
            "ltm_error_pct",
            "measured_wh_per_km",
            "avm_wh_per_km",
            "distance_km",
        ] {
            let value: f64 = field(&header, row, column).parse().unwrap_or(f64::NAN);
            assert!(value.is_finite(), "{column} = {}", field(&header, row, column));
        }
    }
    // The measured DC energy agrees with the reference summary's own integral (read, not copied).
    if let Ok(mut summary) = csv::Reader::from_path(SHARED_SUMMARY) {
        let sh: Vec<String> = summary.headers().unwrap().iter().map(str::to_string).collect();
        for record in summary.records() {
            let record: Vec<String> = record.unwrap().iter().map(str::to_string).collect();
            let id = field(&sh, &record, "anl_test_id");
            let expected: f64 = field(&sh, &record, "dc_energy_wh_t_ge_0").parse().unwrap();
            let row = rows.iter().find(|r| field(&header, r, "test") == id).expect("test in validation.csv");
            let measured: f64 = field(&header, row, "measured_wh").parse().unwrap();
            assert!((measured / expected - 1.0).abs() < 1e-3, "{id}: {measured} vs {expected}");
        }
    } else {
        eprintln!("skipped part: {SHARED_SUMMARY} not readable");
    }
}
