//! Unit tests of the router readers: one fixture per format (written by hand from each router's
//! documentation, coordinates made up), the choices where a format is ambiguous, and refusals.

use super::*;
use crate::ingest::gpx::parse_gpx_with_extensions;

const GH_JSON: &[u8] = include_bytes!("../../../fixtures/router/graphhopper.json");
const OSRM_JSON: &[u8] = include_bytes!("../../../fixtures/router/osrm.json");
const VALHALLA_ROUTE: &[u8] = include_bytes!("../../../fixtures/router/valhalla_route.json");
const VALHALLA_TRACE: &[u8] = include_bytes!("../../../fixtures/router/valhalla_trace_attributes.json");
const GH_GPX: &str = include_str!("../../../fixtures/router/graphhopper.gpx");
const OSMAND_GPX: &str = include_str!("../../../fixtures/router/osmand.gpx");

fn json(bytes: &[u8]) -> RouterRoute {
    read_router_json(bytes, "r.json", "r").unwrap().expect("a router layout")
}

fn json_err(text: &str) -> String {
    read_router_json(text.as_bytes(), "bad.json", "bad").unwrap_err().to_string()
}

fn gpx(text: &str) -> Option<RouterRoute> {
    let (route, extensions) = parse_gpx_with_extensions(text.as_bytes(), "r.gpx", "r").unwrap();
    router_gpx(&route, &extensions).unwrap()
}

fn stretch(from: usize, to: usize, speed: Option<f64>, limit: Option<f64>, class: Option<&str>) -> RouterStretch {
    RouterStretch {
        from_point: from,
        to_point: to,
        speed_kmh: speed,
        speed_limit_kmh: limit,
        road_class: class.map(str::to_string),
    }
}

/// Speed of `d` m in `t` s, km/h, computed as the readers compute it.
fn kmh(d: f64, t: f64) -> Option<f64> {
    Some(d / t * 3.6)
}

fn length_km(route: &RouterRoute) -> f64 {
    let points: Vec<(f64, f64)> = route.gpx.points.iter().map(|p| (p.lat_deg, p.lon_deg)).collect();
    path_length_m(&points) / 1000.0
}

fn assert_planned(route: &RouterRoute, points: usize) {
    assert_eq!(route.gpx.points.len(), points);
    assert_eq!(route.gpx.from, PointsFrom::Route);
    assert!(route.gpx.points.iter().all(|p| p.unix_time_s.is_none()));
    assert!(route.stretches.windows(2).all(|w| w[0].to_point <= w[1].from_point));
    assert!(route.stretches.iter().all(|s| s.from_point < s.to_point && s.to_point < points));
}

#[test]
fn graphhopper_json_details_and_instruction_speeds() {
    let route = json(GH_JSON);
    assert_eq!(route.format, RouterFormat::GraphHopperJson);
    assert_eq!(route.format.name(), "GraphHopper JSON");
    // 12 points x 3 values also decode as 18 points x 2: the intervals (up to index 11) decide.
    assert_planned(&route, 12);
    let (first, last) = (route.gpx.points[0], route.gpx.points[11]);
    assert_eq!((first.lat_deg, first.lon_deg, first.elevation_m), (48.30712, 14.28531, Some(262.4)));
    assert_eq!((last.lat_deg, last.lon_deg, last.elevation_m), (48.31845, 14.31585, Some(266.55)));
    assert_eq!(route.gpx.name, "r");
    // The instructions' distances add up to the geometry's length.
    assert!((length_km(&route) - 2.7133).abs() < 0.001, "{}", length_km(&route));
    assert_eq!(
        route.stretches,
        vec![
            stretch(0, 4, Some(65.0), Some(70.0), Some("primary")),
            stretch(4, 8, Some(45.0), Some(50.0), Some("secondary")),
            // No average_speed from point 8: the instructions' distance / time; max_speed null.
            stretch(8, 9, kmh(1268.0, 99.235), None, Some("residential")),
            stretch(9, 11, kmh(385.1, 46.212), None, Some("residential")),
        ]
    );
}

