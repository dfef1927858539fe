//! Unit tests of the AVM loop (analytic identities, energy balance, limits), kept beside the
//! module in their own file.

use super::*;
use crate::cycle::{DriveKind, GradeProfile};
use crate::units::kmh_to_mps;

fn constant_cycle(speed_kmh: f64, duration_s: f64) -> Cycle {
    let n = duration_s as usize + 1;
    let time_s: Vec<f64> = (0..n).map(|k| k as f64).collect();
    Cycle::new("const", "test", DriveKind::StandardCycle, time_s, vec![kmh_to_mps(speed_kmh); n]).unwrap()
}

fn traced(vehicle: &Vehicle, scenario: &Scenario, mode: Mode, cycle: &Cycle) -> (RunResult, Trace) {
    let options = SimOptions { keep_trace: true, ..SimOptions::default() };
    let (result, trace) = simulate(vehicle, scenario, mode, cycle, &options).unwrap();
    (result, trace.unwrap())
}

fn leaf() -> Vehicle {
    Vehicle::resolve("leaf-ze0").unwrap()
}

fn x5() -> Vehicle {
    Vehicle::resolve("x5-40e").unwrap()
}

#[test]
fn constant_speed_steady_state_is_resistance_power_over_efficiency() {
    let vehicle = leaf();
    let scenario = Scenario::test_cycle();
    let cycle = constant_cycle(60.0, 600.0);
    let (_, trace) = traced(&vehicle, &scenario, Mode::Electric, &cycle);
    let p = Prepared::new(&vehicle, &scenario);
    let v = kmh_to_mps(60.0);
    let wheel_w = p.resistance_n(v, 0.0) * v;
    let expected_w =
        (vehicle.battery_base_load_w + scenario.aux_total_w() + wheel_w) / vehicle.electric_path_efficiency;
    let last = trace.len() - 1;
    // After 600 s the PI loop has settled (slow pole I/P, about 10 s): an identity to round-off.
    assert!((trace.speed_mps[last] - v).abs() < 1e-6, "speed {}", trace.speed_mps[last]);
    let rel = (trace.battery_power_w[last] - expected_w).abs() / expected_w;
    assert!(rel < 1e-6, "battery {} W vs {} W", trace.battery_power_w[last], expected_w);

    // ICE mode: Eq. 9 at steady state.
    let vehicle = x5();
    let (_, trace) = traced(&vehicle, &scenario, Mode::Ice, &cycle);
    let p = Prepared::new(&vehicle, &scenario);
    let expected_kg_s = p.idle_fuel_kg_per_s + p.sfc_kg_per_j * (scenario.aux_total_w() + p.resistance_n(v, 0.0) * v);
    let rel = (trace.fuel_rate_kg_per_s[last] - expected_kg_s).abs() / expected_kg_s;
    assert!(rel < 1e-6, "fuel {} vs {}", trace.fuel_rate_kg_per_s[last], expected_kg_s);
}

#[test]
fn standstill_consumes_only_time_dependent_terms() {
    let scenario = Scenario::real_drive();
    let cycle = constant_cycle(0.0, 300.0);
    let vehicle = leaf();
    let (result, _) = simulate(&vehicle, &scenario, Mode::Electric, &cycle, &SimOptions::default()).unwrap();
    let expected_j = (vehicle.battery_base_load_w + scenario.aux_total_w()) / vehicle.electric_path_efficiency * 300.0;
    assert!((kwh_to_j(result.battery_kwh) - expected_j).abs() < 1e-6 * expected_j);
    assert_eq!(result.distance_km, 0.0);
    assert_eq!(result.fuel_kg, 0.0);

    let vehicle = x5();
    let (result, _) = simulate(&vehicle, &scenario, Mode::Ice, &cycle, &SimOptions::default()).unwrap();
    let p = Prepared::new(&vehicle, &scenario);
    let expected_kg = (p.idle_fuel_kg_per_s + p.sfc_kg_per_j * scenario.aux_total_w()) * 300.0;
    assert!((result.fuel_kg - expected_kg).abs() < 1e-9, "{} vs {}", result.fuel_kg, expected_kg);
    assert_eq!(result.battery_kwh, 0.0);
}

fn hard_braking_cycle() -> Cycle {
    // 0 -> 100 km/h in 20 s, hold, then 100 -> 0 in 6 s (about 4.6 m/s²).
    let time_s = vec![0.0, 20.0, 60.0, 66.0, 80.0];
    let speed = [0.0, 100.0, 100.0, 0.0, 0.0].map(kmh_to_mps).to_vec();
    Cycle::new("brake", "test", DriveKind::StandardCycle, time_s, speed).unwrap()
}

