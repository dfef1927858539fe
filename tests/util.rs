//! Helpers shared by the integration tests.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root.
pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

// Tests that need the public reference data in `../shared/reference/` carry
// `#[ignore = "needs ../shared/reference"]`: `cargo test` reports them as ignored (not as
// passed), and `.ci/run` runs them with `--include-ignored` when the data is there. Inside such
// a test, [`reference`] fails loudly when the data is missing, so an explicit run never passes
// without having checked anything.

/// The shared reference data folder beside the repository.
pub fn reference_root() -> PathBuf {
    root().join("../shared/reference")
}

/// A path under the shared reference data, for a test marked
/// `#[ignore = "needs ../shared/reference"]`: panics with the missing path when absent.
pub fn reference(relative: &str) -> PathBuf {
    let path = reference_root().join(relative);
    assert!(
        path.exists(),
        "reference data {relative} not found beside the repository (../shared/reference): this test needs it"
    );
    path
}

/// A path under the shared reference data for a test that also checks something without it:
/// `None` (with a printed note) when absent.
pub fn optional_reference(relative: &str) -> Option<PathBuf> {
    let path = reference_root().join(relative);
    if path.exists() {
        Some(path)
    } else {
        eprintln!("note: reference data {relative} not found; that part of the test is left out");
        None
    }
}

const JC08: &str = "measured/anl_d3/2013_nissan_leaf/61403100_jc08_time_speed_kmh.csv";

/// The JC08 stand-in trace (Argonne's measured JC08 dyno run of a 2013 Leaf); see [`reference`].
pub fn jc08() -> PathBuf {
    reference(JC08)
}

/// The JC08 stand-in when present.
pub fn optional_jc08() -> Option<PathBuf> {
    optional_reference(JC08)
}

/// Runs the binary with `args` in the repository root.
pub fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_routes2report"))
        .args(args)
        .current_dir(root())
        .env_remove("RUST_BACKTRACE")
        .output()
        .expect("the binary runs")
}

pub fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

pub fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// Asserts exit code 2 with exactly one line on stderr that contains every `needle`.
pub fn assert_bad_input(output: &Output, needles: &[&str]) {
    let err = stderr(output);
    assert_eq!(output.status.code(), Some(2), "stderr: {err}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.starts_with("warning:")).collect();
    assert_eq!(lines.len(), 1, "one line expected: {err}");
    for needle in needles {
        assert!(lines[0].contains(needle), "{needle:?} not in {:?}", lines[0]);
    }
    assert!(!err.contains("panicked"), "{err}");
}

/// Runs the binary, asserts success and parses stdout as one JSON object.
pub fn run_json(args: &[&str]) -> serde_json::Value {
    let output = run(args);
    assert!(output.status.success(), "{}", stderr(&output));
    serde_json::from_slice(&output.stdout).expect("stdout is one JSON object")
}

/// Asserts that a result carries every field of the `simulate --format json` contract
/// (spec/PRODUCT.md).
pub fn assert_result_contract(json: &serde_json::Value) {
    for field in [
        "model",
        "vehicle",
        "mode",
        "cycle",
        "distance_km",
        "duration_s",
        "battery_kwh",
        "fuel_kg",
        "fuel_l",
        "energy_kwh",
        "kwh_per_100km",
        "l_per_100km",
        "km_per_kwh",
        "co2_kg",
        "soc_start_pct",
        "soc_end_pct",
        "relative_control_error",
        "completed",
    ] {
        assert!(json.get(field).is_some(), "missing {field}: {json}");
    }
}

/// Runs the binary in `dir` (not the repository root), without the environment's cycle and
/// reference folders (stderr is not a terminal: plain log lines).
pub fn run_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_routes2report"))
        .args(args)
        .current_dir(dir)
        .env_remove("RUST_BACKTRACE")
        .env_remove("ROUTES2REPORT_CYCLES")
        .env_remove("ROUTES2REPORT_REFERENCE")
        .output()
        .expect("the binary runs")
}

/// A file's bytes, or a panic naming it.
pub fn read(path: PathBuf) -> Vec<u8> {
    std::fs::read(&path).unwrap_or_else(|err| panic!("{}: {err}", path.display()))
}

/// Copies a folder tree (fixtures into a temporary workspace).
pub fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_tree(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target).unwrap();
        }
    }
}