#[test]
fn graphhopper_json_geojson_and_plain_polyline() {
    let text = r#"{"paths": [{"points_encoded": false, "points": {"type": "LineString",
        "coordinates": [[14.0, 48.0, 300.0], [14.001, 48.0, 301.0], [14.002, 48.0]]},
        "instructions": [{"interval": [0, 2], "distance": 148.8, "time": 10712}]}]}"#;
    let route = json(text.as_bytes());
    assert_planned(&route, 3);
    assert_eq!(route.gpx.points[1].elevation_m, Some(301.0));
    assert_eq!(route.gpx.points[2].elevation_m, None);
    assert_eq!(route.stretches, vec![stretch(0, 2, kmh(148.8, 10.712), None, None)]);
    // Google's example: 6 values are 3 points of 2 or 2 of 3 (both on Earth). Nothing to decide
    // by: two (GraphHopper's default); a stated distance of 240 km (the misread's length, not the
    // 789 km of the three points) picks three.
    let route = json(br#"{"paths": [{"points": "_p~iF~ps|U_ulLnnqC_mqNvxq`@"}]}"#);
    assert_eq!(route.gpx.points.len(), 3);
    assert_eq!(route.gpx.points[2].lat_deg, 43.252);
    assert!(route.stretches.is_empty());
    let misread = json(br#"{"paths": [{"points": "_p~iF~ps|U_ulLnnqC_mqNvxq`@", "distance": 240000}]}"#);
    assert_eq!(misread.gpx.points.len(), 2);
    assert_eq!(misread.gpx.points[0].elevation_m, Some(2200.0));
}

#[test]
fn osrm_annotations_grouped_per_way() {
    let route = json(OSRM_JSON);
    assert_eq!(route.format, RouterFormat::OsrmJson);
    assert_planned(&route, 9);
    // polyline6 near Graz: the 1e5 reading puts the points at 470 degrees north.
    assert_eq!((route.gpx.points[0].lat_deg, route.gpx.points[0].lon_deg), (47.07011, 15.43912));
    assert_eq!((route.gpx.points[8].lat_deg, route.gpx.points[8].lon_deg), (47.07899, 15.45487));
    assert_eq!(route.gpx.name, "Elisabethstrasse; Leonhardstrasse");
    assert!((length_km(&route) - 1.5767).abs() < 0.001, "{}", length_km(&route));
    let mph25 = Some(25.0 * KM_PER_MILE);
    assert_eq!(
        route.stretches,
        vec![
            stretch(0, 3, kmh(210.3 + 210.4 + 209.9, 15.1 + 15.1 + 15.1), Some(50.0), None),
            stretch(3, 4, kmh(210.4, 25.3), None, None),
            // The second leg starts on the first one's last point (4).
            stretch(4, 5, kmh(183.9, 22.2), None, None),
            stretch(5, 7, kmh(183.9 + 183.9, 16.6 + 16.6), mph25, None),
            stretch(7, 8, kmh(183.9, 16.6), None, None),
        ]
    );
}

#[test]
fn osrm_precision_by_waypoints_then_length() {
    // Lagos: a polyline6 read at 1e5 is still on Earth (64.5 N, 33.9 E), as a polyline read at
    // 1e6 always is (0.64 N, 0.34 E). The waypoints decide, else the stated distance.
    let (a, b) = ((6.45, 3.39), (6.46, 3.40));
    for (encoded, factor) in [("_tthK_b|mE_pR_pR", 1e6), ("owjf@obuSo}@o}@", 1e5)] {
        let located = format!(
            r#"{{"routes": [{{"geometry": "{encoded}"}}], "waypoints": [{{"location": [{}, {}]}}, {{"location": [{}, {}]}}]}}"#,
            a.1, a.0, b.1, b.0
        );
        let route = json(located.as_bytes());
        assert_eq!((route.gpx.points[1].lat_deg, route.gpx.points[1].lon_deg), b, "{factor}");
        let measured = format!(r#"{{"routes": [{{"geometry": "{encoded}", "distance": 1567.6}}]}}"#);
        let route = json(measured.as_bytes());
        assert_eq!((route.gpx.points[0].lat_deg, route.gpx.points[0].lon_deg), a, "{factor}");
    }
    // Nothing to decide by: precision 1e5 (OSRM's default).
    let route = json(br#"{"routes": [{"geometry": "owjf@obuSo}@o}@"}]}"#);
    assert_eq!(route.gpx.points[0].lat_deg, 6.45);
}

#[test]
fn osrm_geojson_without_annotations_is_one_stretch() {
    let text = r#"{"code": "Ok", "routes": [{"geometry": {"type": "LineString",
        "coordinates": [[15.0, 47.0], [15.001, 47.0], [15.002, 47.001]]}, "distance": 210.0, "duration": 18.0,
        "legs": [{"summary": "", "distance": 210.0, "duration": 18.0}]}]}"#;
    let route = json(text.as_bytes());
    assert_eq!(route.gpx.name, "r");
    assert_eq!(route.stretches, vec![stretch(0, 2, kmh(210.0, 18.0), None, None)]);
}

