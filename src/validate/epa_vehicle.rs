//! The vehicle file `vehicles from-epa` writes: the fitted vehicle as TOML, headed by comments
//! that record its source rows, the conversion, the fit, its residuals (per fit test, and of
//! `simulate --cycle udds|hwfet --mode ice` with the file itself) and everything assumed.

use std::fmt::Write as _;

use crate::cycle::Cycle;
use crate::epa::TestVehicle;
use crate::error::Result;
use crate::model::{Mode, SimOptions, avm};
use crate::scenario::Scenario;
use crate::validate::epa::{Fit, Measured, TestKind, measured_tests};
use crate::vehicle::{Powertrain, Vehicle};

/// `simulate --cycle NAME --mode ice` with the fitted vehicle against the measured test it
/// stands for: `udds` against the warm UDDS (FTP bag 3 then bag 2, distance-weighted),
/// `hwfet` against the HWFET. (cycle, measured, simulated l/100 km, error %).
pub fn reproduction(vehicle: &Vehicle, measured: &[Measured]) -> Result<Vec<(&'static str, f64, f64, f64)>> {
    let get = |k: TestKind| measured.iter().find(|m| m.kind == k).map(|m| m.l_per_100km);
    let scenario = Scenario::test_cycle();
    let mut out = Vec::new();
    let phases = crate::validate::epa::phase_cycles();
    let d = |c: &Cycle| c.key_data().distance_m;
    let warm_udds = match (get(TestKind::Bag3), get(TestKind::Bag2)) {
        (Some(b3), Some(b2)) => Some((b3 * d(&phases[0]) + b2 * d(&phases[1])) / (d(&phases[0]) + d(&phases[1]))),
        _ => None,
    };
    for (name, want) in [("udds", warm_udds), ("hwfet", get(TestKind::Hwfet))] {
        let Some(want) = want else { continue };
        let cycle = Cycle::built_in(name).expect("built-in cycle");
        let (result, _) = avm::simulate(vehicle, &scenario, Mode::Ice, &cycle, &SimOptions::default())?;
        out.push((name, want, result.l_per_100km, (result.l_per_100km / want - 1.0) * 100.0));
    }
    Ok(out)
}

/// Text from the list (or the command line) for a TOML comment line: `text::escape_controls`
/// escapes line feeds, ESC, NUL and the other characters a TOML comment may not hold, so no
/// make or model can end the comment and start a key.
fn comment(text: &str) -> std::borrow::Cow<'_, str> {
    crate::text::escape_controls(text)
}

/// The TOML text with its header, read back before it is returned: the text must parse as
/// exactly `vehicle` (else a model error: the file would not be the vehicle computed).
pub fn vehicle_toml(tv: &TestVehicle, vehicle: &Vehicle, fit: &Fit, electric_from: Option<&str>) -> Result<String> {
    let text = vehicle_toml_text(tv, vehicle, fit, electric_from)?;
    check_read_back(&text, vehicle)?;
    Ok(text)
}

/// Parses `text` as a vehicle file and compares it with `vehicle`, field by field.
fn check_read_back(text: &str, vehicle: &Vehicle) -> Result<()> {
    let back = Vehicle::from_toml_str(text, "the written vehicle file").map_err(|err| {
        crate::error::Error::Model(format!("vehicles from-epa: the written file does not load: {err}"))
    })?;
    if back != *vehicle {
        return Err(crate::error::Error::Model(format!(
            "vehicles from-epa: the written file reads back as another vehicle than {} (a bug)",
            crate::text::quote(&vehicle.name)
        )));
    }
    Ok(())
}

