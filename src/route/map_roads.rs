//! A route on a map (issue 33): match a drive's points to an OpenStreetMap road map and turn the
//! matched path into [`RoadInfo`] (street class, posted limit and controls per stretch).
//!
//! - A planned route (no timestamps) is replaced by the matched road path, so its length is
//!   the road's, not the straight lines' between route points; heights are carried over from
//!   the input by distance.
//! - A recording keeps its own geometry (its recorded speed and the filters work on the fixes);
//!   the road facts are placed at the input's distances.

use crate::ingest::GpxRoute;
use crate::ingest::osm::{NodeControl, RoadMap};

use super::matching::{MatchOptions, MatchedPath, RoadGraph, match_points};
use super::roads::{
    Control, LimitSource, RoadControl, RoadInfo, RoadSource, RoadStretch, default_limit, parse_maxspeed,
    street_class_of_highway,
};

/// Controls of one kind closer than this are one control (the nodes of one junction), m.
pub const CONTROL_MERGE_M: f64 = 30.0;

/// The matched path of a drive with the facts of the roads it uses.
pub struct MapMatch {
    pub path: MatchedPath,
    /// Cumulative length of the path, m.
    pub path_m: Vec<f64>,
}

/// Matches the drive's points to the map.
pub fn match_drive(graph: &RoadGraph<'_>, gpx: &GpxRoute, options: &MatchOptions) -> MapMatch {
    let lat: Vec<f64> = gpx.points.iter().map(|p| p.lat_deg).collect();
    let lon: Vec<f64> = gpx.points.iter().map(|p| p.lon_deg).collect();
    let original = super::cumulative_distance(&lat, &lon);
    let path = match_points(graph, &lat, &lon, &original, options);
    let path_m = super::cumulative_distance(&path.lat_deg, &path.lon_deg);
    MapMatch { path, path_m }
}

/// The planned route as its matched road path: one point per path vertex, heights interpolated
/// from the input over its distance, no times.
pub fn matched_route(gpx: &GpxRoute, matched: &MapMatch) -> GpxRoute {
    let lat: Vec<f64> = gpx.points.iter().map(|p| p.lat_deg).collect();
    let lon: Vec<f64> = gpx.points.iter().map(|p| p.lon_deg).collect();
    let original = super::cumulative_distance(&lat, &lon);
    let mut out = gpx.clone();
    out.points.clear();
    out.segment_starts = vec![0];
    let mut hint = 0usize;
    let part = gpx.points.first().map(|p| p.part).unwrap_or(0);
    for k in 0..matched.path.lat_deg.len() {
        let d = matched.path.original_m[k];
        let elevation_m = elevation_at(gpx, &original, d, &mut hint);
        out.points.push(crate::ingest::GpxPoint {
            lat_deg: matched.path.lat_deg[k],
            lon_deg: matched.path.lon_deg[k],
            elevation_m,
            unix_time_s: None,
            speed_mps: None,
            part,
        });
    }
    for p in out.parts.iter_mut() {
        p.first_point = 0;
    }
    out
}

/// Height of the input at distance `d` (linear between the neighbouring points that have one).
fn elevation_at(gpx: &GpxRoute, original: &[f64], d: f64, hint: &mut usize) -> Option<f64> {
    let n = original.len();
    while *hint + 1 < n && original[*hint + 1] < d {
        *hint += 1;
    }
    let a = gpx.points.get(*hint)?;
    let b = gpx.points.get((*hint + 1).min(n - 1))?;
    match (a.elevation_m, b.elevation_m) {
        (Some(ea), Some(eb)) => {
            let span = original[(*hint + 1).min(n - 1)] - original[*hint];
            let w = if span > 0.0 { ((d - original[*hint]) / span).clamp(0.0, 1.0) } else { 0.0 };
            Some(ea + w * (eb - ea))
        }
        (ea, eb) => ea.or(eb),
    }
}

/// The road facts of the matched path at route distances `basis_m` (one per path vertex: the
/// path's own length for a planned route, the input's distance for a recording).
pub fn road_info(matched: &MapMatch, map: &RoadMap, basis_m: &[f64], country: Option<&str>) -> RoadInfo {
    let path = &matched.path;
    let mut stretches = Vec::with_capacity(path.way.len());
    let mut unmatched_m = 0.0;
    for k in 1..path.way.len().min(basis_m.len()) {
        let (start_m, end_m) = (basis_m[k - 1], basis_m[k]);
        let Some(w) = path.way[k] else {
            unmatched_m += end_m - start_m;
            stretches.push(RoadStretch::unmatched(start_m, end_m));
            continue;
        };
        let way = &map.ways[w as usize];
        let (limit_kmh, limit_source) = match way.maxspeed.as_deref().and_then(|v| parse_maxspeed(v, country)) {
            Some((kmh, source)) => (kmh, source),
            None => (default_limit(country, &way.highway), LimitSource::NationalDefault),
        };
        stretches.push(RoadStretch {
            start_m,
            end_m,
            class: Some(street_class_of_highway(&way.highway)),
            road_type: Some(way.highway.clone()),
            limit_kmh: Some(limit_kmh),
            limit_source: Some(limit_source),
            router_speed_kmh: None,
        });
    }
    let mut controls: Vec<RoadControl> = Vec::new();
    let length = basis_m.last().copied().unwrap_or(0.0);
    for &(vertex, control) in &path.controls {
        let Some(&distance_m) = basis_m.get(vertex) else { continue };
        let control = match control {
            NodeControl::TrafficSignals => Control::TrafficSignals,
            NodeControl::Stop => Control::Stop,
            NodeControl::GiveWay => Control::GiveWay,
            NodeControl::None => continue,
        };
        // Not at the very start or finish (the drive starts and ends standing anyway).
        if distance_m < 10.0 || distance_m > length - 10.0 {
            continue;
        }
        if controls
            .iter()
            .rev()
            .take(4)
            .any(|c| c.control == control && (distance_m - c.distance_m).abs() < CONTROL_MERGE_M)
        {
            continue;
        }
        controls.push(RoadControl { distance_m, control });
    }
    controls.sort_by(|a, b| a.distance_m.total_cmp(&b.distance_m));
    let mut info = RoadInfo {
        source: RoadSource::Map(map.source.clone()),
        stretches,
        controls,
        unmatched_m,
        country: country.map(str::to_string).unwrap_or_else(|| "other".to_string()),
    };
    info.merge_adjacent();
    info
}

