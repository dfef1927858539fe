//! The report's tables as plain data (caption, header, rows of formatted text), in the
//! layouts of the thesis (thesis-tables.md): key data (Tables 7-10), vehicle comparison
//! (Table 12, "EC rate / CO2"), mode comparison (Tables 13 and 14) and profile comparison
//! (Tables 18-20). The same [`Table`] renders as HTML (template) and as aligned text
//! ([`Table::to_text`], used by the golden tests).
//!
//! Formatting conventions: energy consumption rate (EC rate) in kWh/100 km with two decimals,
//! CO2 in kg with three decimals (a single route is a few kg at most), shares in % with one
//! decimal, changes as signed percentages with one decimal. Runs that ended early because
//! the battery ran empty are marked with `*` and a note.

use serde::Serialize;

use super::{DriveRuns, ReportInput};
use crate::cycle::KeyData;
use crate::model::{Mode, RunResult};
use crate::route::view::RouteFacts;
use crate::scenario::Grid;

/// One table, already formatted.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Table {
    /// Anchor id in the page.
    pub id: String,
    pub caption: String,
    pub header: Vec<String>,
    pub rows: Vec<Row>,
    /// Leading columns that hold labels (left-aligned); the rest are numbers.
    pub label_columns: usize,
    pub notes: Vec<String>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    pub cells: Vec<String>,
    /// Derived rows (percentages, averages) are set apart.
    pub derived: bool,
}

impl Row {
    fn plain(cells: Vec<String>) -> Row {
        Row { cells, derived: false }
    }
    fn derived(cells: Vec<String>) -> Row {
        Row { cells, derived: true }
    }
}

impl Table {
    /// Aligned plain text: caption, header, a rule, rows (columns separated by ` | `), notes.
    pub fn to_text(&self) -> String {
        let n_cols = self.header.len();
        let mut widths: Vec<usize> = self.header.iter().map(|h| h.chars().count()).collect();
        for row in &self.rows {
            for (idx, cell) in row.cells.iter().enumerate().take(n_cols) {
                widths[idx] = widths[idx].max(cell.chars().count());
            }
        }
        let line = |cells: &[String]| -> String {
            let parts: Vec<String> = cells
                .iter()
                .enumerate()
                .map(|(idx, cell)| {
                    let pad = widths[idx].saturating_sub(cell.chars().count());
                    if idx < self.label_columns {
                        format!("{cell}{}", " ".repeat(pad))
                    } else {
                        format!("{}{cell}", " ".repeat(pad))
                    }
                })
                .collect();
            parts.join(" | ").trim_end().to_string()
        };
        let mut out = format!("{}\n{}\n", self.caption, line(&self.header));
        let rule: Vec<String> = widths.iter().map(|w| "-".repeat(*w)).collect();
        out.push_str(&rule.join("-+-"));
        out.push('\n');
        for row in &self.rows {
            out.push_str(&line(&row.cells));
            out.push('\n');
        }
        for note in &self.notes {
            out.push_str(&format!("note: {note}\n"));
        }
        out
    }
}

/// One run as the tables see it: the drive's column label (profile or cycle) and the result.
#[derive(Debug, Clone, Copy)]
pub struct RunRow<'a> {
    pub drive: &'a str,
    pub result: &'a RunResult,
}

/// A run's name on the page: vehicle and mode ("x5-40e plug-in hybrid").
pub fn run_label(r: &RunResult) -> String {
    format!("{} {}", r.vehicle, r.mode.thesis_label().to_lowercase())
}

/// Formats with `decimals`, or "n/a" when not finite.
pub fn num(value: f64, decimals: usize) -> String {
    if value.is_finite() { format!("{value:.decimals$}") } else { "n/a".to_string() }
}

/// A signed percentage change "+12.3 %".
pub fn change_pct(base: f64, value: f64) -> String {
    if base.is_finite() && value.is_finite() && base.abs() > 1e-12 {
        format!("{:+.1} %", (value - base) / base * 100.0)
    } else {
        "n/a".to_string()
    }
}

fn mark(result: &RunResult, text: String) -> String {
    if result.completed { text } else { format!("{text}*") }
}

