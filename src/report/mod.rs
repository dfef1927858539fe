//! Reports: one self-contained HTML page per route or drive, with machine-readable results
//! beside it (spec/PRODUCT.md stage 6).
//!
//! The command layer runs the models and hands a [`ReportInput`] (drives, runs with their
//! traces, the route geometry as a [`RouteView`], parameters and provenance) to [`render`],
//! which draws the charts ([`charts`], plotters SVG, decimated), builds the thesis-style
//! tables ([`tables`]) and the constant-speed curves ([`steady`]), fills the minijinja
//! templates ([`html`]) and serialises `results.csv`, `results.parquet` (polars) and
//! `run.json`. [`write`] puts the folder in place atomically.
//!
//! Rendering is a pure function of its input (apart from the date the caller puts in), and
//! no number in a table depends on the drawing decimation.

pub mod charts;
pub mod html;
pub mod steady;
pub mod tables;
pub mod write;

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use serde::Serialize;

use crate::cycle::{Cycle, KeyData};
use crate::drive::{LoadedInput, Trace as DriveTrace};
use crate::error::Result;
use crate::model::{Mode, RunResult, Trace};
use crate::scenario::{Grid, Scenario};
use crate::units::mps_to_kmh;
use crate::vehicle::Vehicle;
use charts::{Chart, LegendEntry, LineChart, Marker, Series, TrackPart, palette};
use tables::{RunRow, Table};
pub use crate::ingest::source::SourceFile;
pub use crate::route::view::{RouteFacts, RouteView, VIEW_POINTS, envelope_indices};

/// One simulated run: vehicle, result and the per-step trace.
#[derive(Debug, Clone)]
pub struct Run {
    pub result: RunResult,
    pub trace: Trace,
}

/// All runs on one drive (one speed profile of a route, or the measured drive).
#[derive(Debug, Clone)]
pub struct DriveRuns {
    /// Long label ("Profile 1").
    pub label: String,
    /// Table column label (thesis style "SDP1", or the cycle name).
    pub column: String,
    /// Profile preset or file, when the drive was synthesised.
    pub profile: Option<String>,
    /// The drive of the file (GPX part group, 0-based).
    pub part: usize,
    pub cycle: Cycle,
    pub runs: Vec<Run>,
}

impl DriveRuns {
    /// One empty [`DriveRuns`] per drive, in drive order, for the runs to be filed into.
    pub fn empty_for(input: &LoadedInput) -> Vec<DriveRuns> {
        input.drives
            .iter()
            .map(|d| DriveRuns {
                label: d.label.clone(),
                column: d.column.clone(),
                profile: d.profile.clone(),
                part: d.part,
                cycle: d.cycle().clone(),
                runs: Vec::new(),
            })
            .collect()
    }

    /// Moves the drives out into empty [`DriveRuns`] (no copy of a long drive's
    /// trace); the input keeps its other fields.
    pub fn take_from(input: &mut LoadedInput) -> Vec<DriveRuns> {
        std::mem::take(&mut input.drives)
            .into_iter()
            .map(|d| DriveRuns {
                label: d.label,
                column: d.column,
                profile: d.profile,
                part: d.part,
                cycle: match d.trace {
                    DriveTrace::Synthetic(built) => built.cycle,
                    DriveTrace::Plain(cycle) => cycle,
                },
                runs: Vec::new(),
            })
            .collect()
    }
}

/// Motor efficiency map of the LTM, for drawing operating points over it.
#[derive(Debug, Clone, PartialEq)]
pub struct EfficiencyGrid {
    pub speed_rpm: Vec<f64>,
    pub torque_nm: Vec<f64>,
    /// `efficiency[torque_idx][speed_idx]`, fraction.
    pub efficiency: Vec<Vec<f64>>,
}

