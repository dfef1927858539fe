//! The template context: the page's sections built from a [`ReportInput`].

use serde::Serialize;

use super::sections::{
    ChartBlock, DriveSection, LtmSection, RouteSection, drive_section, ltm_section, route_section, steady_section,
};
use super::tables::{self, RunRow, Table, run_label};
use super::{ReportInput, RouteView};
use crate::text::unique_lines;
use crate::cycle::KeyData;
use crate::model::{Mode, RunResult};
use crate::scenario::{Grid, Scenario};

/// All runs of the report as table rows.
pub(super) fn run_rows(input: &ReportInput) -> Vec<RunRow<'_>> {
    input
        .drives
        .iter()
        .flat_map(|d| d.runs.iter().map(move |r| RunRow { drive: d.column.as_str(), result: &r.result }))
        .collect()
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
    /// Which option is best, by how much, under which conditions (issue 25).
    pub verdict: Option<super::verdict::Verdict>,
    /// Where the energy goes, per drive.
    pub flows: Vec<super::flow::FlowSection>,
    /// Where along each drive the energy goes.
    pub along: Vec<super::along::AlongSection>,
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

pub(super) fn page(input: &ReportInput) -> anyhow::Result<Page> {
    let rows = run_rows(input);
    let facts = input.route.as_ref().filter(|r| r.is_drawable()).map(RouteView::facts);
    let key: Vec<(String, KeyData)> = input.drives.iter().map(|d| (d.label.clone(), d.cycle.key_data())).collect();
    let header = header_facts(input, &key, facts.as_ref());

    let route = match input.route.as_ref().filter(|r| r.is_drawable()) {
        Some(view) => Some(route_section(view)?),
        None => None,
    };

    let mut drives = Vec::new();
    for (idx, drive) in input.drives.iter().enumerate() {
        drives.push(drive_section(idx, drive, input.scenario.grid, &input.vehicles)?);
    }

    let thesis_tables = thesis_tables(input, &rows);

    let (steady, steady_minima) = steady_section(input)?;
    let ltm = match &input.ltm {
        Some(cmp) => Some(ltm_section(cmp)?),
        None => None,
    };

    let provenance_facts = provenance_facts(input);

    Ok(Page {
        title: input.title.clone(),
        generated_at: input.generated_at.clone(),
        tool_version: env!("CARGO_PKG_VERSION").to_string(),
        header,
        verdict: super::verdict::verdict(input, input.prices),
        flows: super::flow::flow_sections(input),
        along: super::along::along_sections(&input.drives)?,
        glance: glance(input),
        notes: input.notes.clone(),
        warnings: unique_lines(&input.warnings).into_iter().filter(|w| !is_reader_detail(w)).collect(),
        route,
        key_data: tables::key_data(&key, facts.as_ref().filter(|_| key.len() == 1)),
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

/// The header's facts: route, length (the trip total for several drives), file, tool, runs,
/// scenario and the grid factor with its source, year and basis.
fn header_facts(input: &ReportInput, key: &[(String, KeyData)], facts: Option<&super::RouteFacts>) -> Vec<Fact> {
    let length_m = if key.len() > 1 {
        key.iter().map(|k| k.1.distance_m).sum()
    } else {
        facts.map(|f| f.length_m).or_else(|| key.first().map(|k| k.1.distance_m)).unwrap_or(0.0)
    };
    let length = if key.len() > 1 {
        format!("{:.2} km in {} drives (trip total)", length_m / 1000.0, key.len())
    } else {
        format!("{:.2} km", length_m / 1000.0)
    };
    let mut header = vec![fact("Route", input.title.clone()), fact("Length", length)];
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
            "{}{}{}",
            input.scenario.grid.describe(),
            if input.grid_reason.is_empty() { String::new() } else { format!(" ({})", input.grid_reason) },
            if input.scenario.grid.per_grid_kwh() {
                format!(
                    "; applied to the energy drawn from the grid, battery kWh / {} charging efficiency",
                    input.scenario.charging_efficiency
                )
            } else {
                "; applied to the battery's energy, as in the thesis".to_string()
            }
        ),
    ));
    header
}

/// The thesis-style comparison tables (Tables 12-14, 18-20) the runs allow.
fn thesis_tables(input: &ReportInput, rows: &[RunRow<'_>]) -> Vec<Table> {
    let mut thesis_tables = Vec::new();
    let vehicle_names: Vec<&str> = input.vehicles.iter().map(|v| v.name.as_str()).collect();
    if let Some(table) = tables::vehicle_comparison(rows, &vehicle_names, input.scenario.grid) {
        thesis_tables.push(table);
    }
    for vehicle in &vehicle_names {
        if let Some((ec, co2)) = tables::mode_comparison(rows, vehicle) {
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
                    if let Some(table) = tables::profile_comparison(rows, vehicle, base, other, what) {
                        thesis_tables.push(table);
                    }
                }
            }
        }
    }
    thesis_tables
}

/// The provenance facts: profile, seed, step, scenario, loads, input, drives, the input
/// stages' lines and the reader's details.
fn provenance_facts(input: &ReportInput) -> Vec<Fact> {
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
    for detail in unique_lines(&input.warnings).into_iter().filter(|w| is_reader_detail(w)) {
        provenance_facts.push(fact("Reader", detail));
    }
    provenance_facts
}

/// Whether a warning is about how the file was read (nothing a reader of the page can act on):
/// it goes to the provenance, not to the warnings at the top (issue 25).
fn is_reader_detail(warning: &str) -> bool {
    ["read by the tolerant reader", "has no GPX namespace", "route points (rte) ignored", "track point(s) ignored"]
        .iter()
        .any(|needle| warning.contains(needle))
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
    use super::verdict::sig3;
    let l = (sig3(r.l_per_100km), "l/100 km".to_string());
    let kwh = (sig3(r.kwh_per_100km), "kWh/100 km".to_string());
    let battery_kwh_per_100km = r.battery_kwh_per_100km;
    let (lead, second, extra) = match r.mode {
        Mode::Ice => (l, None, format!(" · {} kWh/100 km fuel energy", kwh.0)),
        Mode::Electric => {
            let fuel = if r.fuel_l > 0.0 { format!(" · {} l/100 km", l.0) } else { String::new() };
            (kwh, None, fuel)
        }
        Mode::Hybrid | Mode::Plugin => (
            l,
            Some((sig3(battery_kwh_per_100km), "kWh/100 km battery".to_string())),
            format!(" · {} kWh/100 km battery + fuel energy", kwh.0),
        ),
    };
    let empty = if r.completed { "" } else { " · battery ran empty" };
    Glance {
        label: run_label(r),
        value: lead.0,
        unit: lead.1,
        second,
        detail: format!(
            "CO2 {} kg, {} g/km ({}){extra} · SoC {:.0} → {:.0} %{empty}",
            sig3(r.co2_kg.for_grid(grid)),
            sig3(r.co2_kg.for_grid(grid) * 1000.0 / r.distance_km),
            grid.as_str(),
            r.soc_start_pct,
            r.soc_end_pct
        ),
    }
}
