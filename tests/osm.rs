//! Road speeds from maps (issue 33): `--osm` on self-made `.osm` maps (a motorway, signals, a
//! map beside the route, a gap) and on the real Helsinki extract (ignored pass).
//! Map data of the Helsinki extract © OpenStreetMap contributors (ODbL 1.0).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::util::{assert_bad_input, reference, run, stderr};

const LAT0: f64 = 47.50;
const LON0: f64 = 9.70;

fn deg(x_m: f64, y_m: f64) -> (f64, f64) {
    (LAT0 + routes2report::units::m_to_deg_lat(y_m), LON0 + routes2report::units::m_to_deg_lon(x_m, LAT0))
}

/// An `.osm` XML map of ways given in local metres: (highway, tags, points); `signals` are
/// positions (m) tagged `highway=traffic_signals` that lie on the first way.
fn write_map(path: &Path, ways: &[(&str, &[(&str, &str)], Vec<(f64, f64)>)], signals: &[(f64, f64)]) {
    let mut xml = String::from("<?xml version='1.0' encoding='UTF-8'?>\n<osm version='0.6' generator='test'>\n");
    let mut id = 0i64;
    let mut way_nodes: Vec<Vec<i64>> = Vec::new();
    for (_, _, pts) in ways {
        let mut ids = Vec::new();
        for &(x, y) in pts {
            id += 1;
            let (lat, lon) = deg(x, y);
            let signal = signals.iter().any(|s| (s.0 - x).abs() < 1e-6 && (s.1 - y).abs() < 1e-6);
            if signal {
                let _ = writeln!(
                    xml,
                    "<node id='{id}' lat='{lat:.8}' lon='{lon:.8}'><tag k='highway' v='traffic_signals'/></node>"
                );
            } else {
                let _ = writeln!(xml, "<node id='{id}' lat='{lat:.8}' lon='{lon:.8}'/>");
            }
            ids.push(id);
        }
        way_nodes.push(ids);
    }
    for (k, ((highway, tags, _), ids)) in ways.iter().zip(&way_nodes).enumerate() {
        let _ = writeln!(xml, "<way id='{}'>", k + 1);
        for n in ids {
            let _ = writeln!(xml, "<nd ref='{n}'/>");
        }
        let _ = writeln!(xml, "<tag k='highway' v='{highway}'/>");
        for (key, value) in tags.iter() {
            let _ = writeln!(xml, "<tag k='{key}' v='{value}'/>");
        }
        xml.push_str("</way>\n");
    }
    xml.push_str("</osm>\n");
    std::fs::write(path, xml).unwrap();
}

/// A planned GPX route through local-metre points (offset `dy` m from the road).
fn write_route(path: &Path, pts: &[(f64, f64)]) {
    let mut gpx = String::from(
        "<?xml version='1.0'?>\n<gpx version='1.1' creator='test' xmlns='http://www.topografix.com/GPX/1/1'><rte><name>test</name>\n",
    );
    for &(x, y) in pts {
        let (lat, lon) = deg(x, y);
        let _ = writeln!(gpx, "<rtept lat='{lat:.8}' lon='{lon:.8}'/>");
    }
    gpx.push_str("</rte></gpx>\n");
    std::fs::write(path, gpx).unwrap();
}

fn line(x0: f64, x1: f64, y: f64, step: f64) -> Vec<(f64, f64)> {
    let n = ((x1 - x0).abs() / step).round() as usize;
    (0..=n).map(|k| (x0 + (x1 - x0) * k as f64 / n as f64, y)).collect()
}

/// The profile CSV's rows: (time s, speed km/h, distance m, class, limit km/h).
fn profile_rows(csv: &Path) -> Vec<(f64, f64, f64, String, Option<f64>)> {
    let text = std::fs::read_to_string(csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("time_s,speed_kmh,distance_m,grade,street_class,speed_limit_kmh"));
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[0].parse().unwrap(), f[1].parse().unwrap(), f[2].parse().unwrap(), f[4].to_string(), f[5].parse().ok())
        })
        .collect()
}