#[test]
fn valhalla_route_legs_joined() {
    let route = json(VALHALLA_ROUTE);
    assert_eq!(route.format, RouterFormat::ValhallaJson);
    // 4 + 5 shape points, the break location kept once.
    assert_planned(&route, 8);
    assert_eq!(route.gpx.name, "Lehen loop");
    assert_eq!((route.gpx.points[3].lat_deg, route.gpx.points[3].lon_deg), (47.81165, 13.06338));
    assert!((length_km(&route) - 1.4307).abs() < 0.001, "{}", length_km(&route));
    assert_eq!(
        route.stretches,
        vec![
            stretch(0, 2, kmh(0.446 * 1000.0, 33.45), None, None),
            stretch(2, 3, kmh(0.223 * 1000.0, 20.07), None, None),
            stretch(3, 7, kmh(0.761 * 1000.0, 52.685), None, None),
        ]
    );
    // Lengths in miles when the trip says so.
    let miles = String::from_utf8_lossy(VALHALLA_ROUTE).replace("\"kilometers\"", "\"miles\"");
    let route = json(miles.as_bytes());
    assert_eq!(route.stretches[0].speed_kmh, kmh(0.446 * KM_PER_MILE * 1000.0, 33.45));
}

#[test]
fn valhalla_trace_attributes_edges_in_miles() {
    let route = json(VALHALLA_TRACE);
    assert_planned(&route, 7);
    assert_eq!(route.gpx.points[6].lat_deg, 47.2705);
    assert!((length_km(&route) - 1.4160).abs() < 0.001, "{}", length_km(&route));
    let mph = |v: f64| Some(v * KM_PER_MILE);
    assert_eq!(
        route.stretches,
        vec![
            // "unlimited": no posted limit.
            stretch(0, 2, mph(43.0), None, Some("trunk")),
            stretch(2, 3, mph(43.0), mph(45.0), Some("trunk")),
            stretch(3, 6, mph(22.0), mph(25.0), Some("tertiary")),
        ]
    );
}

#[test]
fn graphhopper_gpx_instructions_on_the_track() {
    let route = gpx(GH_GPX).expect("a GraphHopper export");
    assert_eq!(route.format, RouterFormat::GraphHopperGpx);
    // The track is the geometry; its timestamps (the router's estimate) are dropped.
    assert_planned(&route, 9);
    assert_eq!(route.gpx.name, "GraphHopper Track");
    assert_eq!(route.gpx.points[4].elevation_m, Some(320.2));
    assert!((length_km(&route) - 1.5629).abs() < 0.001, "{}", length_km(&route));
    assert!(route.gpx.warnings.iter().any(|w| w.contains("timestamps")), "{:?}", route.gpx.warnings);
    assert!(!route.gpx.warnings.iter().any(|w| w.contains("ignored")), "{:?}", route.gpx.warnings);
    assert_eq!(
        route.stretches,
        vec![
            stretch(0, 3, kmh(631.1, 40.571), None, None),
            // The third instruction has no time: the router said nothing about points 6 to 8.
            stretch(3, 6, kmh(541.9, 51.338), None, None),
        ]
    );
    // A plain reading of the same file is unchanged: the track, with its times.
    let plain = crate::ingest::gpx::parse_gpx(GH_GPX.as_bytes(), "r.gpx", "r").unwrap();
    assert_eq!(plain.from, PointsFrom::Track);
    assert!(plain.points.iter().all(|p| p.unix_time_s.is_some()));
    assert!(!plain.warnings.iter().any(|w| w.contains("gh:")), "{:?}", plain.warnings);
}

