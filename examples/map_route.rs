//! Makes test drives on a real map (issue 33): the shortest road path between two points of an
//! OpenStreetMap file, written as a planned GPX route (a route point every N metres) and as a
//! noisy 1 Hz phone-style recording of the same drive, with the ground truth (the path's length
//! and its street-class lengths) on stdout.
//!
//!     cargo run --release --example map_route -- MAP.osm.pbf LAT1 LON1 LAT2 LON2 OUT_PREFIX [SPACING_M]
//!
//! Writes OUT_PREFIX-planned.gpx and OUT_PREFIX-phone.gpx. The same construction is used by the
//! Helsinki test in `tests/osm.rs` (`routes2report::route::map_roads::test_drive`).

use std::path::Path;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 7 {
        eprintln!("usage: map_route MAP LAT1 LON1 LAT2 LON2 OUT_PREFIX [SPACING_M]");
        std::process::exit(2);
    }
    let num = |k: usize| args[k].parse::<f64>().expect("a number");
    let spacing = args.get(7).map(|s| s.parse::<f64>().expect("a number")).unwrap_or(150.0);
    let (a, b) = ((num(2), num(3)), (num(4), num(5)));
    let mut area = routes2report::ingest::osm::GeoBox::empty();
    area.include(a.0, a.1);
    area.include(b.0, b.1);
    let map = routes2report::ingest::osm::read_road_map(Path::new(&args[1]), &area.grown(2000.0)).unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(2)
    });
    let drive = routes2report::route::map_roads::test_drive(&map, a, b, spacing, 7).unwrap_or_else(|| {
        eprintln!("error: no road path between the points");
        std::process::exit(2)
    });
    std::fs::write(format!("{}-planned.gpx", args[6]), &drive.planned_gpx).expect("writable");
    std::fs::write(format!("{}-phone.gpx", args[6]), &drive.phone_gpx).expect("writable");
    println!("path {:.1} m; classes {:?}", drive.length_m, drive.class_lengths_m);
}
