//! Study outcomes as text: the thesis-layout table (a [`Table`] of the report module, shown as
//! HTML by the report's table macro, as CSV and as aligned text), the per-run CSV, the figures
//! (line charts from [`crate::report::charts`], bars and colour maps from [`super::figures`])
//! and the HTML pages (the report's style and macros, minijinja auto-escaping).

use std::path::Path;

use serde::Serialize;

use super::figures;
use super::{Cell, DriveId, FigureDef, Metric, Part, StudyOptions, StudyOutcome, TableDef, TraceSignal};
use crate::error::{Error, Result};
use crate::report::charts::{self, Chart, LineChart, Marker, Series, palette};
use crate::report::tables::{Row, Table};

/// Text of a value that could not be computed.
const DASH: &str = "–";
/// Cell text for a drive that is not there.
pub const NOT_AVAILABLE: &str = "not available";
/// Marker: the battery ran empty and the drive was cut short.
pub const MARK_CUT_SHORT: &str = "†";
/// Marker: the automatic switch to hybrid happened (real drives, SoC below 10 %).
pub const MARK_SWITCHED: &str = "‡";

fn fmt_number(value: f64, decimals: usize) -> String {
    if value.is_finite() { format!("{value:.decimals$}") } else { DASH.to_string() }
}

fn fmt_pct(value: f64) -> String {
    if value.is_finite() { format!("{value:+.1} %") } else { DASH.to_string() }
}

fn pct_change(value: f64, base: f64) -> f64 {
    if base != 0.0 { (value - base) / base * 100.0 } else { f64::NAN }
}

/// "main / parts (paren / parts)".
fn join_parts(main: &[String], paren: &[String]) -> String {
    let mut text = main.join(" / ");
    if !paren.is_empty() {
        text.push_str(&format!(" ({})", paren.join(" / ")));
    }
    text
}

fn legend(table: &TableDef, options: &StudyOptions) -> String {
    let mut main = Vec::new();
    let mut paren = Vec::new();
    for part in &table.format {
        match *part {
            Part::Value(metric, _) => main.push(metric.label(options)),
            Part::ChangeVs { metric, row, col } => main.push(format!(
                "change of the {} against {}, {}",
                metric.label(options).split(',').next().unwrap_or_default(),
                table.rows[row].label,
                table.cols[col].label
            )),
            Part::Paren(metric, _) => paren.push(metric.label(options)),
        }
    }
    let mut text = format!("Cells: {}", join_parts(&main, &paren));
    if options.samples > 1 {
        text.push_str(&format!("; synthetic drives: median [5th-95th percentile] over {} seeds", options.samples));
    }
    text
}

/// The text of one cell.
fn cell_text(table: &TableDef, cells: &[Vec<Cell>], row: usize, col: usize, options: &StudyOptions) -> String {
    let cell = &cells[row][col];
    let runs = match cell {
        Cell::Missing(_) => return NOT_AVAILABLE.to_string(),
        Cell::Runs(runs) => runs,
    };
    let spread_text = |metric: Metric, decimals: usize| match cell.spread(metric, options) {
        Some(s) if s.n > 1 => format!(
            "{} [{}–{}]",
            fmt_number(s.median, decimals),
            fmt_number(s.p5, decimals),
            fmt_number(s.p95, decimals)
        ),
        Some(s) => fmt_number(s.median, decimals),
        None => DASH.to_string(),
    };
    let mut main = Vec::new();
    let mut paren = Vec::new();
    for part in &table.format {
        match *part {
            Part::Value(metric, decimals) => main.push(spread_text(metric, decimals)),
            Part::Paren(metric, decimals) => paren.push(spread_text(metric, decimals)),
            Part::ChangeVs { metric, row: r, col: c } => {
                let value = cell.median(metric, options);
                let base = cells[r][c].median(metric, options);
                main.push(match (value, base) {
                    (Some(v), Some(b)) => fmt_pct(pct_change(v, b)),
                    _ => DASH.to_string(),
                });
            }
        }
    }
    let mut text = join_parts(&main, &paren);
    if runs.iter().any(|r| !r.result.completed) {
        text.push(' ');
        text.push_str(MARK_CUT_SHORT);
    }
    if runs.iter().any(|r| r.result.switched_to_hybrid_at_s.is_some()) {
        text.push(' ');
        text.push_str(MARK_SWITCHED);
    }
    text
}

