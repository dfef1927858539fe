//! Output of a validation run: `validation.csv` (one row per test), `index.html` (one
//! self-contained page: table with the mean absolute error, calibration, power plots, ANL
//! attribution) and `calibrated-vehicle.toml` (the fitted vehicle, reusable with `--vehicle`).
//!
//! The page is rendered from `templates/validation.html.j2` (embedded at build time) in the
//! report module's template environment, so it shares the report's style and chart macros; the
//! `.html.j2` name turns on minijinja's HTML auto-escaping, so test names and paths from the
//! user's folder are escaped. Plots are the report module's line charts (plotters SVG,
//! LTTB-decimated, legends as HTML); no fonts, scripts or network.

use std::fmt::Write as _;

use minijinja::context;
use serde::Serialize;

use super::{ModelFigure, TestResult, Validation, mean_abs_error};
use crate::error::{Error, Result};
use crate::report::charts::{self, Chart, LineChart, Series};

/// What an absent model column says.
pub const LTM_ABSENT: &str = "not available";
pub const FASTSIM_ABSENT: &str = "not available";

/// Why the LTM column is empty, for the page.
pub const LTM_REASON: &str = "the vehicle has no LTM drivetrain data";
/// How the LTM column was made, for the page.
pub const LTM_NOTE: &str = "the look-up-table model with the vehicle's drivetrain data, uncalibrated";

/// Text Argonne requires for any use of D3 data.
pub const ANL_ATTRIBUTION: &str = "This data is from the Downloadable Dynamometer Database (http://www.transportation.anl.gov/D3/) and was generated at the Advanced Powertrain Research Facility (APRF) at Argonne National Laboratory under the funding and guidance of the U.S. Department of Energy (DOE)";

const TEMPLATE_NAME: &str = "validation.html.j2";
const TEMPLATE: &str = include_str!("../../templates/validation.html.j2");

/// Goal of issue 8: each cycle within this of the measured DC energy, %.
pub const GOAL_PCT: f64 = 3.0;

/// The CSV header; the first eight columns are the contract of issue 8.
pub const CSV_COLUMNS: [&str; 32] = [
    "test",
    "cycle",
    "distance_km",
    "measured_wh_per_km",
    "avm_wh_per_km",
    "avm_error_pct",
    "ltm_wh_per_km",
    "ltm_error_pct",
    "avm_cal_wh_per_km",
    "avm_cal_error_pct",
    "fastsim_wh_per_km",
    "fastsim_error_pct",
    "role",
    "duration_s",
    "measured_wh",
    "avm_wh",
    "avm_cal_wh",
    "avm_distance_km",
    "avm_control_error_pct",
    "initial_soc_pct",
    "fit_status",
    "fit_bounds",
    "fit_residual_pct",
    "fit_power_rms_w",
    "plausibility",
    "road_load_wh_per_km",
    "wheel_traction_wh_per_km",
    "wheel_braking_wh_per_km",
    "measured_traction_wh_per_km",
    "measured_recuperation_wh_per_km",
    "standstill_w",
    "plausibility_notes",
];

/// `fit_status` of the CSV: `ok`, `at_bound` or `not_calibrated`.
pub fn fit_status(validation: &Validation) -> &'static str {
    match &validation.calibration {
        Ok(cal) => cal.status(),
        Err(_) => "not_calibrated",
    }
}

/// Fixed decimals, without a "-0.00" for values that round to zero.
pub fn fmt(value: f64, decimals: usize) -> String {
    let text = format!("{value:.decimals$}");
    match text.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => text,
    }
}

fn figure_cells(figure: &Option<ModelFigure>, absent: &str) -> (String, String, String) {
    match figure {
        Some(f) => (fmt(f.wh_per_km, 2), fmt(f.error_pct, 2), fmt(f.wh, 1)),
        None => (absent.to_string(), absent.to_string(), absent.to_string()),
    }
}