#[test]
fn recuperation_never_exceeds_its_limit() {
    let vehicle = leaf();
    let scenario = Scenario { initial_soc_pct: 50.0, ..Scenario::test_cycle() };
    let (result, trace) = traced(&vehicle, &scenario, Mode::Electric, &hard_braking_cycle());
    let limit_w = vehicle.max_recuperation_power_kw * 1e3;
    let max_rec = trace.recuperation_power_w.iter().cloned().fold(0.0, f64::max);
    assert!(max_rec <= limit_w + 1e-9, "{max_rec}");
    assert!((max_rec - limit_w).abs() < 1.0, "hard braking should reach the limit: {max_rec}");
    assert!(result.energy.friction_brake_kwh > 0.0);
    // Recuperation is also limited by the electric machine (addendum to section 5.1): with
    // both limits far above the braking power, nothing goes to the friction brakes.
    let mut machine_limited = vehicle.clone();
    machine_limited.max_recuperation_power_kw = 10_000.0;
    let (_, trace) = traced(&machine_limited, &scenario, Mode::Electric, &hard_braking_cycle());
    let max_rec = trace.recuperation_power_w.iter().cloned().fold(0.0, f64::max);
    assert!(max_rec <= vehicle.motor_power_kw * 1e3 + 1e-9, "{max_rec}");
    let mut unlimited = machine_limited.clone();
    unlimited.motor_power_kw = 10_000.0;
    let (result, _) =
        simulate(&unlimited, &scenario, Mode::Electric, &hard_braking_cycle(), &SimOptions::default()).unwrap();
    assert!(result.energy.friction_brake_kwh.abs() < 1e-12);
}

#[test]
fn energy_bookkeeping_closes() {
    let vehicle = leaf();
    let scenario = Scenario::real_drive();
    let grade = GradeProfile { distance_m: vec![0.0, 3000.0, 6000.0, 11_000.0], grade: vec![0.0, 0.03, -0.03, 0.0] };
    let cycle = Cycle::nedc().with_grade(grade);
    let options = SimOptions::default();
    let drive = PreparedDrive::new(&cycle, options.dt_s);
    let p = Prepared::new(&vehicle, &scenario);
    let totals = run(&p, &scenario, Mode::Electric, &drive, &mut NoRecord);
    // Mechanics: wheel energy = Δ kinetic energy + road load + grade.
    let wheel_net = totals.wheel_traction_j - totals.wheel_braking_j;
    let mech = totals.final_kinetic_j - totals.initial_kinetic_j + totals.road_load_j + totals.grade_j;
    assert!((wheel_net - mech).abs() < 1e-9 * totals.wheel_traction_j, "{wheel_net} vs {mech}");
    // Battery, Eq. 10 summed: fixed terms and traction over η minus recuperation times η.
    let fixed = (totals.battery_base_j + totals.aux_j) / p.eta;
    let battery = fixed + totals.motor_j / p.eta - totals.recuperated_j * p.eta;
    assert!((totals.battery_j - battery).abs() < 1e-9 * totals.battery_j.abs());
    // The ICE mode's fuel energy sums Eq. 9's terms.
    let totals = run(&Prepared::new(&x5(), &scenario), &scenario, Mode::Ice, &drive, &mut NoRecord);
    let p = Prepared::new(&x5(), &scenario);
    let fuel = p.idle_fuel_kg_per_s * totals.duration_s + p.sfc_kg_per_j * totals.engine_j;
    assert!((totals.fuel_kg - fuel).abs() < 1e-9 * fuel);
}

#[test]
fn soc_stays_within_bounds_and_empty_battery_ends_the_drive() {
    let mut vehicle = leaf();
    vehicle.battery_capacity_kwh = 0.5;
    let scenario = Scenario::test_cycle();
    let (result, _) = simulate(&vehicle, &scenario, Mode::Electric, &Cycle::nedc(), &SimOptions::default()).unwrap();
    assert!(!result.completed);
    assert!(result.soc_end_pct >= 0.0 && result.soc_end_pct < 5.0, "{}", result.soc_end_pct);
    assert!(result.distance_km > 0.5 && result.distance_km < 11.0);

    // A long descent with a full battery: SoC never exceeds 100 %.
    let grade = GradeProfile { distance_m: vec![0.0, 20_000.0], grade: vec![-0.06, -0.06] };
    let cycle = constant_cycle(50.0, 1200.0).with_grade(grade);
    let (result, trace) = traced(&vehicle, &Scenario::test_cycle(), Mode::Electric, &cycle);
    assert!(trace.soc.iter().all(|&s| (0.0..=1.0).contains(&s)));
    assert!(result.soc_end_pct <= 100.0);
    assert!(result.energy.friction_brake_kwh > 0.0, "a full battery cannot take the descent's energy");
}

#[test]
fn power_limits_hold() {
    let vehicle = x5();
    let scenario = Scenario { initial_soc_pct: 50.0, ..Scenario::test_cycle() };
    let wltc_like = hard_braking_cycle();
    for mode in Mode::ALL {
        let (_, trace) = traced(&vehicle, &scenario, mode, &wltc_like);
        let limit_w = Prepared::new(&vehicle, &scenario).power_limit_w(mode);
        for k in 0..trace.len() {
            let v = trace.speed_mps[k];
            if v > 1.0 && trace.drive_force_n[k] > 0.0 {
                assert!(
                    trace.drive_force_n[k] * v <= limit_w * (1.0 + 1e-9),
                    "{mode}: {} W",
                    trace.drive_force_n[k] * v
                );
            }
        }
        assert!(trace.engine_power_w.iter().all(|&pw| pw <= vehicle.engine_power_kw * 1e3 + 1e-6));
        assert!(trace.controller_output.iter().all(|u| (-1.0..=1.0).contains(u)));
    }
}

