//! The route, drive, run, constant-speed and LTM sections of the page (charts and tables).

use serde::Serialize;

use super::charts::{self, Chart, LegendEntry, LineChart, Marker, Series, TrackPart, palette};
use super::tables::{self, RunRow, Table, run_label};
use super::verdict::sig3;
use super::{DriveRuns, LtmComparison, ReportInput, RouteView, steady};
use crate::model::{Mode, RunResult, Trace};
use crate::scenario::Grid;
use crate::units::mps_to_kmh;

#[derive(Debug, Serialize)]
pub struct ChartBlock {
    pub title: String,
    pub caption: String,
    pub chart: Chart,
}

#[derive(Debug, Serialize)]
pub struct RouteSection {
    pub map: Chart,
    pub classes: Vec<LegendEntry>,
    pub height: Chart,
    pub grade: Chart,
}

#[derive(Debug, Serialize)]
pub struct RunSection {
    pub id: String,
    pub title: String,
    pub summary: String,
    pub charts: Vec<ChartBlock>,
}

#[derive(Debug, Serialize)]
pub struct DriveSection {
    pub id: String,
    pub label: String,
    pub speed: Chart,
    pub soc: Chart,
    pub runs: Vec<RunSection>,
}

#[derive(Debug, Serialize)]
pub struct LtmSection {
    pub drive: String,
    pub table: Table,
    pub battery: Chart,
    pub map: Option<Chart>,
    pub notes: Vec<String>,
}

/// Points per series in the per-run time-series charts (there are many of them).
const RUN_CHART_POINTS: usize = 320;

