//! The one call from the portfolio to the per-route report.
//!
//! The portfolio hands over everything it ran for one route (drives, vehicles, scenarios,
//! results and, when [`NEEDS_TRACES`], the per-step traces) and gets back the page's path
//! relative to the route's folder. Traces live only for the duration of this call.
//!
//! Integration status: the HTML report (`src/report/`, issue 5) has not landed on main yet, so
//! for now this writes the route's machine-readable results (`results.csv`, the route's rows of
//! the portfolio table) and the index links to that. When `src/report/` lands, this function
//! calls it and returns `index.html`; nothing else in the portfolio changes.

use std::path::Path;

use super::results::{self, Row};
use crate::cycle::Cycle;
use crate::error::Result;
use crate::model::{RunResult, Trace};
use crate::scenario::Scenario;
use crate::vehicle::Vehicle;

/// Whether the report needs per-step traces (the runs are then done with `keep_trace`).
pub const NEEDS_TRACES: bool = false;

/// Version of the report's inputs contract; part of the report's cache key.
pub const REPORT_VERSION: &str = "route-results-csv-1";

/// One run of the route, as the report sees it.
pub struct RouteRun<'a> {
    pub row: &'a Row,
    pub vehicle: &'a Vehicle,
    pub scenario: &'a Scenario,
    pub drive: &'a Cycle,
    pub result: &'a RunResult,
    pub trace: Option<&'a Trace>,
}

/// Everything the portfolio ran for one route.
pub struct RouteReportInput<'a> {
    /// The route's id (path relative to the manifest).
    pub route_id: &'a str,
    /// The route file.
    pub route_path: &'a Path,
    /// All rows of the route, failed ones included, in plan order.
    pub rows: &'a [Row],
    /// The runs that produced a result.
    pub runs: Vec<RouteRun<'a>>,
}

/// Renders the route's report into `dir` (created). Returns, for each of `input.rows`, the page
/// that shows it, relative to `dir` (empty when none does).
pub fn render(input: &RouteReportInput<'_>, dir: &Path) -> Result<Vec<String>> {
    results::write_results_csv(dir, input.rows)?;
    Ok(vec!["results.csv".to_string(); input.rows.len()])
}