/// Values (medians) of the value and paren parts of a cell, in format order.
fn value_medians(table: &TableDef, cell: &Cell, options: &StudyOptions) -> Option<Vec<(bool, f64)>> {
    if matches!(cell, Cell::Missing(_)) {
        return None;
    }
    Some(
        table
            .format
            .iter()
            .filter_map(|part| match *part {
                Part::Value(m, _) => Some((false, cell.median(m, options).unwrap_or(f64::NAN))),
                Part::Paren(m, _) => Some((true, cell.median(m, options).unwrap_or(f64::NAN))),
                Part::ChangeVs { .. } => None,
            })
            .collect(),
    )
}

/// Monte Carlo percentage cells: when both cells ran the same seeds (more than one), the
/// change seed by seed (paired: the same random numbers drawn on both sides), as median
/// [5th-95th percentile] of the per-seed changes.
fn paired_pct(table: &TableDef, value: &Cell, base: &Cell, options: &StudyOptions) -> Option<String> {
    let (Cell::Runs(a), Cell::Runs(b)) = (value, base) else { return None };
    if a.len() < 2 || a.len() != b.len() || a.iter().zip(b).any(|(x, y)| x.seed != y.seed) {
        return None;
    }
    let mut main = Vec::new();
    let mut paren = Vec::new();
    for part in &table.format {
        let (metric, in_paren) = match *part {
            Part::Value(m, _) => (m, false),
            Part::Paren(m, _) => (m, true),
            Part::ChangeVs { .. } => continue,
        };
        let changes: Vec<f64> =
            a.iter().zip(b).map(|(x, y)| pct_change(metric.value(x, options), metric.value(y, options))).collect();
        let spread = crate::stats::Spread::of(&changes);
        let text = format!("{} [{} – {}]", fmt_pct(spread.median), fmt_pct(spread.p5), fmt_pct(spread.p95));
        if in_paren { paren.push(text) } else { main.push(text) }
    }
    Some(join_parts(&main, &paren))
}

fn decimals_of(table: &TableDef) -> Vec<usize> {
    table
        .format
        .iter()
        .filter_map(|part| match *part {
            Part::Value(_, d) | Part::Paren(_, d) => Some(d),
            Part::ChangeVs { .. } => None,
        })
        .collect()
}

fn values_text(values: &[(bool, f64)], decimals: &[usize], pct: bool) -> String {
    let mut main = Vec::new();
    let mut paren = Vec::new();
    for (k, &(in_paren, v)) in values.iter().enumerate() {
        let text = if pct { fmt_pct(v) } else { fmt_number(v, decimals.get(k).copied().unwrap_or(2)) };
        if in_paren { paren.push(text) } else { main.push(text) }
    }
    join_parts(&main, &paren)
}

