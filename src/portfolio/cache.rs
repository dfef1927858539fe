//! Run keys, the portfolio's metadata file (`portfolio.json`) and the cache of a previous output.
//!
//! A run key is the SHA-256 of everything a run's numbers depend on: tool version, model and
//! step, the route file's content hash and id, the drive options (every column setting and
//! unit, the gap rules, the join distance: [`super::plan::Plan::drive_key`]), the profile (name, or the profile file's hash), the
//! seed, the fully resolved scenario, the fully resolved vehicle and the mode. A run whose key
//! is found in the previous output's `results.parquet` is reused instead of recomputed. A route's
//! report is reused (copied, after its files are checked against the route folder's
//! `SHA256SUMS`: [`super::pages`]) when the keys of all its runs and the report version match.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::error::{Error, Result};
use crate::model::Mode;
use crate::results::{Row, Status, read_rows};
use crate::text::hex;

/// Name of the metadata file in every portfolio output.
pub const META_FILE: &str = "portfolio.json";

/// The run key (hex SHA-256) of one run.
#[allow(clippy::too_many_arguments)]
pub fn run_key(
    step_s: f64,
    route_sha256: &str,
    profile_key: &str,
    seed: Option<u64>,
    scenario_key: &str,
    vehicle_key: &str,
    mode: Mode,
) -> String {
    let text = format!(
        "routes2report {}\nmodel avm\nstep_s {step_s:?}\nroute {route_sha256}\nprofile {profile_key}\nseed {seed:?}\nmode {mode}\n[scenario]\n{scenario_key}\n[vehicle]\n{vehicle_key}",
        env!("CARGO_PKG_VERSION")
    );
    hex(&Sha256::digest(text.as_bytes()))
}

/// The key of a route's report: the report version plus the keys of all its runs.
pub fn report_key(report_version: &str, run_keys: &[&str]) -> String {
    let mut hasher = Sha256::new();
    hasher.update(report_version.as_bytes());
    for key in run_keys {
        hasher.update(b"\n");
        hasher.update(key.as_bytes());
    }
    hex(&hasher.finalize())
}

/// One route in `portfolio.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RouteMeta {
    pub id: String,
    pub folder: String,
    /// The report page relative to the output folder, or empty.
    pub report: String,
    pub report_key: String,
    /// Why the report could not be rendered, or empty.
    pub report_error: String,
}

/// `portfolio.json`: what a later run, `merge` and the index need besides the rows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Meta {
    pub tool_version: String,
    pub manifest: String,
    pub manifest_sha256: String,
    /// `[i, n]` for a shard folder.
    pub shard: Option<[usize; 2]>,
    pub total_runs: usize,
    pub skipped: Vec<String>,
    pub change_threshold_pct: f64,
    pub routes: Vec<RouteMeta>,
    /// SHA-256 over everything the whole portfolio's numbers depend on (tool version, manifest,
    /// every route's content, vehicles, scenarios, profiles, step; see
    /// [`super::plan::Plan::input_identity`]): `merge` recomputes it from the manifest and refuses
    /// a shard whose identity differs (a stale shard). Empty in files of older versions.
    #[serde(default)]
    pub input_identity: String,
    /// For a shard folder: the manifest's path relative to this folder, so that `merge` can find
    /// it without `--manifest` when the layout is unchanged.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub manifest_from_output: Option<String>,
}

impl Meta {
    /// Reads `DIR/portfolio.json`.
    pub fn read(dir: &Path) -> Result<Meta> {
        let path = dir.join(META_FILE);
        let text = crate::input_file::read_input_text(&path)?;
        serde_json::from_str(&text).map_err(|err| {
            Error::input_file(
                &path,
                format!("line {}", err.line()),
                format!("a portfolio.json written by routes2report ({err})"),
            )
        })
    }

    pub fn to_json(&self) -> String {
        // Plain data always serialises.
        serde_json::to_string_pretty(self).expect("metadata serialises") + "\n"
    }
}

/// Results and reports of a previous output, by key.
#[derive(Debug, Default)]
pub struct Cache {
    /// The previous output folder.
    pub dir: PathBuf,
    rows: HashMap<String, Row>,
    reports: HashMap<String, RouteMeta>,
}

impl Cache {
    /// The cache of the previous output in `dir`; empty when there is none (or it is unreadable,
    /// which only costs a recomputation).
    pub fn load(dir: &Path) -> Cache {
        let mut cache = Cache { dir: dir.to_path_buf(), ..Cache::default() };
        let Ok(meta) = Meta::read(dir) else {
            return cache;
        };
        if meta.tool_version != env!("CARGO_PKG_VERSION") {
            return cache;
        }
        if let Ok(rows) = read_rows(&dir.join("results.parquet")) {
            for row in rows {
                if row.status() != Status::Failed && !row.run_key().is_empty() {
                    cache.rows.insert(row.run_key().to_string(), row);
                }
            }
        }
        for route in meta.routes {
            if route.report_error.is_empty() && !route.report.is_empty() {
                cache.reports.insert(route.folder.clone(), route);
            }
        }
        cache
    }

    pub fn row(&self, key: &str) -> Option<&Row> {
        if key.is_empty() { None } else { self.rows.get(key) }
    }

    /// The previous report of a route folder when its key matches.
    pub fn report(&self, folder: &str, key: &str) -> Option<&RouteMeta> {
        self.reports.get(folder).filter(|r| r.report_key == key)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_change_with_every_input() {
        let base = run_key(0.1, "r", "p1", None, "s", "v", Mode::Ice);
        assert_eq!(base, run_key(0.1, "r", "p1", None, "s", "v", Mode::Ice));
        for other in [
            run_key(0.2, "r", "p1", None, "s", "v", Mode::Ice),
            run_key(0.1, "r2", "p1", None, "s", "v", Mode::Ice),
            run_key(0.1, "r", "p2", None, "s", "v", Mode::Ice),
            run_key(0.1, "r", "p1", Some(1), "s", "v", Mode::Ice),
            run_key(0.1, "r", "p1", None, "s2", "v", Mode::Ice),
            run_key(0.1, "r", "p1", None, "s", "v2", Mode::Ice),
            run_key(0.1, "r", "p1", None, "s", "v", Mode::Hybrid),
        ] {
            assert_ne!(base, other);
        }
        assert_ne!(report_key("1", &["a", "b"]), report_key("1", &["ab"]));
    }
}
