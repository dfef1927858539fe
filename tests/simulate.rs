//! `simulate`, `cycles`, `vehicles`: the JSON contract, the thesis's Table 11 values and the
//! bad-input messages.

use crate::util::{assert_bad_input, jc08, run, stdout};

fn simulate_json(args: &[&str]) -> serde_json::Value {
    let mut all = vec!["simulate", "--format", "json"];
    all.extend_from_slice(args);
    crate::util::run_json(&all)
}

#[test]
fn json_contract_has_every_field() {
    let json = simulate_json(&["--cycle", "nedc", "--vehicle", "x5-40e", "--mode", "hybrid", "--soc0", "50"]);
    crate::util::assert_result_contract(&json);
    assert_eq!(json["model"], "avm");
    assert_eq!(json["mode"], "hybrid");
    // Section 3.2.7 and Table 1: CO2 = battery kWh x grid factor + fuel kg x 3.908; the two
    // mixes differ by the battery's energy times (0.506 - 0.219) kg/kWh, to round-off.
    let (battery, fuel) = (json["battery_kwh"].as_f64().unwrap(), json["fuel_kg"].as_f64().unwrap());
    let (japan, austria) = (json["co2_kg"]["japan"].as_f64().unwrap(), json["co2_kg"]["austria"].as_f64().unwrap());
    assert!((japan - (battery * 0.506 + fuel * 3.908)).abs() < 1e-9, "{japan} vs {battery} kWh, {fuel} kg");
    assert!((austria - (battery * 0.219 + fuel * 3.908)).abs() < 1e-9, "{austria} vs {battery} kWh, {fuel} kg");
    assert!(fuel > 0.0, "hybrid mode burns fuel");
    assert_eq!(json["completed"], true);
    let energy = json["battery_kwh"].as_f64().unwrap() + json["fuel_l"].as_f64().unwrap() * 9.2;
    assert!((energy - json["energy_kwh"].as_f64().unwrap()).abs() < 1e-9);
}

/// Thesis Table 11: the simulated value within `tolerance` of the thesis's simulated value,
/// and within 0.2 % of what this model gave when the tolerance was set (`measured`: Leaf JC08
/// 12.59, NEDC 13.86 kWh/100 km, X5 ICE JC08 7.43 l/100 km), so a drift of the model shows
/// long before it leaves the thesis's band.
fn assert_near(value: f64, thesis: f64, measured: f64, tolerance: f64, what: &str) {
    let deviation = (value - thesis) / thesis;
    eprintln!("{what}: {value:.3} vs thesis {thesis} ({:+.2} %)", deviation * 100.0);
    assert!(deviation.abs() < tolerance, "{what}: {value} vs {thesis}");
    assert!((value / measured - 1.0).abs() < 0.002, "{what}: {value} vs {measured} before");
}

#[test]
fn table_11_leaf_nedc() {
    let json = simulate_json(&["--cycle", "nedc", "--vehicle", "leaf-ze0", "--mode", "electric"]);
    assert_near(json["kwh_per_100km"].as_f64().unwrap(), 13.65, 13.86, 0.02, "Leaf NEDC kWh/100 km");
}

#[test]
#[ignore = "needs ../shared/reference"]
fn table_11_leaf_jc08() {
    let jc08 = jc08();
    // A file is a real drive by default; Table 11 is under test-cycle conditions.
    let json = simulate_json(&[
        "--cycle",
        jc08.to_str().unwrap(),
        "--vehicle",
        "leaf-ze0",
        "--mode",
        "electric",
        "--scenario",
        "test-cycle",
    ]);
    assert_near(json["kwh_per_100km"].as_f64().unwrap(), 12.37, 12.59, 0.02, "Leaf JC08 kWh/100 km");
}

#[test]
#[ignore = "needs ../shared/reference"]
fn table_11_x5_ice_jc08() {
    let jc08 = jc08();
    let json = simulate_json(&[
        "--cycle",
        jc08.to_str().unwrap(),
        "--vehicle",
        "x5-40e",
        "--mode",
        "ice",
        "--scenario",
        "test-cycle",
    ]);
    assert_near(json["l_per_100km"].as_f64().unwrap(), 7.43, 7.43, 0.005, "X5 ICE JC08 l/100 km");
}

