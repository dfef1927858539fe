//! `vehicles from-epa`, `vehicles search --epa` and `validate --epa` on a made-up list in the
//! EPA Test Car List's format (always) and on the shared 2013/2016 lists (ignored without them).

use crate::util::{assert_bad_input, reference, run, run_json, stderr, stdout};

const LIST: &str = "fixtures/epa/made_up_test_car_list.csv";

/// l/100 km from mpg (exact US gallon and mile).
fn l100(mpg: f64) -> f64 {
    100.0 * 3.785411784 / 1.609344 / mpg
}

/// The stated residual of `simulate --cycle NAME` in a from-epa file, % and the measured value.
fn stated(text: &str, cycle: &str) -> (f64, f64) {
    let residual: f64 = text
        .lines()
        .find_map(|l| l.strip_prefix(&format!("# residual {cycle} ")))
        .and_then(|rest| rest.trim_end_matches('%').trim().parse().ok())
        .unwrap_or_else(|| panic!("no residual for {cycle} in:\n{text}"));
    let measured: f64 = text
        .lines()
        .find(|l| l.contains(&format!("simulate --cycle {cycle} --mode ice")))
        .and_then(|l| l.split_whitespace().last())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no measured value for {cycle}"));
    (residual, measured)
}

/// Writes the vehicle file of `id`, then checks that `simulate --cycle udds|hwfet --mode ice`
/// reproduces the measured tests within the residuals the file states (the raw figure, as
/// `validate::epa_vehicle::reproduction` states it); a conventional car's SoC-corrected figure
/// is its raw one.
fn reproduces(list: &str, id: &str, config: Option<&str>) -> String {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("car.toml");
    let out_s = out.to_str().unwrap();
    let mut args = vec!["vehicles", "from-epa", list, "--vehicle-id", id, "--out", out_s];
    if let Some(c) = config {
        args.extend(["--config", c]);
    }
    let output = run(&args);
    assert!(output.status.success(), "{}", stderr(&output));
    let text = std::fs::read_to_string(&out).unwrap();
    for cycle in ["udds", "hwfet"] {
        let (residual, measured) = stated(&text, cycle);
        let json = run_json(&["simulate", "--vehicle", out_s, "--cycle", cycle, "--mode", "ice", "--format", "json"]);
        let sim = json["l_per_100km"].as_f64().unwrap();
        if text.contains("powertrain = \"conventional\"") {
            assert_eq!(json["l_per_100km_soc_corrected"].as_f64().unwrap(), sim, "{id} {cycle}");
        }
        let error = (sim / measured - 1.0) * 100.0;
        assert!((error - residual).abs() < 0.01, "{id} {cycle}: {sim} vs {measured}: {error} % stated {residual} %");
    }
    text
}

#[test]
fn search_lists_ids_and_configurations() {
    let output = run(&["vehicles", "search", "made up wagon", "--epa", LIST]);
    assert!(output.status.success(), "{}", stderr(&output));
    let text = stdout(&output);
    assert_eq!(text.lines().filter(|l| l.starts_with("MU-CONV-2")).count(), 2, "{text}");
    assert!(!text.contains("MU-CONV-1"));
    assert_bad_input(&run(&["vehicles", "search", "no such car", "--epa", LIST]), &[LIST, "no such car"]);
}

#[test]
fn from_epa_conventional_car_reproduces_its_tests() {
    let text = reproduces(LIST, "MU-CONV-1", None);
    assert!(text.contains("powertrain = \"conventional\""), "{text}");
    assert!(text.contains("fuel_consumption_rise_at_rated_power = 0.5"));
    assert!(text.contains("line 2: MU0001") && text.contains("line 4: MU0003"), "{text}");
    // The two HWFET tests (44.5 and 45.5 mpg) are averaged in l/100 km.
    let (_, hwfet) = stated(&text, "hwfet");
    assert!((hwfet - (l100(44.5) + l100(45.5)) / 2.0).abs() < 1e-3, "{hwfet}");
    // Test mass from the equivalent test weight: 3500 lb.
    assert!(text.contains("mass_kg = 1587.5"), "{text}");
}

