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

pub mod along;
pub mod charts;
mod files;
pub mod flow;
pub mod html;
mod page;
mod sections;
mod spread;
pub mod steady;
pub mod tables;
pub mod verdict;
pub mod write;

use std::path::{Path, PathBuf};

use anyhow::Context as _;

use crate::cycle::Cycle;
use crate::drive::LoadedInput;
use crate::error::Result;
use crate::ingest::source::SourceFile;
use crate::model::{RunResult, Trace};
use crate::route::view::{RouteFacts, RouteView};
use crate::scenario::Scenario;
use crate::vehicle::Vehicle;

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
    /// Where the drive's speeds came from.
    pub speed_source: crate::profile::SpeedSource,
    /// The posted limit per cycle sample, km/h (NaN unknown; empty without road facts).
    pub speed_limit_kmh: Vec<f32>,
    /// Where the speeds came from, in words with shares of the length.
    pub speed_note: String,
}

impl DriveRuns {
    /// One empty [`DriveRuns`] per drive, in drive order, for the runs to be filed into.
    pub fn empty_for(input: &LoadedInput) -> Vec<DriveRuns> {
        input
            .drives
            .iter()
            .map(|d| DriveRuns {
                label: d.label.clone(),
                column: d.column.clone(),
                profile: d.profile.clone(),
                part: d.part,
                cycle: d.cycle().clone(),
                runs: Vec::new(),
                speed_source: d.speed_source(),
                speed_limit_kmh: match &d.trace {
                    crate::drive::Trace::Synthetic(built) => built.speed_limit_kmh.clone(),
                    crate::drive::Trace::Plain(_) => Vec::new(),
                },
                speed_note: d.speed_note(),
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
    /// Prices for the cost ranking of the verdict (`--price-kwh`, `--price-l`).
    pub prices: Prices,
}
pub use page::{Page, scenario_text};
pub use spread::SeedSpread;
pub use verdict::Prices;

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

/// Renders the page and the result files.
pub fn render(input: &ReportInput) -> anyhow::Result<Rendered> {
    let page = page::page(input)?;
    let html = html::render_page(&page)?;
    let frame = files::results_frame(input).context("building the results table")?;
    Ok(Rendered { html, results_csv: frame.0, results_parquet: frame.1, run_json: files::run_json(input)? })
}