const EMPTY_NOTE: &str = "* battery ran empty: the drive was cut short, figures cover the distance driven";

fn empty_note(rows: &[RunRow<'_>]) -> Vec<String> {
    if rows.iter().any(|r| !r.result.completed) { vec![EMPTY_NOTE.to_string()] } else { Vec::new() }
}

/// Key data in the layout of thesis Tables 7-10: one column per drive, rows duration,
/// distance, max. speed, average speed, idling time; with route facts when known.
pub fn key_data(drives: &[(String, KeyData)], route: Option<&RouteFacts>) -> Table {
    let mut header = vec!["Data".to_string()];
    header.extend(drives.iter().map(|d| d.0.clone()));
    let row = |label: &str, f: &dyn Fn(&KeyData) -> String| -> Row {
        let mut cells = vec![label.to_string()];
        cells.extend(drives.iter().map(|d| f(&d.1)));
        Row::plain(cells)
    };
    let mut rows = vec![
        row("Duration", &|k| format!("{} s", num(k.duration_s, 0))),
        row("Distance", &|k| format!("{} m", num(k.distance_m, 0))),
        row("Max. Speed", &|k| format!("{} km/h", num(k.max_speed_kmh, 1))),
        row("Average Speed", &|k| format!("{} km/h", num(k.avg_speed_kmh, 1))),
        row("Idling time", &|k| format!("{} %", num(k.idle_share * 100.0, 1))),
    ];
    if let Some(facts) = route {
        let route_row = |label: &str, value: String| -> Row {
            let mut cells = vec![label.to_string()];
            cells.extend(drives.iter().map(|_| value.clone()));
            Row::derived(cells)
        };
        rows.push(route_row("Route length", format!("{} m", num(facts.length_m, 0))));
        rows.push(route_row("Height difference, maximum", format!("{} m", num(facts.max_height_difference_m, 1))));
        rows.push(route_row("Height difference, start-finish", format!("{:+.1} m", facts.start_finish_height_m)));
        rows.push(route_row(
            "Total ascent / descent",
            format!("{} / {} m", num(facts.ascent_m, 1), num(facts.descent_m, 1)),
        ));
    }
    Table {
        id: "key-data".into(),
        caption: "Key data of the drive (thesis Tables 7-10 layout)".into(),
        header,
        rows,
        label_columns: 1,
        notes: Vec::new(),
    }
}

/// Every run with every figure: one row per drive x vehicle x mode.
pub fn results(rows: &[RunRow<'_>]) -> Table {
    let header = [
        "Drive",
        "Vehicle",
        "Mode",
        "EC rate kWh/100 km",
        "km/kWh",
        "Fuel l/100 km",
        "Fuel l/100 km SoC-corrected",
        "Battery kWh",
        "Fuel kWh",
        "CO2 Japan kg",
        "CO2 Austria kg",
        "SoC start %",
        "SoC end %",
        "Control error %",
    ];
    let body = rows
        .iter()
        .map(|row| {
            let r = row.result;
            Row::plain(vec![
                row.drive.to_string(),
                r.vehicle.clone(),
                r.mode.thesis_label().to_string(),
                mark(r, num(r.kwh_per_100km, 2)),
                num(r.km_per_kwh, 3),
                num(r.l_per_100km, 2),
                soc_corrected(r),
                num(r.battery_kwh, 3),
                num(r.fuel_energy_kwh, 3),
                num(r.co2_kg.japan, 3),
                num(r.co2_kg.austria, 3),
                num(r.soc_start_pct, 1),
                num(r.soc_end_pct, 1),
                num(r.relative_control_error * 100.0, 2),
            ])
        })
        .collect();
    Table {
        id: "results-table".into(),
        caption: "Results per drive, vehicle and mode (AVM)".into(),
        header: header.iter().map(|h| h.to_string()).collect(),
        rows: body,
        label_columns: 3,
        notes: empty_note(rows).into_iter().chain(soc_corrected_note(rows)).collect(),
    }
}

/// The SoC-corrected fuel of a run that has one (hybrid, a plug-in's charge, after the
/// automatic switch), "–" for runs with nothing to correct (ICE, electric, a depleting plug-in).
fn soc_corrected(r: &RunResult) -> String {
    if r.soc_correction_kwh != 0.0 || r.fuel_l_soc_corrected != r.fuel_l {
        num(r.l_per_100km_soc_corrected, 2)
    } else {
        "–".into()
    }
}

/// What the corrected column means, when a row has one.
fn soc_corrected_note(rows: &[RunRow<'_>]) -> Option<String> {
    rows.iter().any(|row| soc_corrected(row.result) != "–").then(|| {
        "Fuel SoC-corrected: the fuel with the battery's net change in charge-sustaining operation put back \
         at the run's own marginal fuel b_e / η_ep (SAE J1711's energy balance; a hybrid's whole change, a \
         plug-in's net charge, the change after the automatic switch to hybrid); a plug-in's depletion stays \
         electricity."
            .to_string()
    })
}

/// Drive columns in first-seen order.
fn drive_columns<'a>(rows: &[RunRow<'a>]) -> Vec<&'a str> {
    let mut out: Vec<&str> = Vec::new();
    for row in rows {
        if !out.contains(&row.drive) {
            out.push(row.drive);
        }
    }
    out
}