#[test]
fn from_epa_plug_in_and_diesel() {
    let text = reproduces(LIST, "MU-PHEV-1", None);
    assert!(text.contains("powertrain = \"plug-in\""), "{text}");
    assert!(text.contains("use --mode ice"), "{text}");
    let text = reproduces(LIST, "MU-DSL-1", None);
    assert!(text.contains("fuel_density_kg_per_l = 0.832"), "{text}");
    reproduces(LIST, "MU-CONV-2", Some("1"));
}

#[test]
fn from_epa_bad_requests_exit_2_with_one_line() {
    assert_bad_input(&run(&["vehicles", "from-epa", LIST, "--vehicle-id", "MU-CONV-2"]), &[LIST, "--config"]);
    assert_bad_input(&run(&["vehicles", "from-epa", LIST, "--vehicle-id", "nope"]), &[LIST, "nope"]);
    assert_bad_input(&run(&["vehicles", "from-epa", LIST, "--vehicle-id", "MU-EV-1"]), &[LIST, "electricity"]);
    assert_bad_input(&run(&["vehicles", "from-epa", LIST, "--vehicle-id", "MU-FFV-1"]), &[LIST, "gasoline or diesel"]);
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.csv");
    let text = std::fs::read_to_string(crate::util::root().join(LIST)).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    lines[3] = lines[3].replace(",3500,", ",heavy,");
    std::fs::write(&bad, lines.join("\n")).unwrap();
    let bad_s = bad.to_str().unwrap();
    assert_bad_input(
        &run(&["vehicles", "from-epa", bad_s, "--vehicle-id", "MU-CONV-1"]),
        &["bad.csv", "line 4", "Equivalent Test Weight (lbs.)", "heavy"],
    );
    std::fs::write(&bad, "a,b\n1,2\n").unwrap();
    assert_bad_input(&run(&["validate", "--epa", bad_s]), &["bad.csv", "line 1", "Model Year"]);
}

#[test]
fn validate_epa_writes_csv_and_page() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("epa");
    let output = run(&["validate", "--epa", LIST, "--out", out.to_str().unwrap()]);
    assert!(output.status.success(), "{}", stderr(&output));
    let csv = std::fs::read_to_string(out.join("epa-validation.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(
        header.starts_with("vehicle_id,config,model_year,make,model,powertrain,fuel,form,fit_set,test,role"),
        "{header}"
    );
    assert!(header.contains("fit_status") && header.contains("error_pct"));
    let rows: Vec<&str> = csv.lines().collect();
    let holdout = rows.iter().filter(|l| l.starts_with("MU-CONV-1,") && l.contains(",ftp,hwfet,holdout,")).count();
    assert_eq!(holdout, 2, "thesis and extended forms: {csv}");
    assert!(rows.iter().any(|l| l.starts_with("MU-EV-1,") && l.contains("not_fitted")), "{csv}");
    // A US06 row is a hold-out test of both fit sets.
    let us06 = rows.iter().filter(|l| l.starts_with("MU-CONV-2,0,") && l.contains(",us06,holdout,")).count();
    assert_eq!(us06, 4, "two forms x two fit sets: {csv}");
    assert!(stdout(&output).lines().any(|l| l.contains("ftp+hwfet") && l.contains("us06")), "{}", stdout(&output));
    let page = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(page.contains("conventional gasoline") && page.contains("90th percentile"), "{page}");
    // --make/--model pick vehicles.
    let output = run(&["validate", "--epa", LIST, "--model", "wagon", "--out", out.to_str().unwrap()]);
    assert!(output.status.success(), "{}", stderr(&output));
    let csv = std::fs::read_to_string(out.join("epa-validation.csv")).unwrap();
    assert!(csv.lines().skip(1).all(|l| l.starts_with("MU-CONV-2,")), "{csv}");
    assert_bad_input(
        &run(&["validate", "--epa", LIST, "--make", "nobody", "--out", out.to_str().unwrap()]),
        &["--make"],
    );
}