#[test]
fn hybrid_engine_runs_at_least_at_minimum_power_and_charges() {
    let vehicle = x5();
    let scenario = Scenario { initial_soc_pct: 50.0, ..Scenario::test_cycle() };
    let strategy = scenario.hybrid;
    let (result, trace) = traced(&vehicle, &scenario, Mode::Hybrid, &constant_cycle(80.0, 600.0));
    // 80 km/h needs about 15 kW: above the threshold the engine drives at its 30 kW minimum
    // power and charges the battery with the difference (section 3.2.4), within the
    // battery's charging limit and below the ceiling.
    let ceiling = strategy.charge_ceiling_soc_pct / 100.0;
    let mut charged_steps = 0;
    for k in 0..trace.len() {
        if trace.charging_power_w[k] > 0.0 {
            charged_steps += 1;
            assert!(trace.soc[k] < ceiling);
            let at_min = (trace.engine_power_w[k] - vehicle.engine_min_power_kw * 1e3).abs() < 1e-6;
            let at_limit = (trace.charging_power_w[k] - vehicle.max_recuperation_power_kw * 1e3).abs() < 1e-6;
            assert!(at_min || at_limit, "step {k}: engine {} W", trace.engine_power_w[k]);
        }
    }
    assert!(charged_steps > 0);
    assert!(result.energy.engine_charging_kwh > 0.0);
    // The charging lifts the SoC until the lifted threshold reaches the cruise speed:
    // v = base + lift gain (SoC − SoC0), so SoC_end = SoC0 + (v − base) / gain; the engine and
    // the battery then take turns within one step's SoC change of it.
    let v = kmh_to_mps(80.0);
    let equilibrium_pct = 50.0 + (v - strategy.hybrid_base_speed_mps) / strategy.lift_gain_mps_per_pct;
    assert!((result.soc_end_pct - equilibrium_pct).abs() < 0.01, "{} vs {equilibrium_pct}", result.soc_end_pct);
    assert!(result.fuel_kg > 0.0);
}

#[test]
fn plugin_threshold_stays_at_its_minimum_from_a_full_battery() {
    // Section 3.2.4 refers the threshold to the initial SoC: from SoC0 = 100 % the SoC never
    // exceeds it, so the plug-in threshold stays at 10 m/s and the battery drives every
    // step below it (done-when of issue 22).
    let vehicle = x5();
    let scenario = Scenario::test_cycle();
    assert_eq!(scenario.initial_soc_pct, 100.0);
    let (result, trace) = traced(&vehicle, &scenario, Mode::Plugin, &Cycle::nedc());
    let threshold = scenario.hybrid.plugin_min_speed_mps;
    let mut electric_steps = 0;
    for k in 0..trace.len() - 1 {
        let mean_speed = 0.5 * (trace.speed_mps[k] + trace.speed_mps[k + 1]);
        let traction = trace.wheel_power_w[k] > 0.0;
        if traction && mean_speed < threshold - 1e-9 && trace.wheel_power_w[k] < vehicle.motor_power_kw * 1e3 {
            electric_steps += 1;
            assert_eq!(trace.engine_power_w[k], 0.0, "step {k}: engine on below 10 m/s");
            assert!(trace.motor_power_w[k] > 0.0 && trace.battery_power_w[k] > 0.0, "step {k}");
        }
        if traction && mean_speed > threshold + 1e-9 {
            assert!(trace.engine_power_w[k] > 0.0, "step {k}: engine off above 10 m/s");
        }
    }
    assert!(electric_steps > 1000, "{electric_steps}");
    // The held-SoC reading (min(SoC0, 90 %)) lifts the threshold by 20 m/s at the start and
    // drives far more on the battery.
    let mut held = scenario.clone();
    held.hybrid.threshold_reference = crate::scenario::ThresholdReference::Held;
    let held = run_with(&vehicle, &held, Mode::Plugin, &Cycle::nedc());
    assert!(held.battery_kwh > result.battery_kwh + 0.2, "{} vs {}", held.battery_kwh, result.battery_kwh);
}

