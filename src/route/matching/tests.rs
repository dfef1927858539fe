//! The matcher on self-made maps: a parallel road, a one-way pair, a roundabout, a gap in the
//! map, a sparse planned route on a winding road.

use super::*;
use crate::ingest::osm::{GeoBox, RoadWay};

const LAT0: f64 = 60.17;
const LON0: f64 = 24.94;

/// Local metres (east, north) -> degrees around (LAT0, LON0).
fn deg(x_m: f64, y_m: f64) -> (f64, f64) {
    (LAT0 + crate::units::m_to_deg_lat(y_m), LON0 + crate::units::m_to_deg_lon(x_m, LAT0))
}

/// A map from ways given as local-metre polylines: (highway, oneway, roundabout, points).
fn map(ways: &[(&str, Oneway, bool, Vec<(f64, f64)>)]) -> RoadMap {
    let mut m = RoadMap {
        source: "test.osm".into(),
        lat_deg: Vec::new(),
        lon_deg: Vec::new(),
        control: Vec::new(),
        ways: Vec::new(),
        file_bounds: GeoBox::empty(),
        area: GeoBox::empty(),
    };
    let node_of = |m: &mut RoadMap, x: f64, y: f64| -> u32 {
        let (la, lo) = deg(x, y);
        if let Some(k) =
            (0..m.lat_deg.len()).find(|&k| (m.lat_deg[k] - la).abs() < 1e-9 && (m.lon_deg[k] - lo).abs() < 1e-9)
        {
            return k as u32;
        }
        m.lat_deg.push(la);
        m.lon_deg.push(lo);
        m.control.push(NodeControl::None);
        m.area.include(la, lo);
        m.file_bounds.include(la, lo);
        (m.lat_deg.len() - 1) as u32
    };
    for (i, (highway, oneway, roundabout, pts)) in ways.iter().enumerate() {
        let nodes: Vec<u32> = pts.iter().map(|&(x, y)| node_of(&mut m, x, y)).collect();
        m.ways.push(RoadWay {
            id: i as i64 + 1,
            highway: highway.to_string(),
            maxspeed: None,
            oneway: *oneway,
            roundabout: *roundabout,
            name: None,
            nodes,
        });
    }
    m
}

fn line(x0: f64, x1: f64, y: f64, step: f64) -> Vec<(f64, f64)> {
    let n = ((x1 - x0).abs() / step).round() as usize;
    (0..=n).map(|k| (x0 + (x1 - x0) * k as f64 / n as f64, y)).collect()
}

/// Deterministic noise in [-a, a] (no RNG needed).
fn wobble(k: usize, a: f64) -> f64 {
    a * ((k as f64 * 1.7).sin() * 0.6 + (k as f64 * 0.37).cos() * 0.4)
}

fn run(m: &RoadMap, pts: &[(f64, f64)]) -> MatchedPath {
    let (lat, lon): (Vec<f64>, Vec<f64>) = pts.iter().map(|&(x, y)| deg(x, y)).unzip();
    let original = crate::route::cumulative_distance(&lat, &lon);
    match_points(&RoadGraph::new(m), &lat, &lon, &original, &MatchOptions::default())
}

/// Path length per way id (None = unmatched), m.
fn length_by_way(m: &RoadMap, p: &MatchedPath) -> Vec<(Option<i64>, f64)> {
    let mut out: Vec<(Option<i64>, f64)> = Vec::new();
    for k in 1..p.lat_deg.len() {
        let d = haversine_m(p.lat_deg[k - 1], p.lon_deg[k - 1], p.lat_deg[k], p.lon_deg[k]);
        let id = p.way[k].map(|w| m.ways[w as usize].id);
        match out.iter_mut().find(|e| e.0 == id) {
            Some(e) => e.1 += d,
            None => out.push((id, d)),
        }
    }
    out
}

fn share_on(m: &RoadMap, p: &MatchedPath, id: i64) -> f64 {
    let by = length_by_way(m, p);
    let total: f64 = by.iter().map(|e| e.1).sum();
    by.iter().filter(|e| e.0 == Some(id)).map(|e| e.1).sum::<f64>() / total
}

#[test]
fn a_parallel_road_40_m_away_does_not_steal_a_noisy_track() {
    // Way 1: the road driven (y = 0). Way 2: a street 40 m north, linked every 500 m (ways 3..).
    let mut ways = vec![
        ("primary", Oneway::Both, false, line(0.0, 2000.0, 0.0, 50.0)),
        ("residential", Oneway::Both, false, line(0.0, 2000.0, 40.0, 50.0)),
    ];
    for x in [0.0, 500.0, 1000.0, 1500.0, 2000.0] {
        ways.push(("service", Oneway::Both, false, vec![(x, 0.0), (x, 40.0)]));
    }
    let m = map(&ways);
    // 1 Hz at 14 m/s with noise up to 17 m towards the parallel street (more than halfway at
    // some fixes once the tails add up: 0.6 + 0.4 of 17 m, the worst fix at 20 m is placed below).
    let mut pts: Vec<(f64, f64)> = (0..=140).map(|k| (k as f64 * 14.0, 8.0 + wobble(k, 12.0))).collect();
    pts[60].1 = 22.0; // one fix nearer the parallel street than the road
    let p = run(&m, &pts);
    let share = share_on(&m, &p, 1);
    assert!(share > 0.97, "share on the driven road {share:.3}: {:?}", length_by_way(&m, &p));
    assert_eq!(p.chains, 1);
}

