//! Unit tests of the LTM loop (analytic identities, energy balance, limits), kept beside the
//! module in their own file.

use super::*;
use crate::cycle::{DriveKind, GradeProfile};
use crate::units::kmh_to_mps;
use crate::vehicle::drivetrain::MapFiles;

fn leaf() -> Vehicle {
    Vehicle::resolve("leaf-ze0").unwrap()
}

fn constant_cycle(speed_kmh: f64, duration_s: f64) -> Cycle {
    let n = duration_s as usize + 1;
    let time_s: Vec<f64> = (0..n).map(|k| k as f64).collect();
    Cycle::new("const", "test", DriveKind::StandardCycle, time_s, vec![kmh_to_mps(speed_kmh); n]).unwrap()
}

/// Full-power launch to 150 km/h, hold, hard stop: the N-T curve and the regeneration limit bind.
fn launch_cycle() -> Cycle {
    let time_s = vec![0.0, 1.0, 2.0, 40.0, 60.0, 66.0, 80.0];
    let speed = [0.0, 0.0, 150.0, 150.0, 100.0, 0.0, 0.0].map(kmh_to_mps).to_vec();
    Cycle::new("launch", "test", DriveKind::StandardCycle, time_s, speed).unwrap()
}

fn traced(vehicle: &Vehicle, scenario: &Scenario, cycle: &Cycle) -> (RunResult, Trace) {
    let options = SimOptions { keep_trace: true, ..SimOptions::default() };
    let (result, trace) = simulate(vehicle, scenario, Mode::Electric, cycle, &options).unwrap();
    (result, trace.unwrap())
}

fn prepared(vehicle: &Vehicle, scenario: &Scenario) -> PreparedLtm {
    PreparedLtm::new(vehicle, scenario, vehicle.ltm.as_ref().unwrap()).unwrap()
}

#[test]
fn n_t_limit_is_never_exceeded() {
    let vehicle = leaf();
    let scenario = Scenario { initial_soc_pct: 60.0, ..Scenario::test_cycle() };
    let d = vehicle.ltm.as_ref().unwrap();
    for cycle in [launch_cycle(), Cycle::nedc()] {
        let (result, trace) = traced(&vehicle, &scenario, &cycle);
        let mut at_limit = 0;
        for k in 0..trace.len() {
            let omega = trace.motor_speed_rpm[k] * RAD_PER_S_PER_RPM;
            let limit = d.max_torque_nm(omega);
            let torque = trace.motor_torque_nm[k];
            assert!(
                torque.abs() <= limit * (1.0 + 1e-12) + 1e-12,
                "step {k}: {torque} N m > {limit} N m at {omega} rad/s"
            );
            assert!(torque * omega <= d.motor_max_power_kw * 1e3 * (1.0 + 1e-12));
            if torque >= 0.999 * limit {
                at_limit += 1;
            }
        }
        if cycle.name == "launch" {
            assert!(at_limit > 100, "the launch should run on the N-T curve: {at_limit} steps");
            let details = result.ltm.unwrap();
            assert!((details.max_motor_torque_nm - d.motor_max_torque_nm).abs() < 1e-9);
        }
        assert!(trace.controller_output.iter().all(|u| (-1.0..=1.0).contains(u)));
        // Regeneration stays within its wheel-power limit.
        let max_rec = trace.recuperation_power_w.iter().cloned().fold(0.0, f64::max);
        assert!(max_rec <= d.regen_max_power_kw * 1e3 * (1.0 + 1e-12), "{max_rec}");
    }
}

