//! Portfolio: one manifest, every combination of route x profile x seed x scenario x vehicle x
//! mode, run in parallel and fault isolated, with a results table (Parquet and CSV), an index
//! page, reuse of unchanged runs, a baseline comparison, and shards that merge.
//!
//! Stages: [`manifest`] (TOML in) -> [`plan`] (combinations, rules, shard) -> [`run`] (rayon over
//! routes; [`cache`] for reuse; [`route_report`] per route) -> [`results`] + [`index`] (+
//! [`baseline`], [`plots`]) -> an output folder written to a temporary sibling and renamed into
//! place. [`merge`] combines shard folders through the same last step.

pub mod baseline;
pub mod cache;
pub mod index;
pub mod manifest;
pub mod merge;
pub mod plan;
pub mod plots;
pub mod results;
pub mod route_report;
pub mod run;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use crate::cli::PortfolioArgs;
use crate::error::{Error, Result};
use cache::{META_FILE, Meta};
use results::{Row, Status};

/// An output folder being built: a temporary sibling of the target, renamed into place when
/// everything is written, so a failed run leaves the previous output intact.
pub struct Staging {
    target: PathBuf,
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

    /// Writes results, metadata and index, then swaps the folder into place.
    pub fn finish(self, meta: &Meta, rows: &[Row], reused: Option<usize>, baseline: Option<&Path>) -> Result<()> {
        let dir = self.temp.path();
        results::write_results(dir, rows)?;
        crate::output::write_atomic(&dir.join(META_FILE), meta.to_json().as_bytes())?;
        let comparison = match baseline {
            Some(b) => Some(baseline::compare(b, rows, meta.change_threshold_pct)?),
            None => None,
        };
        // The page is a function of the inputs (a merged output is byte-identical to an
        // unsharded one): how many runs were reused is history, said on stderr only.
        let _ = reused;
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

/// Exit status and summary line after a portfolio or merge.
fn finish_message(out: &Path, rows: &[Row], meta: &Meta, reused: Option<usize>) -> ExitCode {
    let failed = rows.iter().filter(|r| r.status() != Status::Ok).count();
    let report_failed = meta.routes.iter().filter(|r| !r.report_error.is_empty()).count();
    let reused = reused.map(|n| format!(", {n} reused")).unwrap_or_default();
    eprintln!(
        "portfolio: {} runs over {} routes{reused}, {failed} failed or incomplete{}",
        rows.len(),
        meta.routes.len(),
        if report_failed > 0 { format!(", {report_failed} reports failed") } else { String::new() }
    );
    println!("{}", out.join("index.html").display());
    if failed > 0 || report_failed > 0 { ExitCode::from(1) } else { ExitCode::SUCCESS }
}

/// `routes2report portfolio MANIFEST.toml`.
pub fn run_command(args: &PortfolioArgs) -> anyhow::Result<ExitCode> {
    let manifest = manifest::Manifest::from_file(&args.manifest)?;
    let shard = args.shard.as_deref().map(str::parse::<plan::Shard>).transpose()?;
    let out = match (&args.out, shard) {
        (Some(out), _) => out.clone(),
        (None, None) => manifest.output.clone(),
        (None, Some(s)) => {
            let mut name = manifest.output.file_name().map(|n| n.to_os_string()).unwrap_or_default();
            name.push(format!("-shard-{}-of-{}", s.index, s.count));
            manifest.output.with_file_name(name)
        }
    };
    if let Some(baseline) = &args.baseline {
        check_baseline(baseline)?;
    }
    let jobs = match args.jobs {
        Some(0) => return Err(Error::input("--jobs", "0", "a number of threads >= 1").into()),
        Some(n) => n,
        None => std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|err| Error::Model(format!("thread pool: {err}")))?;
    let plan = plan::Plan::new(manifest, shard);
    if plan.total_runs == 0 {
        return Err(Error::input(
            plan.manifest.path.display().to_string(),
            "modes",
            "a mode at least one of the vehicles can drive (every combination was skipped by rule)",
        )
        .into());
    }
    let staging = Staging::new(&out)?;
    // Reuse from the previous output in the same folder; a fresh folder (one per night) reuses
    // from the baseline instead.
    let cache = match &args.baseline {
        Some(baseline) if !out.join(META_FILE).is_file() => cache::Cache::load(baseline),
        _ => cache::Cache::load(&out),
    };
    let (rows, routes, stats) = pool.install(|| run::execute(&plan, &cache, staging.path(), args.force));
    let meta = Meta {
        tool_version: env!("CARGO_PKG_VERSION").to_string(),
        manifest: plan.manifest.path.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default(),
        manifest_sha256: plan.manifest.sha256.clone(),
        shard: shard.map(|s| [s.index, s.count]),
        total_runs: plan.total_runs,
        skipped: plan.skipped.clone(),
        change_threshold_pct: plan.manifest.change_threshold_pct,
        routes,
        input_identity: plan.input_identity(),
        manifest_from_output: shard.and_then(|_| merge::manifest_from_output(&plan.manifest.path, &staging.target)),
    };
    staging.finish(&meta, &rows, Some(stats.reused), args.baseline.as_deref())?;
    Ok(finish_message(&out, &rows, &meta, Some(stats.reused)))
}

/// `routes2report merge DIR...`.
pub fn merge_command(args: &crate::cli::MergeArgs) -> anyhow::Result<ExitCode> {
    if let Some(baseline) = &args.baseline {
        check_baseline(baseline)?;
    }
    let staging = Staging::new(&args.out)?;
    let (meta, rows) = merge::merge(&args.dirs, args.manifest.as_deref(), staging.path())?;
    staging.finish(&meta, &rows, None, args.baseline.as_deref())?;
    Ok(finish_message(&args.out, &rows, &meta, None))
}
