//! Study engine speed: the 625-run efficiency grid (one 25 x 25 map, hybrid mode, on a real
//! 1 Hz drive) and every study's runs (`study all` without writing pages), in parallel.
//! Run with RUST_BACKTRACE unset: `env -u RUST_BACKTRACE cargo bench --bench study`.
//! Needs the reference data beside the repository (a CMAP drive and the JC08 stand-in) and
//! the Nagoya route; skips with a message when they are absent.

use std::path::{Path, PathBuf};

use divan::Bencher;
use routes2report::commands::study::CliDrives;
use routes2report::study::{StudyOptions, defs, render, run_studies};

fn main() {
    divan::main();
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn drives() -> Option<CliDrives> {
    let measured: PathBuf = root().join("../shared/reference/measured/cmap/cmap_4115766_2_20070328T073131.csv");
    let jc08 = root().join("../shared/reference/measured/anl_d3/2013_nissan_leaf/61403100_jc08_time_speed_kmh.csv");
    if !measured.is_file() || !jc08.is_file() {
        eprintln!("skipped: reference data not found beside the repository");
        return None;
    }
    Some(CliDrives {
        jc08: Some(jc08.to_string_lossy().into_owned()),
        measured: Some(measured),
        route: root().join("routes/nagoya.gpx").to_string_lossy().into_owned(),
        route_given: true,
        columns: Default::default(),
    })
}

#[divan::bench(sample_count = 10)]
fn efficiency_grid_625_runs(bencher: Bencher) {
    let Some(drives) = drives() else { return };
    let mut def = defs::efficiency();
    let map = def.tables.iter().position(|t| t.id == "map-hybrid").expect("the hybrid map");
    def.tables = vec![def.tables.swap_remove(map)];
    def.figures.clear();
    assert_eq!(def.tables[0].cells.iter().flatten().count(), 625);
    bencher.bench(|| run_studies(vec![def.clone()], &drives, &StudyOptions::default()).unwrap());
}

#[divan::bench(sample_count = 5)]
fn all_studies_runs_and_pages(bencher: Bencher) {
    let Some(drives) = drives() else { return };
    bencher.bench(|| {
        let outcomes = run_studies(defs::all(), &drives, &StudyOptions::default()).unwrap();
        outcomes.iter().map(|o| render::render_study(o, true).unwrap().html.len()).sum::<usize>()
    });
}