/// `validation.csv`: one row per test. Every cell goes through `text::escape_controls` and the csv
/// crate's quoting, so a test id, cycle name or note from input carries no raw control character.
pub fn csv(validation: &Validation) -> Result<Vec<u8>> {
    let mut writer = csv::Writer::from_writer(Vec::new());
    let csv_error = |err: csv::Error| Error::Model(format!("validation.csv: {err}"));
    writer.write_record(CSV_COLUMNS).map_err(csv_error)?;
    let status = fit_status(validation);
    let bounds = validation.calibration.as_ref().map(|c| c.bound_summary()).unwrap_or_default();
    for t in &validation.tests {
        let residual = validation.calibration.as_ref().ok().and_then(|c| c.residuals.iter().find(|r| r.id == t.id));
        let pl = &t.plausibility;
        let (ltm_wh_per_km, ltm_error, _) = figure_cells(&t.ltm, LTM_ABSENT);
        let (cal_wh_per_km, cal_error, cal_wh) = figure_cells(&t.avm_calibrated, "not calibrated");
        let (fs_wh_per_km, fs_error, _) = figure_cells(&t.fastsim, FASTSIM_ABSENT);
        let row = [
            t.id.clone(),
            t.cycle.clone(),
            fmt(t.distance_km, 3),
            fmt(t.measured_wh_per_km, 2),
            fmt(t.avm.wh_per_km, 2),
            fmt(t.avm.error_pct, 2),
            ltm_wh_per_km,
            ltm_error,
            cal_wh_per_km,
            cal_error,
            fs_wh_per_km,
            fs_error,
            t.role.as_str().to_string(),
            fmt(t.duration_s, 1),
            fmt(t.measured_wh, 1),
            fmt(t.avm.wh, 1),
            cal_wh,
            fmt(t.avm_run.distance_km, 3),
            fmt(t.avm_run.relative_control_error * 100.0, 3),
            fmt(t.initial_soc_pct, 1),
            status.to_string(),
            bounds.clone(),
            residual.map(|r| fmt(r.error_pct, 3)).unwrap_or_default(),
            residual.map(|r| fmt(r.power_rms_w, 1)).unwrap_or_default(),
            pl.status().to_string(),
            fmt(pl.per_km(pl.road_load_j), 2),
            fmt(pl.per_km(pl.wheel_traction_j), 2),
            fmt(pl.per_km(pl.wheel_braking_j), 2),
            fmt(pl.per_km(pl.measured_traction_j), 2),
            fmt(pl.per_km(pl.measured_recuperation_j), 2),
            pl.standstill_w.map(|w| fmt(w, 1)).unwrap_or_default(),
            pl.flags.iter().map(|f| format!("{}: {}", f.severity.as_str(), f.text)).collect::<Vec<_>>().join(" | "),
        ];
        writer.write_record(row.iter().map(|c| crate::text::escape_controls(c).into_owned())).map_err(csv_error)?;
    }
    writer.into_inner().map_err(|err| Error::Model(format!("validation.csv: {err}")))
}

/// One model cell of the page's table.
#[derive(Debug, Serialize)]
struct Cell {
    wh_per_km: String,
    error_pct: String,
    /// `ok` within the goal, `off` outside, `na` absent.
    class: &'static str,
}