/// AVM vs LTM for one EV on one drive (thesis chapter 6).
#[derive(Debug, Clone)]
pub struct LtmComparison {
    pub drive: String,
    /// The AVM run of the report (same vehicle, drive and scenario).
    pub avm: Run,
    /// The LTM as configured (the thesis's LTM has no auxiliary loads); its trace carries the
    /// motor operating points (`motor_speed_rpm`, `motor_torque_nm`).
    pub ltm: Run,
    /// The LTM with the scenario's auxiliary loads switched on, the like-for-like row.
    pub ltm_with_aux: Option<RunResult>,
    /// Motor efficiency over (speed, torque) inside the N-T envelope.
    pub efficiency_map: Option<EfficiencyGrid>,
    pub notes: Vec<String>,
}

/// Everything a report shows.
#[derive(Debug, Clone)]
pub struct ReportInput {
    /// Display name (from the file's metadata or its stem; user text, escaped on output).
    pub title: String,
    /// Output folder name (sanitised).
    pub folder_name: String,
    pub source: Option<SourceFile>,
    pub command_line: String,
    /// RFC 3339 time of the run.
    pub generated_at: String,
    pub route: Option<RouteView>,
    pub drives: Vec<DriveRuns>,
    pub scenario: Scenario,
    pub vehicles: Vec<Vehicle>,
    /// `--profile` as given.
    pub profile_arg: String,
    pub seed: Option<u64>,
    pub step_s: f64,
    /// Notes for the reader (e.g. that the Nagoya route is an approximation).
    pub notes: Vec<String>,
    /// Warnings from reading the inputs.
    pub warnings: Vec<String>,
    /// Further provenance lines from the input stages (reader used, sidecar file, ...).
    pub provenance: Vec<(String, String)>,
    /// Choices made where the thesis is ambiguous, in words.
    pub choices: Vec<String>,
    /// Further inputs shown verbatim in the provenance (title, text), e.g. the profile recipes
    /// as TOML and the street-class ranges.
    pub documents: Vec<(String, String)>,
    pub ltm: Option<LtmComparison>,
    /// Why the scenario's grid mix was chosen (flag, scenario file, the route's country, default).
    pub grid_reason: String,
    /// Monte Carlo pages (a portfolio route with several seeds): every seed's results, shown
    /// as their spread; the drives above hold the representative seed's runs with traces.
    pub seed_spread: Option<SeedSpread>,
}

/// The results of every seed of a page, and which seed's traces are drawn per drive.
#[derive(Debug, Clone, Default)]
pub struct SeedSpread {
    /// (drive column, representative seed) per drive, in drive order.
    pub representatives: Vec<(String, u64)>,
    /// Every run: (drive column, seed, result).
    pub runs: Vec<(String, u64, RunResult)>,
}

impl SeedSpread {
    /// The seed whose results lie closest to the median over seeds: the smallest sum, over
    /// vehicle x mode, of |energy per 100 km - median| / median (ties: the first seed).
    /// `runs` are (seed, result) of one drive.
    pub fn representative(runs: &[(u64, &RunResult)]) -> Option<u64> {
        let mut seeds: Vec<u64> = runs.iter().map(|r| r.0).collect();
        seeds.sort_unstable();
        seeds.dedup();
        let mut groups: Vec<((&str, Mode), Vec<f64>)> = Vec::new();
        for (_, r) in runs {
            let key = (r.vehicle.as_str(), r.mode);
            match groups.iter_mut().find(|g| g.0 == key) {
                Some(g) => g.1.push(r.kwh_per_100km),
                None => groups.push((key, vec![r.kwh_per_100km])),
            }
        }
        let medians: Vec<((&str, Mode), f64)> =
            groups.iter().map(|(k, v)| (*k, crate::stats::Spread::of(v).median)).collect();
        let score = |seed: u64| -> f64 {
            runs.iter()
                .filter(|r| r.0 == seed)
                .filter_map(|(_, r)| {
                    let m = medians.iter().find(|g| g.0 == (r.vehicle.as_str(), r.mode))?.1;
                    let d = (r.kwh_per_100km - m).abs() / m.abs().max(1e-9);
                    d.is_finite().then_some(d)
                })
                .sum()
        };
        seeds.into_iter().map(|s| (s, score(s))).min_by(|a, b| a.1.total_cmp(&b.1)).map(|(s, _)| s)
    }