/// A study table in the thesis's layout (data rows, percentage rows, average column); the
/// first note says what the cells hold.
pub fn text_table(outcome: &StudyOutcome, index: usize) -> Table {
    let table = &outcome.def.tables[index];
    let cells = &outcome.cells[index];
    let options = &outcome.options;
    let available_cols: Vec<usize> =
        (0..table.cols.len()).filter(|&c| cells.iter().all(|row| matches!(row[c], Cell::Runs(_)))).collect();
    let decimals = decimals_of(table);
    let mut header = vec![table.corner.clone()];
    header.extend(table.cols.iter().map(|a| a.label.clone()));
    if table.average_column {
        let names: Vec<&str> = available_cols.iter().map(|&c| table.cols[c].label.as_str()).collect();
        header.push(if names.is_empty() { "Average".to_string() } else { format!("Average ({})", names.join(", ")) });
    }
    // Row averages over the available columns (means of the medians).
    let average = |row: usize| -> Option<Vec<(bool, f64)>> {
        let per_col: Vec<Vec<(bool, f64)>> =
            available_cols.iter().filter_map(|&c| value_medians(table, &cells[row][c], options)).collect();
        let first = per_col.first()?;
        Some(
            (0..first.len())
                .map(|k| (first[k].0, per_col.iter().map(|v| v[k].1).sum::<f64>() / per_col.len() as f64))
                .collect(),
        )
    };
    let mut rows = Vec::new();
    for r in 0..table.rows.len() {
        let mut texts: Vec<String> = (0..table.cols.len()).map(|c| cell_text(table, cells, r, c, options)).collect();
        if table.average_column {
            texts.push(average(r).map(|v| values_text(&v, &decimals, false)).unwrap_or_else(|| NOT_AVAILABLE.into()));
        }
        let mut cells = vec![table.rows[r].label.clone()];
        cells.extend(texts);
        rows.push(Row { cells, derived: false });
    }
    let pct_of = |value: Option<Vec<(bool, f64)>>, base: Option<Vec<(bool, f64)>>| match (value, base) {
        (Some(v), Some(b)) => {
            let change: Vec<(bool, f64)> = v.iter().zip(&b).map(|(v, b)| (v.0, pct_change(v.1, b.1))).collect();
            values_text(&change, &decimals, true)
        }
        _ => NOT_AVAILABLE.to_string(),
    };
    for pct in &table.pct_rows {
        let mut texts: Vec<String> = (0..table.cols.len())
            .map(|c| {
                paired_pct(table, &cells[pct.row][c], &cells[pct.base][c], options).unwrap_or_else(|| {
                    pct_of(
                        value_medians(table, &cells[pct.row][c], options),
                        value_medians(table, &cells[pct.base][c], options),
                    )
                })
            })
            .collect();
        if table.average_column {
            texts.push(pct_of(average(pct.row), average(pct.base)));
        }
        let mut cells = vec![pct.label.clone()];
        cells.extend(texts);
        rows.push(Row { cells, derived: true });
    }
    let mut notes = vec![legend(table, options)];
    notes.extend(table.note.clone());
    Table { id: table.id.clone(), caption: table.title.clone(), header, rows, label_columns: 1, notes }
}

/// The layout table as CSV (header row, then one row per table row).
pub fn table_csv(table: &Table) -> Result<Vec<u8>> {
    let mut writer = csv::Writer::from_writer(Vec::new());
    let csv_error = |err: csv::Error| Error::Model(format!("writing CSV: {err}"));
    writer.write_record(&table.header).map_err(csv_error)?;
    for row in &table.rows {
        writer.write_record(&row.cells).map_err(csv_error)?;
    }
    writer.into_inner().map_err(|err| Error::Model(format!("writing CSV: {err}")))
}

/// Every run behind a study, one CSV row per table cell and seed (numbers, SI-ish units named).
pub fn runs_csv(outcome: &StudyOutcome) -> Result<Vec<u8>> {
    let mut writer = csv::Writer::from_writer(Vec::new());
    let csv_error = |err: csv::Error| Error::Model(format!("writing CSV: {err}"));
    writer
        .write_record([
            "study",
            "table",
            "row",
            "column",
            "drive",
            "available",
            "seed",
            "vehicle",
            "mode",
            "distance_km",
            "duration_s",
            "battery_kwh",
            "fuel_kg",
            "fuel_l",
            "energy_kwh",
            "kwh_per_100km",
            "grid",
            "co2_kg",
            "co2_thesis_convention_kg",
            "co2_japan_kg",
            "co2_austria_kg",
            "relative_control_error",
            "drive_efficiency",
            "soc_end_pct",
            "completed",
            "switched_to_hybrid_at_s",
            "soc_correction_kwh",
            "fuel_l_soc_corrected",
            "kwh_per_100km_soc_corrected",
        ])
        .map_err(csv_error)?;
    for (t, table) in outcome.def.tables.iter().enumerate() {
        for (r, row) in outcome.cells[t].iter().enumerate() {
            for (c, cell) in row.iter().enumerate() {
                let spec = &table.cells[r][c];
                let lead = [
                    outcome.def.name.to_string(),
                    table.id.clone(),
                    table.rows[r].label.clone(),
                    table.cols[c].label.clone(),
                    spec.drive.label(),
                ];
                match cell {
                    Cell::Missing(reason) => {
                        let mut record: Vec<String> = lead.to_vec();
                        record.push(format!("false: {reason}"));
                        record.resize(29, String::new());
                        writer.write_record(&record).map_err(csv_error)?;
                    }
                    Cell::Runs(runs) => {
                        for run in runs {
                            let x = &run.result;
                            let mut record: Vec<String> = lead.to_vec();
                            record.extend([
                                "true".to_string(),
                                run.seed.map(|s| s.to_string()).unwrap_or_default(),
                                x.vehicle.clone(),
                                x.mode.to_string(),
                                x.distance_km.to_string(),
                                x.duration_s.to_string(),
                                x.battery_kwh.to_string(),
                                x.fuel_kg.to_string(),
                                x.fuel_l.to_string(),
                                x.energy_kwh.to_string(),
                                x.kwh_per_100km.to_string(),
                                run.grid.to_string(),
                                x.co2_kg.for_grid(run.grid).to_string(),
                                run.thesis_co2_kg(run.grid).to_string(),
                                x.co2_kg.japan.to_string(),
                                x.co2_kg.austria.to_string(),
                                x.relative_control_error.to_string(),
                                run.drive_efficiency().to_string(),
                                x.soc_end_pct.to_string(),
                                x.completed.to_string(),
                                x.switched_to_hybrid_at_s.map(|t| t.to_string()).unwrap_or_default(),
                                x.soc_correction_kwh.to_string(),
                                x.fuel_l_soc_corrected.to_string(),
                                x.kwh_per_100km_soc_corrected.to_string(),
                            ]);
                            writer.write_record(&record).map_err(csv_error)?;
                        }
                    }
                }
            }
        }
    }
    writer.into_inner().map_err(|err| Error::Model(format!("writing CSV: {err}")))
}