/// The TOML text with its header (every text from the list through [`comment`]).
fn vehicle_toml_text(tv: &TestVehicle, vehicle: &Vehicle, fit: &Fit, electric_from: Option<&str>) -> Result<String> {
    let measured = measured_tests(tv);
    let repro = reproduction(vehicle, &measured)?;
    let r = tv.first();
    let coast = tv.coastdown();
    let rl = coast.road_load();
    let mut h = String::new();
    let _ =
        writeln!(h, "# Written by `routes2report vehicles from-epa` from the US EPA Test Car List (public domain):");
    let _ = writeln!(
        h,
        "# {} ({}), test vehicle {} configuration {}, rows (file line: test number, procedure, fuel):",
        comment(&tv.label()),
        comment(
            &std::path::Path::new(&r.source).file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
        ),
        comment(&tv.id),
        comment(&tv.config)
    );
    for row in &tv.rows {
        let fe = row.fe.map(|v| format!("{v} {}", comment(&row.fe_unit))).unwrap_or_else(|| "-".into());
        let bags: Vec<String> =
            row.bags.iter().map(|b| b.map(|v| format!("{v:.3}")).unwrap_or_else(|| "-".into())).collect();
        let _ = writeln!(
            h,
            "#   line {}: {} {} ({}), FE {fe}, bags {}",
            row.line,
            comment(&row.test_number),
            comment(&row.procedure_text),
            comment(&row.fuel_text),
            bags.join(" / ")
        );
    }
    let _ = writeln!(
        h,
        "# Conversion: equivalent test weight {} lb x 0.45359237 = {:.1} kg (mass_kg, the dyno's inertia);",
        coast.test_weight_lb,
        coast.mass_kg()
    );
    let _ = writeln!(
        h,
        "#   target A {} lbf, B {} lbf/mph, C {} lbf/mph2 = F0 {:.3} N, F1 {:.4} N/(m/s), F2 {:.5} N/(m/s)2 (road_load);",
        coast.a_lbf, coast.b_lbf_per_mph, coast.c_lbf_per_mph2, rl.f0_n, rl.f1_n_per_mps, rl.f2_n_per_mps2
    );
    let _ = writeln!(
        h,
        "#   rated power {} hp x 0.7457 = {:.1} kW (engine_power_kw); powertrain {} (from the data).",
        r.rated_hp,
        vehicle.engine_power_kw,
        tv.powertrain().as_str()
    );
    let _ = writeln!(
        h,
        "# Fuel model (AVM ice mode, test-cycle conditions: 350 W small consumers), fitted on every FTP bag and the HWFET:"
    );
    let _ = writeln!(
        h,
        "#   fuel = m0 + b_e (1 + k P/P_rated) P: m0 {:.4} l/h, b_e {:.2} g/kWh, k {} (one constant for every car); fit_status {}{}",
        fit.idle_fuel_l_per_h,
        fit.sfc_g_per_kwh,
        fit.rise_at_rated_power,
        fit.status,
        if fit.reason.is_empty() { String::new() } else { format!(" ({})", comment(&fit.reason)) }
    );
    let _ = writeln!(
        h,
        "#   cold start: {:.1} g of fuel more in FTP bag 1 than the warm model of the same 505 s (not applied by simulate, which runs warm).",
        fit.cold_start_g
    );
    let _ = writeln!(h, "# Residuals (simulated vs measured l/100 km):");
    for p in &fit.predictions {
        let _ = writeln!(
            h,
            "#   {} ({}): {:.3} vs {:.3}: {:+.2} %",
            p.kind.as_str(),
            p.role.as_str(),
            p.simulated_l_per_100km,
            p.measured_l_per_100km,
            p.error_pct
        );
    }
    for (name, want, got, err) in &repro {
        let what = if *name == "udds" { "warm UDDS (FTP bag 3 + bag 2)" } else { "HWFET" };
        let _ = writeln!(h, "#   simulate --cycle {name} --mode ice: {got:.3} vs {what} {want:.3}");
        let _ = writeln!(h, "# residual {name} {err:+.3} %");
    }
    assumptions(&mut h, tv, vehicle, electric_from);
    Ok(format!("{h}{}", vehicle.to_toml()))
}

/// The header's last lines: what was assumed (inertia, placeholders, battery and motor).
fn assumptions(h: &mut String, tv: &TestVehicle, vehicle: &Vehicle, electric_from: Option<&str>) {
    let _ =
        writeln!(h, "# Assumed: inertia factor 1.03 (as leaf-2013-d3); c_d, A, f_r unused while road_load is given;");
    match (tv.powertrain(), electric_from) {
        (_, Some(from)) => {
            let _ = writeln!(h, "#   battery, motor and electric-path efficiency from {}.", comment(from));
        }
        (Powertrain::Conventional, None) => {
            let _ = writeln!(
                h,
                "#   conventional: motor_power_kw and battery_capacity_kwh are placeholders the format needs (ice mode never uses them)."
            );
        }
        (kind, None) => {
            let _ = writeln!(
                h,
                "#   {}: the list has no battery or motor: {:.0} kW motor, {:.1} kWh battery, {:.0} kW recuperation assumed (see epa::assumed_electric);",
                kind.as_str(),
                vehicle.motor_power_kw,
                vehicle.battery_capacity_kwh,
                vehicle.max_recuperation_power_kw
            );
            let _ = writeln!(
                h,
                "#   the fuel fit is an ice-mode equivalent of the charge-sustaining tests: use --mode ice (hybrid mode would count recuperation twice)."
            );
        }
    }
}