#[test]
fn graphhopper_gpx_without_a_track_uses_the_route_points() {
    let start = GH_GPX.find("<trk>").unwrap();
    let end = GH_GPX.find("</trk>").unwrap() + "</trk>".len();
    let route = gpx(&format!("{}{}", &GH_GPX[..start], &GH_GPX[end..])).unwrap();
    assert_planned(&route, 4);
    assert_eq!(
        route.stretches,
        vec![stretch(0, 1, kmh(631.1, 40.571), None, None), stretch(1, 2, kmh(541.9, 51.338), None, None)]
    );
}

#[test]
fn osmand_gpx_segments_and_types() {
    let route = gpx(OSMAND_GPX).expect("an OsmAnd route");
    assert_eq!(route.format, RouterFormat::OsmAndGpx);
    assert_planned(&route, 9);
    assert_eq!(route.gpx.name, "Steyr Ennsleite");
    assert!((length_km(&route) - 1.4815).abs() < 0.001, "{}", length_km(&route));
    let points: Vec<(f64, f64)> = route.gpx.points.iter().map(|p| (p.lat_deg, p.lon_deg)).collect();
    let expected = vec![
        stretch(0, 3, Some(13.89 * 3.6), Some(50.0), Some("secondary")),
        // No speed attribute: the segment's length over its segmentTime.
        stretch(3, 6, kmh(path_length_m(&points[3..=6]), 52.77), Some(30.0 * KM_PER_MILE), Some("tertiary")),
        // maxspeed=AT:urban is implicit: no number here (the map layer knows the table).
        stretch(6, 8, Some(8.33 * 3.6), None, Some("residential")),
    ];
    assert_eq!(route.stretches, expected);
    // The osmand: prefix, and segments without startTrkptIdx (each starts on the previous end).
    let prefixed = OSMAND_GPX
        .replace("<route>", "<osmand:route>")
        .replace("</route>", "</osmand:route>")
        .replace("<segment ", "<osmand:segment ")
        .replace("<types>", "<osmand:types>")
        .replace("</types>", "</osmand:types>")
        .replace("<type ", "<osmand:type ")
        .replace(" startTrkptIdx=\"3\"", "")
        .replace(" startTrkptIdx=\"6\"", "");
    assert_eq!(gpx(&prefixed).unwrap().stretches, expected);
}