/// A drive made on a map for tests and benchmarks: the shortest road path between two points
/// as a planned route (a point every `spacing_m`) and as a 1 Hz phone-style recording (12 m/s,
/// AR(1) position noise of 6 m with correlation 0.9 between fixes, seeded), with the truth.
pub struct TestDrive {
    pub planned_gpx: String,
    pub phone_gpx: String,
    /// The road path's length, m.
    pub length_m: f64,
    /// Street class lengths of the path, m.
    pub class_lengths_m: Vec<(String, f64)>,
    /// The path's segments: (lat1, lon1, lat2, lon2, class).
    pub truth: Vec<(f64, f64, f64, f64, &'static str)>,
}

/// See [`TestDrive`]; `None` when the points have no road path between them.
pub fn test_drive(map: &RoadMap, a: (f64, f64), b: (f64, f64), spacing_m: f64, seed: u64) -> Option<TestDrive> {
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    let graph = RoadGraph::new(map);
    let from = graph.nearest_node(a.0, a.1, 500.0)?;
    let to = graph.nearest_node(b.0, b.1, 500.0)?;
    let nodes = graph.shortest_path(from, to)?;
    let lat: Vec<f64> = nodes.iter().map(|&(n, _)| map.lat_deg[n as usize]).collect();
    let lon: Vec<f64> = nodes.iter().map(|&(n, _)| map.lon_deg[n as usize]).collect();
    let along = super::cumulative_distance(&lat, &lon);
    let length_m = *along.last()?;
    let mut truth = Vec::new();
    let mut class_lengths_m: Vec<(String, f64)> = Vec::new();
    for k in 1..nodes.len() {
        let class = nodes[k].1.map(|w| street_class_of_highway(&map.ways[w as usize].highway)).unwrap_or("small");
        truth.push((lat[k - 1], lon[k - 1], lat[k], lon[k], class));
        let len = along[k] - along[k - 1];
        match class_lengths_m.iter_mut().find(|(c, _)| c == class) {
            Some(e) => e.1 += len,
            None => class_lengths_m.push((class.to_string(), len)),
        }
    }
    let at = |s: f64| super::position_at(&along, &lat, &lon, s);
    let mut planned = String::from(
        "<?xml version=\"1.0\"?>\n<gpx version=\"1.1\" creator=\"routes2report test_drive\" xmlns=\"http://www.topografix.com/GPX/1/1\"><rte><name>map test drive</name>\n",
    );
    let count = (length_m / spacing_m).ceil().max(1.0) as usize;
    for k in 0..=count {
        let (la, lo) = at(length_m * k as f64 / count as f64);
        planned.push_str(&format!("<rtept lat=\"{la:.7}\" lon=\"{lo:.7}\"/>\n"));
    }
    planned.push_str("</rte></gpx>\n");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let normal = Normal::new(0.0, 6.0 * (1.0f64 - 0.81).sqrt()).ok()?;
    let (mut ex, mut ey) = (0.0f64, 0.0f64);
    let mut phone = String::from(
        "<?xml version=\"1.0\"?>\n<gpx version=\"1.1\" creator=\"routes2report test_drive\" xmlns=\"http://www.topografix.com/GPX/1/1\"><trk><name>phone recording</name><trkseg>\n",
    );
    let seconds = (length_m / 12.0).ceil() as usize;
    for t in 0..=seconds {
        let (la, lo) = at((t as f64 * 12.0).min(length_m));
        ex = 0.9 * ex + normal.sample(&mut rng);
        ey = 0.9 * ey + normal.sample(&mut rng);
        let (la, lo) = (la + crate::units::m_to_deg_lat(ey), lo + crate::units::m_to_deg_lon(ex, la));
        phone.push_str(&format!(
            "<trkpt lat=\"{la:.7}\" lon=\"{lo:.7}\"><time>2024-05-01T10:{:02}:{:02}Z</time></trkpt>\n",
            t / 60,
            t % 60
        ));
    }
    phone.push_str("</trkseg></trk></gpx>\n");
    Some(TestDrive { planned_gpx: planned, phone_gpx: phone, length_m, class_lengths_m, truth })
}
