//! Router files as route inputs (issue 33 item 5, the reading half): every fixture of
//! `fixtures/router/` through the library's one entry point, and the planned route each gives
//! through today's route stage (geometry, length, grade), so the stretches can be laid over it.

use routes2report::ingest::router::{RouterFormat, load_router_file};
use routes2report::route::{Route, RouteOptions};

use crate::util::root;

/// (file, format, points, length of the route stage in km: geodesic on the ellipsoid, with the
/// climb where the file has heights).
const FIXTURES: &[(&str, RouterFormat, usize, f64)] = &[
    ("graphhopper.gpx", RouterFormat::GraphHopperGpx, 9, 1.566),
    ("osmand.gpx", RouterFormat::OsmAndGpx, 9, 1.485),
    ("graphhopper.json", RouterFormat::GraphHopperJson, 12, 2.719),
    ("osrm.json", RouterFormat::OsrmJson, 9, 1.579),
    ("valhalla_route.json", RouterFormat::ValhallaJson, 8, 1.433),
    ("valhalla_trace_attributes.json", RouterFormat::ValhallaJson, 7, 1.419),
];

#[test]
fn every_router_fixture_is_a_planned_route_with_stretches() {
    for &(name, format, points, length_km) in FIXTURES {
        let path = root().join("fixtures/router").join(name);
        let router = load_router_file(&path).unwrap().unwrap_or_else(|| panic!("{name}: not recognised"));
        assert_eq!(router.format, format, "{name}");
        assert_eq!(router.gpx.points.len(), points, "{name}");
        assert!(router.gpx.timed_points().is_empty(), "{name}: a planned route has no timestamps");
        // Stretches in order, inside the route, each saying something, a speed in a car's range.
        assert!(!router.stretches.is_empty(), "{name}");
        assert!(router.stretches.windows(2).all(|w| w[0].to_point <= w[1].from_point), "{name}");
        for s in &router.stretches {
            assert!(s.from_point < s.to_point && s.to_point < points, "{name}: {s:?}");
            assert!(s.speed_kmh.is_some() || s.speed_limit_kmh.is_some() || s.road_class.is_some(), "{name}");
            assert!(s.speed_kmh.is_none_or(|v| (10.0..=130.0).contains(&v)), "{name}: {s:?}");
        }
        // Today's route stage takes the geometry as it takes a GPX route.
        let route = Route::from_gpx(&router.gpx, None, &RouteOptions::default()).unwrap();
        assert!((route.length_m() / 1000.0 - length_km).abs() < 0.002, "{name}: {} m", route.length_m());
    }
}

#[test]
fn other_files_are_not_router_files() {
    for name in ["fixtures/gpx/selfmade_route-types.gpx", "fixtures/drives/selfmade_with-elevation.csv"] {
        assert!(load_router_file(&root().join(name)).unwrap().is_none(), "{name}");
    }
    // A router file that breaks its layout is refused, naming the file and the field.
    let dir = tempfile::tempdir().unwrap();
    let broken = dir.path().join("broken.json");
    let text = std::fs::read_to_string(root().join("fixtures/router/osrm.json")).unwrap();
    std::fs::write(&broken, text.replacen("15.1,", "-15.1,", 1)).unwrap();
    let err = load_router_file(&broken).unwrap_err();
    assert_eq!(err.exit_code(), 2);
    let message = err.to_string();
    assert!(message.contains("broken.json") && message.contains("routes[0].legs[0].annotation.duration"), "{message}");
}
