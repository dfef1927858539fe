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
use super::roads::{Control, LimitSource, RoadControl, RoadInfo, RoadSource, RoadStretch, default_limit, parse_maxspeed, street_class_of_highway};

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
            stretches.push(RoadStretch { start_m, end_m, class: None, road_type: None, limit_kmh: None, limit_source: None, router_speed_kmh: None });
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
        if controls.iter().rev().take(4).any(|c| c.control == control && (distance_m - c.distance_m).abs() < CONTROL_MERGE_M) {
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