    /// Per drive x vehicle x mode: seeds, and median [5th-95th percentile] of consumption,
    /// fuel, CO2 (selected grid) and end SoC over the seeds.
    pub fn table(&self, grid: Grid) -> Table {
        let mut keys: Vec<(&str, &str, Mode)> = Vec::new();
        for (drive, _, r) in &self.runs {
            let key = (drive.as_str(), r.vehicle.as_str(), r.mode);
            if !keys.contains(&key) {
                keys.push(key);
            }
        }
        let cell = |values: Vec<f64>, digits: usize| -> String {
            let spread = crate::stats::Spread::of(&values);
            format!(
                "{} [{} – {}]",
                tables::num(spread.median, digits),
                tables::num(spread.p5, digits),
                tables::num(spread.p95, digits)
            )
        };
        let rows = keys
            .iter()
            .map(|&(drive, vehicle, mode)| {
                let members: Vec<&RunResult> = self
                    .runs
                    .iter()
                    .filter(|(d, _, r)| d == drive && r.vehicle == vehicle && r.mode == mode)
                    .map(|(_, _, r)| r)
                    .collect();
                let of = |f: &dyn Fn(&RunResult) -> f64| members.iter().map(|r| f(r)).collect::<Vec<f64>>();
                let representative = self.representatives.iter().find(|r| r.0 == drive).map(|r| r.1.to_string());
                tables::Row {
                    cells: vec![
                        drive.to_string(),
                        vehicle.to_string(),
                        mode.thesis_label().to_string(),
                        members.len().to_string(),
                        cell(of(&|r| r.kwh_per_100km), 2),
                        if members.iter().any(|r| r.fuel_l > 0.0) {
                            cell(of(&|r| r.l_per_100km), 2)
                        } else {
                            "–".into()
                        },
                        cell(of(&|r| r.co2_kg.for_grid(grid)), 3),
                        cell(of(&|r| r.soc_end_pct), 1),
                        representative.unwrap_or_default(),
                    ],
                    derived: false,
                }
            })
            .collect();
        Table {
            id: "seed-spread".into(),
            caption: "Spread over seeds: median [5th – 95th percentile] of every seed's run (random stops); the \
                      time series show the representative seed"
                .into(),
            header: [
                "Drive",
                "Vehicle",
                "Mode",
                "Seeds",
                "EC in kWh/100 km",
                "Fuel in l/100 km",
                &format!("CO2 in kg ({})", grid.as_str()),
                "SoC end in %",
                "Seed drawn",
            ]
            .iter()
            .map(|s| s.to_string())
            .collect(),
            rows,
            label_columns: 3,
            notes: vec![
                "Percentiles interpolate linearly between order statistics (type 7); the representative seed is the one \
                 whose consumption is closest to the median over all vehicles and modes of the drive."
                    .into(),
            ],
        }
    }
}

/// The files of a report, ready to write.
#[derive(Debug, Clone)]
pub struct Rendered {
    pub html: String,
    pub results_csv: Vec<u8>,
    pub results_parquet: Vec<u8>,
    pub run_json: Vec<u8>,
}

impl Rendered {
    /// Writes the folder `out_dir/name` atomically (see [`write::write_report_dir`]).
    pub fn write(&self, out_dir: &Path, name: &str) -> Result<PathBuf> {
        write::write_report_dir(
            out_dir,
            name,
            &[
                ("index.html", self.html.as_bytes()),
                ("results.csv", &self.results_csv),
                ("results.parquet", &self.results_parquet),
                ("run.json", &self.run_json),
            ],
        )
    }
}

/// The lines in first-seen order without repeats (warnings raised alike by several profiles
/// of one route are shown once, on stderr and on the page).
pub fn unique_lines(lines: &[String]) -> Vec<String> {
    let mut seen = std::collections::HashSet::new();
    lines.iter().filter(|l| seen.insert(l.trim().to_string())).cloned().collect()
}

/// Points per series in the per-run time-series charts (there are many of them).
const RUN_CHART_POINTS: usize = 320;