fn find<'a>(rows: &[RunRow<'a>], drive: &str, vehicle: &str, mode: Mode) -> Option<&'a RunResult> {
    rows.iter().find(|r| r.drive == drive && r.result.vehicle == vehicle && r.result.mode == mode).map(|r| r.result)
}

fn mean(values: &[f64]) -> f64 {
    if values.is_empty() { f64::NAN } else { values.iter().sum::<f64>() / values.len() as f64 }
}

/// Header: label column, one per drive, "Average" when there is more than one drive.
fn drive_header(first: &str, drives: &[&str]) -> Vec<String> {
    let mut header = vec![first.to_string()];
    header.extend(drives.iter().map(|d| d.to_string()));
    if drives.len() > 1 {
        header.push("Average".into());
    }
    header
}

/// Thesis Table 12 style: vehicles in all-electric mode, "EC rate / CO2" per drive with the
/// selected grid, plus a percentage-increase row per vehicle against the first. `None` unless
/// at least two vehicles ran in electric mode on the same drive.
pub fn vehicle_comparison(rows: &[RunRow<'_>], vehicles: &[&str], grid: Grid) -> Option<Table> {
    let drives = drive_columns(rows);
    let electric: Vec<&str> = vehicles
        .iter()
        .copied()
        .filter(|v| drives.iter().all(|d| find(rows, d, v, Mode::Electric).is_some()))
        .collect();
    if electric.len() < 2 || drives.is_empty() {
        return None;
    }
    let figures = |vehicle: &str| -> Vec<(f64, f64, bool)> {
        drives
            .iter()
            .filter_map(|d| find(rows, d, vehicle, Mode::Electric))
            .map(|r| (r.kwh_per_100km, r.co2_kg.for_grid(grid), r.completed))
            .collect()
    };
    let with_average = |mut values: Vec<(f64, f64, bool)>| -> Vec<(f64, f64, bool)> {
        if values.len() > 1 {
            let ec: Vec<f64> = values.iter().map(|v| v.0).collect();
            let co2: Vec<f64> = values.iter().map(|v| v.1).collect();
            values.push((mean(&ec), mean(&co2), values.iter().all(|v| v.2)));
        }
        values
    };
    let base = with_average(figures(electric[0]));
    let mut body = Vec::new();
    for vehicle in &electric {
        let values = with_average(figures(vehicle));
        let mut cells = vec![vehicle.to_string()];
        cells.extend(values.iter().map(|v| {
            let text = format!("{} / {}", num(v.0, 2), num(v.1, 3));
            if v.2 { text } else { format!("{text}*") }
        }));
        body.push(Row::plain(cells));
    }
    for vehicle in &electric[1..] {
        let values = with_average(figures(vehicle));
        let mut cells = vec![format!("{vehicle} vs {}", electric[0])];
        cells.extend(
            values.iter().zip(&base).map(|(v, b)| format!("{} / {}", change_pct(b.0, v.0), change_pct(b.1, v.1))),
        );
        body.push(Row::derived(cells));
    }
    let relevant: Vec<RunRow<'_>> = rows.iter().copied().filter(|r| r.result.mode == Mode::Electric).collect();
    Some(Table {
        id: "table-12".into(),
        caption: format!(
            "Vehicle comparison, all electric (thesis Table 12 style): EC rate in kWh/100 km / CO2 in kg with the {} mix",
            grid_label(grid)
        ),
        header: drive_header("Vehicle", &drives),
        rows: body,
        label_columns: 1,
        notes: empty_note(&relevant),
    })
}

/// Adjective for a grid mix, as the thesis's captions use it.
pub fn grid_label(grid: Grid) -> &'static str {
    match grid {
        Grid::Japan => "Japanese",
        Grid::Austria => "Austrian",
        Grid::Country(_) => grid.factor().country,
        Grid::Custom { .. } => "custom",
    }
}