#[test]
fn automatic_switch_to_hybrid_under_real_drive_conditions_only() {
    let vehicle = x5();
    let cycle = Cycle::nedc();
    let real = Scenario { initial_soc_pct: 11.0, ..Scenario::real_drive() };
    let (result, _) = simulate(&vehicle, &real, Mode::Electric, &cycle, &SimOptions::default()).unwrap();
    // Electric mode was asked and fuel was burned: the run says so and is not ok (issue 21).
    assert!(!result.completed, "{:?}", result.shortfall);
    assert!(result.shortfall.as_deref().is_some_and(|s| s.contains("electric mode asked")), "{:?}", result.shortfall);
    assert!(result.switched_to_hybrid_at_s.is_some());
    assert!(result.fuel_kg > 0.0);
    let test = Scenario { initial_soc_pct: 11.0, ..Scenario::test_cycle() };
    let (result, _) = simulate(&vehicle, &test, Mode::Electric, &cycle, &SimOptions::default()).unwrap();
    assert!(result.switched_to_hybrid_at_s.is_none());
    assert!(!result.completed);
    // A battery electric vehicle never switches.
    let (result, _) =
        simulate(&leaf(), &Scenario { initial_soc_pct: 5.0, ..real }, Mode::Electric, &cycle, &SimOptions::default())
            .unwrap();
    assert!(result.switched_to_hybrid_at_s.is_none());
}

#[test]
fn a_car_that_cannot_follow_the_target_is_incomplete_with_where() {
    // 50 km/h up a 60 % grade: the Leaf's 80 kW carry it at about 30 km/h.
    let cycle = Cycle::new("steep", "test", DriveKind::MeasuredDrive, vec![0.0, 600.0], vec![13.9, 13.9])
        .unwrap()
        .with_grade(GradeProfile { distance_m: vec![0.0, 20_000.0], grade: vec![0.6, 0.6] });
    let (result, _) =
        simulate(&leaf(), &Scenario::real_drive(), Mode::Electric, &cycle, &SimOptions::default()).unwrap();
    assert!(!result.completed);
    let why = result.shortfall.unwrap();
    assert!(why.contains("fell behind the target from") && why.contains("km"), "{why}");
    // The same drive on the flat is ok.
    let flat = Cycle::new("flat", "test", DriveKind::MeasuredDrive, vec![0.0, 600.0], vec![13.9, 13.9]).unwrap();
    let (result, _) =
        simulate(&leaf(), &Scenario::real_drive(), Mode::Electric, &flat, &SimOptions::default()).unwrap();
    assert!(result.completed && result.shortfall.is_none(), "{:?}", result.shortfall);
}

/// A city drive: 12 stop-and-go blocks to 50 km/h, then 10 minutes at 100 km/h.
fn city_then_highway_cycle() -> Cycle {
    let mut time_s = vec![0.0];
    let mut speed = vec![0.0];
    let mut t = 0.0;
    for _ in 0..12 {
        for (dt, v) in [(10.0, 50.0), (40.0, 50.0), (8.0, 0.0), (20.0, 0.0)] {
            t += dt;
            time_s.push(t);
            speed.push(kmh_to_mps(v));
        }
    }
    for (dt, v) in [(20.0, 100.0), (600.0, 100.0), (15.0, 0.0), (10.0, 0.0)] {
        t += dt;
        time_s.push(t);
        speed.push(kmh_to_mps(v));
    }
    Cycle::new("city-highway", "test", DriveKind::StandardCycle, time_s, speed).unwrap()
}

fn run_with(vehicle: &Vehicle, scenario: &Scenario, mode: Mode, cycle: &Cycle) -> RunResult {
    simulate(vehicle, scenario, mode, cycle, &SimOptions::default()).unwrap().0
}

/// Total energy (battery + fuel), kWh: the thesis's EC rate's numerator.
fn total_kwh(r: &RunResult) -> f64 {
    r.energy_kwh
}

#[test]
fn electrified_modes_need_less_energy_than_ice_on_cycles() {
    // What the thesis's model promises (section 3.2.4, Fig. 17): the hybrid modes recover
    // braking energy and drive slowly on the battery, so on the standard cycles they need
    // less total energy (battery + fuel) than ICE mode, from any start SoC and under both
    // load presets. The JC08 stand-in and the synthetic profiles P1-P4 are checked in tests/.
    // HWFET, a highway cycle with one stop, is the exception: from a SoC below 90 % the
    // minimum-power rule cycles energy through the battery (1 − η² of every joule lost) and
    // the electrified modes need up to 4.1 % more (ARCHITECTURE.md).
    let vehicle = x5();
    for name in ["nedc", "wltc3b", "udds", "us06", "hwfet"] {
        let cycle = Cycle::built_in(name).unwrap();
        for base in [Scenario::test_cycle(), Scenario::real_drive()] {
            for soc0 in [30.0, 50.0, 70.0, 90.0, 100.0] {
                let scenario = Scenario { initial_soc_pct: soc0, ..base.clone() };
                let ice = run_with(&vehicle, &scenario, Mode::Ice, &cycle);
                for mode in [Mode::Plugin, Mode::Hybrid] {
                    let r = run_with(&vehicle, &scenario, mode, &cycle);
                    let ratio = total_kwh(&r) / total_kwh(&ice);
                    let what = format!("{name} {} SoC0 {soc0}: {mode} {ratio:.4} of ICE", scenario.name);
                    if name == "hwfet" {
                        assert!(ratio < 1.05, "{what}");
                    } else {
                        assert!(ratio < 0.95, "{what}");
                    }
                }
            }
        }
    }
}

