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

/// Runs `validate` with any arguments.
fn run_args(args: &[&std::ffi::OsStr]) -> std::process::Output {
    Command::new(BIN).arg("validate").args(args).output().expect("binary runs")
}

fn number(header: &[String], row: &[String], name: &str) -> f64 {
    field(header, row, name).parse().unwrap_or_else(|_| panic!("{name} = {:?}", field(header, row, name)))
}

#[test]
fn fit_at_a_bound_is_visible_in_csv_page_and_stderr() {
    // A vehicle whose road load alone needs far more energy than the fixtures' batteries gave.
    let out = tempfile::tempdir().unwrap();
    let vehicle = Path::new(FIXTURES).join("overstated_roadload_vehicle.toml");
    let output = run_validate(Path::new(FIXTURES), out.path(), &["--vehicle", vehicle.to_str().unwrap()]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("fit_status at_bound"), "{stderr}");
    assert!(stderr.contains("fit at a bound: eta_traction = 1") && stderr.contains("upper bound"), "{stderr}");
    assert!(stderr.contains("impossible") && stderr.contains("road-load work"), "{stderr}");
    let (header, rows) = read_csv(&out.path().join("validation.csv"));
    for row in &rows {
        assert_eq!(field(&header, row, "fit_status"), "at_bound");
        assert!(field(&header, row, "fit_bounds").contains("eta_traction=1@upper"), "{row:?}");
        assert_eq!(field(&header, row, "plausibility"), "impossible");
        // The road-load work exceeds the measured net energy: the reason is in the row.
        assert!(number(&header, row, "road_load_wh_per_km") > number(&header, row, "measured_wh_per_km"));
    }
    // Residuals only for the fit tests.
    assert!(field(&header, &rows[0], "fit_residual_pct").parse::<f64>().is_ok());
    assert_eq!(field(&header, &rows[2], "fit_residual_pct"), "");
    let html = std::fs::read_to_string(out.path().join("index.html")).unwrap();
    assert!(html.contains("not trustworthy") && html.contains("at its upper bound"), "page lacks the bound warning");
    assert!(html.contains("AVM fitted (at a bound!)"));
    let toml = std::fs::read_to_string(out.path().join("calibrated-vehicle.toml")).unwrap();
    assert!(toml.contains("fit_status = at_bound") && toml.contains("AT ITS UPPER BOUND"), "{toml}");
}

/// Writes a TOML manifest of (file, phases, cycle, role) entries.
fn write_manifest(path: &Path, entries: &[(&Path, Option<&str>, Option<&str>, Option<&str>)]) {
    let mut text = String::new();
    for (file, phases, cycle, role) in entries {
        text.push_str(&format!("[[test]]\nfile = {:?}\n", file.to_str().unwrap()));
        if let Some(p) = phases {
            text.push_str(&format!("phases = [{p}]\n"));
        }
        if let Some(c) = cycle {
            text.push_str(&format!("cycle = {c:?}\n"));
        }
        if let Some(r) = role {
            text.push_str(&format!("role = {r:?}\n"));
        }
        text.push('\n');
    }
    std::fs::write(path, text).unwrap();
}