fn profile_of(dir: &Path, route: &Path, map: &Path, extra: &[&str]) -> Vec<(f64, f64, f64, String, Option<f64>)> {
    let out = dir.join("p.csv");
    let mut args =
        vec!["profile", route.to_str().unwrap(), "--osm", map.to_str().unwrap(), "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let o = run(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    profile_rows(&out)
}

#[test]
fn a_planned_route_over_a_motorway_is_driven_near_its_limit() {
    let dir = tempfile::tempdir().unwrap();
    let map = dir.path().join("m.osm");
    // 6 km of motorway (posted 120) between two 300 m residential streets (untagged: 50 in Austria).
    write_map(
        &map,
        &[
            ("residential", &[], line(-300.0, 0.0, 0.0, 50.0)),
            ("motorway", &[("maxspeed", "120")], line(0.0, 6000.0, 0.0, 100.0)),
            ("residential", &[], line(6000.0, 6300.0, 0.0, 50.0)),
        ],
        &[],
    );
    let route = dir.path().join("r.gpx");
    write_route(&route, &line(-300.0, 6300.0, 6.0, 400.0));
    let rows = profile_of(dir.path(), &route, &map, &[]);
    let on = |class: &str| rows.iter().filter(|r| r.3 == class).count() as f64 / rows.len() as f64;
    let max = rows.iter().map(|r| r.1).fold(0.0, f64::max);
    let (dist, time) = (rows.last().unwrap().2, rows.last().unwrap().0);
    assert!(max > 119.0 && max <= 120.001, "max {max} km/h");
    assert!(on("highway") > 0.7, "highway share of samples {}", on("highway"));
    assert!(rows.iter().filter(|r| r.3 == "highway").all(|r| r.4 == Some(120.0)));
    assert!(rows.iter().filter(|r| r.3 == "small").all(|r| r.4 == Some(50.0)), "Austria's urban default");
    assert!((dist - 6600.0).abs() < 66.0, "length {dist} m against the road's 6600 m");
    assert!(dist / time * 3.6 > 90.0, "average {} km/h", dist / time * 3.6);
    // The user's own speed for the class wins.
    let rows = profile_of(dir.path(), &route, &map, &["--class-speed", "highway=100"]);
    let max = rows.iter().map(|r| r.1).fold(0.0, f64::max);
    assert!((max - 100.0).abs() < 0.01, "max {max} km/h");
    // P1 keeps the thesis's class speeds on the map's classes (highway 80 km/h in Table 9).
    let rows = profile_of(dir.path(), &route, &map, &["--profile", "p1"]);
    let max = rows.iter().map(|r| r.1).fold(0.0, f64::max);
    assert!(max < 80.01 && max > 79.0, "p1 max {max} km/h");
}

#[test]
fn traffic_signals_on_the_path_stop_the_map_profile_at_the_stated_rate() {
    let dir = tempfile::tempdir().unwrap();
    let map = dir.path().join("m.osm");
    // A 4 km primary road (maxspeed 50) with signals every 500 m.
    let signals: Vec<(f64, f64)> = (1..8).map(|k| (k as f64 * 500.0, 0.0)).collect();
    write_map(&map, &[("primary", &[("maxspeed", "50")], line(0.0, 4000.0, 0.0, 100.0))], &signals);
    let route = dir.path().join("r.gpx");
    write_route(&route, &line(0.0, 4000.0, 3.0, 250.0));
    let mut stops = 0usize;
    for seed in 1..=20 {
        let rows = profile_of(dir.path(), &route, &map, &["--seed", &seed.to_string()]);
        // A stop: a standstill away from the ends.
        let mut standing = false;
        for r in &rows {
            let stopped = r.1 < 0.01 && r.2 > 50.0 && r.2 < 3950.0;
            if stopped && !standing {
                stops += 1;
            }
            standing = stopped;
        }
    }
    // 20 runs x 7 signals x 0.5 = 70 expected; binomial sd 5.9 (waits of 0 s don't show: a few).
    assert!((45..=90).contains(&stops), "{stops} stops at 140 signal passes");
}

#[test]
fn a_map_that_does_not_cover_the_route_is_refused_naming_its_bounds() {
    let dir = tempfile::tempdir().unwrap();
    let map = dir.path().join("m.osm");
    write_map(&map, &[("primary", &[], line(0.0, 1000.0, 0.0, 100.0))], &[]);
    let route = dir.path().join("far.gpx");
    write_route(&route, &line(50_000.0, 52_000.0, 0.0, 200.0));
    let o = run(&[
        "profile",
        route.to_str().unwrap(),
        "--osm",
        map.to_str().unwrap(),
        "--out",
        dir.path().join("p.csv").to_str().unwrap(),
    ]);
    assert_bad_input(&o, &["m.osm", "the map covers lat 47.5000"]);
    assert!(!dir.path().join("p.csv").exists());
}

#[test]
fn a_partly_covered_route_is_warned_with_its_share_and_the_rest_keeps_the_default_class() {
    let dir = tempfile::tempdir().unwrap();
    let map = dir.path().join("m.osm");
    write_map(&map, &[("motorway", &[("maxspeed", "100")], line(0.0, 2000.0, 0.0, 100.0))], &[]);
    let route = dir.path().join("r.gpx");
    write_route(&route, &line(0.0, 4000.0, 0.0, 200.0));
    let out = dir.path().join("p.csv");
    let o = run(&["profile", route.to_str().unwrap(), "--osm", map.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("the map covers 5") || err.contains("the map covers 4"), "{err}");
    let rows = profile_rows(&out);
    let main = rows.iter().filter(|r| r.3 == "main").count() as f64 / rows.len() as f64;
    assert!(main > 0.3, "unmatched half keeps the default class main: {main}");
    assert!(rows.iter().filter(|r| r.3 == "main").all(|r| r.4.is_none()));
}

#[test]
fn files_that_are_not_maps_are_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let route = dir.path().join("r.gpx");
    write_route(&route, &line(0.0, 1000.0, 0.0, 200.0));
    let junk = dir.path().join("junk.osm.pbf");
    std::fs::write(&junk, [0x00, 0x00, 0x00, 0x0d, 0x0a, 0x09, b'O', b'S', b'M', 0xff, 0xff, 0x7f, 0x00, 0x01])
        .unwrap();
    let o = run(&[
        "profile",
        route.to_str().unwrap(),
        "--osm",
        junk.to_str().unwrap(),
        "--out",
        dir.path().join("p.csv").to_str().unwrap(),
    ]);
    assert_bad_input(&o, &["junk.osm.pbf", "OpenStreetMap PBF"]);
    // A blob header claiming a 2 GiB blob in a 130-byte file: refused, nothing allocated for it.
    let huge = dir.path().join("huge.osm.pbf");
    let mut bytes = vec![0, 0, 0, 15, 0x0a, 0x07];
    bytes.extend_from_slice(b"OSMData");
    bytes.extend_from_slice(&[0x18, 0xff, 0xff, 0xff, 0xff, 0x07]);
    bytes.extend_from_slice(&[0u8; 110]);
    std::fs::write(&huge, &bytes).unwrap();
    let o = run(&["profile", route.to_str().unwrap(), "--osm", huge.to_str().unwrap(), "--out", dir.path().join("p.csv").to_str().unwrap()]);
    assert_bad_input(&o, &["huge.osm.pbf", "OpenStreetMap PBF"]);
    let xml = dir.path().join("broken.osm");
    std::fs::write(&xml, "<osm><node id='1' lat='x' lon='2'/></osm>").unwrap();
    let o = run(&[
        "profile",
        route.to_str().unwrap(),
        "--osm",
        xml.to_str().unwrap(),
        "--out",
        dir.path().join("p.csv").to_str().unwrap(),
    ]);
    assert_bad_input(&o, &["broken.osm", "a number in attribute lat"]);
    let o = run(&[
        "profile",
        route.to_str().unwrap(),
        "--class-speed",
        "highway=fast",
        "--out",
        dir.path().join("p.csv").to_str().unwrap(),
    ]);
    assert_bad_input(&o, &["--class-speed", "CLASS=KMH"]);
    let o = run(&[
        "profile",
        route.to_str().unwrap(),
        "--profile",
        "map",
        "--out",
        dir.path().join("p.csv").to_str().unwrap(),
    ]);
    assert_bad_input(&o, &["--profile map", "--osm"]);
}

#[test]
fn results_and_page_say_where_the_speeds_came_from() {
    let dir = tempfile::tempdir().unwrap();
    let map = dir.path().join("m.osm");
    write_map(&map, &[("primary", &[("maxspeed", "60")], line(0.0, 3000.0, 0.0, 100.0))], &[]);
    let route = dir.path().join("r.gpx");
    write_route(&route, &line(0.0, 3000.0, 4.0, 300.0));
    let out = dir.path().join("rep");
    let o = run(&[
        route.to_str().unwrap(),
        "--osm",
        map.to_str().unwrap(),
        "--vehicle",
        "leaf-ze0",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut csv = csv::Reader::from_path(out.join("r/results.csv")).unwrap();
    let header = csv.headers().unwrap().clone();
    let col = header.iter().position(|h| h == "speed_source").expect("speed_source column");
    let profile = header.iter().position(|h| h == "profile").unwrap();
    let mut rows = 0;
    for row in csv.records() {
        let row = row.unwrap();
        assert_eq!(&row[col], "map", "{row:?}");
        assert_eq!(&row[profile], "map");
        rows += 1;
    }
    assert!(rows >= 2);
    let page = std::fs::read_to_string(out.join("r/index.html")).unwrap();
    assert!(page.contains("© OpenStreetMap contributors"), "attribution on the page");
    assert!(page.contains("posted limits") || page.contains("posted limit"), "holds-for names the source");
}

/// Share of the route's length (sampled every 10 m) whose class is the class of the nearest
/// segment of the true path.
fn class_agreement(route: &routes2report::route::Route, truth: &[(f64, f64, f64, f64, &'static str)]) -> f64 {
    let cos = route.lat_deg[0].to_radians().cos();
    let k = routes2report::units::EARTH_RADIUS_M.to_radians();
    let xy = |lat: f64, lon: f64| (lon * cos * k, lat * k);
    let (mut agree, mut total) = (0usize, 0usize);
    let length = route.length_m();
    let mut s = 5.0;
    let mut seg = 0usize;
    while s < length {
        while seg + 2 < route.distance_m.len() && route.distance_m[seg + 1] < s {
            seg += 1;
        }
        let (d0, d1) = (route.distance_m[seg], route.distance_m[seg + 1]);
        let w = if d1 > d0 { ((s - d0) / (d1 - d0)).clamp(0.0, 1.0) } else { 0.0 };
        let p = xy(
            route.lat_deg[seg] + w * (route.lat_deg[seg + 1] - route.lat_deg[seg]),
            route.lon_deg[seg] + w * (route.lon_deg[seg + 1] - route.lon_deg[seg]),
        );
        let class =
            route.classes.iter().find(|c| s >= c.start_m && s <= c.end_m).map(|c| c.class.as_str()).unwrap_or("");
        let nearest = truth
            .iter()
            .map(|t| {
                let (a, b) = (xy(t.0, t.1), xy(t.2, t.3));
                let (dx, dy) = (b.0 - a.0, b.1 - a.1);
                let l2 = dx * dx + dy * dy;
                let u = if l2 > 0.0 { (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / l2).clamp(0.0, 1.0) } else { 0.0 };
                ((a.0 + u * dx - p.0).hypot(a.1 + u * dy - p.1), t.4)
            })
            .min_by(|x, y| x.0.total_cmp(&y.0))
            .map(|t| t.1)
            .unwrap_or("");
        agree += usize::from(class == nearest);
        total += 1;
        s += 10.0;
    }
    agree as f64 / total.max(1) as f64
}

fn load(path: &Path, map: &Path) -> routes2report::drive::LoadedInput {
    let options = routes2report::drive::DriveOptions { osm: Some(map.to_path_buf()), ..Default::default() };
    routes2report::drive::load(path, &options).unwrap()
}

#[test]
#[ignore = "needs ../shared/reference"]
fn helsinki_routes_and_phone_recordings_get_the_classes_of_the_roads_they_follow() {
    let map_path: PathBuf = reference("osm/Helsinki.osm.pbf");
    let dir = tempfile::tempdir().unwrap();
    let mut area = routes2report::ingest::osm::GeoBox::empty();
    area.include(60.1642, 24.9352);
    area.include(60.1791, 24.9534);
    let map = routes2report::ingest::osm::read_road_map(&map_path, &area.grown(2000.0)).unwrap();
    assert!(map.ways.len() > 500, "{} drivable ways", map.ways.len());
    let pairs = [
        ((60.1655, 24.9380), (60.1775, 24.9510)),
        ((60.1770, 24.9400), (60.1660, 24.9500)),
        ((60.1700, 24.9380), (60.1690, 24.9510)),
        ((60.1760, 24.9480), (60.1670, 24.9400)),
        ((60.1650, 24.9460), (60.1785, 24.9420)),
    ];
    for (i, (a, b)) in pairs.iter().enumerate() {
        let drive =
            routes2report::route::map_roads::test_drive(&map, *a, *b, 150.0, i as u64 + 1).expect("a road path");
        let planned = dir.path().join(format!("planned{i}.gpx"));
        let phone = dir.path().join(format!("phone{i}.gpx"));
        std::fs::write(&planned, &drive.planned_gpx).unwrap();
        std::fs::write(&phone, &drive.phone_gpx).unwrap();
        // Route points 150 m apart, and 400 m apart (sparse: the road between them is found).
        let sparse = routes2report::route::map_roads::test_drive(&map, *a, *b, 400.0, 1).unwrap();
        let sparse_path = dir.path().join(format!("sparse{i}.gpx"));
        std::fs::write(&sparse_path, &sparse.planned_gpx).unwrap();
        for path in [&planned, &sparse_path] {
            let input = load(path, &map_path);
            let route = &input.routes[0];
            let agreement = class_agreement(route, &drive.truth);
            let length_error = route.length_m() / drive.length_m - 1.0;
            eprintln!(
                "pair {i}: planned agreement {agreement:.3}, length {:.0} m vs {:.0} m",
                route.length_m(),
                drive.length_m
            );
            assert!(agreement >= 0.90, "planned route {i}: classes agree on {agreement:.3}");
            assert!(length_error.abs() < 0.03, "planned route {i}: length off by {:.1} %", length_error * 100.0);
            assert!(
                input.drives.iter().any(|d| d.profile.as_deref() == Some("map")),
                "an untimed route drives profile map"
            );
        }
        let input = load(&phone, &map_path);
        let agreement = class_agreement(&input.routes[0], &drive.truth);
        eprintln!("pair {i}: phone agreement {agreement:.3}");
        assert!(agreement >= 0.85, "phone recording {i}: classes agree on {agreement:.3}");
    }
    // The whole command on the extract and a 2 km route (timed in the README, not here).
    let o = run(&[
        dir.path().join("planned0.gpx").to_str().unwrap(),
        "--osm",
        map_path.to_str().unwrap(),
        "--out",
        dir.path().join("rep").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // A truncated copy of the real file is refused naming it.
    let bytes = std::fs::read(&map_path).unwrap();
    let cut = dir.path().join("cut.osm.pbf");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let o = run(&[
        "profile",
        dir.path().join("planned0.gpx").to_str().unwrap(),
        "--osm",
        cut.to_str().unwrap(),
        "--out",
        dir.path().join("p.csv").to_str().unwrap(),
    ]);
    assert_bad_input(&o, &["cut.osm.pbf", "OpenStreetMap PBF"]);
}

#[test]
fn the_profile_as_a_gpx_track_shows_class_and_limit_and_reads_back_to_the_same_drive() {
    let dir = tempfile::tempdir().unwrap();
    let map = dir.path().join("m.osm");
    write_map(
        &map,
        &[
            ("motorway", &[("maxspeed", "110")], line(0.0, 3000.0, 0.0, 100.0)),
            ("secondary", &[("maxspeed", "60")], line(3000.0, 4000.0, 0.0, 100.0)),
        ],
        &[],
    );
    let route = dir.path().join("r.gpx");
    write_route(&route, &line(0.0, 4000.0, 5.0, 300.0));
    let gpx = dir.path().join("p.gpx");
    let o = run(&["profile", route.to_str().unwrap(), "--osm", map.to_str().unwrap(), "--out", gpx.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&gpx).unwrap();
    assert!(text.contains("<type>highway</type>") && text.contains("<type>main</type>"), "classes per point");
    assert!(text.contains("<cmt>speed_limit_kmh=110</cmt>") && text.contains("<cmt>speed_limit_kmh=60</cmt>"));
    let csv = dir.path().join("p.csv");
    let o = run(&["profile", route.to_str().unwrap(), "--osm", map.to_str().unwrap(), "--out", csv.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let synthetic = profile_rows(&csv);
    // Read back by the project's own reader: a timed track, driven at its recorded speed.
    let back = dir.path().join("back.csv");
    let o = run(&["profile", gpx.to_str().unwrap(), "--out", back.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&back).unwrap();
    let last: Vec<f64> = text.lines().last().unwrap().split(',').take(3).map(|v| v.parse().unwrap()).collect();
    let (t, d) = (synthetic.last().unwrap().0, synthetic.last().unwrap().2);
    assert!((last[0] - t).abs() <= 1.0, "duration {} s against {t} s", last[0]);
    assert!((last[2] / d - 1.0).abs() < 0.02, "distance {} m against {d} m", last[2]);
}

#[test]
fn router_files_of_the_five_kinds_drive_their_own_speeds() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["graphhopper.gpx", "graphhopper.json", "osmand.gpx", "osrm.json", "valhalla_route.json", "valhalla_trace_attributes.json"] {
        let file = crate::util::root().join("fixtures/router").join(name);
        let out = dir.path().join(format!("{name}.csv"));
        let o = run(&["profile", file.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        let text = crate::util::stdout(&o);
        assert!(text.contains("profile: router"), "{name}: the router's speeds by default: {text}");
        let rows = profile_rows(&out);
        let max = rows.iter().map(|r| r.1).fold(0.0, f64::max);
        assert!(max > 15.0 && max < 131.0, "{name}: max {max} km/h");
        // p1 on the same file keeps the thesis's class speeds (at most 80 km/h, Table 9).
        let o = run(&["profile", file.to_str().unwrap(), "--profile", "p1", "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
    }
    let report = dir.path().join("rep");
    let o = run(&["fixtures/router/osrm.json", "--vehicle", "leaf-ze0", "--out", report.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut csv = csv::Reader::from_path(report.join("osrm/results.csv")).unwrap();
    let col = csv.headers().unwrap().iter().position(|h| h == "speed_source").unwrap();
    assert!(csv.records().all(|r| &r.unwrap()[col] == "router"));
    let junk = dir.path().join("other.json");
    std::fs::write(&junk, r#"{"type": "FeatureCollection", "features": []}"#).unwrap();
    let o = run(&["profile", junk.to_str().unwrap(), "--out", dir.path().join("x.csv").to_str().unwrap()]);
    assert_bad_input(&o, &["other.json", "a router's route response"]);
}

#[test]
fn a_portfolio_matches_its_routes_to_the_manifests_map() {
    let dir = tempfile::tempdir().unwrap();
    write_map(&dir.path().join("m.osm"), &[("motorway", &[("maxspeed", "100")], line(0.0, 3000.0, 0.0, 100.0))], &[]);
    write_route(&dir.path().join("r.gpx"), &line(0.0, 3000.0, 4.0, 300.0));
    std::fs::write(
        dir.path().join("portfolio.toml"),
        "routes = [\"r.gpx\"]\nvehicles = [\"leaf-ze0\"]\nprofiles = [\"map\", \"p1\"]\nosm = \"m.osm\"\nreports = false\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = run(&["portfolio", dir.path().join("portfolio.toml").to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut csv = csv::Reader::from_path(out.join("results.csv")).unwrap();
    let h = csv.headers().unwrap().clone();
    let (src, prof) = (h.iter().position(|x| x == "speed_source").unwrap(), h.iter().position(|x| x == "profile").unwrap());
    let rows: Vec<(String, String)> = csv.records().map(|r| r.unwrap()).map(|r| (r[prof].to_string(), r[src].to_string())).collect();
    assert!(rows.contains(&("map".into(), "map".into())), "{rows:?}");
    assert!(rows.contains(&("p1".into(), "thesis classes".into())), "{rows:?}");
}