const LIST_2013: &str = "vehicles/epa_test_car_list/2013_test_car_list_without_us06.csv";
const LIST_2016: &str = "vehicles/epa_test_car_list/2016_test_car_list_without_us06.csv";

#[test]
#[ignore = "needs ../shared/reference"]
fn x5_xdrive40e_and_a_conventional_car_from_the_2016_list() {
    let list = reference(LIST_2016);
    let list = list.to_str().unwrap();
    let text = reproduces(list, "0F74534", None);
    assert!(text.contains("2016 BMW X5 xDrive40e") && text.contains("powertrain = \"plug-in\""), "{text}");
    let text = reproduces(list, "14-ZE1A", None);
    assert!(text.contains("TOYOTA COROLLA") && text.contains("fit_status ok"), "{text}");
}

/// The measured HWFET error distribution the README states (fit on the FTP bags alone).
#[test]
#[ignore = "needs ../shared/reference"]
fn hwfet_from_ftp_over_both_lists() {
    for (list, median_max, p90_max) in [(LIST_2013, 3.5, 9.0), (LIST_2016, 3.5, 9.5)] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("epa");
        let path = reference(list);
        let output = run(&["validate", "--epa", path.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        assert!(output.status.success(), "{}", stderr(&output));
        let text = stdout(&output);
        let line = text
            .lines()
            .find(|l| {
                l.starts_with("conventional gasoline")
                    && l.contains(" ftp ")
                    && l.contains("hwfet")
                    && l.contains("extended")
            })
            .unwrap_or_else(|| panic!("{text}"));
        let numbers: Vec<f64> = line.split_whitespace().filter_map(|w| w.trim_end_matches('%').parse().ok()).collect();
        let (n, median, p90) = (numbers[0], numbers[1], numbers[2]);
        assert!(n > 800.0 && median < median_max && p90 < p90_max, "{list}: {line}");
    }
}

/// Issue 30 item 3: a hybrid built from the EPA list (the 2016 Prius, fitted with the ice-mode
/// recuperation credit of 0.4) never has a negative fuel rate on US06 (before the fix 122 s of
/// it did), and its SoC-corrected fuel is at most its raw fuel (the credit left at the end is
/// stored energy).
#[test]
#[ignore = "needs ../shared/reference"]
fn epa_hybrid_on_us06_never_burns_negative_fuel() {
    let list = reference(LIST_2016);
    let dir = tempfile::tempdir().unwrap();
    let car = dir.path().join("prius.toml");
    let trace = dir.path().join("us06.csv");
    let (car_s, trace_s) = (car.to_str().unwrap(), trace.to_str().unwrap());
    let args = ["vehicles", "from-epa", list.to_str().unwrap(), "--vehicle-id", "16-ZV1H", "--config", "1"];
    let output = run(&[&args[..], &["--out", car_s]].concat());
    assert!(output.status.success(), "{}", stderr(&output));
    let text = std::fs::read_to_string(&car).unwrap();
    assert!(text.contains("powertrain = \"hybrid\"") && text.contains("ice_mode_recuperation_share = 0.4"), "{text}");
    let json = run_json(&[
        "simulate",
        "--vehicle",
        car_s,
        "--cycle",
        "us06",
        "--mode",
        "ice",
        "--format",
        "json",
        "--trace",
        trace_s,
    ]);
    let csv = std::fs::read_to_string(&trace).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "fuel_rate_kg_per_s").expect("fuel rate column");
    let rates: Vec<f64> = lines.map(|l| l.split(',').nth(col).unwrap().parse().unwrap()).collect();
    assert!(rates.len() > 5000, "{} steps", rates.len());
    let negative = rates.iter().filter(|r| **r < 0.0).count();
    assert_eq!(negative, 0, "{negative} steps with negative fuel");
    let (raw, corrected) = (json["fuel_l"].as_f64().unwrap(), json["fuel_l_soc_corrected"].as_f64().unwrap());
    assert!(corrected > 0.0 && corrected <= raw, "{corrected} vs {raw}");
}