/// A drawn figure with its caption (the chart carries its legend as HTML entries).
#[derive(Debug, Clone, Serialize)]
pub struct Figure {
    pub title: String,
    pub chart: Chart,
    pub caption: String,
}

/// One series per column of `table` (labelled by the column), a point per row from
/// `point(row, col)`; columns without points are left out.
fn column_series(
    table: &TableDef,
    point: impl Fn(usize, usize) -> Option<(f64, f64)>,
) -> Vec<(String, Vec<(f64, f64)>)> {
    table
        .cols
        .iter()
        .enumerate()
        .filter_map(|(c, axis)| {
            let points: Vec<(f64, f64)> = (0..table.rows.len()).filter_map(|r| point(r, c)).collect();
            (!points.is_empty()).then(|| (axis.label.clone(), points))
        })
        .collect()
}

/// A line chart of labelled point series with the report's look (palette, axes, HTML legend),
/// a ring on each series' minimum when `mark_minima`.
fn lines(x_label: &str, y_label: &str, series: Vec<(String, Vec<(f64, f64)>)>, mark_minima: bool) -> Result<Chart> {
    let mut spec = LineChart::new(x_label, y_label);
    spec.zero_line = true;
    for (k, (label, points)) in series.into_iter().enumerate() {
        if mark_minima && let Some(min) = points.iter().filter(|p| p.1.is_finite()).min_by(|a, b| a.1.total_cmp(&b.1)) {
            spec.markers.push(Marker { x: min.0, y: min.1, rgb: palette(k) });
        }
        spec.series.push(Series::new(label, palette(k), points));
    }
    charts::line_chart(&spec).map_err(|err| Error::Model(format!("{err:#}")))
}

/// Draws a figure; `None` when its table has no available data.
pub fn figure(outcome: &StudyOutcome, def: &FigureDef) -> Result<Option<Figure>> {
    match def {
        FigureDef::ColourMap { table, metric, reference, title, x_label, y_label } => {
            colour_map_figure(outcome, table, metric, reference, title, x_label, y_label)
        }
        FigureDef::Lines { table, metric, title, x_label, saving } => {
            lines_figure(outcome, table, metric, title, x_label, saving)
        }
        FigureDef::LinesOverRows { table, metric, title, x_label } => {
            lines_over_rows_figure(outcome, table, metric, title, x_label)
        }
        FigureDef::SavingBars { table, metrics, reference_row, title } => {
            saving_bars_figure(outcome, table, metrics, reference_row, title)
        }
        FigureDef::Traces { cells, signals, window_s, title, y_label } => {
            traces_figure(outcome, cells, signals, window_s, title, y_label)
        }
        FigureDef::Scatter { table, x, y, title } => scatter_figure(outcome, table, x, y, title),
    }
}