/// On a steady cruise (no stops, no braking) the hybrid modes have nothing to recover: they
/// draw the battery base load and the big consumers from the battery, and at 80 km/h (about
/// 15 kW) the engine runs at its 30 kW minimum power and charges the difference, which the
/// battery spends again when the lifted threshold turns the engine off: every joule cycled
/// costs 1 − η² of it, and the AVM's constant b_e gives the better operating point no
/// credit. Measured (real-drive loads, SoC0 50 %): plug-in and hybrid +14 % against ICE
/// (ARCHITECTURE.md). With the SoC held exactly (`charge_only_below_hold`, not the thesis's
/// reading) only the auxiliaries' detour is left, analytically
/// b_e ((P_base + P_big) / η² − P_big) more fuel.
#[test]
fn steady_cruise_pays_the_battery_detour_of_the_auxiliaries() {
    let vehicle = x5();
    let mut scenario = Scenario { initial_soc_pct: 50.0, ..Scenario::real_drive() };
    let cycle = constant_cycle(80.0, 900.0);
    let ice = run_with(&vehicle, &scenario, Mode::Ice, &cycle);
    for mode in [Mode::Plugin, Mode::Hybrid] {
        let r = run_with(&vehicle, &scenario, mode, &cycle);
        let extra = total_kwh(&r) / total_kwh(&ice) - 1.0;
        assert!(extra > 0.12 && extra < 0.16, "{mode}: {:+.2} % against ICE", 100.0 * extra);
    }
    // Above the engine's minimum power (about 125 km/h) nothing is cycled and the engine
    // cannot charge: the battery feeds its base load and the big consumers (1/η = 1.18 J
    // per joule instead of 2.49 J of fuel through b_e) and its SoC falls, so the total is
    // within a few percent of ICE mode (measured −0.95 %), bought with the battery's charge.
    let fast = constant_cycle(130.0, 900.0);
    let ice_fast = run_with(&vehicle, &scenario, Mode::Ice, &fast);
    for mode in [Mode::Plugin, Mode::Hybrid] {
        let r = run_with(&vehicle, &scenario, mode, &fast);
        let extra = total_kwh(&r) / total_kwh(&ice_fast) - 1.0;
        assert!(extra.abs() < 0.03, "{mode} 130 km/h: {:+.2} %", 100.0 * extra);
        assert!(r.soc_end_pct < 50.0 - 1.0, "{mode} 130 km/h: SoC {}", r.soc_end_pct);
    }

    scenario.hybrid.charge_only_below_hold = true;
    let p = Prepared::new(&vehicle, &scenario);
    let plugin = run_with(&vehicle, &scenario, Mode::Plugin, &cycle);
    let big_w = scenario.air_conditioning_w + scenario.big_consumers_w;
    let expected_kg =
        p.sfc_kg_per_j * ((vehicle.battery_base_load_w + big_w) / (p.eta * p.eta) - big_w) * plugin.duration_s;
    let extra_kg = plugin.fuel_kg - ice.fuel_kg;
    // The start (the PI driver reaching 80 km/h in both modes) is the only difference.
    assert!((extra_kg - expected_kg).abs() < 0.01 * expected_kg, "extra {extra_kg} kg vs {expected_kg} kg");
}

#[test]
fn more_recuperation_power_never_costs_energy() {
    // Addendum to section 5.1: more recuperation power never raises the total energy
    // (battery + fuel). In electric mode the battery limit acts on recuperation only; in
    // the hybrid modes it also limits the engine's charging, so the engine's limit is held
    // at the X5's 20 kW here to vary recuperation alone (the one-limit effect on engine
    // charging is `one_battery_limit_also_limits_engine_charging`).
    let vehicle = x5();
    for cycle in [Cycle::nedc(), city_then_highway_cycle(), hard_braking_cycle()] {
        for mode in [Mode::Electric, Mode::Hybrid, Mode::Plugin] {
            for soc0 in [30.0, 60.0, 100.0] {
                let scenario = Scenario { initial_soc_pct: soc0, ..Scenario::test_cycle() };
                let mut previous: Option<RunResult> = None;
                for limit_kw in [0.0, 10.0, 20.0, 40.0, 60.0, 80.0, 10_000.0] {
                    let mut v = vehicle.clone();
                    v.max_recuperation_power_kw = limit_kw;
                    v.max_engine_charging_power_kw = Some(vehicle.max_recuperation_power_kw);
                    let r = run_with(&v, &scenario, mode, &cycle);
                    if let Some(prev) = &previous {
                        let what = format!("{} {mode} SoC0 {soc0} at {limit_kw} kW", cycle.name);
                        if prev.completed && r.completed {
                            assert!(
                                r.energy_kwh <= prev.energy_kwh * (1.0 + 1e-9) + 1e-9,
                                "{what}: {} kWh after {} kWh",
                                r.energy_kwh,
                                prev.energy_kwh
                            );
                        } else {
                            // An emptied battery: more recuperation drives at least as far.
                            assert!(r.completed || r.distance_km >= prev.distance_km - 1e-9, "{what}");
                        }
                    }
                    previous = Some(r);
                }
            }
        }
    }
}