#[test]
fn plain_files_are_no_router_files() {
    let plain = "<gpx version=\"1.1\"><trk><trkseg><trkpt lat=\"1\" lon=\"1\"/><trkpt lat=\"1.001\" lon=\"1\"/></trkseg></trk></gpx>";
    assert!(gpx(plain).is_none());
    for text in [r#"{"type": "FeatureCollection", "features": []}"#, "[1, 2]", r#"{"message": "Cannot find point 0"}"#]
    {
        assert!(read_router_json(text.as_bytes(), "x.json", "x").unwrap().is_none(), "{text}");
    }
}

#[test]
fn broken_layouts_name_the_field() {
    let cases: &[(&str, &str)] = &[
        (r#"{"paths": [{"points": "_p~iF~ps|"}]}"#, "paths[0].points: an encoded polyline"),
        (
            r#"{"paths": [{"points": "_p~iF~ps|U_ulLnnqC", "details": {"max_speed": [[0, 7, 50]]}}]}"#,
            "paths[0].details.max_speed[0][1]",
        ),
        (
            r#"{"paths": [{"points": "_p~iF~ps|U_ulLnnqC", "details": {"average_speed": [[0, 1, -3]]}}]}"#,
            "average_speed[0][2]",
        ),
        (
            r#"{"paths": [{"points": "_p~iF~ps|U_ulLnnqC", "details": {"max_speed": [[0, 1, "NaN"]]}}]}"#,
            "a number, found a string",
        ),
        (
            r#"{"paths": [{"points": "_p~iF~ps|U_ulLnnqC", "instructions": [{"interval": [0, 1], "distance": 5, "time": -1}]}]}"#,
            "instructions[0].time",
        ),
        (r#"{"paths": []}"#, "paths: at least one path"),
        (
            r#"{"routes": [{"geometry": "_p~iF~ps|U_ulLnnqC", "legs": [{"annotation": {"duration": [1, 2]}}]}]}"#,
            "one entry per segment",
        ),
        (
            r#"{"routes": [{"geometry": "_p~iF~ps|U_ulLnnqC", "legs": [{"annotation": {"duration": [-4]}}]}]}"#,
            "routes[0].legs[0].annotation.duration[0]",
        ),
        (
            r#"{"routes": [{"geometry": "_p~iF~ps|U_ulLnnqC", "legs": [{"annotation": {"maxspeed": [{"speed": 5, "unit": "kn"}]}}]}]}"#,
            "maxspeed[0].unit",
        ),
        (r#"{"routes": [{"geometry": {"coordinates": [[200, 1], [1, 1]]}}]}"#, "routes[0].geometry.coordinates[0]"),
        (r#"{"trip": {"units": "furlongs", "legs": []}}"#, "trip.units"),
        (
            r#"{"trip": {"legs": [{"shape": "_izlhA~rlgdF??", "maneuvers": [{"begin_shape_index": 0, "end_shape_index": 9}]}]}}"#,
            "trip.legs[0].maneuvers[0].end_shape_index",
        ),
        (
            r#"{"edges": [{"begin_shape_index": 1, "end_shape_index": 0}], "shape": "_izlhA~rlgdF??"}"#,
            "edges[0].end_shape_index",
        ),
        (r#"{"edges": [], "shape": "_izlhA~rlgdF~"}"#, "shape: an encoded polyline"),
        (r#"{"paths": [{"points": "??", "time": NaN}]}"#, "valid JSON"),
    ];
    for (text, needle) in cases {
        let err = json_err(text);
        assert!(err.starts_with("bad.json: "), "{err}");
        assert!(err.contains(needle), "{needle}: {err}");
    }
}

#[test]
fn broken_gpx_extensions_name_the_line() {
    let negative = GH_GPX.replace("<gh:time>51338</gh:time>", "<gh:time>-5</gh:time>");
    let err = parse_gpx_with_extensions(negative.as_bytes(), "g.gpx", "g").unwrap_err().to_string();
    assert!(err.starts_with("g.gpx: line 5: <gh:time>-5</gh:time>: expected"), "{err}");
    let long = OSMAND_GPX.replace("length=\"3\"", "length=\"30\"");
    let (route, extensions) = parse_gpx_with_extensions(long.as_bytes(), "o.gpx", "o").unwrap();
    let err = router_gpx(&route, &extensions).unwrap_err().to_string();
    assert!(err.contains("OsmAnd route segment 3: points within the track"), "{err}");
    let typed = OSMAND_GPX.replace("types=\"6,7,8,2\"", "types=\"6,70\"");
    let (route, extensions) = parse_gpx_with_extensions(typed.as_bytes(), "o.gpx", "o").unwrap();
    let err = router_gpx(&route, &extensions).unwrap_err().to_string();
    assert!(err.contains("type indices below 9"), "{err}");
    let bad = OSMAND_GPX.replace("segmentTime=\"41.66\"", "segmentTime=\"soon\"");
    let err = parse_gpx_with_extensions(bad.as_bytes(), "o.gpx", "o").unwrap_err().to_string();
    assert!(err.contains("segmentTime=\"soon\""), "{err}");
}

#[test]
fn combine_cuts_prioritises_and_merges() {
    fn span<T>(from: usize, to: usize, value: T) -> Span<T> {
        Span { from, to, value }
    }
    let primary = vec![span(0, 2, 50.0), span(2, 4, 50.0)];
    let fallback = vec![span(0, 6, 30.0)];
    let limits = vec![span(1, 6, 60.0)];
    let got = combine(&[primary, fallback], &limits, &[span(5, 6, "service".to_string())]);
    assert_eq!(
        got,
        vec![
            stretch(0, 1, Some(50.0), None, None),
            stretch(1, 4, Some(50.0), Some(60.0), None),
            stretch(4, 5, Some(30.0), Some(60.0), None),
            stretch(5, 6, Some(30.0), Some(60.0), Some("service")),
        ]
    );
    assert!(combine(&[], &[], &[]).is_empty());
    assert_eq!(gpx_export::maxspeed_kmh("30 mph"), Some(30.0 * KM_PER_MILE));
    assert_eq!(gpx_export::maxspeed_kmh("DE:urban"), None);
    assert_eq!(gpx_export::maxspeed_kmh("none"), None);
}

#[test]
fn files_are_recognised_by_content() {
    let dir = tempfile::tempdir().unwrap();
    let fixtures = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/router");
    for (name, format) in [
        ("graphhopper.json", RouterFormat::GraphHopperJson),
        ("osrm.json", RouterFormat::OsrmJson),
        ("valhalla_route.json", RouterFormat::ValhallaJson),
        ("graphhopper.gpx", RouterFormat::GraphHopperGpx),
        ("osmand.gpx", RouterFormat::OsmAndGpx),
    ] {
        // The extension does not matter: a route saved as .txt is still read.
        let copy = dir.path().join(format!("{name}.txt"));
        std::fs::copy(fixtures.join(name), &copy).unwrap();
        let route = load_router_file(&copy).unwrap().unwrap_or_else(|| panic!("{name}"));
        assert_eq!(route.format, format, "{name}");
        assert_eq!(route.gpx.source, copy.display().to_string());
    }
    let csv = dir.path().join("drive.csv");
    std::fs::write(&csv, "time_s,speed_kmh\n0,0\n").unwrap();
    assert!(load_router_file(&csv).unwrap().is_none());
    assert!(load_router_file(&dir.path().join("missing.json")).is_err());
}

/// Google's encoding, for synthetic inputs (the readers only decode).
fn encode(values: &[i64]) -> String {
    let mut out = String::new();
    for &v in values {
        let mut u = if v < 0 { !((v as u64) << 1) } else { (v as u64) << 1 };
        while u >= 0x20 {
            out.push(((0x20 | (u & 0x1f)) as u8 + 63) as char);
            u >>= 5;
        }
        out.push((u as u8 + 63) as char);
    }
    out
}

/// A GraphHopper response of `n` points with elevation, 1 detail interval per 100 points and
/// one instruction per 200.
fn synthetic_graphhopper(n: usize) -> String {
    let mut deltas = Vec::with_capacity(3 * n);
    for k in 0..n {
        let (lat, lon, ele) = if k == 0 { (4_830_000, 1_428_000, 26_000) } else { (9, 13, (k % 7) as i64 - 3) };
        deltas.extend([lat, lon, ele]);
    }
    let spans = |step: usize, value: &dyn Fn(usize) -> String| -> String {
        let items: Vec<String> =
            (0..n - 1).step_by(step).map(|a| format!("[{a},{},{}]", (a + step).min(n - 1), value(a / step))).collect();
        items.join(",")
    };
    let instructions: Vec<String> = (0..n - 1)
        .step_by(200)
        .map(|a| format!(r#"{{"interval":[{a},{}],"distance":{},"time":{}}}"#, (a + 200).min(n - 1), 300.0, 21_600))
        .collect();
    format!(
        r#"{{"paths":[{{"distance":{},"points":"{}","instructions":[{}],"details":{{"road_class":[{}],"max_speed":[{}],"average_speed":[{}]}}}}]}}"#,
        n as f64 * 1.5,
        encode(&deltas),
        instructions.join(","),
        spans(100, &|k| if k % 2 == 0 { "\"primary\"".into() } else { "\"residential\"".into() }),
        spans(100, &|k| if k % 3 == 0 { "null".into() } else { format!("{}", 30 + 10 * (k % 4)) }),
        spans(300, &|k| format!("{}", 25.0 + (k % 5) as f64)),
    )
}

#[test]
fn a_large_graphhopper_response_reads_in_one_go() {
    let n = 100_000;
    let text = synthetic_graphhopper(n);
    // The best of three runs (the machine is shared).
    let mut elapsed = std::time::Duration::MAX;
    let mut route = None;
    for _ in 0..3 {
        let started = std::time::Instant::now();
        route = read_router_json(text.as_bytes(), "big.json", "big").unwrap();
        elapsed = elapsed.min(started.elapsed());
    }
    let route = route.unwrap();
    eprintln!("GraphHopper JSON, {n} points, {} bytes: {:.1} ms", text.len(), elapsed.as_secs_f64() * 1e3);
    assert_planned(&route, n);
    assert_eq!(route.gpx.points[0].elevation_m, Some(260.0));
    // Cuts every 100 points (class and limit change there), none merged across.
    assert_eq!(route.stretches.len(), (n - 1).div_ceil(100));
    assert_eq!(route.stretches[0].speed_kmh, Some(25.0));
    assert!(elapsed.as_secs_f64() < 5.0, "{elapsed:?}");
}