fn colour_map_figure(
    outcome: &StudyOutcome,
    table: &usize,
    metric: &Metric,
    reference: &(usize, usize),
    title: &str,
    x_label: &str,
    y_label: &str,
) -> Result<Option<Figure>> {
    let options = &outcome.options;
    let (t, cells) = (&outcome.def.tables[*table], &outcome.cells[*table]);
    let Some(base) = cells[reference.0][reference.1].median(*metric, options) else {
        return Ok(None);
    };
    let values: Vec<Vec<Option<f64>>> = cells
        .iter()
        .map(|row| row.iter().map(|cell| cell.median(*metric, options).map(|v| pct_change(v, base))).collect())
        .collect();
    let xs: Vec<f64> = t.cols.iter().map(|a| a.value).collect();
    let ys: Vec<f64> = t.rows.iter().map(|a| a.value).collect();
    let chart = figures::colour_map(x_label, y_label, &xs, &ys, &values)?;
    let extremes =
        values.iter().flatten().flatten().fold((f64::INFINITY, f64::NEG_INFINITY), |m, &v| (m.0.min(v), m.1.max(v)));
    let caption = format!(
        "{} runs; change from {} to {} against the centre ({}, {}: {} kWh/100 km).",
        t.rows.len() * t.cols.len(),
        fmt_pct(extremes.0),
        fmt_pct(extremes.1),
        t.rows[reference.0].label,
        t.cols[reference.1].label,
        fmt_number(base, 2)
    );
    Ok(Some(Figure { title: title.to_string(), chart, caption }))
}

fn lines_figure(
    outcome: &StudyOutcome,
    table: &usize,
    metric: &Metric,
    title: &str,
    x_label: &str,
    saving: &bool,
) -> Result<Option<Figure>> {
    let options = &outcome.options;
    let (t, cells) = (&outcome.def.tables[*table], &outcome.cells[*table]);
    let series: Vec<(String, Vec<(f64, f64)>)> = t
        .rows
        .iter()
        .enumerate()
        .filter_map(|(r, axis)| {
            let first = cells[r][0].median(*metric, options);
            let points: Vec<(f64, f64)> = t
                .cols
                .iter()
                .enumerate()
                .filter_map(|(c, col)| {
                    let v = cells[r][c].median(*metric, options)?;
                    let y = if *saving { -pct_change(v, first?) } else { v };
                    Some((col.value, y))
                })
                .collect();
            (!points.is_empty()).then(|| (axis.label.clone(), points))
        })
        .collect();
    if series.is_empty() {
        return Ok(None);
    }
    let y_label = if *saving { format!("saving of the {}, %", metric.label(options)) } else { metric.label(options) };
    let chart = lines(x_label, &y_label, series, false)?;
    Ok(Some(Figure { title: title.to_string(), chart, caption: String::new() }))
}

fn lines_over_rows_figure(
    outcome: &StudyOutcome,
    table: &usize,
    metric: &Metric,
    title: &str,
    x_label: &str,
) -> Result<Option<Figure>> {
    let options = &outcome.options;
    let (t, cells) = (&outcome.def.tables[*table], &outcome.cells[*table]);
    let series = column_series(t, |r, c| Some((t.rows[r].value, cells[r][c].median(*metric, options)?)));
    if series.is_empty() {
        return Ok(None);
    }
    let minima: Vec<String> = series
        .iter()
        .filter_map(|(label, points)| {
            let min = points.iter().filter(|p| p.1.is_finite()).min_by(|a, b| a.1.total_cmp(&b.1))?;
            Some(format!("{label}: {} at {}", fmt_number(min.1, 2), fmt_number(min.0, 0)))
        })
        .collect();
    let chart = lines(x_label, &metric.label(options), series, true)?;
    let caption = format!("rings: minimum of each line ({})", minima.join("; "));
    Ok(Some(Figure { title: title.to_string(), chart, caption }))
}