/// Issue 22, done when: from SoC0 100 % the plug-in mode's threshold stays at 10 m/s (it is
/// referred to the initial SoC, which the SoC never exceeds), so the battery drives the slow
/// parts and the engine never charges above the 90 % ceiling.
#[test]
fn plugin_nedc_from_a_full_battery_draws_the_battery() {
    let json = simulate_json(&["--cycle", "nedc", "--vehicle", "x5-40e", "--mode", "plugin"]);
    assert_eq!(json["soc_start_pct"], 100.0);
    let battery = json["battery_kwh"].as_f64().unwrap();
    let soc_end = json["soc_end_pct"].as_f64().unwrap();
    eprintln!("NEDC plug-in from 100 %: battery {battery:.3} kWh, SoC end {soc_end:.2} %");
    assert!(battery > 0.1, "{battery} kWh");
    // SoC = 100 % - battery / 6.8 kWh (Eq. 10 integrated; no charging from outside).
    assert!((soc_end - (100.0 - battery / 6.8 * 100.0)).abs() < 1e-6, "{soc_end} vs {battery} kWh");
    assert!(json["fuel_kg"].as_f64().unwrap() > 0.0);
}

#[test]
fn empty_battery_ends_cleanly() {
    let json = simulate_json(&["--cycle", "nedc", "--vehicle", "x5-40e", "--mode", "electric", "--soc0", "5"]);
    assert_eq!(json["completed"], false);
    assert!(json["distance_km"].as_f64().unwrap() < 11.0);
}

#[test]
fn parameter_flags_change_the_result() {
    let base = simulate_json(&["--cycle", "nedc", "--vehicle", "leaf-ze0"]);
    let heavy = simulate_json(&["--cycle", "nedc", "--vehicle", "leaf-ze0", "--mass-kg", "2000"]);
    let lossy = simulate_json(&["--cycle", "nedc", "--vehicle", "leaf-ze0", "--eta-ep", "0.8"]);
    let aux = simulate_json(&["--cycle", "nedc", "--vehicle", "leaf-ze0", "--aux-w", "750", "--ac-w", "1000"]);
    let e = |j: &serde_json::Value| j["kwh_per_100km"].as_f64().unwrap();
    assert!(e(&heavy) > e(&base));
    assert!(e(&lossy) > e(&base));
    assert!(e(&aux) > e(&base));
    let file = simulate_json(&["--cycle", "nedc", "--vehicle", "fixtures/vehicles/leaf_light.toml"]);
    assert!(e(&file) < e(&base));
    assert_eq!(file["vehicle"], "leaf-light");
}

#[test]
fn csv_cycle_and_trace_output() {
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("trace.csv");
    let output = run(&[
        "simulate",
        "--cycle",
        "fixtures/cycles/short_trip.csv",
        "--vehicle",
        "leaf-ze0",
        "--trace",
        trace.to_str().unwrap(),
    ]);
    assert!(output.status.success());
    assert!(stdout(&output).contains("kWh/100 km"));
    let text = std::fs::read_to_string(&trace).unwrap();
    assert!(text.starts_with("time_s,target_speed_mps,speed_mps"));
    assert_eq!(text.lines().count(), 501, "50 s at 0.1 s plus the header");
}

#[test]
fn table_output_is_readable() {
    let output = run(&["simulate", "--cycle", "nedc", "--vehicle", "leaf-ze0"]);
    let text = stdout(&output);
    assert!(text.contains("EC rate") && text.contains("control error"), "{text}");
}

#[test]
fn bad_inputs_exit_2_with_one_line() {
    assert_bad_input(
        &run(&["simulate", "--cycle", "nedc", "--vehicle", "tesla"]),
        &["--vehicle", "x5-40e", "leaf-ze0"],
    );
    assert_bad_input(
        &run(&["simulate", "--cycle", "nedc", "--vehicle", "leaf-ze0", "--mode", "warp"]),
        &["--mode", "hybrid"],
    );
    assert_bad_input(
        &run(&["simulate", "--cycle", "nedc", "--vehicle", "leaf-ze0", "--mode", "ice"]),
        &["combustion engine"],
    );
    assert_bad_input(&run(&["simulate", "--cycle", "moon", "--vehicle", "leaf-ze0"]), &["--cycle", "nedc"]);
    assert_bad_input(
        &run(&["simulate", "--cycle", "fixtures/cycles/bad_row.csv", "--vehicle", "leaf-ze0"]),
        &["bad_row.csv", "line 4"],
    );
    assert_bad_input(
        &run(&["simulate", "--cycle", "fixtures/cycles/nan_speed.csv", "--vehicle", "leaf-ze0"]),
        &["nan_speed.csv", "line 4"],
    );
    assert_bad_input(
        &run(&["simulate", "--cycle", "fixtures/cycles/negative_speed.csv", "--vehicle", "leaf-ze0"]),
        &["negative_speed.csv", "line 4", ">= 0"],
    );
    assert_bad_input(
        &run(&["simulate", "--cycle", "nedc", "--vehicle", "fixtures/vehicles/bad_mass_type.toml"]),
        &["bad_mass_type.toml", "line"],
    );
    assert_bad_input(
        &run(&["simulate", "--cycle", "nedc", "--vehicle", "leaf-ze0", "--soc0", "150"]),
        &["initial_soc_pct"],
    );
    assert_bad_input(
        &run(&["simulate", "--cycle", "nedc", "--vehicle", "leaf-ze0", "--eta-ep", "1.5"]),
        &["electric_path_efficiency"],
    );
    assert_bad_input(&run(&["simulate", "--cycle", "nedc", "--vehicle", "leaf-ze0", "--grid", "mars"]), &["--grid"]);
}