/// Modes of `vehicle` that ran on every drive, in the thesis's row order.
fn modes_of(rows: &[RunRow<'_>], drives: &[&str], vehicle: &str) -> Vec<Mode> {
    Mode::ALL.iter().copied().filter(|&m| drives.iter().all(|d| find(rows, d, vehicle, m).is_some())).collect()
}

/// Thesis Table 13 style (EC rate per mode and drive) and Table 14 style (CO2 with the
/// Austrian / Japanese mix) for one vehicle; `None` unless it ran in at least two modes.
pub fn mode_comparison(rows: &[RunRow<'_>], vehicle: &str) -> Option<(Table, Table)> {
    let drives = drive_columns(rows);
    let modes = modes_of(rows, &drives, vehicle);
    if modes.len() < 2 {
        return None;
    }
    let mut ec_rows = Vec::new();
    let mut co2_rows = Vec::new();
    for &mode in &modes {
        let results: Vec<&RunResult> = drives.iter().filter_map(|d| find(rows, d, vehicle, mode)).collect();
        let mut ec = vec![mode.thesis_label().to_string()];
        let mut co2 = ec.clone();
        for r in &results {
            ec.push(mark(r, num(r.kwh_per_100km, 2)));
            co2.push(mark(r, format!("{} / {}", num(r.co2_kg.austria, 3), num(r.co2_kg.japan, 3))));
        }
        if results.len() > 1 {
            let all_done = results.iter().all(|r| r.completed);
            let avg = |f: &dyn Fn(&RunResult) -> f64| mean(&results.iter().map(|r| f(r)).collect::<Vec<_>>());
            let star = if all_done { "" } else { "*" };
            ec.push(format!("{}{star}", num(avg(&|r| r.kwh_per_100km), 2)));
            co2.push(format!("{} / {}{star}", num(avg(&|r| r.co2_kg.austria), 3), num(avg(&|r| r.co2_kg.japan), 3)));
        }
        ec_rows.push(Row::plain(ec));
        co2_rows.push(Row::plain(co2));
    }
    let relevant: Vec<RunRow<'_>> = rows.iter().copied().filter(|r| r.result.vehicle == vehicle).collect();
    let ec_table = Table {
        id: format!("table-13-{}", crate::report::write::sanitize_name(vehicle)),
        caption: format!("{vehicle} in its drive modes (thesis Table 13 style): EC rate in kWh/100 km"),
        header: drive_header("Mode", &drives),
        rows: ec_rows,
        label_columns: 1,
        notes: empty_note(&relevant),
    };
    let co2_table = Table {
        id: format!("table-14-{}", crate::report::write::sanitize_name(vehicle)),
        caption: format!(
            "{vehicle} in its drive modes (thesis Table 14 style): CO2 with Austrian mix / CO2 with Japanese mix, kg"
        ),
        header: drive_header("Mode", &drives),
        rows: co2_rows,
        label_columns: 1,
        notes: empty_note(&relevant),
    };
    Some((ec_table, co2_table))
}

/// Thesis Tables 18-20 style: EC rate on drive `base` vs drive `other` for each mode of
/// `vehicle`, with a percentage row; `None` unless both drives ran.
pub fn profile_comparison(rows: &[RunRow<'_>], vehicle: &str, base: &str, other: &str, what: &str) -> Option<Table> {
    let drives = [base, other];
    let modes = modes_of(rows, &drives, vehicle);
    if modes.is_empty() {
        return None;
    }
    let mut header = vec!["Profile".to_string()];
    header.extend(modes.iter().map(|m| m.thesis_label().to_string()));
    let mut body = Vec::new();
    for drive in drives {
        let mut cells = vec![drive.to_string()];
        cells.extend(
            modes.iter().filter_map(|&m| find(rows, drive, vehicle, m)).map(|r| mark(r, num(r.kwh_per_100km, 2))),
        );
        body.push(Row::plain(cells));
    }
    let mut pct = vec![format!("{other} vs {base}")];
    pct.extend(modes.iter().map(|&m| match (find(rows, base, vehicle, m), find(rows, other, vehicle, m)) {
        (Some(b), Some(o)) => change_pct(b.kwh_per_100km, o.kwh_per_100km),
        _ => "n/a".to_string(),
    }));
    body.push(Row::derived(pct));
    let relevant: Vec<RunRow<'_>> =
        rows.iter().copied().filter(|r| r.result.vehicle == vehicle && drives.contains(&r.drive)).collect();
    Some(Table {
        id: format!(
            "profiles-{}-{}",
            crate::report::write::sanitize_name(vehicle),
            crate::report::write::sanitize_name(other)
        ),
        caption: format!("{what}: {base} vs {other}, {vehicle} (thesis Tables 18-20 style): EC rate in kWh/100 km"),
        header,
        rows: body,
        label_columns: 1,
        notes: empty_note(&relevant),
    })
}

/// Minimum of each constant-speed curve (thesis Figs. 3, 4, 23).
pub fn steady_minima(curves: &[crate::report::steady::SteadyCurve]) -> Table {
    let body = curves
        .iter()
        .filter_map(|c| {
            c.minimum().map(|(v, e)| {
                Row::plain(vec![
                    c.vehicle.clone(),
                    c.mode.thesis_label().to_string(),
                    format!("{} W", num(c.aux_w, 0)),
                    format!("{} km/h", num(v, 0)),
                    num(e, 2),
                ])
            })
        })
        .collect();
    Table {
        id: "steady-minima".into(),
        caption: "Speed of minimum consumption at constant speed on a flat road".into(),
        header: ["Vehicle", "Mode", "Auxiliary power", "Speed at minimum", "EC rate kWh/100 km"]
            .iter()
            .map(|s| s.to_string())
            .collect(),
        rows: body,
        label_columns: 3,
        notes: Vec::new(),
    }
}

/// The route as the results name it: the input as given, its path and SHA-256.
pub(super) fn route_of(input: &ReportInput) -> (&str, &str, &str) {
    match &input.source {
        Some(source) => (source.path.as_str(), source.path.as_str(), source.sha256.as_str()),
        None => (input.title.as_str(), "", ""),
    }
}

/// The run id of one result row (`results.csv`, and the verdict in `run.json`): a file of
/// several drives has the drive in the id (unique per row, issue 21), in the portfolio's form.
pub(super) fn run_id(input: &ReportInput, drive: &DriveRuns, r: &RunResult, variant: &str) -> String {
    let route = route_of(input).0;
    let drives = input.drives.iter().map(|d| d.part + 1).max().unwrap_or(1);
    let profile = drive.profile.as_deref().unwrap_or("");
    let seed = if drive.profile.is_some() { input.seed } else { None };
    let mut run_id = format!(
        "{} | {} | {} | {} | {} | {}",
        crate::results::drive_name(route, drive.part, drives),
        if profile.is_empty() { "-" } else { profile },
        seed.map(|s| s.to_string()).unwrap_or_else(|| "-".into()),
        r.scenario,
        r.vehicle,
        r.mode
    );
    if r.model != crate::model::ModelKind::Avm {
        run_id.push_str(&format!(" | {}", r.model.as_str()));
    }
    if !variant.is_empty() {
        run_id.push_str(&format!(", {variant}"));
    }
    run_id
}