fn saving_bars_figure(
    outcome: &StudyOutcome,
    table: &usize,
    metrics: &[Metric],
    reference_row: &usize,
    title: &str,
) -> Result<Option<Figure>> {
    let options = &outcome.options;
    let (t, cells) = (&outcome.def.tables[*table], &outcome.cells[*table]);
    let groups: Vec<String> = t.cols.iter().map(|a| a.label.clone()).collect();
    let mut series = Vec::new();
    for metric in metrics {
        for (r, axis) in t.rows.iter().enumerate() {
            if r == *reference_row {
                continue;
            }
            let values: Vec<Option<f64>> = (0..t.cols.len())
                .map(|c| {
                    let v = cells[r][c].median(*metric, options)?;
                    let base = cells[*reference_row][c].median(*metric, options)?;
                    Some(-pct_change(v, base))
                })
                .collect();
            let label = if metrics.len() > 1 {
                format!("{}, {}", axis.label, metric.label(options).split(',').next().unwrap_or_default())
            } else {
                axis.label.clone()
            };
            series.push((label, values));
        }
    }
    if series.iter().all(|s| s.1.iter().all(Option::is_none)) {
        return Ok(None);
    }
    let y_label = format!("saving against {}, %", t.rows[*reference_row].label);
    let chart = figures::bar_chart(&y_label, &groups, &series)?;
    Ok(Some(Figure { title: title.to_string(), chart, caption: String::new() }))
}

fn traces_figure(
    outcome: &StudyOutcome,
    cells: &[(usize, usize, usize)],
    signals: &[TraceSignal],
    window_s: &(f64, f64),
    title: &str,
    y_label: &str,
) -> Result<Option<Figure>> {
    let mut series = Vec::new();
    for &(t, r, c) in cells {
        let Some(trace) = outcome.traces.get(&(t, r, c)) else { continue };
        let table = &outcome.def.tables[t];
        let cell_label = match (table.rows.len(), table.cols.len()) {
            (1, _) => table.cols[c].label.clone(),
            (_, 1) => table.rows[r].label.clone(),
            _ => format!("{}, {}", table.rows[r].label, table.cols[c].label),
        };
        for &signal in signals {
            let points: Vec<(f64, f64)> = (0..trace.len())
                .filter(|&k| (window_s.0..=window_s.1).contains(&trace.time_s[k]))
                .map(|k| (trace.time_s[k], signal.at(trace, k)))
                .collect();
            let label = if cells.len() > 1 && signals.len() > 1 {
                format!("{cell_label}: {}", signal.label())
            } else if cells.len() > 1 {
                cell_label.clone()
            } else {
                format!("{} ({cell_label})", signal.label())
            };
            series.push((label, points));
        }
    }
    if series.is_empty() {
        return Ok(None);
    }
    let chart = lines("time, s", y_label, series, false)?;
    let caption = format!("traced runs, {:.0}-{:.0} s, 0.1 s steps drawn decimated", window_s.0, window_s.1);
    Ok(Some(Figure { title: title.to_string(), chart, caption }))
}

