//! `routes2report portfolio MANIFEST.toml` and `routes2report merge DIR...`: the portfolio
//! library's stages behind the two commands, with the summary line and the exit status.

use std::path::Path;
use std::process::ExitCode;

use crate::cli::{MergeArgs, PortfolioArgs};
use crate::error::Error;
use crate::portfolio::cache::{self, META_FILE, Meta};
use crate::portfolio::{Staging, check_baseline, manifest, merge, plan, run as run_stage};
use crate::results::{Row, Status};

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
    println!("{}", crate::text::terminal(&out.join("index.html").display().to_string()));
    if failed > 0 || report_failed > 0 { ExitCode::from(1) } else { ExitCode::SUCCESS }
}

/// `routes2report portfolio MANIFEST.toml`.
pub fn run(args: &PortfolioArgs) -> anyhow::Result<ExitCode> {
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
    // A page that cannot be written stops the run here (exit 3): the staging folder is removed
    // and the previous output stays as it was.
    let (rows, routes, stats) = pool
        .install(|| run_stage::execute(&plan, &cache, staging.path(), args.force))
        .map_err(|err| staging.published(err))?;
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
    staging.finish(&meta, &rows, args.baseline.as_deref())?;
    Ok(finish_message(&out, &rows, &meta, Some(stats.reused)))
}

/// `routes2report merge DIR...`.
pub fn merge(args: &MergeArgs) -> anyhow::Result<ExitCode> {
    if let Some(baseline) = &args.baseline {
        check_baseline(baseline)?;
    }
    let staging = Staging::new(&args.out)?;
    let (meta, rows) =
        merge::merge(&args.dirs, args.manifest.as_deref(), staging.path()).map_err(|err| staging.published(err))?;
    staging.finish(&meta, &rows, args.baseline.as_deref())?;
    Ok(finish_message(&args.out, &rows, &meta, None))
}
