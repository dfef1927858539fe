//! `simulate --model ltm` and `compare`: the JSON contract with the LTM's extra figures, the
//! trace's operating-point columns, the side-by-side table and the bad-input messages.

use crate::util::{assert_bad_input, jc08, reference, run, stderr, stdout};

use crate::util::run_json as json;

/// `simulate --model ltm` of the Leaf on NEDC as JSON, with `extra` flags.
fn ltm_nedc(extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["simulate", "--model", "ltm", "--vehicle", "leaf-ze0", "--cycle", "nedc", "--format", "json"];
    args.extend_from_slice(extra);
    json(&args)
}

#[test]
fn simulate_ltm_json_has_the_avm_fields_and_the_ltm_details() {
    let v = ltm_nedc(&[]);
    crate::util::assert_result_contract(&v);
    assert_eq!(v["model"], "ltm");
    assert_eq!(v["mode"], "electric");
    let km_per_kwh = v["km_per_kwh"].as_f64().unwrap();
    let kwh_per_100km = v["kwh_per_100km"].as_f64().unwrap();
    assert!((km_per_kwh * kwh_per_100km - 100.0).abs() < 1e-9);
    // What the equations give for the Leaf on NEDC with the generated maps (pinned, not the
    // thesis's cell): the run is deterministic (fixed 0.1 s step, no randomness, one thread per
    // run), so only a reordering of floating-point sums may move it, by about 1e-13 over its
    // 11,800 steps; 1e-6 relative is far above that and far below any change of physics (0.1 %
    // of the mass moves it by about 1e-4). A deliberate change of the model updates the number.
    assert!((kwh_per_100km / 12.221_581_808 - 1.0).abs() < 1e-6, "{kwh_per_100km}");
    let ltm = &v["ltm"];
    assert!(ltm["motor_maps"].as_str().unwrap().contains("generated from the loss model"));
    assert!(ltm["inverter_loss_kwh"].as_f64().unwrap() > 0.0);
    assert_eq!(ltm["aux_loads_included"], false);
    // The AVM's JSON has no LTM block.
    let avm = json(&["simulate", "--vehicle", "leaf-ze0", "--cycle", "nedc", "--format", "json"]);
    assert!(avm.get("ltm").is_none());
}

#[test]
fn ltm_switches_move_the_result() {
    let base = ltm_nedc(&[]);
    let no_inv = ltm_nedc(&["--no-inverter-losses"]);
    let aux = ltm_nedc(&["--ltm-aux"]);
    let km = |v: &serde_json::Value| v["km_per_kwh"].as_f64().unwrap();
    assert!(km(&no_inv) > km(&base) && km(&aux) < km(&base));
    assert_eq!(no_inv["ltm"]["inverter"], "off");
    assert_eq!(aux["ltm"]["aux_loads_included"], true);
}