fn scatter_figure(
    outcome: &StudyOutcome,
    table: &usize,
    x: &Metric,
    y: &Metric,
    title: &str,
) -> Result<Option<Figure>> {
    let options = &outcome.options;
    let (t, cells) = (&outcome.def.tables[*table], &outcome.cells[*table]);
    let mut series =
        column_series(t, |r, c| Some((cells[r][c].median(*x, options)?, cells[r][c].median(*y, options)?)));
    for (_, points) in &mut series {
        points.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    if series.is_empty() {
        return Ok(None);
    }
    let chart = lines(&x.label(options), &y.label(options), series, false)?;
    let caption = format!("one point per {}, joined in order of the x value", t.corner.to_lowercase());
    Ok(Some(Figure { title: title.to_string(), chart, caption }))
}

#[derive(Debug, Clone, Serialize)]
struct DriveView {
    label: String,
    available: bool,
    source: String,
    kind: String,
    key: String,
    grid: String,
    conditions: String,
    seeds: String,
}

fn drive_views(outcome: &StudyOutcome) -> Vec<DriveView> {
    let constant: Vec<u32> =
        outcome.drives.iter().filter_map(|d| if let DriveId::ConstantKmh(v) = d.id { Some(v) } else { None }).collect();
    let mut views: Vec<DriveView> = outcome
        .drives
        .iter()
        .filter(|d| !matches!(d.id, DriveId::ConstantKmh(_)))
        .map(|d| {
            let kind = d.kind.map(|k| format!("{k:?}")).unwrap_or_default();
            let key = d
                .key
                .map(|k| {
                    format!(
                        "{:.0} s, {:.3} km, max {:.1} km/h, avg {:.1} km/h, idle {:.1} %{}",
                        k.duration_s,
                        k.distance_m / 1000.0,
                        k.max_speed_kmh,
                        k.avg_speed_kmh,
                        k.idle_share * 100.0,
                        if d.has_grade { ", with height profile" } else { ", flat" }
                    )
                })
                .unwrap_or_default();
            let conditions = match d.kind {
                Some(kind) if kind.is_real_drive() => "real drive: 750 W + 1000 W AC, switch to hybrid below 10 % SoC",
                Some(_) => "standardised cycle: 350 W, no switch to hybrid",
                None => "",
            };
            let seeds: Vec<String> = d.seeds.iter().flatten().map(|s| s.to_string()).collect();
            DriveView {
                label: d.id.label(),
                available: d.available,
                source: d.source.clone(),
                kind,
                key,
                grid: d.id.grid().to_string(),
                conditions: conditions.to_string(),
                seeds: if seeds.is_empty() { "as defined".to_string() } else { seeds.join(", ") },
            }
        })
        .collect();
    // The constant-speed drives of the speed study: one line for all of them.
    if let (Some(lo), Some(hi)) = (constant.iter().min(), constant.iter().max()) {
        views.push(DriveView {
            label: format!("constant speed {lo}-{hi} km/h"),
            available: true,
            source: format!("built in: {} speeds", constant.len()),
            kind: format!("{:?}", crate::cycle::DriveKind::StandardCycle),
            key: format!("{:.0} s each at constant speed, flat", super::CONSTANT_SPEED_DURATION_S),
            grid: DriveId::ConstantKmh(*lo).grid().to_string(),
            conditions: "standardised cycle: 350 W unless the column says otherwise".into(),
            seeds: "as defined".into(),
        });
    }
    views
}

const STUDY_TEMPLATE: &str = include_str!("../../templates/study.html.j2");
const INDEX_TEMPLATE: &str = include_str!("../../templates/study_index.html.j2");

/// The report's template environment (style, macros, strict undefined) plus the study pages.
fn environment() -> Result<minijinja::Environment<'static>> {
    let template_error = |err: String| Error::Model(format!("study template: {err}"));
    let mut env = crate::report::html::environment().map_err(|err| template_error(format!("{err:#}")))?;
    env.add_template("study.html.j2", STUDY_TEMPLATE).map_err(|err| template_error(err.to_string()))?;
    env.add_template("study_index.html.j2", INDEX_TEMPLATE).map_err(|err| template_error(err.to_string()))?;
    Ok(env)
}

/// What the page shows, also used by `study` on stdout.
pub struct RenderedStudy {
    pub tables: Vec<Table>,
    pub figures: Vec<Figure>,
    pub html: String,
}

/// Renders a study's tables, figures and page.
pub fn render_study(outcome: &StudyOutcome, has_index: bool) -> Result<RenderedStudy> {
    let tables: Vec<Table> = (0..outcome.def.tables.len())
        .filter(|&t| outcome.def.tables[t].shown)
        .map(|t| text_table(outcome, t))
        .collect();
    let mut figures = Vec::new();
    let mut missing_figures = Vec::new();
    for def in &outcome.def.figures {
        match figure(outcome, def)? {
            Some(fig) => figures.push(fig),
            None => missing_figures.push(figure_title(def).to_string()),
        }
    }
    let drive_charts = drive_charts(outcome)?;
    let env = environment()?;
    let template = env.get_template("study.html.j2").map_err(|err| Error::Model(format!("study template: {err}")))?;
    let html = template
        .render(minijinja::context! {
            name => outcome.def.name,
            title => &outcome.def.title,
            thesis => &outcome.def.thesis,
            conditions => &outcome.def.conditions,
            drives => drive_views(outcome),
            drive_charts => drive_charts,
            tables => &tables,
            figures => &figures,
            missing_figures => missing_figures,
            samples => outcome.options.samples,
            runs => outcome.run_count,
            version => env!("CARGO_PKG_VERSION"),
            mark_cut_short => MARK_CUT_SHORT,
            mark_switched => MARK_SWITCHED,
            has_index => has_index,
        })
        .map_err(|err| Error::Model(format!("study template: {err}")))?;
    Ok(RenderedStudy { tables, figures, html })
}

