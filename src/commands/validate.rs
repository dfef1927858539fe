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
use crate::validate::{self, FastsimResults, ValidationOptions, d3, report};
use crate::vehicle::Vehicle;

/// Runs `validate`.
pub fn run(args: &ValidateArgs) -> anyhow::Result<ExitCode> {
    if !(args.step_s.is_finite() && args.step_s > 0.0 && args.step_s <= 1.0) {
        return Err(Error::input("--step-s", args.step_s.to_string(), "a step in (0, 1] s").into());
    }
    let vehicle = Vehicle::resolve(&args.vehicle)?;
    let files = validate::d3_files(&args.d3)?;
    let mut tests = Vec::with_capacity(files.len());
    let mut inputs = Vec::with_capacity(files.len() + 1);
    for path in &files {
        let test = d3::read_d3_file(path)?;
        super::print_warnings(&test.warnings);
        tests.push(test);
        inputs.push((path.display().to_string(), sha256_hex(&crate::error::read_input_file(path)?)));
    }
    let fastsim_bytes = args.fastsim.as_deref().map(crate::error::read_input_file).transpose()?;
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
    let csv_path = args.out.join("validation.csv");
    let html_path = args.out.join("index.html");

    match &validation.calibration {
        Ok(cal) => eprintln!(
            "calibrated on {}: eta_ep {:.4}, time-dependent load {:.1} W",
            cal.fit_tests.join(", "),
            cal.electric_path_efficiency,
            cal.time_dependent_load_w
        ),
        Err(reason) => eprintln!("not calibrated: {reason}"),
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
            t.id,
            t.cycle,
            t.role.as_str(),
            t.distance_km,
            t.measured_wh_per_km,
            t.avm.wh_per_km,
            signed(t.avm.error_pct),
            cal,
            cal_err
        );
    }
    println!("{}", csv_path.display());
    println!("{}", html_path.display());
    Ok(ExitCode::SUCCESS)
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
fn write_output(out: &Path, files: &[(&str, &[u8])]) -> crate::error::Result<()> {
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
    let digest = Sha256::digest(bytes);
    let mut out = String::with_capacity(64);
    for byte in digest {
        use std::fmt::Write as _;
        let _ = write!(out, "{byte:02x}");
    }
    out
}
