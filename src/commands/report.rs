//! The main job, `routes2report <INPUT>...`: for each input, the drive layer's drives x every
//! vehicle x mode (`job`), the report rendered and written to `<out>/<name>/index.html` with
//! `results.csv`, `results.parquet` and `run.json` beside it; the page's path on stdout.
//!
//! Defaults (issue 5, issue 12): both built-in vehicles (Leaf first, as in thesis Table 12),
//! all four modes for a vehicle with an engine and electric for one without, the recorded
//! speed of a timed GPX track else Profile 1 (`--profile all` adds p1..p4), real-drive
//! conditions for every file and test-cycle conditions for a cycle named by its name
//! (`--scenario` overrides), the grid mix from `--grid-kg-per-kwh` / `--grid`, else the
//! drive's country.

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use crate::cli::ReportArgs;
use crate::error::Error;
use crate::job::{Plan, build_input};
use crate::report;

/// Builds, renders and writes the report of one input; returns the report folder.
pub fn report_one(path: &Path, plan: &Plan, out_dir: &Path, folder_name: &str) -> anyhow::Result<PathBuf> {
    let input = build_input(path, plan, folder_name)?;
    super::print_warnings(&input.warnings);
    let rendered = report::render(&input)?;
    Ok(rendered.write(out_dir, folder_name)?)
}

/// Runs the main job over all inputs. With one input its error is returned (exit 2 for bad
/// input, 1 otherwise); with several, every failure is printed, the others are written, and
/// the exit code is the worst one.
pub fn run(args: &ReportArgs) -> anyhow::Result<ExitCode> {
    let plan = Plan::new(&args.plan_request()?)?;
    let mut used: HashSet<String> = HashSet::new();
    let mut worst: u8 = 0;
    for path in &args.inputs {
        let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let base = report::write::sanitize_name(&stem);
        let mut name = base.clone();
        let mut idx = 2;
        while !used.insert(name.clone()) {
            name = format!("{base}-{idx}");
            idx += 1;
        }
        match report_one(path, &plan, &args.out, &name) {
            Ok(folder) => println!("{}", folder.join("index.html").display()),
            Err(err) if args.inputs.len() == 1 => return Err(err),
            Err(err) => {
                let code = err.chain().find_map(|c| c.downcast_ref::<Error>()).map(Error::exit_code).unwrap_or(1);
                worst = worst.max(code);
                crate::cli::print_error(&err);
            }
        }
    }
    Ok(if worst == 0 { ExitCode::SUCCESS } else { ExitCode::from(worst) })
}