/// Renders the page and the result files.
pub fn render(input: &ReportInput) -> anyhow::Result<Rendered> {
    let page = page(input)?;
    let html = html::render_page(&page)?;
    let frame = results_frame(input).context("building the results table")?;
    Ok(Rendered { html, results_csv: frame.0, results_parquet: frame.1, run_json: run_json(input)? })
}

/// All runs of the report as table rows.
fn run_rows(input: &ReportInput) -> Vec<RunRow<'_>> {
    input
        .drives
        .iter()
        .flat_map(|d| d.runs.iter().map(move |r| RunRow { drive: d.column.as_str(), result: &r.result }))
        .collect()
}

fn run_label(r: &RunResult) -> String {
    format!("{} {}", r.vehicle, r.mode.thesis_label().to_lowercase())
}

#[derive(Debug, Serialize)]
pub struct Fact {
    pub label: String,
    pub value: String,
    /// Render in monospace (hashes, command lines).
    pub code: bool,
}

fn fact(label: &str, value: impl Into<String>) -> Fact {
    Fact { label: label.to_string(), value: value.into(), code: false }
}

fn code_fact(label: &str, value: impl Into<String>) -> Fact {
    Fact { label: label.to_string(), value: value.into(), code: true }
}

/// A headline card of one run: the figure in the mode's own unit first (l/100 km for ICE,
/// kWh/100 km for electric, both for the hybrid and plug-in modes of a PHEV).
#[derive(Debug, Serialize)]
pub struct Glance {
    pub label: String,
    /// The leading figure and its unit.
    pub value: String,
    pub unit: String,
    /// A second headline figure (the plug-in and hybrid modes' other energy), if any.
    pub second: Option<(String, String)>,
    pub detail: String,
}

/// The cards of one drive (one row per profile).
#[derive(Debug, Serialize)]
pub struct GlanceRow {
    pub label: String,
    pub cards: Vec<Glance>,
}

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

#[derive(Debug, Serialize)]
pub struct Provenance {
    pub facts: Vec<Fact>,
    pub vehicles: Vec<(String, String)>,
    pub scenario_toml: String,
    pub choices: Vec<String>,
    pub documents: Vec<(String, String)>,
}

/// The template context.
#[derive(Debug, Serialize)]
pub struct Page {
    pub title: String,
    pub generated_at: String,
    pub tool_version: String,
    pub header: Vec<Fact>,
    pub glance: Vec<GlanceRow>,
    pub notes: Vec<String>,
    pub warnings: Vec<String>,
    pub route: Option<RouteSection>,
    pub key_data: Table,
    pub drives: Vec<DriveSection>,
    pub results: Table,
    pub thesis_tables: Vec<Table>,
    pub steady: Vec<ChartBlock>,
    pub steady_minima: Table,
    pub ltm: Option<LtmSection>,
    /// Monte Carlo pages: the spread over seeds.
    pub seed_spread: Option<Table>,
    pub provenance: Provenance,
}

