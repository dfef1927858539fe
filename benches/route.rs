//! Route-stage speed: GPX ingestion (streaming pass + gpx crate), route building (geodesic
//! distances, elevation cleaning, grade) and synthetic-profile building for a generated
//! ~2 MB GPX track (1 Hz, elevation and times; target: all three well under 100 ms).
//! Run with `env -u RUST_BACKTRACE cargo bench --bench route`.

use std::fmt::Write;
use std::hint::black_box;

use routes2report::ingest::gpx::parse_gpx;
use routes2report::profile::{self, ProfileSpec};
use routes2report::route::{Route, RouteOptions};

fn main() {
    divan::main();
}

/// A 1 Hz drive around Nagoya: ~20,000 points, ~2 MB, wavy elevation, times.
fn generated_gpx() -> Vec<u8> {
    let mut text = String::from(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<gpx version=\"1.1\" creator=\"bench\" xmlns=\"http://www.topografix.com/GPX/1/1\">\n<trk><name>bench</name><trkseg>\n",
    );
    let (mut lat, mut lon) = (35.15_f64, 136.90_f64);
    let mut k = 0usize;
    while text.len() < 2_000_000 {
        let heading = (k as f64 / 600.0).sin() * 2.0;
        lat += 1.0e-4 * heading.cos();
        lon += 1.2e-4 * heading.sin();
        let ele = 20.0 + 15.0 * (k as f64 / 900.0).sin() + ((k * 7919) % 13) as f64 * 0.1;
        let (h, m, s) = (k / 3600 % 24, k / 60 % 60, k % 60);
        let _ = writeln!(
            text,
            "<trkpt lat=\"{lat:.7}\" lon=\"{lon:.7}\"><ele>{ele:.2}</ele><time>2024-05-01T{h:02}:{m:02}:{s:02}Z</time></trkpt>"
        );
        k += 1;
    }
    text.push_str("</trkseg></trk></gpx>\n");
    text.into_bytes()
}

#[divan::bench(sample_count = 10)]
fn ingest_2mb(bencher: divan::Bencher) {
    let bytes = generated_gpx();
    bencher.bench_local(|| parse_gpx(black_box(&bytes), "bench.gpx", "bench").map(|r| r.points.len()));
}

#[divan::bench(sample_count = 10)]
fn route_2mb(bencher: divan::Bencher) {
    let gpx = parse_gpx(&generated_gpx(), "bench.gpx", "bench").expect("generated GPX parses");
    bencher.bench_local(|| Route::from_gpx(black_box(&gpx), None, &RouteOptions::default()).map(|r| r.length_m()));
}

#[divan::bench(sample_count = 10)]
fn profile_2mb(bencher: divan::Bencher) {
    let gpx = parse_gpx(&generated_gpx(), "bench.gpx", "bench").expect("generated GPX parses");
    let route = Route::from_gpx(&gpx, None, &RouteOptions::default()).expect("route builds");
    let spec = ProfileSpec::preset("p1").expect("preset");
    bencher.bench_local(|| profile::build(black_box(&route), &spec, 1).map(|p| p.cycle.time_s.len()));
}

#[divan::bench(sample_count = 10)]
fn all_stages_2mb(bencher: divan::Bencher) {
    let bytes = generated_gpx();
    let spec = ProfileSpec::preset("p1").expect("preset");
    bencher.bench_local(|| {
        let gpx = parse_gpx(black_box(&bytes), "bench.gpx", "bench")?;
        let route = Route::from_gpx(&gpx, None, &RouteOptions::default())?;
        profile::build(&route, &spec, 1).map(|p| p.key_data.duration_s)
    });
}
