//! Portfolio: one manifest, every combination of route x profile x seed x scenario x vehicle x
//! mode, run in parallel and fault isolated, with a results table (Parquet and CSV), an index
//! page, reuse of unchanged runs, a baseline comparison, and shards that merge.
//!
//! Stages: [`manifest`] (TOML in) -> [`plan`] (combinations, rules, shard) -> [`run`] (rayon over
//! routes; [`cache`] for reuse; [`route_report`] per route) -> [`crate::results`] + [`index`] (+
//! [`baseline`], [`plots`]) -> an output folder written to a temporary sibling and renamed into
//! place. [`merge`] combines shard folders through the same last step.

pub mod baseline;
pub mod cache;
pub mod index;
pub mod manifest;
pub mod merge;
pub mod pages;
pub mod plan;
pub mod plots;
pub mod route_report;
pub mod run;

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::results::{self, Row};
use cache::{META_FILE, Meta};

/// An output folder being built: a temporary sibling of the target, renamed into place when
/// everything is written, so a failed run leaves the previous output intact.
pub struct Staging {
    pub target: PathBuf,
    temp: tempfile::TempDir,
}

impl Staging {
    /// Prepares `target`. Refuses a non-empty folder that is not a portfolio output, so that
    /// `--out` can never replace unrelated files.
    pub fn new(target: &Path) -> Result<Staging> {
        // `--out last` where `last` is a link: the link's target is replaced, the link stays.
        let target = &crate::output::resolve_target(target).map_err(|err| Error::output(target, err))?;
        if target.exists() {
            let is_ours = target.join(META_FILE).is_file();
            let empty = std::fs::read_dir(target).map(|mut d| d.next().is_none()).unwrap_or(false);
            if !target.is_dir() || !(is_ours || empty) {
                return Err(Error::input(
                    "--out",
                    target.display().to_string(),
                    "a new or empty folder, or a previous portfolio output (with portfolio.json)",
                ));
            }
        }
        let temp = crate::output::temp_dir_beside(target)?;
        Ok(Staging { target: target.to_path_buf(), temp })
    }

    /// The folder to write into.
    pub fn path(&self) -> &Path {
        self.temp.path()
    }

    /// An output error named by the path it would have had in the published folder (not the
    /// temporary folder's, which is gone when the error is printed): a path relative to the
    /// output, or one inside the temporary folder, becomes the same path under the target.
    pub fn published(&self, err: Error) -> Error {
        match err {
            Error::Output { path, message } => {
                let path = Path::new(&path);
                let relative = path.strip_prefix(self.temp.path()).unwrap_or(path);
                Error::output(&self.target.join(relative), message)
            }
            other => other,
        }
    }

    /// Writes results, metadata and index, then swaps the folder into place.
    pub fn finish(self, meta: &Meta, rows: &[Row], baseline: Option<&Path>) -> Result<()> {
        let dir = self.temp.path();
        results::write_results(dir, rows)?;
        crate::output::write_atomic(&dir.join(META_FILE), meta.to_json().as_bytes())?;
        let comparison = match baseline {
            Some(b) => Some(baseline::compare(b, rows, meta.change_threshold_pct)?),
            None => None,
        };
        // The page is a function of the inputs (a merged output is byte-identical to an
        // unsharded one): how many runs were reused is history, said on stderr only.
        let page = index::render(meta, rows, None, comparison.as_ref())?;
        crate::output::write_atomic(&dir.join("index.html"), page.as_bytes())?;
        let temp_path = self.temp.keep();
        // One atomic exchange: the output folder (also the next run's reuse cache) is whole at
        // every instant.
        if let Err(err) = crate::output::replace_dir(&temp_path, &self.target) {
            let _ = std::fs::remove_dir_all(&temp_path);
            return Err(Error::output(&self.target, err));
        }
        Ok(())
    }
}

/// Checks a `--baseline` folder before any work is done.
pub fn check_baseline(dir: &Path) -> Result<()> {
    if dir.join("results.parquet").is_file() {
        Ok(())
    } else {
        Err(Error::input(
            "--baseline",
            dir.display().to_string(),
            "a previous portfolio output folder (with results.parquet)",
        ))
    }
}