fn cell(figure: &Option<ModelFigure>, absent: &str) -> Cell {
    match figure {
        Some(f) => Cell {
            wh_per_km: fmt(f.wh_per_km, 1),
            error_pct: format!("{}{} %", if f.error_pct >= 0.05 { "+" } else { "" }, fmt(f.error_pct, 1)),
            class: if f.error_pct.abs() <= GOAL_PCT { "ok" } else { "off" },
        },
        None => Cell { wh_per_km: absent.to_string(), error_pct: String::new(), class: "na" },
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn no_negative_zero() {
        assert_eq!(super::fmt(-0.001, 2), "0.00");
        assert_eq!(super::fmt(-0.01, 2), "-0.01");
        assert_eq!(super::fmt(2.345, 1), "2.3");
    }
}

#[derive(Debug, Serialize)]
struct Row {
    id: String,
    cycle: String,
    role: &'static str,
    source: String,
    columns: String,
    distance_km: String,
    duration_s: String,
    measured_wh: String,
    measured_wh_per_km: String,
    measured_idle_w: String,
    initial_soc_pct: String,
    control_error_pct: String,
    avm: Cell,
    avm_calibrated: Cell,
    ltm: Cell,
    fastsim: Cell,
    warnings: Vec<String>,
    plausibility: PlausibilityRow,
    phases: Vec<PhaseRow>,
}

#[derive(Debug, Serialize)]
struct PlausibilityRow {
    status: &'static str,
    road_load: String,
    wheel_traction: String,
    wheel_braking: String,
    recuperable: String,
    measured_traction: String,
    measured_recuperation: String,
    measured_net: String,
    standstill_w: String,
    tractive: String,
    channel: String,
    flags: Vec<String>,
}

#[derive(Debug, Serialize)]
struct PhaseRow {
    phase: u32,
    start_s: String,
    end_s: String,
    distance_km: String,
    measured_wh: String,
    measured_wh_per_km: String,
    avm: Cell,
    avm_calibrated: Cell,
    ltm: Cell,
}

fn plausibility_row(t: &TestResult) -> PlausibilityRow {
    let p = &t.plausibility;
    let per_km = |j: f64| fmt(p.per_km(j), 1);
    PlausibilityRow {
        status: p.status(),
        road_load: per_km(p.road_load_j),
        wheel_traction: per_km(p.wheel_traction_j),
        wheel_braking: per_km(p.wheel_braking_j),
        recuperable: per_km(p.recuperable_j),
        measured_traction: per_km(p.measured_traction_j),
        measured_recuperation: per_km(p.measured_recuperation_j),
        measured_net: per_km(p.measured_net_j),
        standstill_w: p.standstill_w.map(|w| fmt(w, 0)).unwrap_or_else(|| "-".into()),
        tractive: p.tractive_j.map(per_km).unwrap_or_else(|| "-".into()),
        channel: p
            .channel
            .as_ref()
            .map(|(name, j)| format!("{name}: {}", per_km(*j)))
            .unwrap_or_else(|| "none in the file".into()),
        flags: p.flags.iter().map(|f| format!("{}: {}", f.severity.as_str(), f.text)).collect(),
    }
}

fn phase_rows(t: &TestResult) -> Vec<PhaseRow> {
    t.phases
        .iter()
        .map(|ph| PhaseRow {
            phase: ph.phase,
            start_s: fmt(ph.start_s, 1),
            end_s: fmt(ph.end_s, 1),
            distance_km: fmt(ph.distance_km, 3),
            measured_wh: fmt(ph.measured_wh, 1),
            measured_wh_per_km: if ph.distance_km > 0.01 {
                fmt(ph.measured_wh / ph.distance_km, 1)
            } else {
                "-".into()
            },
            avm: phase_cell(Some(ph.avm), ph.distance_km),
            avm_calibrated: phase_cell(ph.avm_calibrated, ph.distance_km),
            ltm: phase_cell(ph.ltm, ph.distance_km),
        })
        .collect()
}

/// A phase's model cell: Wh (a standstill phase has no meaningful Wh/km) and the error.
fn phase_cell(figure: Option<ModelFigure>, distance_km: f64) -> Cell {
    match figure {
        Some(f) if f.wh.is_finite() => Cell {
            wh_per_km: if distance_km > 0.01 { fmt(f.wh, 1) } else { format!("{} Wh", fmt(f.wh, 1)) },
            error_pct: if f.error_pct.is_finite() {
                format!("{}{} %", if f.error_pct >= 0.05 { "+" } else { "" }, fmt(f.error_pct, 1))
            } else {
                String::new()
            },
            class: if !f.error_pct.is_finite() {
                "na"
            } else if f.error_pct.abs() <= GOAL_PCT {
                "ok"
            } else {
                "off"
            },
        },
        _ => Cell { wh_per_km: "-".into(), error_pct: String::new(), class: "na" },
    }
}

fn mae_text(value: Option<(f64, usize)>) -> String {
    match value {
        Some((mae, n)) => format!("{mae:.1} % (n = {n})"),
        None => "-".to_string(),
    }
}

/// The HTML page.
pub fn html(validation: &Validation, tool_version: &str, inputs: &[(String, String)]) -> Result<String> {
    let rows = test_rows(validation);
    let tests = &validation.tests;
    let holdout = || tests.iter().filter(|t| t.role == super::Role::Holdout);
    let summary = context! {
        avm => mae_text(mean_abs_error(tests.iter().map(|t| Some(t.avm)))),
        avm_calibrated => mae_text(mean_abs_error(tests.iter().map(|t| t.avm_calibrated))),
        avm_calibrated_holdout => mae_text(mean_abs_error(holdout().map(|t| t.avm_calibrated))),
        ltm => mae_text(mean_abs_error(tests.iter().map(|t| t.ltm))),
        fastsim => mae_text(mean_abs_error(tests.iter().map(|t| t.fastsim))),
    };
    let calibration = calibration_context(validation);
    let vehicle = &validation.vehicle;
    let road_load = road_load_text(vehicle);
    let mut plots = Vec::with_capacity(tests.len());
    for t in tests {
        plots.push(context! { id => t.id.clone(), cycle => t.cycle.clone(), power => power_chart(t)?, energy => energy_chart(t)? });
    }
    let (fastsim_note, ltm_note) = (fastsim_note(validation), ltm_note(validation));
    let mut env =
        crate::report::html::environment().map_err(|err| Error::Model(format!("{TEMPLATE_NAME}: {err:#}")))?;
    env.add_template(TEMPLATE_NAME, TEMPLATE).map_err(|err| Error::Model(format!("{TEMPLATE_NAME}: {err:#}")))?;
    let template = env.get_template(TEMPLATE_NAME).map_err(|err| Error::Model(format!("{TEMPLATE_NAME}: {err:#}")))?;
    template
        .render(context! {
            tool_version => tool_version,
            vehicle_name => vehicle.name.clone(),
            vehicle_description => vehicle.description.clone(),
            mass_kg => fmt(vehicle.mass_kg, 1),
            inertia_factor => vehicle.inertia_factor,
            road_load => road_load,
            eta => vehicle.electric_path_efficiency,
            base_load_w => vehicle.battery_base_load_w,
            rec_max_kw => vehicle.max_recuperation_power_kw,
            scenario_name => validation.scenario.name.clone(),
            aux_w => validation.scenario.aux_total_w(),
            dt_s => validation.dt_s,
            goal_pct => GOAL_PCT,
            rows => rows,
            summary => summary,
            calibration => calibration,
            ltm_note => ltm_note,
            has_ltm => tests.iter().any(|t| t.ltm.is_some()),
            has_fastsim => validation.fastsim_source.is_some(),
            has_calibration => validation.calibration.is_ok(),
            fastsim_note => fastsim_note,
            plots => plots,
            has_phases => tests.iter().any(|t| !t.phases.is_empty()),
            flagged => tests.iter().filter(|t| t.plausibility.worst().is_some()).map(|t| context! {
                id => t.id.clone(),
                cycle => t.cycle.clone(),
                status => t.plausibility.status(),
                flags => t.plausibility.flags.iter().map(|f| f.text.clone()).collect::<Vec<_>>(),
            }).collect::<Vec<_>>(),
            inputs => inputs.iter().map(|(path, hash)| context! { path => path, sha256 => hash }).collect::<Vec<_>>(),
            attribution => ANL_ATTRIBUTION,
        })
        .map_err(|err| Error::Model(format!("{TEMPLATE_NAME}: {err:#}")))
}

/// One row per test for the page's table.
fn test_rows(validation: &Validation) -> Vec<Row> {
    validation
        .tests
        .iter()
        .map(|t| Row {
            id: t.id.clone(),
            cycle: t.cycle.clone(),
            role: t.role.as_str(),
            source: t.source.clone(),
            columns: format!("{}, {}, {}, {}", t.columns.time, t.columns.speed, t.columns.voltage, t.columns.current),
            distance_km: fmt(t.distance_km, 3),
            duration_s: fmt(t.duration_s, 1),
            measured_wh: fmt(t.measured_wh, 1),
            measured_wh_per_km: fmt(t.measured_wh_per_km, 1),
            measured_idle_w: t.measured_idle_w.map(|w| fmt(w, 0)).unwrap_or_else(|| "-".into()),
            initial_soc_pct: fmt(t.initial_soc_pct, 1),
            control_error_pct: fmt(t.avm_run.relative_control_error * 100.0, 2),
            avm: cell(&Some(t.avm), ""),
            avm_calibrated: cell(&t.avm_calibrated, "not calibrated"),
            ltm: cell(&t.ltm, LTM_ABSENT),
            fastsim: cell(&t.fastsim, FASTSIM_ABSENT),
            warnings: t.warnings.clone(),
            plausibility: plausibility_row(t),
            phases: phase_rows(t),
        })
        .collect()
}

/// The calibration section: fitted parameters, bounds, residuals (or why there is none).
fn calibration_context(validation: &Validation) -> minijinja::Value {
    let holdout = || validation.tests.iter().filter(|t| t.role == super::Role::Holdout);
    match &validation.calibration {
        Ok(cal) => context! {
            ok => true,
            status => cal.status(),
            bounds => cal.at_bound().iter().map(|p| context! {
                key => p.key,
                label => p.label,
                value => fmt(p.value, 4),
                bound => p.at_bound.map(|b| b.as_str()).unwrap_or(""),
                reason => p.reason.clone().unwrap_or_default(),
            }).collect::<Vec<_>>(),
            parameters => cal.parameters.iter().map(|p| context! {
                key => p.key,
                label => p.label,
                unit => p.unit,
                value => fmt(p.value, if p.unit == "W" { 1 } else { 4 }),
                lower => p.lower,
                upper => p.upper,
                fitted => p.fitted,
                status => match (p.fitted, p.at_bound) {
                    (false, _) => "held".to_string(),
                    (true, None) => "inside its range".to_string(),
                    (true, Some(_)) if p.term_off => "at 0: term off".to_string(),
                    (true, Some(b)) => format!("at its {} bound", b.as_str()),
                },
                at_bound => p.fitted && p.at_bound.is_some() && !p.term_off,
                reason => p.reason.clone().unwrap_or_default(),
            }).collect::<Vec<_>>(),
            residuals => cal.residuals.iter().map(|r| context! {
                id => r.id.clone(),
                cycle => r.cycle.clone(),
                measured_wh => fmt(r.measured_wh, 1),
                fitted_wh => fmt(r.fitted_wh, 1),
                error_pct => fmt(r.error_pct, 2),
                power_rms_w => if r.power_rms_w.is_finite() { fmt(r.power_rms_w, 0) } else { "-".to_string() },
            }).collect::<Vec<_>>(),
            eta_rec => fmt(cal.recuperation_efficiency, 4),
            quadratic => fmt(cal.quadratic_loss_w_per_kw2, 3),
            method => cal.method.as_str(),
            model_idle_w => fmt(cal.time_dependent_load_w / cal.electric_path_efficiency, 1),
            fit_tests => cal.fit_tests.join(", "),
            holdout_tests => holdout().map(|t| format!("{} ({})", t.id, t.cycle)).collect::<Vec<_>>().join(", "),
            idle_power_w => fmt(cal.idle_power_w, 1),
            idle_time_s => fmt(cal.idle_time_s, 1),
            eta => fmt(cal.electric_path_efficiency, 4),
            load_w => fmt(cal.time_dependent_load_w, 1),
            rms_pct => fmt(cal.fit_rms_error_pct, 2),
        },
        Err(reason) => context! { ok => false, status => "not_calibrated", reason => reason.clone() },
    }
}

/// The road-load model the vehicle file gives, in words.
fn road_load_text(vehicle: &crate::vehicle::Vehicle) -> String {
    match &vehicle.road_load {
        Some(r) => format!(
            "coast-down road load F = {} N + {} N/(m/s) v + {} N/(m/s)² v² (replaces c_d, A and f_r)",
            r.f0_n, r.f1_n_per_mps, r.f2_n_per_mps2
        ),
        None => format!(
            "drag and rolling resistance: c_d {}, A {} m², f_r {} (thesis Eqs. 6-7)",
            vehicle.drag_coefficient, vehicle.frontal_area_m2, vehicle.rolling_resistance_coefficient
        ),
    }
}

/// Where the FASTSim column came from, or why it is empty.
fn fastsim_note(validation: &Validation) -> String {
    match &validation.fastsim_source {
        Some(f) => format!(
            "FASTSim results read from {}{}",
            f.source,
            if f.vehicle.is_empty() { String::new() } else { format!(" (vehicle: {})", f.vehicle) }
        ),
        None => "FASTSim not run: no --fastsim results file given (bench/fastsim_validation.py writes one)".to_string(),
    }
}

/// What the LTM column ran with, or why it is empty.
fn ltm_note(validation: &Validation) -> String {
    let (tests, vehicle) = (&validation.tests, &validation.vehicle);
    if tests.iter().any(|t| t.ltm.is_some()) {
        format!(
            "{LTM_NOTE}, {}",
            if validation.ltm_aux_loads {
                format!(
                    "drawing the same {} W auxiliary and {} W base load as the thesis-defaults AVM as DC loads",
                    validation.scenario.aux_total_w(),
                    vehicle.battery_base_load_w
                )
            } else {
                "without auxiliary loads (as the thesis's LTM)".to_string()
            }
        )
    } else {
        LTM_REASON.to_string()
    }
}

/// Line colours: measured (ink), then the models in the order of [`super::PowerSeries::lines`].
fn line_color(idx: usize) -> (u8, u8, u8) {
    if idx == 0 { (29, 35, 43) } else { charts::palette(idx - 1) }
}

/// Measured and simulated battery power over time, kW.
pub fn power_chart(test: &TestResult) -> Result<Chart> {
    chart_of(test, "battery power (kW)", |line| &line.power_w, 1e-3)
}

/// Cumulative battery energy over time, Wh.
pub fn energy_chart(test: &TestResult) -> Result<Chart> {
    chart_of(test, "battery energy (Wh)", |line| &line.energy_wh, 1.0)
}

fn chart_of(
    test: &TestResult,
    y_label: &str,
    values: impl Fn(&super::PlotLine) -> &Vec<f64>,
    y_scale: f64,
) -> Result<Chart> {
    let p = &test.power;
    let mut spec = LineChart::new("time (s)", y_label);
    spec.zero_line = true;
    for (idx, line) in p.lines.iter().enumerate() {
        let series = Series::from_columns(line.label, line_color(idx), &p.time_s, 1.0, values(line), y_scale);
        spec.series.push(if idx == 0 { series.stroke(2) } else { series.stroke(1) });
    }
    charts::line_chart(&spec).map_err(|err| Error::Model(format!("validation chart {}: {err:#}", test.id)))
}

/// Text from input (vehicle name, test ids, cycles) for a TOML comment line: escaped, so that it
/// cannot end the comment and start a key.
fn comment(text: &str) -> std::borrow::Cow<'_, str> {
    crate::text::escape_controls(text)
}