#[test]
fn energy_bookkeeping_closes() {
    let vehicle = leaf();
    let mut scenario = Scenario { initial_soc_pct: 80.0, ..Scenario::real_drive() };
    scenario.ltm_aux_loads = true;
    let grade =
        GradeProfile { distance_m: vec![0.0, 3000.0, 6000.0, 11_000.0], grade: vec![0.0, 0.04, -0.05, 0.0] };
    for cycle in [Cycle::nedc().with_grade(grade), launch_cycle()] {
        let p = prepared(&vehicle, &scenario);
        let drive = PreparedDrive::new(&cycle, 0.1);
        let t = run(&p, &scenario, &drive, &mut NoRecord);
        assert!(t.completed);
        // Mechanics: net wheel work (motor + friction brakes) = Δ kinetic energy + road load + grade.
        let wheel_net = t.wheel_traction_j - t.recuperated_j - t.friction_j;
        let mech = t.final_kinetic_j - t.initial_kinetic_j + t.road_load_j + t.grade_j;
        assert!((wheel_net - mech).abs() < 1e-9 * t.wheel_traction_j, "{}: {wheel_net} vs {mech}", cycle.name);
        // Braking work is split between generator and friction brakes.
        assert!((t.wheel_braking_j - t.recuperated_j - t.friction_j).abs() < 1e-6 * t.wheel_braking_j);
        // Battery: motor wheel work + gear + motor + inverter losses + DC loads.
        let battery =
            t.wheel_traction_j - t.recuperated_j + t.gear_loss_j + t.motor_loss_j + t.inverter_loss_j + t.aux_j;
        assert!((t.battery_j - battery).abs() < 1e-9 * t.motoring_dc_j, "{} vs {battery}", t.battery_j);
        assert!((t.battery_j - (t.motoring_dc_j - t.regenerated_dc_j + t.aux_j)).abs() < 1e-9 * t.motoring_dc_j);
        assert!((t.aux_j - p.aux_w * t.duration_s).abs() < 1e-6 * t.aux_j);
        assert!(t.regenerated_dc_j > 0.0 && t.motor_loss_j > 0.0 && t.inverter_loss_j > 0.0 && t.gear_loss_j > 0.0);
        // SoC follows the battery energy.
        let soc = scenario.initial_soc_pct / 100.0 - t.battery_j / p.battery_capacity_j;
        assert!((t.soc_end - soc).abs() < 1e-9);
    }
}

#[test]
fn constant_speed_equals_the_hand_calculation_from_the_map() {
    let vehicle = leaf();
    let scenario = Scenario::test_cycle();
    let d = vehicle.ltm.as_ref().unwrap();
    let p = prepared(&vehicle, &scenario);
    for speed_kmh in [30.0, 50.0, 100.0] {
        let cycle = constant_cycle(speed_kmh, 600.0);
        let (result, _) = simulate(&vehicle, &scenario, Mode::Electric, &cycle, &SimOptions::default()).unwrap();
        let v = kmh_to_mps(speed_kmh);
        // By hand: road load -> wheel torque -> motor torque and speed -> map losses.
        let force = p.base.resistance_n(v, 0.0);
        let torque = force * d.wheel_dynamic_radius_m / (d.gear_ratio * d.gear_efficiency);
        let rpm = v / d.wheel_dynamic_radius_m * d.gear_ratio * 60.0 / (2.0 * std::f64::consts::PI);
        let (motor_loss, clamped) = p.motor_motoring.at(rpm, torque);
        assert!(!clamped);
        let i = &d.inverter;
        let current = torque * i.phase_current_a_per_nm;
        let inverter_loss = i.standby_w + i.linear_w_per_a * current + i.resistance_ohm * current * current;
        let dc_w = force * v / d.gear_efficiency + motor_loss + inverter_loss;
        let expected_kwh = j_to_kwh(dc_w * 600.0);
        assert!(
            (result.battery_kwh - expected_kwh).abs() < 1e-9 * expected_kwh,
            "{speed_kmh} km/h: {} vs {expected_kwh}",
            result.battery_kwh
        );
        assert!((result.distance_km - v * 0.6).abs() < 1e-9);
        assert_eq!(result.relative_control_error, 0.0);
        // The map reproduces the loss model it was generated from to within the interpolation error.
        let s = result.ltm.as_ref().unwrap().loss_model_scale.unwrap();
        let model_loss = s * d.motor_loss.shape_w(rpm / d.motor_max_speed_rpm, torque / d.motor_max_torque_nm);
        assert!((motor_loss - model_loss).abs() < 0.02 * model_loss, "{motor_loss} vs {model_loss}");
    }
}

#[test]
fn generated_map_peaks_at_the_calibrated_efficiency() {
    let vehicle = leaf();
    let d = vehicle.ltm.as_ref().unwrap();
    let (grid, scale) = generated_motor_losses(d);
    assert!(scale.unwrap() > 0.0);
    let mut best: f64 = 0.0;
    for (i, &rpm) in grid.speed.nodes().iter().enumerate() {
        for (j, &torque) in grid.torque.nodes().iter().enumerate() {
            if rpm > 0.0 && torque > 0.0 && torque <= d.max_torque_nm(rpm * RAD_PER_S_PER_RPM) {
                best = best.max(efficiency_from_loss(rpm, torque, grid.node(i, j)));
            }
        }
    }
    let peak = d.motor_loss.peak_efficiency.unwrap();
    assert!(best <= peak + 1e-9 && best > peak - 0.005, "best node {best} vs calibrated peak {peak}");
}