#[test]
fn manifest_picks_phases_out_of_a_multi_phase_file() {
    let dir = tempfile::tempdir().unwrap();
    let fixtures = Path::new(FIXTURES);
    let multi = fixtures.join("multiphase/90000010 Test Data.txt");
    let udds = fixtures.join("90000001_udds_test_data.txt");
    let manifest = dir.path().join("tests.toml");
    write_manifest(
        &manifest,
        &[
            (&udds, None, None, None),
            (&multi, Some("1"), Some("hwy"), Some("fit")),
            (&multi, Some("2"), Some("JC08"), None),
        ],
    );
    let out = dir.path().join("manifest");
    let output = run_args(&["--tests".as_ref(), manifest.as_os_str(), "--out".as_ref(), out.as_os_str()]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let folder_out = dir.path().join("folder");
    let output = run_validate(fixtures, &folder_out, &[]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let (h1, by_manifest) = read_csv(&out.join("validation.csv"));
    let (h2, by_folder) = read_csv(&folder_out.join("validation.csv"));
    assert_eq!(by_manifest.len(), 3);
    let roles: Vec<&str> = by_manifest.iter().map(|r| field(&h1, r, "role")).collect();
    assert_eq!(roles, ["fit", "fit", "holdout"]);
    assert_eq!(field(&h1, &by_manifest[1], "test"), "90000010-p1");
    // The phases are the one-cycle files: same samples, same results (JC08 shifted in time).
    for (m, f) in [(1, 1), (2, 2)] {
        assert_eq!(field(&h1, &by_manifest[m], "cycle"), field(&h2, &by_folder[f], "cycle"));
        for column in ["distance_km", "measured_wh", "avm_wh", "avm_cal_wh", "road_load_wh_per_km", "standstill_w"] {
            let (a, b) = (number(&h1, &by_manifest[m], column), number(&h2, &by_folder[f], column));
            assert!((a - b).abs() <= 1e-9 * b.abs().max(1.0) + 0.051, "{column}: {a} vs {b}");
        }
    }
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(html.contains("id=\"phases\"") && html.contains("90000010-p2 (JC08)"));
    // The CSV form of the same manifest gives the same file.
    let csv_manifest = dir.path().join("tests.csv");
    std::fs::write(
        &csv_manifest,
        format!(
            "file,phases,cycle,role\n{},,,\n\"{}\",1,hwy,fit\n\"{}\",2,JC08,\n",
            udds.display(),
            multi.display(),
            multi.display()
        ),
    )
    .unwrap();
    let csv_out = dir.path().join("csv");
    let output = run_args(&["--tests".as_ref(), csv_manifest.as_os_str(), "--out".as_ref(), csv_out.as_os_str()]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    assert_eq!(
        std::fs::read(csv_out.join("validation.csv")).unwrap(),
        std::fs::read(out.join("validation.csv")).unwrap()
    );
}

#[test]
fn bad_manifest_exits_2_naming_the_entry() {
    let dir = tempfile::tempdir().unwrap();
    let multi = Path::new(FIXTURES).join("multiphase/90000010 Test Data.txt");
    let manifest = dir.path().join("tests.toml");
    write_manifest(&manifest, &[(&multi, Some("7"), None, None)]);
    let output =
        run_args(&["--tests".as_ref(), manifest.as_os_str(), "--out".as_ref(), dir.path().join("o").as_os_str()]);
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains("90000010 Test Data.txt") && stderr.contains("phase 7"), "{stderr}");
    write_manifest(&manifest, &[(&multi, Some("1"), None, Some("sometimes"))]);
    let output =
        run_args(&["--tests".as_ref(), manifest.as_os_str(), "--out".as_ref(), dir.path().join("o").as_os_str()]);
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("tests.toml") && stderr.contains("test 1") && stderr.contains("fit or holdout"),
        "{stderr}"
    );
}

#[test]
fn vehicles_from_coastdown_writes_the_si_toml() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("leaf.toml");
    // The 2013 Leaf's ANL D3 sheet in its own units.
    let output = Command::new(BIN)
        .args(["vehicles", "from-coastdown", "--test-weight-lb", "3302", "--a-lbf", "31.91"])
        .args(["--b-lbf-per-mph", "0.11159", "--c-lbf-per-mph2", "0.017757", "--name", "my-leaf", "--out"])
        .arg(&path)
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let vehicle = routes2report::vehicle::Vehicle::from_file(&path).unwrap();
    let d3 = routes2report::vehicle::Vehicle::resolve("leaf-2013-d3").unwrap();
    let (r, want) = (vehicle.road_load.unwrap(), d3.road_load.unwrap());
    assert_eq!(vehicle.name, "my-leaf");
    assert!((vehicle.mass_kg - d3.mass_kg).abs() < 0.05, "{}", vehicle.mass_kg);
    assert!((r.f0_n - want.f0_n).abs() < 0.005 && (r.f1_n_per_mps - want.f1_n_per_mps).abs() < 5e-5);
    assert!((r.f2_n_per_mps2 - want.f2_n_per_mps2).abs() < 5e-6, "{r:?}");
    let output = Command::new(BIN)
        .args(["vehicles", "from-coastdown", "--test-weight-lb", "0", "--a-lbf", "1"])
        .args(["--b-lbf-per-mph", "0", "--c-lbf-per-mph2", "0"])
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&output.stderr).contains("--test-weight-lb"));
}

/// The shared Leaf tests' files, or `None` (with the reason printed) when absent.
/// The shared Leaf D3 tests, for a test marked `#[ignore = "needs ../shared/reference"]`: panics
/// when the folder is absent, so an explicit run never passes without having checked anything.
fn shared_leaf_files() -> Vec<std::path::PathBuf> {
    assert!(Path::new(SHARED_D3).is_dir(), "{SHARED_D3} not found (shared reference data absent): this test needs it");
    let mut files: Vec<_> = std::fs::read_dir(SHARED_D3)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.to_string_lossy().ends_with("_test_data.txt"))
        .collect();
    files.sort();
    assert_eq!(files.len(), 4, "the four Leaf D3 tests (UDDS, HWFET, JC08, NEDC)");
    files
}