fn page(input: &ReportInput) -> anyhow::Result<Page> {
    let rows = run_rows(input);
    let facts = input.route.as_ref().filter(|r| r.is_drawable()).map(RouteView::facts);
    let key: Vec<(String, KeyData)> = input.drives.iter().map(|d| (d.label.clone(), d.cycle.key_data())).collect();
    let length_m = facts.map(|f| f.length_m).or_else(|| key.first().map(|k| k.1.distance_m)).unwrap_or(0.0);

    let mut header = vec![fact("Route", input.title.clone()), fact("Length", format!("{:.2} km", length_m / 1000.0))];
    if let Some(source) = &input.source {
        header.push(code_fact("Source file", source.path.clone()));
        header.push(code_fact("SHA-256", source.sha256.clone()));
    }
    header.push(fact("Generated", input.generated_at.clone()));
    header.push(fact("Tool", format!("routes2report {}", env!("CARGO_PKG_VERSION"))));
    header.push(code_fact("Command", input.command_line.clone()));
    header.push(fact(
        "Runs",
        format!(
            "{} drive(s) x {} vehicle/mode combination(s), AVM{}",
            input.drives.len(),
            input.drives.first().map(|d| d.runs.len()).unwrap_or(0),
            if input.ltm.is_some() { " and LTM" } else { "" }
        ),
    ));
    header.push(fact("Scenario", scenario_text(&input.scenario)));
    header.push(fact(
        "Grid mix",
        format!(
            "{}{}; the thesis's Japanese and Austrian mixes also in the tables",
            input.scenario.grid.describe(),
            if input.grid_reason.is_empty() { String::new() } else { format!(" ({})", input.grid_reason) }
        ),
    ));

    let route = match input.route.as_ref().filter(|r| r.is_drawable()) {
        Some(view) => Some(route_section(view)?),
        None => None,
    };

    let mut drives = Vec::new();
    for (idx, drive) in input.drives.iter().enumerate() {
        drives.push(drive_section(idx, drive)?);
    }

    let mut thesis_tables = Vec::new();
    let vehicle_names: Vec<&str> = input.vehicles.iter().map(|v| v.name.as_str()).collect();
    if let Some(table) = tables::vehicle_comparison(&rows, &vehicle_names, input.scenario.grid) {
        thesis_tables.push(table);
    }
    for vehicle in &vehicle_names {
        if let Some((ec, co2)) = tables::mode_comparison(&rows, vehicle) {
            thesis_tables.push(ec);
            thesis_tables.push(co2);
        }
    }
    let columns: Vec<(&str, Option<&str>)> =
        input.drives.iter().map(|d| (d.column.as_str(), d.profile.as_deref())).collect();
    if let Some(&(base, _)) = columns.iter().find(|c| c.1 == Some("p1")) {
        for (other_profile, what) in [("p2", "Traffic"), ("p3", "Speed"), ("p4", "Speed")] {
            if let Some(&(other, _)) = columns.iter().find(|c| c.1 == Some(other_profile)) {
                for vehicle in &vehicle_names {
                    if let Some(table) = tables::profile_comparison(&rows, vehicle, base, other, what) {
                        thesis_tables.push(table);
                    }
                }
            }
        }
    }

    let (steady, steady_minima) = steady_section(input)?;
    let ltm = match &input.ltm {
        Some(cmp) => Some(ltm_section(cmp)?),
        None => None,
    };

    let mut provenance_facts = vec![
        fact("Profile", input.profile_arg.clone()),
        fact(
            "Seed",
            match &input.seed_spread {
                Some(spread) => format!(
                    "{} seeds (spread over seeds in the results); time series drawn for {}",
                    {
                        let mut seeds: Vec<u64> = spread.runs.iter().map(|r| r.1).collect();
                        seeds.sort_unstable();
                        seeds.dedup();
                        seeds.len()
                    },
                    spread.representatives.iter().map(|(d, s)| format!("{d} seed {s}")).collect::<Vec<_>>().join(", ")
                ),
                None => input.seed.map(|s| s.to_string()).unwrap_or_else(|| "not used (no synthetic profile)".into()),
            },
        ),
        fact("Time step", format!("{} s", input.step_s)),
        fact("Scenario", input.scenario.name.clone()),
        fact(
            "Auxiliary power",
            format!(
                "{} W small consumers + {} W air conditioning + {} W other big consumers",
                input.scenario.small_consumers_w, input.scenario.air_conditioning_w, input.scenario.big_consumers_w
            ),
        ),
    ];
    if let Some(source) = &input.source {
        provenance_facts.push(code_fact(
            "Input",
            format!("{} ({} bytes, sha256 {})", source.path, source.size_bytes, source.sha256),
        ));
    }
    for drive in &input.drives {
        provenance_facts.push(fact(
            &format!("Drive {}", drive.column),
            format!("{} ({}, {})", drive.label, drive.cycle.name, drive.cycle.source),
        ));
    }
    provenance_facts.extend(input.provenance.iter().map(|(k, v)| fact(k, v.clone())));

    Ok(Page {
        title: input.title.clone(),
        generated_at: input.generated_at.clone(),
        tool_version: env!("CARGO_PKG_VERSION").to_string(),
        header,
        glance: glance(input),
        notes: input.notes.clone(),
        warnings: unique_lines(&input.warnings),
        route,
        key_data: tables::key_data(&key, facts.as_ref()),
        drives,
        results: tables::results(&rows),
        thesis_tables,
        steady,
        steady_minima,
        ltm,
        seed_spread: input.seed_spread.as_ref().map(|spread| spread.table(input.scenario.grid)),
        provenance: Provenance {
            facts: provenance_facts,
            vehicles: input.vehicles.iter().map(|v| (v.name.clone(), v.to_toml())).collect(),
            scenario_toml: input.scenario.to_toml(),
            choices: input.choices.clone(),
            documents: input.documents.clone(),
        },
    })
}