/// Target speed over time and height over distance of the study's drives (one chart each).
fn drive_charts(outcome: &StudyOutcome) -> Result<Vec<Figure>> {
    let named = |pick: fn(&super::DriveInfo) -> &Vec<(f64, f64)>| -> Vec<(String, Vec<(f64, f64)>)> {
        outcome.drives.iter().filter(|d| !pick(d).is_empty()).map(|d| (d.id.label(), pick(d).clone())).collect()
    };
    let mut out = Vec::new();
    let speeds = named(|d| &d.speed_points);
    if !speeds.is_empty() {
        out.push(Figure {
            title: "Target speed of the drives".into(),
            chart: lines("time, s", "speed, km/h", speeds, false)?,
            caption: "first seed's drive where several were run".into(),
        });
    }
    let heights = named(|d| &d.height_points);
    if !heights.is_empty() {
        out.push(Figure {
            title: "Height profile of the drives".into(),
            chart: lines("distance, km", "height above the start, m", heights, false)?,
            caption: "integrated from the grade the model drives (Eq. 8's sin α)".into(),
        });
    }
    Ok(out)
}

fn figure_title(def: &FigureDef) -> &str {
    match def {
        FigureDef::ColourMap { title, .. }
        | FigureDef::Lines { title, .. }
        | FigureDef::LinesOverRows { title, .. }
        | FigureDef::SavingBars { title, .. }
        | FigureDef::Scatter { title, .. }
        | FigureDef::Traces { title, .. } => title,
    }
}

/// Writes `<name>.html`, `<name>.csv` (layout tables, one block per table) and
/// `<name>_runs.csv` into `dir`, each atomically.
pub fn write_study(outcome: &StudyOutcome, rendered: &RenderedStudy, dir: &Path) -> Result<()> {
    let name = outcome.def.name;
    crate::output::write_atomic(&dir.join(format!("{name}.html")), rendered.html.as_bytes())?;
    let mut layout = Vec::new();
    for (k, table) in rendered.tables.iter().enumerate() {
        if k > 0 {
            layout.push(b'\n');
        }
        layout.extend_from_slice(format!("# {}\n", table.caption).as_bytes());
        layout.extend(table_csv(table)?);
    }
    crate::output::write_atomic(&dir.join(format!("{name}.csv")), &layout)?;
    crate::output::write_atomic(&dir.join(format!("{name}_runs.csv")), &runs_csv(outcome)?)?;
    Ok(())
}

#[derive(Debug, Clone, Serialize)]
struct IndexEntry {
    name: String,
    title: String,
    thesis: String,
    runs: usize,
    available_cells: usize,
    cells: usize,
}

/// The index page of `study all`.
pub fn index_html(outcomes: &[StudyOutcome]) -> Result<String> {
    let entries: Vec<IndexEntry> = outcomes
        .iter()
        .map(|o| {
            let shown = o.def.tables.iter().enumerate().filter(|(_, t)| t.shown);
            let (mut available, mut total) = (0, 0);
            for (t, _) in shown {
                for cell in o.cells[t].iter().flatten() {
                    total += 1;
                    available += usize::from(matches!(cell, Cell::Runs(_)));
                }
            }
            IndexEntry {
                name: o.def.name.to_string(),
                title: o.def.title.clone(),
                thesis: o.def.thesis.clone(),
                runs: o.run_count,
                available_cells: available,
                cells: total,
            }
        })
        .collect();
    let env = environment()?;
    let template =
        env.get_template("study_index.html.j2").map_err(|err| Error::Model(format!("study template: {err}")))?;
    template
        .render(minijinja::context! { studies => entries, version => env!("CARGO_PKG_VERSION") })
        .map_err(|err| Error::Model(format!("study template: {err}")))
}
