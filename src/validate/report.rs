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
pub const CSV_COLUMNS: [&str; 20] = [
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
];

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

/// `validation.csv`: one row per test.
pub fn csv(validation: &Validation) -> Result<Vec<u8>> {
    let mut writer = csv::Writer::from_writer(Vec::new());
    let csv_error = |err: csv::Error| Error::Model(format!("validation.csv: {err}"));
    writer.write_record(CSV_COLUMNS).map_err(csv_error)?;
    for t in &validation.tests {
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
        ];
        writer.write_record(&row).map_err(csv_error)?;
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
}

fn mae_text(value: Option<(f64, usize)>) -> String {
    match value {
        Some((mae, n)) => format!("{mae:.1} % (n = {n})"),
        None => "-".to_string(),
    }
}

/// The HTML page.
pub fn html(validation: &Validation, tool_version: &str, inputs: &[(String, String)]) -> Result<String> {
    let rows: Vec<Row> = validation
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
        })
        .collect();
    let tests = &validation.tests;
    let holdout = || tests.iter().filter(|t| t.role == super::Role::Holdout);
    let summary = context! {
        avm => mae_text(mean_abs_error(tests.iter().map(|t| Some(t.avm)))),
        avm_calibrated => mae_text(mean_abs_error(tests.iter().map(|t| t.avm_calibrated))),
        avm_calibrated_holdout => mae_text(mean_abs_error(holdout().map(|t| t.avm_calibrated))),
        ltm => mae_text(mean_abs_error(tests.iter().map(|t| t.ltm))),
        fastsim => mae_text(mean_abs_error(tests.iter().map(|t| t.fastsim))),
    };
    let calibration = match &validation.calibration {
        Ok(cal) => context! {
            ok => true,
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
        Err(reason) => context! { ok => false, reason => reason.clone() },
    };
    let vehicle = &validation.vehicle;
    let road_load = match &vehicle.road_load {
        Some(r) => format!(
            "coast-down road load F = {} N + {} N/(m/s) v + {} N/(m/s)² v² (replaces c_d, A and f_r)",
            r.f0_n, r.f1_n_per_mps, r.f2_n_per_mps2
        ),
        None => format!(
            "drag and rolling resistance: c_d {}, A {} m², f_r {} (thesis Eqs. 6-7)",
            vehicle.drag_coefficient, vehicle.frontal_area_m2, vehicle.rolling_resistance_coefficient
        ),
    };
    let mut plots = Vec::with_capacity(tests.len());
    for t in tests {
        plots.push(context! { id => t.id.clone(), cycle => t.cycle.clone(), power => power_chart(t)?, energy => energy_chart(t)? });
    }
    let fastsim_note = match &validation.fastsim_source {
        Some(f) => format!(
            "FASTSim results read from {}{}",
            f.source,
            if f.vehicle.is_empty() { String::new() } else { format!(" (vehicle: {})", f.vehicle) }
        ),
        None => "FASTSim not run: no --fastsim results file given (bench/fastsim_validation.py writes one)".to_string(),
    };
    // The report module's environment (strict undefined, its partials) plus this page.
    let ltm_note = if tests.iter().any(|t| t.ltm.is_some()) {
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
    };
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
            inputs => inputs.iter().map(|(path, hash)| context! { path => path, sha256 => hash }).collect::<Vec<_>>(),
            attribution => ANL_ATTRIBUTION,
        })
        .map_err(|err| Error::Model(format!("{TEMPLATE_NAME}: {err:#}")))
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

/// The calibrated vehicle as TOML with a header that says where it came from.
pub fn calibrated_vehicle_toml(validation: &Validation) -> Option<String> {
    let cal = validation.calibration.as_ref().ok()?;
    let (vehicle, _) = cal.apply(&validation.vehicle, &validation.scenario);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "# Written by `routes2report validate`: {} with the electric-path efficiency and",
        validation.vehicle.name
    );
    let _ = writeln!(
        out,
        "# the time-dependent load fitted on {} (cycles {}).",
        cal.fit_tests.join(", "),
        cal.fit_cycles.join(", ")
    );
    let _ = writeln!(
        out,
        "# Use it with auxiliary loads off (--aux-w 0): battery_base_load_w holds all of the fitted load."
    );
    out.push_str(&vehicle.to_toml());
    Some(out)
}