#[test]
#[ignore = "needs ../shared/reference"]
fn shared_leaf_through_a_manifest_equals_the_folder() {
    let files = shared_leaf_files();
    let dir = tempfile::tempdir().unwrap();
    let manifest = dir.path().join("leaf.toml");
    let entries: Vec<_> = files.iter().map(|f| (f.as_path(), None, None, None)).collect();
    write_manifest(&manifest, &entries);
    let by_manifest = dir.path().join("manifest");
    let output = run_args(&["--tests".as_ref(), manifest.as_os_str(), "--out".as_ref(), by_manifest.as_os_str()]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let by_folder = dir.path().join("folder");
    let output = run_validate(Path::new(SHARED_D3), &by_folder, &[]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    assert_eq!(
        std::fs::read(by_manifest.join("validation.csv")).unwrap(),
        std::fs::read(by_folder.join("validation.csv")).unwrap(),
        "manifest and folder give different results"
    );
    assert_eq!(
        std::fs::read(by_manifest.join("calibrated-vehicle.toml")).unwrap(),
        std::fs::read(by_folder.join("calibrated-vehicle.toml")).unwrap()
    );
    // Phases: NEDC = ECE (phase 1) + EUDC (phase 2); the per-phase figures add up to the test.
    let (header, rows) = read_csv(&by_folder.join("validation.csv"));
    let nedc = rows.iter().find(|r| field(&header, r, "cycle") == "NEDC").unwrap();
    let nedc_file = files.iter().find(|f| f.to_string_lossy().contains("nedc")).unwrap();
    write_manifest(
        &manifest,
        &[
            (nedc_file.as_path(), Some("1"), Some("ECE"), Some("holdout")),
            (nedc_file.as_path(), Some("2"), Some("EUDC"), Some("holdout")),
        ]
        .into_iter()
        .chain(files.iter().filter(|f| !f.to_string_lossy().contains("nedc")).map(|f| (f.as_path(), None, None, None)))
        .collect::<Vec<_>>(),
    );
    let phases_out = dir.path().join("phases");
    let output = run_args(&["--tests".as_ref(), manifest.as_os_str(), "--out".as_ref(), phases_out.as_os_str()]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let (h, prow) = read_csv(&phases_out.join("validation.csv"));
    let ece = prow.iter().find(|r| field(&h, r, "cycle") == "ECE").unwrap();
    let eudc = prow.iter().find(|r| field(&h, r, "cycle") == "EUDC").unwrap();
    let parts = number(&h, ece, "measured_wh") + number(&h, eudc, "measured_wh");
    // The reference README: ECE 405.5 Wh + EUDC 904.3 Wh; the phase-0 seconds at the ends hold the rest.
    assert!((number(&h, ece, "measured_wh") - 405.5).abs() < 2.0, "{}", number(&h, ece, "measured_wh"));
    assert!((number(&h, eudc, "measured_wh") - 904.3).abs() < 2.0, "{}", number(&h, eudc, "measured_wh"));
    assert!((parts - number(&header, nedc, "measured_wh")).abs() < 5.0, "{parts}");
}

#[test]
#[ignore = "needs ../shared/reference"]
fn shared_leaf_calibration_holds_on_unseen_cycles() {
    // Issue 11 item 4: one calibration fitted on UDDS + HWFET puts every other test within 3 %;
    // judged for generality by fitting on UDDS alone and checking HWFET, JC08 and NEDC.
    shared_leaf_files();
    for fit in ["UDDS,HWFET", "UDDS"] {
        let out = tempfile::tempdir().unwrap();
        let output = run_validate(Path::new(SHARED_D3), out.path(), &["--fit-cycles", fit]);
        assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
        let (header, rows) = read_csv(&out.path().join("validation.csv"));
        for row in &rows {
            assert_eq!(field(&header, row, "fit_status"), "ok", "fit on {fit}");
            assert_eq!(field(&header, row, "plausibility"), "ok", "{row:?}");
            let error = number(&header, row, "avm_cal_error_pct");
            assert!(
                error.abs() <= 3.0,
                "fit on {fit}: {} {} {error} %",
                field(&header, row, "test"),
                field(&header, row, "cycle")
            );
            // The thesis-default column stays beside it, uncalibrated (a number, not a target).
            assert!(number(&header, row, "avm_error_pct").is_finite());
        }
        if fit == "UDDS" {
            let roles: Vec<&str> = rows.iter().map(|r| field(&header, r, "role")).collect();
            assert_eq!(roles, ["fit", "holdout", "holdout", "holdout"]);
        }
    }
}