#[test]
#[ignore = "needs ../shared/reference"]
fn measured_noise_is_clamped_with_a_warning() {
    let jc08 = jc08();
    let output = run(&["simulate", "--cycle", jc08.to_str().unwrap(), "--vehicle", "leaf-ze0"]);
    assert!(output.status.success());
    assert!(crate::util::stderr(&output).contains("clamped to 0"));
}

#[test]
fn catalog_commands() {
    let output = run(&["cycles"]);
    assert!(output.status.success());
    assert!(stdout(&output).contains("nedc") && stdout(&output).contains("1180"));
    let output = run(&["vehicles"]);
    assert!(stdout(&output).contains("x5-40e") && stdout(&output).contains("leaf-ze0"));
    let output = run(&["vehicles", "show", "x5-40e"]);
    let text = stdout(&output);
    assert!(text.contains("mass_kg = 2377.0"));
    // What `vehicles show` prints can be passed back as --vehicle FILE.toml.
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("x5.toml");
    std::fs::write(&file, text).unwrap();
    let json = simulate_json(&["--cycle", "nedc", "--vehicle", file.to_str().unwrap(), "--mode", "ice"]);
    assert_eq!(json["vehicle"], "x5-40e");
    assert_bad_input(&run(&["vehicles", "show", "tesla"]), &["tesla"]);
}

#[test]
#[ignore = "needs ../shared/reference"]
fn cycle_names_resolve_through_the_search_path() {
    let jc08 = jc08();
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(&jc08, dir.path().join("jc08.csv")).unwrap();
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_routes2report"))
        .args(["simulate", "--cycle", "jc08", "--vehicle", "leaf-ze0", "--format", "json"])
        .env("ROUTES2REPORT_CYCLES", dir.path())
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", crate::util::stderr(&output));
    let json: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(json["cycle"], "jc08");
    let listing = std::process::Command::new(env!("CARGO_BIN_EXE_routes2report"))
        .arg("cycles")
        .env("ROUTES2REPORT_CYCLES", dir.path())
        .output()
        .unwrap();
    let text = stdout(&listing);
    assert!(text.contains("jc08") && text.contains("1208"), "{text}");
}

#[test]
#[ignore = "needs ../shared/reference"]
fn built_in_nedc_matches_the_reference_rendering() {
    let path = crate::util::reference("cycles/nedc.csv");
    let reference =
        routes2report::cycle::Cycle::from_csv_path(&path, routes2report::cycle::DriveKind::StandardCycle).unwrap();
    let built_in = routes2report::cycle::Cycle::nedc();
    assert_eq!(reference.time_s.len(), built_in.time_s.len());
    let mut worst = 0.0f64;
    let mut differing = 0;
    for k in 0..built_in.time_s.len() {
        let delta = (reference.speed_mps[k] - built_in.speed_mps[k]).abs() * 3.6;
        worst = worst.max(delta);
        if delta > 0.5 {
            differing += 1;
        }
    }
    let (d_ref, d_ours) = (reference.key_data().distance_m, built_in.key_data().distance_m);
    eprintln!(
        "NEDC vs reference: {differing} samples differ by > 0.5 km/h, worst {worst:.2} km/h; {d_ours:.1} m vs {d_ref:.1} m"
    );
    // The reference folds some two-stage decelerations and gear changes into single ramps; the
    // built-in follows the R83 operation table literally, so compare the key data.
    assert!((d_ref - d_ours).abs() / d_ref < 0.002);
    let (k_ref, k_ours) = (reference.key_data(), built_in.key_data());
    assert_eq!(k_ref.duration_s, k_ours.duration_s);
    assert!((k_ref.max_speed_kmh - k_ours.max_speed_kmh).abs() < 1e-9);
    assert!((k_ref.idle_share - k_ours.idle_share).abs() < 0.01);
    assert!(worst <= 3.0 + 1e-9, "speeds differ by at most one ramp step: {worst}");
}