/// The scenario and its loads in one line for the page header.
pub fn scenario_text(s: &Scenario) -> String {
    format!(
        "{}: small consumers {:.0} W, air conditioning {:.0} W, big consumers {:.0} W (total {:.0} W); initial SoC {:.0} %; {}",
        s.name,
        s.small_consumers_w,
        s.air_conditioning_w,
        s.big_consumers_w,
        s.aux_total_w(),
        s.initial_soc_pct,
        match s.auto_hybrid_below_soc_pct {
            Some(pct) => format!("automatic switch to hybrid below {pct} % SoC"),
            None => "no automatic switch to hybrid".to_string(),
        }
    )
}

fn glance(input: &ReportInput) -> Vec<GlanceRow> {
    let grid = input.scenario.grid;
    input
        .drives
        .iter()
        .map(|drive| GlanceRow {
            label: drive.label.clone(),
            cards: drive.runs.iter().map(|run| glance_card(&run.result, grid)).collect(),
        })
        .collect()
}

/// One card. The energy in kWh/100 km of a PHEV in hybrid or plug-in mode is the battery
/// energy (net) per 100 km beside the fuel in l/100 km; in ICE mode fuel leads, in electric
/// mode the battery energy (with fuel in the detail line if the automatic switch to hybrid
/// burnt some).
fn glance_card(r: &RunResult, grid: Grid) -> Glance {
    let l = (tables::num(r.l_per_100km, 2), "l/100 km".to_string());
    let kwh = (tables::num(r.kwh_per_100km, 2), "kWh/100 km".to_string());
    let battery_kwh_per_100km = if r.distance_km > 0.0 { r.battery_kwh / r.distance_km * 100.0 } else { f64::NAN };
    let (lead, second, extra) = match r.mode {
        Mode::Ice => (l, None, format!(" · {} kWh/100 km", kwh.0)),
        Mode::Electric => {
            let fuel = if r.fuel_l > 0.0 { format!(" · {} l/100 km", l.0) } else { String::new() };
            (kwh, None, fuel)
        }
        Mode::Hybrid | Mode::Plugin => (
            l,
            Some((tables::num(battery_kwh_per_100km, 2), "kWh/100 km battery".to_string())),
            format!(" · {} kWh/100 km in all", kwh.0),
        ),
    };
    let empty = if r.completed { "" } else { " · battery ran empty" };
    Glance {
        label: run_label(r),
        value: lead.0,
        unit: lead.1,
        second,
        detail: format!(
            "CO2 {:.3} kg, {:.0} g/km ({}){extra} · SoC {:.0} → {:.0} %{empty}",
            r.co2_kg.for_grid(grid),
            r.co2_g_per_km,
            grid.as_str(),
            r.soc_start_pct,
            r.soc_end_pct
        ),
    }
}