#[test]
fn a_sparse_planned_route_gets_the_road_length_of_a_winding_road() {
    // A winding road: a sine of amplitude 60 m and wavelength 400 m over 2 km, vertices every 10 m.
    let road: Vec<(f64, f64)> =
        (0..=200).map(|k| (k as f64 * 10.0, 60.0 * (k as f64 * 10.0 * std::f64::consts::TAU / 400.0).sin())).collect();
    let road_length: f64 =
        road.windows(2).map(|w| ((w[1].0 - w[0].0).powi(2) + (w[1].1 - w[0].1).powi(2)).sqrt()).sum();
    let m = map(&[("secondary", Oneway::Both, false, road.clone())]);
    // Route points every 30th vertex (300 m apart along x): the straight lines cut the bends.
    let pts: Vec<(f64, f64)> = road.iter().step_by(30).copied().chain(std::iter::once(road[200])).collect();
    let straight: f64 = pts.windows(2).map(|w| ((w[1].0 - w[0].0).powi(2) + (w[1].1 - w[0].1).powi(2)).sqrt()).sum();
    let p = run(&m, &pts);
    let matched = crate::route::cumulative_distance(&p.lat_deg, &p.lon_deg).last().copied().unwrap();
    assert!(straight < 0.9 * road_length, "the test's points must cut the bends: {straight} vs {road_length}");
    assert!((matched / road_length - 1.0).abs() < 0.01, "matched {matched:.1} m, road {road_length:.1} m");
    assert!(p.way.iter().skip(1).all(|w| w.is_some()));
}

#[test]
fn a_one_way_pair_matches_the_carriageway_of_the_direction_driven() {
    // A dual carriageway: way 1 eastbound at y = +15, way 2 westbound at y = -15 (both one-way,
    // drawn in their driving direction).
    let east = line(0.0, 1500.0, 15.0, 50.0);
    let mut west = line(0.0, 1500.0, -15.0, 50.0);
    west.reverse();
    let m = map(&[("trunk", Oneway::Forward, false, east), ("trunk", Oneway::Forward, false, west)]);
    // Driving east down the middle, wobbling 5 m either way.
    let pts: Vec<(f64, f64)> = (0..=50).map(|k| (k as f64 * 30.0, wobble(k, 5.0))).collect();
    let p = run(&m, &pts);
    assert!(share_on(&m, &p, 1) > 0.97, "{:?}", length_by_way(&m, &p));
    // Driving west: the other carriageway.
    let back: Vec<(f64, f64)> = pts.iter().rev().copied().collect();
    let p = run(&m, &back);
    assert!(share_on(&m, &p, 2) > 0.97, "{:?}", length_by_way(&m, &p));
}

#[test]
fn a_roundabout_is_driven_in_its_direction_and_gives_its_radius() {
    // Arms west (x < -20) and east (x > 20), a roundabout of radius 20 m drawn
    // counter-clockwise from the west entry (right-hand traffic).
    let r = 20.0;
    let circle: Vec<(f64, f64)> = (0..=24)
        .map(|k| {
            let a = std::f64::consts::PI + k as f64 * std::f64::consts::TAU / 24.0;
            if k == 24 { (-r, 0.0) } else { (r * a.cos(), r * a.sin()) }
        })
        .collect();
    let m = map(&[
        ("primary", Oneway::Both, false, line(-300.0, -r, 0.0, 20.0)),
        ("primary", Oneway::Forward, true, circle),
        ("primary", Oneway::Both, false, line(r, 300.0, 0.0, 20.0)),
    ]);
    // A planned route from west to east with points 100 m apart, straight through the middle.
    let pts: Vec<(f64, f64)> = (0..=6).map(|k| (-300.0 + k as f64 * 100.0, 0.0)).collect();
    let p = run(&m, &pts);
    let by = length_by_way(&m, &p);
    let on_circle = by.iter().find(|e| e.0 == Some(2)).map(|e| e.1).unwrap_or(0.0);
    // Counter-clockwise from the west point to the east point: half the circle (via the south,
    // y < 0), about pi x 20 = 62.8 m (a 24-gon: 62.6 m).
    assert!((on_circle - std::f64::consts::PI * r).abs() < 2.0, "{by:?}");
    let south =
        (0..p.lat_deg.len()).any(|k| p.way[k] == Some(1) && p.lat_deg[k] < LAT0 - crate::units::m_to_deg_lat(10.0));
    assert!(south, "counter-clockwise from the west entry passes south of the centre");
}

#[test]
fn a_gap_in_the_map_is_kept_as_driven_and_counted() {
    let m = map(&[
        ("primary", Oneway::Both, false, line(0.0, 1000.0, 0.0, 50.0)),
        ("primary", Oneway::Both, false, line(2000.0, 3000.0, 0.0, 50.0)),
    ]);
    let pts: Vec<(f64, f64)> = (0..=150).map(|k| (k as f64 * 20.0, 3.0)).collect();
    let p = run(&m, &pts);
    let unmatched: f64 = length_by_way(&m, &p).iter().filter(|e| e.0.is_none()).map(|e| e.1).sum();
    // The road ends at 1000 and 2000 m; fixes within the 50 m radius still match its end.
    assert!((880.0..=1020.0).contains(&unmatched), "unmatched {unmatched:.0} m");
    assert_eq!(p.chains, 2);
    assert!(p.points_with_roads < p.points);
}

#[test]
fn a_route_with_no_road_near_it_matches_nothing() {
    let m = map(&[("primary", Oneway::Both, false, line(0.0, 1000.0, 0.0, 50.0))]);
    let pts: Vec<(f64, f64)> = (0..=10).map(|k| (k as f64 * 100.0, 500.0)).collect();
    let p = run(&m, &pts);
    assert_eq!(p.points_with_roads, 0);
    assert!(p.way.iter().all(Option::is_none));
    assert_eq!(p.lat_deg.len(), pts.len());
}
