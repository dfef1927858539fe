//! GPX exports of routers, from what the one GPX pass kept of their extensions
//! ([`RouterExtensions`]).
//!
//! - GraphHopper: each instruction point (`rtept`) is placed on the geometry (the track, else the
//!   route points) at the first point within [`SAME_POINT_M`] at or after the previous
//!   instruction's point (GraphHopper writes both from the same point list), else at the nearest
//!   such point; instruction k's stretch runs to instruction k+1's point (the last one to the end),
//!   at `gh:distance` / `gh:time`.
//! - OsmAnd: a segment covers `length` track points from `startTrkptIdx` (when absent, each
//!   segment starts on the previous one's last point, OsmAnd's usual overlap), at `speed`, else
//!   at its path length / `segmentTime`; `highway` of its `types` is the road class, a numeric
//!   `maxspeed` (`50`, `30 mph`) the limit.

use super::{KM_PER_MILE, RouterFormat, RouterRoute};
use super::{Span, combine, haversine_m, path_length_m, speed_kmh};
use crate::error::{Error, Result};
use crate::ingest::gpx::extensions::{OsmandSegment, OsmandType};
use crate::ingest::gpx::{GpxRoute, PointsFrom, RouterExtensions};

/// An instruction point this close to a geometry point is that point, m.
pub const SAME_POINT_M: f64 = 1.0;

pub(super) fn read(gpx: &GpxRoute, extensions: &RouterExtensions) -> Result<Option<RouterRoute>> {
    let (format, stretches) = if extensions.instructions.iter().any(|i| i.distance_m.is_some() || i.time_ms.is_some()) {
        (RouterFormat::GraphHopperGpx, graphhopper(gpx, extensions))
    } else if !extensions.osmand_segments.is_empty() && gpx.from == PointsFrom::Track {
        (RouterFormat::OsmAndGpx, osmand(gpx, &extensions.osmand_segments, &extensions.osmand_types)?)
    } else {
        return Ok(None);
    };
    let mut route = gpx.clone();
    let had_times = route.points.iter().any(|p| p.unix_time_s.is_some());
    for p in &mut route.points {
        p.unix_time_s = None;
        p.speed_mps = None;
    }
    route.from = PointsFrom::Route;
    route.warnings.retain(|w| !w.contains("route points (rte) ignored"));
    if had_times {
        route.warnings.push(format!(
            "{}: {}: the track's timestamps are the router's estimate and are not used (its speeds per stretch are)",
            gpx.source,
            format.name()
        ));
    }
    Ok(Some(RouterRoute { gpx: route, format, stretches }))
}

/// GraphHopper instructions on the geometry, as speed spans.
fn graphhopper(gpx: &GpxRoute, extensions: &RouterExtensions) -> Vec<super::RouterStretch> {
    let points: Vec<(f64, f64)> = gpx.points.iter().map(|p| (p.lat_deg, p.lon_deg)).collect();
    let n = points.len();
    let mut at = Vec::with_capacity(extensions.instructions.len());
    let mut from = 0usize;
    for instruction in &extensions.instructions {
        from = place(&points, from, (instruction.lat_deg, instruction.lon_deg));
        at.push(from);
    }
    let mut speeds = Vec::new();
    for (k, instruction) in extensions.instructions.iter().enumerate() {
        let (a, b) = (at[k], at.get(k + 1).copied().unwrap_or(n - 1));
        if let (true, Some(d), Some(t)) = (b > a, instruction.distance_m, instruction.time_ms)
            && let Some(value) = speed_kmh(d, t / 1000.0)
        {
            speeds.push(Span { from: a, to: b, value });
        }
    }
    combine(&[speeds], &[], &[])
}

/// The index of `target` on `points` at or after `from` (see the module documentation).
fn place(points: &[(f64, f64)], from: usize, target: (f64, f64)) -> usize {
    let mut best = (f64::INFINITY, from.min(points.len().saturating_sub(1)));
    for (k, &p) in points.iter().enumerate().skip(from) {
        let d = haversine_m(p, target);
        if d <= SAME_POINT_M {
            return k;
        }
        if d < best.0 {
            best = (d, k);
        }
    }
    best.1
}

/// OsmAnd route segments as speed, limit and class spans.
fn osmand(gpx: &GpxRoute, segments: &[OsmandSegment], types: &[OsmandType]) -> Result<Vec<super::RouterStretch>> {
    let points: Vec<(f64, f64)> = gpx.points.iter().map(|p| (p.lat_deg, p.lon_deg)).collect();
    let n = points.len();
    let (mut speeds, mut limits, mut classes) = (Vec::new(), Vec::new(), Vec::new());
    let mut next_start: Option<(usize, usize)> = None; // (trkseg, start of the next segment)
    for (k, segment) in segments.iter().enumerate() {
        let default_start = match next_start {
            Some((trkseg, start)) if trkseg == segment.trkseg => start,
            _ => 0,
        };
        let start = segment.start_trkpt_idx.unwrap_or(default_start);
        let from = segment.trkseg_first_point + start;
        let to = from + segment.length - 1;
        next_start = Some((segment.trkseg, start + segment.length - 1));
        if to >= n {
            return Err(Error::input(
                &gpx.source,
                format!("OsmAnd route segment {}", k + 1),
                format!("points within the track ({} points from point {from}; the track has {n})", segment.length),
            ));
        }
        if to == from {
            continue;
        }
        let own: Vec<&OsmandType> = types.iter().filter(|t| t.trkseg == segment.trkseg).collect();
        let tag = |name: &str| -> Result<Option<&str>> {
            for &i in &segment.types {
                let t = own.get(i).ok_or_else(|| {
                    Error::input(
                        &gpx.source,
                        format!("OsmAnd route segment {}", k + 1),
                        format!("type indices below {} (the types of its track segment), found {i}", own.len()),
                    )
                })?;
                if t.tag == name {
                    return Ok(Some(t.value.as_str()));
                }
            }
            Ok(None)
        };
        let speed = match (segment.speed_mps.filter(|v| *v > 0.0), segment.segment_time_s) {
            (Some(v), _) => Some(v * 3.6),
            (None, Some(t)) => speed_kmh(path_length_m(&points[from..=to]), t),
            _ => None,
        };
        if let Some(value) = speed {
            speeds.push(Span { from, to, value });
        }
        if let Some(value) = tag("maxspeed")?.and_then(maxspeed_kmh) {
            limits.push(Span { from, to, value });
        }
        if let Some(class) = tag("highway")? {
            classes.push(Span { from, to, value: class.to_string() });
        }
    }
    Ok(combine(&[speeds], &limits, &classes))
}

/// An OpenStreetMap `maxspeed` value with a number (`50`, `50 km/h`, `30 mph`), km/h; implicit
/// (`DE:urban`), `none`, `walk`, `signals` are no number.
pub fn maxspeed_kmh(value: &str) -> Option<f64> {
    let mut words = value.split_whitespace();
    let number: f64 = words.next()?.parse().ok().filter(|v: &f64| v.is_finite() && *v > 0.0)?;
    match words.next() {
        None | Some("km/h" | "kmh" | "kph") => Some(number),
        Some("mph") => Some(number * KM_PER_MILE),
        Some("knots") => Some(number * 1.852),
        Some(_) => None,
    }
}