pub(super) fn route_section(view: &RouteView) -> anyhow::Result<RouteSection> {
    let n = view.lat_deg.len();
    let lat0 = view.lat_deg.iter().sum::<f64>() / n as f64;
    let lon0 = view.lon_deg.iter().sum::<f64>() / n as f64;
    let project = |k: usize| crate::route::view::project_m(view.lat_deg[k], view.lon_deg[k], lat0, lon0);
    // Points closer than a 4000th of the track's extent are below a pixel on the map: thin
    // while projecting, so a track of millions of points never exists twice in memory.
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for k in 0..n {
        let (x, y) = project(k);
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    let min_step_m = (x1 - x0).max(y1 - y0) / 4000.0;
    let mut parts: Vec<TrackPart> = Vec::new();
    let mut last_kept: Option<(f64, f64)> = None;
    for k in 0..n {
        let point = project(k);
        let class_idx = view.street_class[k];
        let changes_class = parts.last().is_some_and(|p| p.class_idx != class_idx);
        let far_enough = last_kept.is_none_or(|q| (point.0 - q.0).hypot(point.1 - q.1) >= min_step_m);
        if !(far_enough || changes_class || k + 1 == n) {
            continue;
        }
        last_kept = Some(point);
        match parts.last_mut() {
            Some(part) if part.class_idx == class_idx => part.points_m.push(point),
            Some(part) => {
                // Close the previous stretch at this point so the line has no gap.
                part.points_m.push(point);
                parts.push(TrackPart { class_idx, points_m: vec![point] });
            }
            None => parts.push(TrackPart { class_idx, points_m: vec![point] }),
        }
    }
    let colors: Vec<(u8, u8, u8)> = (0..view.class_names.len().max(1)).map(class_color).collect();
    let map = charts::route_map(&parts, &colors, (900, 560), Some((lat0, lon0)))?;
    let classes = view
        .class_names
        .iter()
        .enumerate()
        .map(|(idx, name)| LegendEntry {
            label: name.clone(),
            color: charts::css_color(class_color(idx)),
            dashed: false,
        })
        .collect();
    let mut height_chart = LineChart::new("distance in km", "height in m").with_series(Series::from_columns(
        "height",
        palette(0),
        &view.profile_distance_m,
        1e-3,
        &view.elevation_m,
        1.0,
    ));
    height_chart.size_px = (900, 220);
    let height = charts::line_chart(&height_chart)?;
    let mut grade_chart = LineChart::new("distance in km", "grade in %").with_series(Series::from_columns(
        "grade (sin α)",
        palette(1),
        &view.profile_distance_m,
        1e-3,
        &view.grade,
        100.0,
    ));
    grade_chart.zero_line = true;
    grade_chart.size_px = (900, 220);
    let grade = charts::line_chart(&grade_chart)?;
    Ok(RouteSection { map, classes, height, grade })
}

/// Street class colours: distinct from the series palette's first entries.
fn class_color(idx: usize) -> (u8, u8, u8) {
    const CLASS: [(u8, u8, u8); 6] =
        [(230, 159, 0), (0, 114, 178), (204, 121, 167), (0, 158, 115), (213, 94, 0), (86, 180, 233)];
    CLASS[idx % CLASS.len()]
}

/// The posted limit over time as a step line (one point per change), where the road says one.
fn limit_series(drive: &DriveRuns) -> Option<Series> {
    let (t, limits) = (&drive.cycle.time_s, &drive.speed_limit_kmh);
    if limits.is_empty() || limits.len() != t.len() || !limits.iter().any(|l| l.is_finite()) {
        return None;
    }
    let mut points: Vec<(f64, f64)> = Vec::new();
    let mut last = f32::NAN;
    for (k, &l) in limits.iter().enumerate() {
        let value = if l.is_finite() { l } else { 0.0 };
        if value != last {
            if let Some(&(_, prev)) = points.last() {
                points.push((t[k], prev));
            }
            points.push((t[k], value as f64));
            last = value;
        }
    }
    points.push((*t.last()?, last as f64));
    Some(Series::new("posted limit (0: none known)", (200, 30, 30), points).stroke(1))
}

pub(super) fn drive_section(
    idx: usize,
    drive: &DriveRuns,
    grid: Grid,
    vehicles: &[crate::vehicle::Vehicle],
) -> anyhow::Result<DriveSection> {
    let (target_t, target_v) =
        charts::min_max_envelope(&drive.cycle.time_s, &drive.cycle.speed_mps, crate::model::CHART_BUCKETS);
    // The actual traces first and the target last as a thin dark dashed line on top: the
    // target stays readable without covering the traces.
    let mut speed = LineChart::new("time in s", "speed in km/h");
    let mut soc = LineChart::new("time in s", "state of charge in %");
    for (k, run) in drive.runs.iter().enumerate() {
        let label = run_label(&run.result);
        let t = &run.trace;
        speed.series.push(
            Series::from_columns(format!("actual, {label}"), palette(k), &t.time_s, 1.0, &t.speed_mps, mps_to_kmh(1.0))
                .stroke(2),
        );
        soc.series.push(Series::from_columns(label, palette(k), &t.time_s, 1.0, &t.soc, 100.0));
    }
    speed.series.push(
        Series::from_columns("target", (25, 28, 32), &target_t, 1.0, &target_v, mps_to_kmh(1.0)).stroke(1).dashed(),
    );
    if let Some(limit) = limit_series(drive) {
        speed.series.push(limit);
    }
    let speed = charts::line_chart(&speed)?;
    let soc = charts::line_chart(&soc)?;
    let mut runs = Vec::new();
    for (k, run) in drive.runs.iter().enumerate() {
        let mut section = run_section(idx, k, &run.result, &run.trace, grid)?;
        let vehicle = vehicles.iter().find(|v| v.name == run.result.vehicle);
        let (margin, _) = super::verdict::uncertainty_of(vehicle);
        section.summary.push_str(&format!(
            "; energy ±{:.0} % ({})",
            margin * 100.0,
            if margin < super::verdict::THESIS_DEFAULT_UNCERTAINTY {
                "calibrated"
            } else {
                "thesis defaults, not calibrated"
            }
        ));
        runs.push(section);
    }
    Ok(DriveSection { id: format!("drive-{}", idx + 1), label: drive.label.clone(), speed, soc, runs })
}

fn small(mut chart: LineChart) -> LineChart {
    chart.size_px = (900, 240);
    chart.max_points = RUN_CHART_POINTS;
    chart
}

fn run_section(drive_idx: usize, run_idx: usize, r: &RunResult, t: &Trace, grid: Grid) -> anyhow::Result<RunSection> {
    let j_to_kwh = 1.0 / 3.6e6;
    let mut energy = small(LineChart::new("time in s", "energy in kWh"));
    energy.series.push(Series::from_columns("battery", palette(0), &t.time_s, 1.0, &t.battery_energy_j, j_to_kwh));
    energy.series.push(Series::from_columns("fuel", palette(1), &t.time_s, 1.0, &t.fuel_energy_j, j_to_kwh));
    energy
        .series
        .push(Series::from_columns("total", (30, 30, 30), &t.time_s, 1.0, &t.total_energy_j, j_to_kwh).dashed());
    energy.zero_line = true;

    let mut power = small(LineChart::new("time in s", "power in kW"));
    power.series.push(Series::from_columns("ICE", palette(1), &t.time_s, 1.0, &t.engine_power_w, 1e-3));
    power.series.push(Series::from_columns("EM", palette(0), &t.time_s, 1.0, &t.motor_power_w, 1e-3));
    power.series.push(Series::from_columns(
        "recuperation (−)",
        palette(2),
        &t.time_s,
        1.0,
        &t.recuperation_power_w,
        -1e-3,
    ));
    power.series.push(Series::from_columns("auxiliary", palette(6), &t.time_s, 1.0, &t.aux_power_w, 1e-3).dashed());
    if t.charging_power_w.iter().any(|&p| p > 0.0) {
        power.series.push(Series::from_columns(
            "ICE charging (−)",
            palette(3),
            &t.time_s,
            1.0,
            &t.charging_power_w,
            -1e-3,
        ));
    }
    power.zero_line = true;

    let mut controller = small(LineChart::new("time in s", "controller output u"));
    controller.series.push(Series::from_columns("u (Eq. 1)", palette(3), &t.time_s, 1.0, &t.controller_output, 1.0));
    controller.y_range = Some((-1.05, 1.05));
    controller.zero_line = true;

    let mut error = small(LineChart::new("time in s", "speed error in km/h"));
    error.series.push(Series::from_columns(
        "target − actual",
        palette(4),
        &t.time_s,
        1.0,
        &t.speed_error_mps,
        mps_to_kmh(1.0),
    ));
    error.zero_line = true;

    let block = |title: &str, caption: &str, chart: &LineChart| -> anyhow::Result<ChartBlock> {
        Ok(ChartBlock { title: title.to_string(), caption: caption.to_string(), chart: charts::line_chart(chart)? })
    };
    let summary = format!(
        "{} kWh/100 km battery{}, CO2 {} kg ({}), SoC {:.1} → {:.1} %, control error {:.2} %{}",
        sig3(r.battery_kwh_per_100km),
        if r.fuel_l > 0.0 || r.fuel_l_soc_corrected != r.fuel_l {
            let corrected = if r.fuel_l_soc_corrected != r.fuel_l {
                format!(
                    " ({} l/100 km corrected for the battery's {:+.3} kWh)",
                    sig3(r.l_per_100km_soc_corrected),
                    -r.soc_correction_kwh
                )
            } else {
                String::new()
            };
            format!(", {} l/100 km fuel{corrected}", sig3(r.l_per_100km))
        } else {
            String::new()
        },
        sig3(r.co2_kg.for_grid(grid)),
        grid.as_str(),
        r.soc_start_pct,
        r.soc_end_pct,
        r.relative_control_error * 100.0,
        if r.completed { String::new() } else { format!(", {}", r.shortfall_text()) }
    );
    Ok(RunSection {
        id: format!("run-{}-{}", drive_idx + 1, run_idx + 1),
        title: run_label(r),
        summary,
        charts: vec![
            block(
                "Cumulative energy by source",
                "battery energy (net, Eq. 10) and fuel chemical energy (Eq. 9)",
                &energy,
            )?,
            block(
                "Power split",
                "ICE and EM output, auxiliary consumers, recuperation and ICE charging as negative",
                &power,
            )?,
            block("Controller output", "PI driver output, limited to [−1, 1] (thesis Fig. 25 style)", &controller)?,
            block("Speed error", "target minus actual speed (thesis Fig. 26 style)", &error)?,
        ],
    })
}

pub(super) fn steady_section(input: &ReportInput) -> anyhow::Result<(Vec<ChartBlock>, Table)> {
    let mut levels = vec![350.0];
    let scenario_aux = input.scenario.aux_total_w();
    if (scenario_aux - 350.0).abs() > 1.0 && (scenario_aux - crate::scenario::FULL_AUX_W).abs() > 1.0 {
        levels.push(scenario_aux);
    }
    levels.push(crate::scenario::FULL_AUX_W);
    let mut blocks = Vec::new();
    let mut all_curves = Vec::new();
    for vehicle in &input.vehicles {
        let modes: Vec<Mode> = Mode::ALL
            .iter()
            .copied()
            .filter(|&m| steady::has_steady_state(m))
            .filter(|&m| {
                input
                    .drives
                    .iter()
                    .any(|d| d.runs.iter().any(|r| r.result.vehicle == vehicle.name && r.result.mode == m))
            })
            .collect();
        if modes.is_empty() {
            continue;
        }
        let mut chart = LineChart::new("constant speed in km/h", "EC rate in kWh/100 km");
        for &mode in &modes {
            for (level_idx, &aux_w) in levels.iter().enumerate() {
                let curve = steady::steady_curve(vehicle, &input.scenario, mode, aux_w);
                let color = palette(level_idx);
                let mut series = Series::from_columns(
                    format!("{}, {aux_w:.0} W", mode.thesis_label().to_lowercase()),
                    color,
                    &curve.speed_kmh,
                    1.0,
                    &curve.kwh_per_100km,
                    1.0,
                );
                if mode == Mode::Ice {
                    series = series.dashed();
                }
                chart.series.push(series);
                if let Some((v, e)) = curve.minimum() {
                    chart.markers.push(Marker { x: v, y: e, rgb: color });
                }
                all_curves.push(curve);
            }
        }
        // Cap the axis so the low-speed rise does not flatten the interesting part.
        let y_max = chart
            .series
            .iter()
            .filter_map(|s| s.points.iter().find(|p| p.0 >= 20.0).map(|p| p.1))
            .fold(0.0f64, f64::max);
        let y_min = chart.markers.iter().map(|m| m.y).fold(f64::INFINITY, f64::min);
        if y_max > 0.0 && y_min.is_finite() {
            chart.y_range = Some(((y_min * 0.8).max(0.0), y_max * 1.05));
            for series in &mut chart.series {
                series.points.retain(|p| p.1 <= y_max * 1.05);
            }
        }
        blocks.push(ChartBlock {
            title: format!("{} — consumption over constant speed", vehicle.name),
            caption: "flat road, steady state of the AVM equations (Eqs. 4-10); solid: all electric, dashed: ICE; rings mark the minimum (thesis Figs. 3, 4, 23 style)".into(),
            chart: charts::line_chart(&chart)?,
        });
    }
    Ok((blocks, tables::steady_minima(&all_curves)))
}

pub(super) fn ltm_section(cmp: &LtmComparison) -> anyhow::Result<LtmSection> {
    let mut rows = vec![
        RunRow { drive: cmp.drive.as_str(), result: &cmp.avm.result },
        RunRow { drive: cmp.drive.as_str(), result: &cmp.ltm.result },
    ];
    if let Some(with_aux) = &cmp.ltm_with_aux {
        rows.push(RunRow { drive: cmp.drive.as_str(), result: with_aux });
    }
    let mut table = tables::results(&rows);
    table.id = "avm-vs-ltm".into();
    table.caption = format!("AVM vs LTM, {} on {} (thesis chapter 6)", cmp.avm.result.vehicle, cmp.drive);
    table.header.insert(0, "Model".into());
    table.label_columns += 1;
    for (row, model) in table.rows.iter_mut().zip(["AVM", "LTM", "LTM + auxiliary loads"]) {
        row.cells.insert(0, model.into());
    }
    let base = cmp.avm.result.kwh_per_100km;
    let mut change = vec!["LTM vs AVM".to_string()];
    change.extend(std::iter::repeat_n(String::new(), table.header.len() - 1));
    change[4] = tables::change_pct(base, cmp.ltm.result.kwh_per_100km);
    table.rows.push(tables::Row { cells: change, derived: true });
    let (a, l) = (&cmp.avm.trace, &cmp.ltm.trace);
    let battery = charts::line_chart(
        &LineChart::new("time in s", "battery power in kW")
            .with_series(Series::from_columns("AVM", palette(0), &a.time_s, 1.0, &a.battery_power_w, 1e-3))
            .with_series(Series::from_columns("LTM", palette(1), &l.time_s, 1.0, &l.battery_power_w, 1e-3)),
    )?;
    let points: Vec<(f64, f64)> = l.motor_speed_rpm.iter().copied().zip(l.motor_torque_nm.iter().copied()).collect();
    let map = match &cmp.efficiency_map {
        Some(grid) => Some(charts::efficiency_map(grid, &points)?),
        None => None,
    };
    Ok(LtmSection { drive: cmp.drive.clone(), table, battery, map, notes: cmp.notes.clone() })
}
