//! Report speed: the main job on the Nagoya route without the disk write (route and profile,
//! AVM runs with traces, the LTM comparison, charts, tables, templates, CSV/Parquet/JSON), for
//! Profile 1 and for all four profiles (target: a full report well under 1 s), and the
//! rendering step alone. Run with `env -u RUST_BACKTRACE cargo bench --bench report`.

use std::hint::black_box;
use std::path::PathBuf;

use routes2report::drive::{DriveOptions, ProfileChoice};
use routes2report::job::{Plan, PlanRequest, build_input};
use routes2report::report;

fn main() {
    divan::main();
}

fn nagoya() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("routes/nagoya.gpx")
}

fn plan(profile: &str) -> Plan {
    let request = PlanRequest {
        drive: DriveOptions { profiles: ProfileChoice::parse(Some(profile)), ..DriveOptions::default() },
        ..PlanRequest::default()
    };
    Plan::new(&request).expect("default plan")
}

#[divan::bench(args = ["p1", "all"], sample_count = 10)]
fn nagoya_report(profile: &str) -> usize {
    let plan = plan(profile);
    let input = build_input(&nagoya(), &plan, "nagoya").expect("Nagoya builds");
    let rendered = report::render(&input).expect("renders");
    black_box(rendered.html.len() + rendered.results_parquet.len())
}

#[divan::bench(sample_count = 10)]
fn nagoya_render_only(bencher: divan::Bencher) {
    let input = build_input(&nagoya(), &plan("p1"), "nagoya").expect("Nagoya builds");
    bencher.bench(|| black_box(report::render(black_box(&input)).expect("renders").html.len()));
}