/// NEDC on a 10 Hz grid with a deterministic ±0.15 km/h jitter while moving (the size of a
/// dynamometer trace's noise).
fn jittered_nedc() -> Cycle {
    let speed_10hz = Cycle::nedc().resample(0.1);
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    let speed: Vec<f64> = speed_10hz
        .iter()
        .map(|&v| {
            state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            let unit = (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
            if v > 0.0 { (v + unit * 0.15 / 3.6).max(0.0) } else { 0.0 }
        })
        .collect();
    let time_s = (0..speed.len()).map(|k| k as f64 * 0.1).collect();
    Cycle::new("nedc-jitter", "test", DriveKind::StandardCycle, time_s, speed).unwrap()
}

/// Issue 22, item 6: the one-step derivative of the target in the feed-forward amplifies
/// speed jitter (NEDC + ±0.15 km/h: −4.6 % km/kWh against the clean cycle, the AVM without
/// feed-forward −2.7 %); the default 1 s preview brings the LTM's sensitivity to the AVM's
/// (−2.2 %) and moves the clean cycle by 0.13 % only.
#[test]
fn feed_forward_preview_keeps_speed_jitter_from_costing_energy() {
    let vehicle = leaf();
    let (clean, noisy) = (Cycle::nedc(), jittered_nedc());
    let km_per_kwh = |scenario: &Scenario, cycle: &Cycle, ltm_model: bool| {
        let options = SimOptions::default();
        let r = if ltm_model {
            simulate(&vehicle, scenario, Mode::Electric, cycle, &options)
        } else {
            crate::model::avm::simulate(&vehicle, scenario, Mode::Electric, cycle, &options)
        };
        r.unwrap().0.km_per_kwh
    };
    let change = |scenario: &Scenario, ltm_model: bool| {
        100.0 * (km_per_kwh(scenario, &noisy, ltm_model) / km_per_kwh(scenario, &clean, ltm_model) - 1.0)
    };
    let default = Scenario::test_cycle();
    assert_eq!(default.ltm_feed_forward_window_s, crate::scenario::LTM_FEED_FORWARD_WINDOW_S);
    let one_step = Scenario { ltm_feed_forward_window_s: 0.1, ..Scenario::test_cycle() };
    let (avm, ltm_preview, ltm_one_step) =
        (change(&default, false), change(&default, true), change(&one_step, true));
    assert!(ltm_one_step < avm - 1.0, "one-step feed-forward {ltm_one_step:+.2} % vs AVM {avm:+.2} %");
    assert!(ltm_preview > avm - 0.5, "1 s preview {ltm_preview:+.2} % vs AVM {avm:+.2} %");
    assert!(ltm_preview > -3.0 && ltm_one_step < -4.0, "{ltm_preview:+.2} / {ltm_one_step:+.2} %");
    // On the clean cycle the preview changes little.
    let shift = km_per_kwh(&default, &clean, true) / km_per_kwh(&one_step, &clean, true) - 1.0;
    assert!(shift.abs() < 0.003, "{:+.3} %", 100.0 * shift);
}

#[test]
fn feed_forward_driver_follows_nedc_closer_than_the_avm() {
    let vehicle = leaf();
    let scenario = Scenario::test_cycle();
    let cycle = Cycle::nedc();
    let (ltm, _) = simulate(&vehicle, &scenario, Mode::Electric, &cycle, &SimOptions::default()).unwrap();
    let (avm, _) =
        crate::model::avm::simulate(&vehicle, &scenario, Mode::Electric, &cycle, &SimOptions::default()).unwrap();
    eprintln!(
        "relative control error NEDC: LTM {:.5} %, AVM {:.5} %",
        ltm.relative_control_error * 100.0,
        avm.relative_control_error * 100.0
    );
    assert!(ltm.relative_control_error < avm.relative_control_error);
    assert!((ltm.distance_km - avm.distance_km).abs() < 0.05);
    // Without the feed-forward share (PI only) the same loop lags like the AVM.
    assert!(avm.relative_control_error > 1e-3);
}

#[test]
fn switches_change_the_result_the_right_way() {
    let vehicle = leaf();
    let scenario = Scenario::test_cycle();
    let cycle = Cycle::nedc();
    let base = simulate(&vehicle, &scenario, Mode::Electric, &cycle, &SimOptions::default()).unwrap().0;
    let mut no_inverter = vehicle.clone();
    no_inverter.ltm.as_mut().unwrap().inverter_losses = false;
    let without = simulate(&no_inverter, &scenario, Mode::Electric, &cycle, &SimOptions::default()).unwrap().0;
    assert!(without.km_per_kwh > base.km_per_kwh);
    assert_eq!(without.ltm.as_ref().unwrap().inverter_loss_kwh, 0.0);
    let with_aux = Scenario { ltm_aux_loads: true, ..scenario.clone() };
    let aux = simulate(&vehicle, &with_aux, Mode::Electric, &cycle, &SimOptions::default()).unwrap().0;
    let expected_aux_kwh = j_to_kwh((with_aux.aux_total_w() + vehicle.battery_base_load_w) * aux.duration_s);
    assert!((aux.battery_kwh - base.battery_kwh - expected_aux_kwh).abs() < 1e-9);
    assert_eq!(base.model, ModelKind::Ltm);
    assert_eq!(base.fuel_kg, 0.0);
}

#[test]
fn drivetrain_round_trips_through_toml_and_is_validated() {
    let vehicle = leaf();
    let again = Vehicle::from_toml_str(&vehicle.to_toml(), "round-trip").unwrap();
    assert_eq!(vehicle, again);
    let text =
        Vehicle::built_in_toml("leaf-ze0").unwrap().replace("gear_efficiency = 0.97", "gear_efficiency = 1.5");
    let err = Vehicle::from_toml_str(&text, "bad.toml").unwrap_err().to_string();
    assert!(err.contains("bad.toml") && err.contains("ltm.gear_efficiency"), "{err}");
    let text = Vehicle::built_in_toml("leaf-ze0")
        .unwrap()
        .replace("constant_w = 100.0", "constant_w = 100.0\nspare_w = 1.0");
    let err = Vehicle::from_toml_str(&text, "typo.toml").unwrap_err().to_string();
    assert!(err.contains("typo.toml") && err.contains("line") && err.contains("spare_w"), "{err}");
}

#[test]
fn standstill_draws_nothing_without_aux() {
    let vehicle = leaf();
    let (result, _) = simulate(
        &vehicle,
        &Scenario::test_cycle(),
        Mode::Electric,
        &constant_cycle(0.0, 100.0),
        &SimOptions::default(),
    )
    .unwrap();
    assert_eq!(result.battery_kwh, 0.0);
    assert!(result.km_per_kwh.is_nan());
}

#[test]
fn wrong_mode_or_missing_drivetrain_is_an_input_error() {
    let vehicle = leaf();
    let err = simulate(&vehicle, &Scenario::test_cycle(), Mode::Hybrid, &Cycle::nedc(), &SimOptions::default())
        .unwrap_err();
    assert_eq!(err.exit_code(), 2);
    assert!(err.to_string().contains("electric"), "{err}");
    let x5 = Vehicle::resolve("x5-40e").unwrap();
    let err =
        simulate(&x5, &Scenario::test_cycle(), Mode::Electric, &Cycle::nedc(), &SimOptions::default()).unwrap_err();
    assert_eq!(err.exit_code(), 2);
    assert!(err.to_string().contains("[ltm]"), "{err}");
}

#[test]
fn full_battery_takes_no_regeneration() {
    let vehicle = leaf();
    let scenario = Scenario::test_cycle();
    let grade = GradeProfile { distance_m: vec![0.0, 20_000.0], grade: vec![-0.06, -0.06] };
    let cycle = constant_cycle(50.0, 600.0).with_grade(grade);
    let (result, trace) = traced(&vehicle, &scenario, &cycle);
    assert!(trace.soc.iter().all(|&s| (0.0..=1.0).contains(&s)));
    assert!(result.energy.friction_brake_kwh > 0.0);
    let half = Scenario { initial_soc_pct: 50.0, ..scenario };
    let (charged, _) = traced(&vehicle, &half, &cycle);
    assert!(charged.battery_kwh < 0.0 && charged.soc_end_pct > 50.0);
}

/// The digitised Leaf maps of the shared reference data load through the CSV path; their
/// efficiencies are compared with the generated default at the maps' own nodes inside the
/// N-T envelope.
#[test]
#[ignore = "needs ../shared/reference"]
fn reference_leaf_maps_load_and_compare_with_the_generated_default() {
    let folder =
        std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/reference/vehicles/nissan_leaf_maps"));
    assert!(folder.exists(), "reference maps {} not found: this test needs them", folder.display());
    let vehicle = leaf();
    let d = vehicle.ltm.as_ref().unwrap();
    let (generated, _) = generated_motor_losses(d);
    let motor = EfficiencyMap::from_csv_file(&folder.join("leaf_motor_efficiency_motoring.csv")).unwrap();
    let regen = EfficiencyMap::from_csv_file(&folder.join("leaf_motor_efficiency_regen.csv")).unwrap();
    let inverter = EfficiencyMap::from_csv_file(&folder.join("leaf_inverter_efficiency_motoring.csv")).unwrap();
    assert_eq!((motor.grid.speed.len(), motor.grid.torque.len()), (15, 15));
    assert!(
        motor.filled_cells > 50 && inverter.filled_cells > 50,
        "the maps mark the outside of the envelope with 0"
    );
    let inside = |rpm: f64, torque: f64| torque <= d.max_torque_nm(rpm * RAD_PER_S_PER_RPM);
    let (mut sum, mut sum_abs, mut n) = (0.0, 0.0, 0);
    let (mut interior_sum, mut interior_n) = (0.0, 0);
    for (i, &rpm) in motor.grid.speed.nodes().iter().enumerate() {
        for (j, &torque) in motor.grid.torque.nodes().iter().enumerate() {
            if inside(rpm, torque) {
                let ours = efficiency_from_loss(rpm, torque, generated.at(rpm, torque).0);
                let diff = ours - motor.grid.node(i, j);
                sum += diff;
                sum_abs += diff.abs();
                n += 1;
                // Without the lowest speed row and torque column (flat, implausible values).
                if i > 0 && j > 0 {
                    interior_sum += diff;
                    interior_n += 1;
                }
                // The "regenerative" map is the motoring map minus 15 points (NOTES.md).
                assert!((motor.grid.node(i, j) - regen.grid.node(i, j) - 0.15).abs() < 1e-9);
            }
        }
    }
    let (mean, mean_abs) = (sum / n as f64 * 100.0, sum_abs / n as f64 * 100.0);
    eprintln!(
        "motor map: generated minus reference over {n} nodes: mean {mean:+.2} points, mean |diff| {mean_abs:.2} points; without the lowest speed row and torque column ({interior_n} nodes): mean {:+.2} points",
        interior_sum / interior_n as f64 * 100.0
    );
    assert!(n > 100 && mean_abs < 10.0, "mean |diff| {mean_abs}");

    // Inverter: the loss model's efficiency (AC out / DC in) at the reference map's nodes.
    let p = prepared(&vehicle, &Scenario::test_cycle());
    let (mut sum, mut sum_abs, mut n) = (0.0, 0.0, 0);
    for (i, &rpm) in inverter.grid.speed.nodes().iter().enumerate() {
        for (j, &torque) in inverter.grid.torque.nodes().iter().enumerate() {
            if inside(rpm, torque) {
                let ac = rpm * RAD_PER_S_PER_RPM * torque + generated.at(rpm, torque).0;
                let ours = ac / (ac + p.inverter_loss_w(rpm, torque).0);
                let diff = ours - inverter.grid.node(i, j);
                sum += diff;
                sum_abs += diff.abs();
                n += 1;
            }
        }
    }
    let (mean, mean_abs) = (sum / n as f64 * 100.0, sum_abs / n as f64 * 100.0);
    eprintln!(
        "inverter map: loss model minus reference over {n} nodes: mean {mean:+.2} points, mean |diff| {mean_abs:.2} points"
    );
    assert!(n > 100 && mean_abs < 10.0, "mean |diff| {mean_abs}");

    // The whole model runs on the reference maps.
    let mut with_maps = vehicle.clone();
    with_maps.ltm.as_mut().unwrap().maps = MapFiles {
        motor_motoring_csv: Some(folder.join("leaf_motor_efficiency_motoring.csv")),
        motor_generating_csv: Some(folder.join("leaf_motor_efficiency_regen.csv")),
        inverter_motoring_csv: Some(folder.join("leaf_inverter_efficiency_motoring.csv")),
        inverter_generating_csv: Some(folder.join("leaf_inverter_efficiency_regen.csv")),
    };
    let (result, _) =
        simulate(&with_maps, &Scenario::test_cycle(), Mode::Electric, &Cycle::nedc(), &SimOptions::default())
            .unwrap();
    let details = result.ltm.as_ref().unwrap();
    eprintln!(
        "NEDC with the reference maps: {:.3} km/kWh, {} clamped look-ups",
        result.km_per_kwh, details.map_clamps
    );
    assert!(details.map_clamps > 0, "the reference maps start at 203 rpm and 4.4 N m");
    assert!(result.km_per_kwh > 5.0 && result.km_per_kwh < 12.0);
}