fn route_section(view: &RouteView) -> anyhow::Result<RouteSection> {
    let n = view.lat_deg.len();
    let lat0 = view.lat_deg.iter().sum::<f64>() / n as f64;
    let lon0 = view.lon_deg.iter().sum::<f64>() / n as f64;
    let project = |k: usize| charts::project_m(view.lat_deg[k], view.lon_deg[k], lat0, lon0);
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

fn drive_section(idx: usize, drive: &DriveRuns) -> anyhow::Result<DriveSection> {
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
    let speed = charts::line_chart(&speed)?;
    let soc = charts::line_chart(&soc)?;
    let mut runs = Vec::new();
    for (k, run) in drive.runs.iter().enumerate() {
        runs.push(run_section(idx, k, &run.result, &run.trace)?);
    }
    Ok(DriveSection { id: format!("drive-{}", idx + 1), label: drive.label.clone(), speed, soc, runs })
}

fn small(mut chart: LineChart) -> LineChart {
    chart.size_px = (900, 240);
    chart.max_points = RUN_CHART_POINTS;
    chart
}

fn run_section(drive_idx: usize, run_idx: usize, r: &RunResult, t: &Trace) -> anyhow::Result<RunSection> {
    let j_to_kwh = 1.0 / 3.6e6;
    let mut energy = small(LineChart::new("time in s", "energy in kWh"));
    energy.series.push(Series::from_columns("battery", palette(0), &t.time_s, 1.0, &t.battery_energy_j, j_to_kwh));
    energy.series.push(Series::from_columns("fuel", palette(1), &t.time_s, 1.0, &t.fuel_energy_j, j_to_kwh));
    energy
        .series
        .push(Series::from_columns("total", (30, 30, 30), &t.time_s, 1.0, &t.total_energy_j, j_to_kwh).dashed());
    energy.zero_line = true;

    let negative = |v: &[f64]| -> Vec<f64> { v.iter().map(|x| -x).collect() };
    let mut power = small(LineChart::new("time in s", "power in kW"));
    power.series.push(Series::from_columns("ICE", palette(1), &t.time_s, 1.0, &t.engine_power_w, 1e-3));
    power.series.push(Series::from_columns("EM", palette(0), &t.time_s, 1.0, &t.motor_power_w, 1e-3));
    power.series.push(Series::from_columns(
        "recuperation (−)",
        palette(2),
        &t.time_s,
        1.0,
        &negative(&t.recuperation_power_w),
        1e-3,
    ));
    power.series.push(Series::from_columns("auxiliary", palette(6), &t.time_s, 1.0, &t.aux_power_w, 1e-3).dashed());
    if t.charging_power_w.iter().any(|&p| p > 0.0) {
        power.series.push(Series::from_columns(
            "ICE charging (−)",
            palette(3),
            &t.time_s,
            1.0,
            &negative(&t.charging_power_w),
            1e-3,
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
        "{:.2} kWh/100 km{}, CO2 {:.3} kg (Japan) / {:.3} kg (Austria), SoC {:.1} → {:.1} %, control error {:.2} %{}",
        r.kwh_per_100km,
        if r.fuel_l > 0.0 { format!(", {:.2} l/100 km", r.l_per_100km) } else { String::new() },
        r.co2_kg.japan,
        r.co2_kg.austria,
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

fn steady_section(input: &ReportInput) -> anyhow::Result<(Vec<ChartBlock>, Table)> {
    let mut levels = vec![350.0];
    let scenario_aux = input.scenario.aux_total_w();
    if (scenario_aux - 350.0).abs() > 1.0 && (scenario_aux - steady::FULL_AUX_W).abs() > 1.0 {
        levels.push(scenario_aux);
    }
    levels.push(steady::FULL_AUX_W);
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

fn ltm_section(cmp: &LtmComparison) -> anyhow::Result<LtmSection> {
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

/// `results.csv` and `results.parquet`: one row per drive x vehicle x mode (and model), in
/// the one results schema the portfolio writes too ([`crate::results`],
/// docs/results-schema.md): `route` is the input as given, with its path and SHA-256,
/// `report` this folder's page, control error in %.
fn results_frame(input: &ReportInput) -> anyhow::Result<(Vec<u8>, Vec<u8>)> {
    use crate::results::{self, Row};
    let mut records: Vec<(&DriveRuns, &RunResult, &str)> = Vec::new();
    for drive in &input.drives {
        for run in &drive.runs {
            records.push((drive, &run.result, ""));
        }
    }
    if let Some(cmp) = &input.ltm
        && let Some(drive) = input.drives.iter().find(|d| d.column == cmp.drive)
    {
        records.push((drive, &cmp.ltm.result, ""));
        if let Some(with_aux) = &cmp.ltm_with_aux {
            records.push((drive, with_aux, "auxiliary loads"));
        }
    }
    let (route, path, sha) = match &input.source {
        Some(source) => (source.path.as_str(), source.path.as_str(), source.sha256.as_str()),
        None => (input.title.as_str(), "", ""),
    };
    // A file of several drives: the drive is part of the id (unique per row, issue 21), in the
    // portfolio's form.
    let drives = input.drives.iter().map(|d| d.part + 1).max().unwrap_or(1);
    let rows: Vec<Row> = records
        .iter()
        .enumerate()
        .map(|(k, (drive, r, variant))| {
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
            let mut row =
                Row::new(k as u32, run_id, route, sha, profile, seed, &r.scenario, &r.vehicle, r.mode.as_str(), "")
                    .with_source_path(path)
                    .on_drive(&drive.column)
                    .with_result(r);
            row.set_report("index.html");
            row
        })
        .collect();
    let mut frame = results::to_frame(&rows)?;
    Ok((results::csv_bytes(&mut frame)?, results::parquet_bytes(&mut frame)?))
}

#[derive(Serialize)]
struct RunJsonDrive<'a> {
    label: &'a str,
    column: &'a str,
    profile: Option<&'a str>,
    cycle: &'a str,
    cycle_source: &'a str,
    key_data: KeyData,
}

#[derive(Serialize)]
struct RunJson<'a> {
    tool: &'static str,
    version: &'static str,
    generated_at: &'a str,
    command_line: &'a str,
    title: &'a str,
    input: Option<&'a SourceFile>,
    profile: &'a str,
    seed: Option<u64>,
    step_s: f64,
    grid: Grid,
    scenario: &'a Scenario,
    vehicles: &'a [Vehicle],
    modes: Vec<(String, Vec<Mode>)>,
    drives: Vec<RunJsonDrive<'a>>,
    choices: &'a [String],
    results: Vec<&'a RunResult>,
}

/// `run.json`: the inputs needed to reproduce the run (full vehicle and scenario parameters,
/// profile, seed, step, input hash) and the results.
fn run_json(input: &ReportInput) -> anyhow::Result<Vec<u8>> {
    let modes = input
        .vehicles
        .iter()
        .map(|v| {
            let mut modes: Vec<Mode> = Vec::new();
            for run in input.drives.iter().flat_map(|d| &d.runs) {
                if run.result.vehicle == v.name && !modes.contains(&run.result.mode) {
                    modes.push(run.result.mode);
                }
            }
            (v.name.clone(), modes)
        })
        .collect();
    let mut results: Vec<&RunResult> = input.drives.iter().flat_map(|d| d.runs.iter().map(|r| &r.result)).collect();
    if let Some(cmp) = &input.ltm {
        results.push(&cmp.ltm.result);
        results.extend(cmp.ltm_with_aux.as_ref());
    }
    let doc = RunJson {
        tool: "routes2report",
        version: env!("CARGO_PKG_VERSION"),
        generated_at: &input.generated_at,
        command_line: &input.command_line,
        title: &input.title,
        input: input.source.as_ref(),
        profile: &input.profile_arg,
        seed: input.seed,
        step_s: input.step_s,
        grid: input.scenario.grid,
        scenario: &input.scenario,
        vehicles: &input.vehicles,
        modes,
        drives: input
            .drives
            .iter()
            .map(|d| RunJsonDrive {
                label: &d.label,
                column: &d.column,
                profile: d.profile.as_deref(),
                cycle: &d.cycle.name,
                cycle_source: &d.cycle.source,
                key_data: d.cycle.key_data(),
            })
            .collect(),
        choices: &input.choices,
        results,
    };
    let mut bytes = serde_json::to_vec_pretty(&doc)?;
    bytes.push(b'\n');
    Ok(bytes)
}