#[test]
fn ltm_trace_has_operating_points() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("trace.csv");
    let output = run(&[
        "simulate",
        "--model",
        "ltm",
        "--vehicle",
        "leaf-ze0",
        "--cycle",
        "nedc",
        "--trace",
        path.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let text = std::fs::read_to_string(&path).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let rpm = header.iter().position(|c| *c == "motor_speed_rpm").expect("motor_speed_rpm column");
    let torque = header.iter().position(|c| *c == "motor_torque_nm").expect("motor_torque_nm column");
    let rows: Vec<Vec<f64>> =
        text.lines().skip(1).map(|l| l.split(',').map(|c| c.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), 11_800);
    assert!(rows.iter().any(|r| r[rpm] > 8000.0), "NEDC reaches 120 km/h");
    assert!(rows.iter().any(|r| r[torque] < 0.0) && rows.iter().any(|r| r[torque] > 0.0));
    // The AVM's trace has no operating-point columns.
    let avm = dir.path().join("avm.csv");
    let output = run(&["simulate", "--vehicle", "leaf-ze0", "--cycle", "nedc", "--trace", avm.to_str().unwrap()]);
    assert!(output.status.success());
    assert!(!std::fs::read_to_string(&avm).unwrap().lines().next().unwrap().contains("motor_speed_rpm"));
}

#[test]
fn compare_table_and_json_on_nedc() {
    let output = run(&["compare", "--vehicle", "leaf-ze0", "--cycle", "nedc"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let table = stdout(&output);
    for needle in ["AVM", "LTM", "LTM vs AVM", "catalogue", "km/kWh", "kWh/100 km", "15.00", "control error"] {
        assert!(table.contains(needle), "{needle:?} not in\n{table}");
    }
    let v = json(&["compare", "--vehicle", "leaf-ze0", "--cycle", "nedc", "--format", "json"]);
    assert_eq!(v["avm"]["model"], "avm");
    assert_eq!(v["ltm"]["model"], "ltm");
    let avm = v["avm"]["km_per_kwh"].as_f64().unwrap();
    let ltm = v["ltm"]["km_per_kwh"].as_f64().unwrap();
    let diff = v["ltm_vs_avm_pct"]["km_per_kwh"].as_f64().unwrap();
    assert!((diff - (ltm - avm) / avm * 100.0).abs() < 1e-9);
    assert_eq!(v["catalogue"]["kwh_per_100km"], 15.0);
    // The feed-forward driver follows the cycle closer than the AVM's PI driver.
    assert!(
        v["ltm"]["relative_control_error"].as_f64().unwrap() < v["avm"]["relative_control_error"].as_f64().unwrap()
    );
}

/// The thesis's LTM: 9.49 km/kWh on JC08 (9.6 without inverter losses). Ours lands within 5 %.
#[test]
#[ignore = "needs ../shared/reference"]
fn compare_on_jc08_lands_near_the_thesis_ltm() {
    let jc08 = jc08();
    let path = jc08.to_str().unwrap();
    let v = json(&["compare", "--cycle", path, "--format", "json"]);
    let ltm = v["ltm"]["km_per_kwh"].as_f64().unwrap();
    eprintln!("JC08 LTM {ltm:.3} km/kWh (thesis LTM 9.49)");
    assert!((ltm - 9.49).abs() / 9.49 < 0.05, "{ltm}");
    assert_eq!(v["catalogue"]["km_per_kwh"], 8.06);
    let no_inv = json(&["compare", "--cycle", path, "--format", "json", "--no-inverter-losses"]);
    assert!(no_inv["ltm"]["km_per_kwh"].as_f64().unwrap() > ltm);
}

#[test]
#[ignore = "needs ../shared/reference"]
fn reference_maps_load_from_the_command_line() {
    let motor = reference("vehicles/nissan_leaf_maps/leaf_motor_efficiency_motoring.csv");
    let inverter = reference("vehicles/nissan_leaf_maps/leaf_inverter_efficiency_motoring.csv");
    let v = ltm_nedc(&["--motor-map", motor.to_str().unwrap(), "--inverter-map", inverter.to_str().unwrap()]);
    assert!(v["ltm"]["map_clamps"].as_u64().unwrap() > 0);
    assert!(v["ltm"]["filled_map_cells"].as_u64().unwrap() > 0);
    assert!(v["ltm"]["motor_maps"].as_str().unwrap().contains("leaf_motor_efficiency_motoring.csv"));
}

#[test]
fn ltm_bad_input_is_one_line_exit_2() {
    assert_bad_input(
        &run(&["simulate", "--model", "ltm", "--vehicle", "leaf-ze0", "--cycle", "nedc", "--mode", "hybrid"]),
        &["--mode", "electric"],
    );
    assert_bad_input(
        &run(&["simulate", "--model", "ltm", "--vehicle", "x5-40e", "--cycle", "nedc"]),
        &["x5-40e", "[ltm]"],
    );
    assert_bad_input(&run(&["compare", "--vehicle", "x5-40e", "--cycle", "nedc"]), &["x5-40e", "ltm"]);
    let dir = tempfile::tempdir().unwrap();
    let map = dir.path().join("map.csv");
    for (text, needle) in [
        ("speed_rpm\\torque_nm,10,20\n2000,90,92\n1000,90,92\n", "line 3"),
        ("speed_rpm,torque_nm,efficiency_pct\n1000,10,90\n1000,20,-5\n", "efficiency -5"),
        ("speed_rpm,torque_nm,efficiency_pct\n1000,10,90\n1000,20,90\n2000,10,91\n", "hole"),
    ] {
        std::fs::write(&map, text).unwrap();
        let output = run(&[
            "simulate",
            "--model",
            "ltm",
            "--vehicle",
            "leaf-ze0",
            "--cycle",
            "nedc",
            "--motor-map",
            map.to_str().unwrap(),
        ]);
        assert_bad_input(&output, &["map.csv", needle]);
    }
    let missing = dir.path().join("missing.csv");
    assert_bad_input(
        &run(&[
            "simulate",
            "--model",
            "ltm",
            "--vehicle",
            "leaf-ze0",
            "--cycle",
            "nedc",
            "--inverter-map",
            missing.to_str().unwrap(),
        ]),
        &["missing.csv"],
    );
    // A vehicle file with an unknown key in its [ltm] section.
    let vehicle = dir.path().join("leaf.toml");
    let text = run(&["vehicles", "show", "leaf-ze0"]);
    let toml = stdout(&text).replace("gear_ratio =", "gear_ration =");
    std::fs::write(&vehicle, toml).unwrap();
    assert_bad_input(
        &run(&["simulate", "--model", "ltm", "--vehicle", vehicle.to_str().unwrap(), "--cycle", "nedc"]),
        &["leaf.toml", "line"],
    );
}

#[test]
fn vehicle_file_maps_are_relative_to_the_file() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("motor.csv"), "speed_rpm\\torque_nm,10,300\n100,90,90\n12000,90,90\n").unwrap();
    let shown = stdout(&run(&["vehicles", "show", "leaf-ze0"]));
    let toml = format!("{shown}\n[ltm.maps]\nmotor_motoring_csv = \"motor.csv\"\n");
    let vehicle = dir.path().join("flat.toml");
    std::fs::write(&vehicle, toml).unwrap();
    let v = json(&[
        "simulate",
        "--model",
        "ltm",
        "--vehicle",
        vehicle.to_str().unwrap(),
        "--cycle",
        "nedc",
        "--format",
        "json",
    ]);
    assert!(v["ltm"]["motor_maps"].as_str().unwrap().contains("motor.csv"));
    // A flat 90 % map (also the generating map, which defaults to the motoring one). The map
    // becomes a loss table at its four nodes, loss = ω T (1/η - 1) motoring and ω T (1 - η)
    // generating; ω T is bilinear in (rpm, T), so the table's bilinear interpolation gives
    // exactly ω_c T_c (1/0.9 - 1) = ω_c T_c / 9 motoring and ω_c |T_c| / 10 generating, with rpm
    // and |T| clamped to the nodes ([100, 12000] rpm, [10, 300] N m), and nothing at zero torque
    // (the inverter does not switch). Summed over the run's operating points (dt = 0.1 s), that
    // is the reported motor loss to round-off.
    let vehicle = routes2report::vehicle::Vehicle::resolve(vehicle.to_str().unwrap()).unwrap();
    let mut points = OperatingPoints(Vec::new());
    let scenario = routes2report::scenario::Scenario::test_cycle();
    let cycle = routes2report::cycle::Cycle::nedc();
    let dt_s = routes2report::cycle::DEFAULT_STEP_S;
    let electric = routes2report::model::Mode::Electric;
    let result =
        routes2report::model::ltm::simulate_recorded(&vehicle, &scenario, electric, &cycle, dt_s, &mut points).unwrap();
    let rad_per_s_per_rpm = 2.0 * std::f64::consts::PI / 60.0;
    let derived_j: f64 = points
        .0
        .iter()
        .map(|&(rpm, torque_nm)| {
            let omega = rpm.clamp(100.0, 12000.0) * rad_per_s_per_rpm;
            let t = torque_nm.abs().clamp(10.0, 300.0);
            let share = if torque_nm > 0.0 {
                1.0 / 0.9 - 1.0
            } else if torque_nm < 0.0 {
                1.0 - 0.9
            } else {
                0.0
            };
            omega * t * share * dt_s
        })
        .sum();
    let derived_kwh = derived_j / 3.6e6;
    let reported = v["ltm"]["motor_loss_kwh"].as_f64().unwrap();
    assert_eq!(result.ltm.as_ref().unwrap().motor_loss_kwh, reported, "library and command agree");
    assert!(derived_kwh > 0.1, "{derived_kwh} kWh: the drive uses the motor");
    let relative = (reported - derived_kwh).abs() / derived_kwh;
    assert!(relative <= 1e-9, "motor loss {reported} kWh, derived {derived_kwh} kWh");
}

/// The motor's operating points of every step, in order: (rpm, N m).
struct OperatingPoints(Vec<(f64, f64)>);

impl routes2report::model::Recorder<routes2report::model::ltm::LtmStep> for OperatingPoints {
    fn record(&mut self, step: &routes2report::model::ltm::LtmStep) {
        self.0.push((step.motor_speed_rpm, step.motor_torque_nm));
    }
}
