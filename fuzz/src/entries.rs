//! One entry point per reader, shared by the fuzz targets (`fuzz_targets/*.rs`) and by the
//! replay test of the main crate (`tests/fuzz_replay.rs` includes this file), so that every
//! input under `fixtures/fuzz/<target>/` (seeds and crashes found) runs through exactly what was
//! fuzzed. Each entry must return without panicking, hanging or aborting, whatever the bytes;
//! an error is fine only as an input error (exit 2) whose message is one line.

use std::path::{Path, PathBuf};

use routes2report::error::Error;

/// Longest message a reader may give, bytes (whatever the input's size: a reader quotes at most
/// a few hundred characters of it, `routes2report::text`).
pub const MAX_MESSAGE_BYTES: usize = 1024;

/// The contract for a reader's outcome: Ok, or an input error with a one-line message of at
/// most [`MAX_MESSAGE_BYTES`].
fn check<T>(result: Result<T, Error>) {
    if let Err(err) = result {
        let text = err.to_string();
        assert!(!text.contains('\n') && !text.contains('\r') && !text.contains('\u{1b}'), "{text:?}");
        assert!(
            text.len() <= MAX_MESSAGE_BYTES,
            "a message of {} bytes: {:?}...",
            text.len(),
            &text[..text.floor_char_boundary(300)]
        );
        assert_eq!(err.exit_code(), 2, "bad bytes are bad input: {text}");
    }
}

/// A scratch file with `bytes` under `name` (readers that take a path: extension matters).
fn scratch(name: &str, bytes: &[u8]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("routes2report-fuzz-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let path = dir.join(name);
    std::fs::write(&path, bytes).expect("scratch file");
    path
}

fn text(data: &[u8]) -> Option<&str> {
    std::str::from_utf8(data).ok()
}

/// GPX: the one streaming validating pass.
pub fn gpx(data: &[u8]) {
    check(routes2report::ingest::gpx::parse_gpx(data, "fuzz.gpx", "fuzz"));
}

/// Measured drive CSV (header detection, units, gaps), then the drive as a cycle.
pub fn drive_csv(data: &[u8]) {
    let path = scratch("drive.csv", data);
    let columns = routes2report::ingest::drive::DriveColumns::default();
    let drive = routes2report::ingest::drive::load_csv(&path, &columns);
    if let Ok(drive) = &drive {
        check(routes2report::route::measured_cycle(drive, &Default::default()));
    }
    check(drive);
}

/// Measured drive XLSX (the sheet limits, then the same table path as CSV).
pub fn xlsx(data: &[u8]) {
    let path = scratch("drive.xlsx", data);
    let columns = routes2report::ingest::drive::DriveColumns::default();
    check(routes2report::ingest::drive::load_spreadsheet(&path, &columns));
}

/// `time_s,speed_kmh` cycle CSV.
pub fn cycle_csv(data: &[u8]) {
    check(routes2report::cycle::Cycle::from_csv_bytes(
        data,
        "fuzz",
        "fuzz.csv",
        routes2report::cycle::DriveKind::StandardCycle,
    ));
}

/// Vehicle TOML.
pub fn vehicle_toml(data: &[u8]) {
    if let Some(text) = text(data) {
        check(routes2report::vehicle::Vehicle::from_toml_str(text, "fuzz.toml"));
    }
}

/// Scenario TOML (read through its file path, as `--scenario FILE` does).
pub fn scenario_toml(data: &[u8]) {
    let path = scratch("scenario.toml", data);
    check(routes2report::scenario::Scenario::resolve(&path.display().to_string()));
}

/// Portfolio manifest TOML (globs resolved against a scratch folder).
pub fn manifest_toml(data: &[u8]) {
    if let Some(text) = text(data) {
        let dir = std::env::temp_dir().join(format!("routes2report-fuzz-{}", std::process::id()));
        check(routes2report::portfolio::manifest::Manifest::from_str(text, &dir.join("portfolio.toml")));
    }
}

/// Argonne D3 test text.
pub fn d3(data: &[u8]) {
    if let Some(text) = text(data) {
        let test = routes2report::validate::d3::parse_d3(text, "fuzz_test_data.txt", "fuzz", "udds");
        check(test.and_then(|t| routes2report::validate::d3::check_plausible(&t, "fuzz_test_data.txt")));
    }
}

/// A shard's `portfolio.json` as `merge` reads it.
pub fn portfolio_json(data: &[u8]) {
    let dir = std::env::temp_dir().join(format!("routes2report-fuzz-{}-shard", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    std::fs::write(dir.join("portfolio.json"), data).expect("scratch file");
    check(routes2report::portfolio::cache::Meta::read(Path::new(&dir)));
}

/// Runs every file under `root/<target>/` through its entry; returns the number of inputs per
/// target, in the order of the targets. A target's folder that is missing or holds no input
/// panics: a replay that checked nothing must not pass.
pub fn replay_all(root: &Path) -> Vec<(&'static str, usize)> {
    let targets: [(&str, fn(&[u8])); 9] = [
        ("gpx", gpx),
        ("drive_csv", drive_csv),
        ("xlsx", xlsx),
        ("cycle_csv", cycle_csv),
        ("vehicle_toml", vehicle_toml),
        ("scenario_toml", scenario_toml),
        ("manifest_toml", manifest_toml),
        ("d3", d3),
        ("portfolio_json", portfolio_json),
    ];
    let mut counts = Vec::with_capacity(targets.len());
    for (name, entry) in targets {
        let folder = root.join(name);
        let files = std::fs::read_dir(&folder).unwrap_or_else(|e| panic!("{}: {e}", folder.display()));
        let mut files: Vec<PathBuf> = files.flatten().map(|e| e.path()).filter(|p| p.is_file()).collect();
        files.sort();
        assert!(!files.is_empty(), "{}: no corpus input for target {name}", folder.display());
        for file in &files {
            let bytes = std::fs::read(file).expect("fixture");
            let outcome = std::panic::catch_unwind(|| entry(&bytes));
            assert!(outcome.is_ok(), "{name}: {} panicked", file.display());
        }
        counts.push((name, files.len()));
    }
    counts
}