/// The one battery limit (section 3.2.4, addendum) also limits what the engine charges;
/// the AVM counts engine charging as a loss (2.5 J of fuel per joule, 0.85 J stored), so in
/// the hybrid modes below the ceiling a higher limit can cost energy. Measured: NEDC,
/// plug-in, SoC0 30 %: +13.7 % from 0 to 10 kW (ARCHITECTURE.md). Electric mode and runs
/// that stay above the ceiling are monotonic.
#[test]
fn one_battery_limit_also_limits_engine_charging() {
    let vehicle = x5();
    let scenario = Scenario { initial_soc_pct: 30.0, ..Scenario::test_cycle() };
    let with = |kw: f64| {
        let mut v = vehicle.clone();
        v.max_recuperation_power_kw = kw;
        run_with(&v, &scenario, Mode::Plugin, &Cycle::nedc())
    };
    let (none, some) = (with(0.0), with(10.0));
    assert_eq!(none.energy.engine_charging_kwh, 0.0);
    assert!(some.energy.engine_charging_kwh > 0.0);
    let rise = some.energy_kwh / none.energy_kwh - 1.0;
    assert!(rise > 0.10 && rise < 0.17, "{:+.1} %", 100.0 * rise);
    // From a full battery under test-cycle loads the engine never charges on these cycles
    // (the SoC stays above 90 %): monotonic like electric mode.
    let full = Scenario { initial_soc_pct: 100.0, ..Scenario::test_cycle() };
    for mode in [Mode::Plugin, Mode::Hybrid] {
        let mut previous = f64::INFINITY;
        for kw in [0.0, 20.0, 40.0, 60.0, 80.0] {
            let mut v = vehicle.clone();
            v.max_recuperation_power_kw = kw;
            let r = run_with(&v, &full, mode, &Cycle::nedc());
            assert!(r.energy_kwh <= previous * (1.0 + 1e-9), "{mode} at {kw} kW");
            previous = r.energy_kwh;
        }
    }
}

#[test]
fn zero_battery_charging_power_charges_nothing() {
    // The recuperation study's 0 kW (section 5.4.7) is the battery's limit: neither
    // recuperation nor the engine can charge (done-when of issue 22).
    let mut vehicle = x5();
    vehicle.max_recuperation_power_kw = 0.0;
    for mode in [Mode::Hybrid, Mode::Plugin] {
        for soc0 in [30.0, 50.0, 89.0] {
            let scenario = Scenario { initial_soc_pct: soc0, ..Scenario::real_drive() };
            let (r, trace) = traced(&vehicle, &scenario, mode, &city_then_highway_cycle());
            assert_eq!(r.energy.engine_charging_kwh, 0.0, "{mode} SoC0 {soc0}");
            assert_eq!(r.energy.recuperated_kwh, 0.0, "{mode} SoC0 {soc0}");
            assert!(trace.battery_power_w.iter().all(|&w| w >= 0.0), "{mode} SoC0 {soc0}: the battery charged");
        }
    }
    // The separate engine limit (not the thesis's reading) lets the engine charge anyway.
    vehicle.max_engine_charging_power_kw = Some(20.0);
    let scenario = Scenario { initial_soc_pct: 50.0, ..Scenario::real_drive() };
    let r = run_with(&vehicle, &scenario, Mode::Hybrid, &city_then_highway_cycle());
    assert!(r.energy.engine_charging_kwh > 0.0);
}

#[test]
fn no_engine_charging_above_the_ceiling() {
    let vehicle = x5();
    let ceiling = Scenario::test_cycle().hybrid.charge_ceiling_soc_pct / 100.0;
    let mut charged = 0;
    for mode in [Mode::Hybrid, Mode::Plugin] {
        for cycle in [Cycle::nedc(), city_then_highway_cycle(), constant_cycle(80.0, 1800.0)] {
            for soc0 in [85.0, 89.5, 100.0] {
                let scenario = Scenario { initial_soc_pct: soc0, ..Scenario::real_drive() };
                let (_, trace) = traced(&vehicle, &scenario, mode, &cycle);
                for k in 0..trace.len() - 1 {
                    if trace.charging_power_w[k] > 0.0 {
                        charged += 1;
                        let what = format!("{mode} {} SoC0 {soc0} step {k}", cycle.name);
                        assert!(trace.soc[k] < ceiling, "{what}: charging at SoC {}", trace.soc[k]);
                        // The step's charge never carries the SoC past the ceiling.
                        assert!(trace.soc[k + 1] <= ceiling + 1e-12, "{what}: to SoC {}", trace.soc[k + 1]);
                    }
                }
            }
        }
    }
    assert!(charged > 0, "the engine charged below the ceiling somewhere");
}