/// The calibrated vehicle as TOML with a header that says where it came from.
pub fn calibrated_vehicle_toml(validation: &Validation) -> Option<String> {
    let cal = validation.calibration.as_ref().ok()?;
    let (vehicle, _) = cal.apply(&validation.vehicle, &validation.scenario);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "# Written by `routes2report validate`: {} with the electrical path fitted (method {})",
        comment(&validation.vehicle.name),
        cal.method
    );
    let _ =
        writeln!(out, "# on {} (cycles {}).", comment(&cal.fit_tests.join(", ")), comment(&cal.fit_cycles.join(", ")));
    let _ = writeln!(out, "# fit_status = {}", cal.status());
    for p in &cal.parameters {
        let _ = writeln!(
            out,
            "# {} = {} {} (range {} to {}){}",
            p.key,
            fmt(p.value, 4),
            p.unit,
            p.lower,
            p.upper,
            match (p.fitted, p.at_bound) {
                (false, _) => " held".to_string(),
                (true, None) => String::new(),
                (true, Some(b)) => format!(
                    " AT ITS {} BOUND: {}",
                    b.as_str().to_uppercase(),
                    comment(p.reason.as_deref().unwrap_or(""))
                ),
            }
        );
    }
    let _ = writeln!(
        out,
        "# Use it with auxiliary loads off (--aux-w 0): battery_base_load_w holds all of the fitted load."
    );
    out.push_str(&vehicle.to_toml());
    Some(out)
}
