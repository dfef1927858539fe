//! `validate`: simulated vs measured battery energy on a folder of Argonne D3 tests; writes
//! `validation.csv`, `index.html` and (when calibrated) `calibrated-vehicle.toml` to `--out`.

use std::path::Path;
use std::process::ExitCode;

use sha2::{Digest, Sha256};

use crate::cli::ValidateArgs;
use crate::error::Error;
use crate::output::write_atomic;
use crate::report::write::{sanitize_name, write_report_dir};
use crate::scenario::Scenario;
use crate::text::terminal;
use crate::validate::{self, FastsimResults, ValidationOptions, manifest, report};
use crate::vehicle::Vehicle;

/// Runs `validate`.
pub fn run(args: &ValidateArgs) -> anyhow::Result<ExitCode> {
    if !(args.step_s.is_finite() && args.step_s > 0.0 && args.step_s <= 1.0) {
        return Err(Error::input("--step-s", args.step_s.to_string(), "a step in (0, 1] s").into());
    }
    let vehicle = Vehicle::resolve(&args.vehicle)?;
    let mut inputs = Vec::new();
    let (entries, source) = match (&args.tests, &args.d3) {
        (Some(manifest), _) => {
            inputs.push((manifest.display().to_string(), sha256_hex(&crate::input_file::read_input_file(manifest)?)));
            (manifest::read(manifest)?, manifest.display().to_string())
        }
        (None, Some(dir)) => (manifest::folder_entries(dir)?, dir.display().to_string()),
        (None, None) => return Err(Error::input("validate", "", "--d3 FOLDER or --tests MANIFEST").into()),
    };
    let tests = manifest::load(&entries, &source)?;
    let mut files: Vec<&Path> = entries.iter().map(|e| e.file.as_path()).collect();
    files.dedup();
    let mut seen = std::collections::HashSet::new();
    for path in files {
        if seen.insert(path) {
            inputs.push((path.display().to_string(), sha256_hex(&crate::input_file::read_input_file(path)?)));
        }
    }
    let mut printed = std::collections::HashSet::new();
    for t in &tests {
        for w in &t.test.warnings {
            if printed.insert(w.clone()) {
                super::print_warnings(std::slice::from_ref(w));
            }
        }
    }
    let fastsim_bytes = args.fastsim.as_deref().map(crate::input_file::read_input_file).transpose()?;
    let mut fastsim = None;
    if let (Some(path), Some(bytes)) = (&args.fastsim, &fastsim_bytes) {
        inputs.push((path.display().to_string(), sha256_hex(bytes)));
        fastsim = Some(FastsimResults::from_csv_bytes(bytes, &path.display().to_string())?);
    }
    let options = ValidationOptions {
        vehicle,
        scenario: Scenario::test_cycle(),
        fit_cycles: args.fit_cycles.clone(),
        fit_method: args.fit_method.parse()?,
        ltm_aux_loads: args.ltm_aux == "on",
        fastsim,
        dt_s: args.step_s,
    };
    let validation = validate::validate(tests, &options)?;

    let csv = report::csv(&validation)?;
    let toml = report::calibrated_vehicle_toml(&validation);
    let html = report::html(&validation, env!("CARGO_PKG_VERSION"), &inputs)?;
    let mut files: Vec<(&str, &[u8])> = vec![("validation.csv", &csv), ("index.html", html.as_bytes())];
    if let Some(toml) = &toml {
        files.push(("calibrated-vehicle.toml", toml.as_bytes()));
    }
    if let Some(bytes) = &fastsim_bytes {
        files.push(("fastsim.csv", bytes));
    }
    write_output(&args.out, &files)?;
    print_summary(&validation);
    println!("{}", terminal(&args.out.join("validation.csv").display().to_string()));
    println!("{}", terminal(&args.out.join("index.html").display().to_string()));
    Ok(ExitCode::SUCCESS)
}

/// The plausibility warnings, the calibration and one table row per test, on the terminal
/// (every name from the input escaped).
fn print_summary(validation: &validate::Validation) {
    for t in &validation.tests {
        for flag in &t.plausibility.flags {
            eprintln!(
                "warning: {} ({}): {}: {}",
                terminal(&t.id),
                terminal(&t.cycle),
                flag.severity.as_str(),
                terminal(&flag.text)
            );
        }
    }
    match &validation.calibration {
        Ok(cal) => {
            eprintln!(
                "calibrated ({}) on {}: eta_traction {:.4}, eta_recuperation {:.4}, recuperation limit {:.0} kW, quadratic loss {:.3} W/kW2, time-dependent load {:.1} W; fit_status {}",
                cal.method,
                terminal(&cal.fit_tests.join(", ")),
                cal.electric_path_efficiency,
                cal.recuperation_efficiency,
                cal.recuperation_limit_kw,
                cal.quadratic_loss_w_per_kw2,
                cal.time_dependent_load_w,
                cal.status()
            );
            for p in cal.at_bound() {
                eprintln!(
                    "warning: fit at a bound: {} = {} at its {} bound (range {} to {}): {}",
                    p.key,
                    report::fmt(p.value, 4),
                    p.at_bound.map(|b| b.as_str()).unwrap_or(""),
                    p.lower,
                    p.upper,
                    p.reason.as_deref().unwrap_or("")
                );
            }
        }
        Err(reason) => eprintln!("not calibrated: {}", terminal(&reason.to_string())),
    }
    println!(
        "{:<10} {:<6} {:<8} {:>9} {:>10} {:>8} {:>8} {:>8} {:>8}",
        "test", "cycle", "role", "km", "meas Wh/km", "avm", "err %", "cal", "err %"
    );
    for t in &validation.tests {
        let (cal, cal_err) = t
            .avm_calibrated
            .map(|f| (report::fmt(f.wh_per_km, 1), signed(f.error_pct)))
            .unwrap_or_else(|| ("-".into(), "-".into()));
        println!(
            "{:<10} {:<6} {:<8} {:>9.3} {:>10.1} {:>8.1} {:>8} {:>8} {:>8}",
            terminal(&t.id),
            terminal(&t.cycle),
            t.role.as_str(),
            t.distance_km,
            t.measured_wh_per_km,
            t.avm.wh_per_km,
            signed(t.avm.error_pct),
            cal,
            cal_err
        );
    }
}

/// An error in % with its sign and two decimals ("+0.00" rather than "-0.00").
fn signed(error_pct: f64) -> String {
    let text = report::fmt(error_pct, 2);
    if text.starts_with('-') { text } else { format!("+{text}") }
}

/// Writes the output folder as a whole (temporary folder, then rename: the report module's
/// `write_report_dir`) when its name is a plain folder name; otherwise file by file, each
/// atomically. A copy of the FASTSim results goes inside, so a folder written over the file it
/// was read from keeps it.
pub(super) fn write_output(out: &Path, files: &[(&str, &[u8])]) -> crate::error::Result<()> {
    let name = out.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    if !name.is_empty() && name == sanitize_name(&name) {
        let parent = match out.parent() {
            Some(parent) if !parent.as_os_str().is_empty() => parent,
            _ => Path::new("."),
        };
        write_report_dir(parent, &name, files)?;
        return Ok(());
    }
    for (file_name, bytes) in files {
        write_atomic(&out.join(file_name), bytes)?;
    }
    Ok(())
}

fn sha256_hex(bytes: &[u8]) -> String {
    crate::text::hex(&Sha256::digest(bytes))
}