/// The threshold gain's reading (issue 30, ARCHITECTURE.md): the base threshold over the
/// 10 points between a full battery and the charging ceiling, so that from SoC0 = 100 % the
/// threshold reaches 0 at the ceiling, where the engine's charging takes over. The SoC then
/// uses the band the thesis keeps free for recuperation: it stays within it on the test
/// cycles, the friction brakes take less of the braking energy than with a stiff controller
/// (20 m/s per %, the earlier default, holds the SoC at 99.5-100 % and sends half the braking
/// energy to the brakes), and the fuel corrected for the battery's change is lower: the stiff
/// controller's cost is not the battery it saves.
#[test]
fn hybrid_threshold_spans_the_recuperation_reserve() {
    let vehicle = x5();
    let h = Scenario::test_cycle().hybrid;
    assert_eq!(h.gain_mps_per_pct, h.hybrid_base_speed_mps / (100.0 - h.charge_ceiling_soc_pct));
    for cycle in [Cycle::nedc(), city_then_highway_cycle()] {
        let scenario = Scenario::test_cycle();
        let soft = run_with(&vehicle, &scenario, Mode::Hybrid, &cycle);
        let mut stiff_scenario = scenario.clone();
        stiff_scenario.hybrid.gain_mps_per_pct = 20.0;
        let stiff = run_with(&vehicle, &stiff_scenario, Mode::Hybrid, &cycle);
        let what = format!("{}: SoC {} / {}", cycle.name, soft.soc_end_pct, stiff.soc_end_pct);
        assert!(soft.soc_end_pct >= h.charge_ceiling_soc_pct && soft.soc_end_pct < 100.0, "{what}");
        let friction = |r: &RunResult| r.energy.friction_brake_kwh / r.energy.wheel_braking_kwh;
        assert!(friction(&soft) < friction(&stiff), "{what}: {} vs {}", friction(&soft), friction(&stiff));
        assert!(soft.fuel_l_soc_corrected < stiff.fuel_l_soc_corrected, "{what}");
        assert!(soft.kwh_per_100km_soc_corrected < stiff.kwh_per_100km_soc_corrected, "{what}");
    }
}

#[test]
fn relative_control_error_is_small_on_nedc() {
    let (result, _) =
        simulate(&leaf(), &Scenario::test_cycle(), Mode::Electric, &Cycle::nedc(), &SimOptions::default()).unwrap();
    // Eq. 11 measured 0.394 % (the thesis reports 0.27 % on JC08 for the AVM's driver); the
    // car covers the cycle's 11.022 km within 0.1 %.
    let e = result.relative_control_error;
    assert!(e > 0.0035 && e < 0.0045, "{e}");
    let cycle_km = Cycle::nedc().key_data().distance_m / 1e3;
    assert!((result.distance_km / cycle_km - 1.0).abs() < 0.001, "{} vs {cycle_km}", result.distance_km);
}

#[test]
fn bev_refuses_engine_modes() {
    let err =
        simulate(&leaf(), &Scenario::test_cycle(), Mode::Ice, &Cycle::nedc(), &SimOptions::default()).unwrap_err();
    assert!(err.to_string().contains("electric"));
}

/// A made-up hybrid fitted the way `vehicles from-epa` fits one (Eq. 9 in ice mode, idle fuel
/// at its bound 0, 0.4 of the braking energy credited): the X5 with the credit switched on.
fn ice_mode_hybrid(motor_kw: f64) -> Vehicle {
    Vehicle { ice_mode_recuperation_share: 0.4, engine_idle_fuel_l_per_h: 0.0, motor_power_kw: motor_kw, ..x5() }
}

/// Issue 30 item 3: the ice-mode recuperation credit never drives a step's fuel rate below
/// zero (before the fix US06 braking did: −0.4 b_e P_brake against b_e x 350 W), and the
/// braking power it is earned on is limited by the machine's power. What is spent over the
/// run plus what is left at the end (taken off by the SoC correction) is exactly
/// 0.4 b_e Σ min(P_brake, P_EM) dt.
#[test]
fn ice_mode_recuperation_credit_never_makes_fuel_negative_and_is_power_limited() {
    let cycle = Cycle::built_in("us06").unwrap();
    let scenario = Scenario::test_cycle();
    for motor_kw in [83.0, 10.0] {
        let vehicle = ice_mode_hybrid(motor_kw);
        let (r, trace) = traced(&vehicle, &scenario, Mode::Ice, &cycle);
        let worst = trace.fuel_rate_kg_per_s.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(worst >= 0.0, "motor {motor_kw} kW: fuel rate down to {worst} kg/s");
        let dt = 0.1;
        let be = 200.0 / 3.6e9;
        let engine_j: f64 = trace.engine_power_w.iter().sum::<f64>() * dt;
        let braking_j: f64 = trace.wheel_power_w.iter().map(|w| (-w).max(0.0).min(motor_kw * 1e3)).sum::<f64>() * dt;
        let linear_kg = be * (engine_j - 0.4 * braking_j);
        let corrected_kg = r.fuel_l_soc_corrected * vehicle.fuel_density_kg_per_l;
        assert!((corrected_kg / linear_kg - 1.0).abs() < 1e-9, "motor {motor_kw} kW: {corrected_kg} vs {linear_kg}");
        assert!(r.fuel_kg >= corrected_kg && r.fuel_kg > 0.0, "{} vs {corrected_kg}", r.fuel_kg);
    }
    // The limit acts: a 10 kW machine earns less credit on US06 than an 83 kW one.
    let big = run_with(&ice_mode_hybrid(83.0), &scenario, Mode::Ice, &cycle);
    let small = run_with(&ice_mode_hybrid(10.0), &scenario, Mode::Ice, &cycle);
    assert!(small.fuel_l_soc_corrected > 1.05 * big.fuel_l_soc_corrected, "{small:?} {big:?}");
}

/// The charge-sustaining correction is an energy balance (issue 30 item 2): a run whose
/// battery ends where it started keeps its fuel, and a run that drew ΔE from the battery gets
/// exactly ΔE b_e / η_ep of fuel added (X5: 200 g/kWh / 0.85 = 0.318 l/kWh at 0.74 kg/l).
#[test]
fn soc_correction_adds_exactly_the_converted_battery_energy() {
    let vehicle = x5();
    let per_kwh_l = 0.2 / 0.85 / 0.74;
    assert!((marginal_fuel_kg_per_battery_j(&vehicle) * 3.6e6 / 0.74 - per_kwh_l).abs() < 1e-12);
    let scenario = Scenario::test_cycle();
    // Battery back where it started: nothing changes.
    let balanced =
        Totals { distance_m: 10e3, duration_s: 900.0, battery_j: 0.0, fuel_kg: 0.5, soc_end: 1.0, ..Totals::default() };
    let r = result_from_totals(&vehicle, &scenario, Mode::Hybrid, "t", &balanced);
    assert_eq!(r.fuel_l_soc_corrected, r.fuel_l);
    assert_eq!(r.kwh_per_100km_soc_corrected, r.kwh_per_100km);
    assert_eq!(r.co2_selected_kg_soc_corrected, r.co2_selected_kg);
    // 1 kWh drawn: 0.318 l more fuel, the battery's kWh become fuel kWh.
    let drawn = Totals { battery_j: 3.6e6, soc_end: 1.0 - 3.6e6 / (6.8 * 3.6e6), ..balanced };
    let r = result_from_totals(&vehicle, &scenario, Mode::Hybrid, "t", &drawn);
    assert!((r.fuel_l_soc_corrected - r.fuel_l - per_kwh_l).abs() < 1e-12, "{r:?}");
    assert!((r.soc_correction_kwh - 1.0).abs() < 1e-12);
    let fuel_kwh = r.fuel_l_soc_corrected * 9.2;
    assert!((r.kwh_per_100km_soc_corrected - fuel_kwh / 10.0 * 100.0).abs() < 1e-9);
    let co2 = r.fuel_l_soc_corrected * 0.74 * 3.908;
    assert!((r.co2_selected_kg_soc_corrected - co2).abs() < 1e-12);
    assert!((r.l_per_100km_soc_corrected - r.fuel_l_soc_corrected * 10.0).abs() < 1e-12);
    // A plug-in's depletion is external energy: not converted; its net charge is.
    let r = result_from_totals(&vehicle, &scenario, Mode::Plugin, "t", &drawn);
    assert_eq!((r.fuel_l_soc_corrected, r.soc_correction_kwh), (r.fuel_l, 0.0));
    let charged = Totals { battery_j: -3.6e6, ..balanced };
    let r = result_from_totals(&vehicle, &scenario, Mode::Plugin, "t", &charged);
    assert!((r.fuel_l - r.fuel_l_soc_corrected - per_kwh_l).abs() < 1e-12);
    // After the automatic switch, the change since the switch (10 % -> 8 %: 0.136 kWh).
    let switched = Totals { switched_at_soc: Some(0.10), soc_end: 0.08, battery_j: 6.8 * 3.6e6 * 0.9, ..balanced };
    let r = result_from_totals(&vehicle, &scenario, Mode::Plugin, "t", &switched);
    assert!((r.soc_correction_kwh - 0.136).abs() < 1e-12, "{}", r.soc_correction_kwh);
    // ICE and electric runs: nothing to correct.
    for mode in [Mode::Ice, Mode::Electric] {
        let r = result_from_totals(&vehicle, &scenario, mode, "t", &drawn);
        assert_eq!(r.fuel_l_soc_corrected, r.fuel_l, "{mode}");
    }
    // A real hybrid run: corrected − raw = battery kWh x 0.318 l/kWh.
    let scenario = Scenario { initial_soc_pct: 60.0, ..Scenario::test_cycle() };
    let r = run_with(&vehicle, &scenario, Mode::Hybrid, &Cycle::nedc());
    assert!(r.battery_kwh.abs() > 1e-3, "{}", r.battery_kwh);
    assert!((r.fuel_l_soc_corrected - r.fuel_l - r.battery_kwh * per_kwh_l).abs() < 1e-9, "{r:?}");
}
