//! OSRM route service responses (`/route/v1`, JSON): `routes[0]` is the route.
//!
//! - `geometry`: GeoJSON `{"type": "LineString", "coordinates": [[lon, lat], ..]}`, or an encoded
//!   polyline of precision 1e5 (`geometries=polyline`, the default) or 1e6 (`polyline6`). The
//!   response does not say which: both are decoded and the rule is, in order: every point in
//!   valid latitude/longitude ranges; then the reading whose ends are closest to the first and
//!   last `waypoints[].location`; then the one whose length is closest to `routes[0].distance`;
//!   then precision 1e5.
//! - `legs[].annotation` (`annotations=true`): one entry per segment between consecutive geometry
//!   points of the leg: `distance` (m), `duration` (s), `speed` (m/s, distance / duration rounded
//!   to 0.1), `maxspeed` (`{"speed": 50, "unit": "km/h"}`, `mph`, or `{"unknown": true}` /
//!   `{"none": true}`). Legs share their boundary point in the route geometry.
//! - Neighbouring segments with the same `speed` (or distance / duration rounded as OSRM rounds
//!   it) and the same limit are one stretch, its speed the sum of distances over the sum of
//!   durations. Without annotations the route's `distance` / `duration` is one stretch.

use serde_json::Value;

use super::json::{Json, in_range};
use super::polyline::{self, PolyPoint};
use super::{KM_PER_MILE, RouterFormat, RouterRoute, Span, combine, planned_route, speed_kmh};
use crate::error::Result;

pub(super) fn read(root: &Value, j: &Json, stem: &str) -> Result<RouterRoute> {
    let routes = j.array(root.get("routes"), &|| "routes".into())?.unwrap_or(&[]);
    let route = routes.first().filter(|r| r.is_object()).ok_or_else(|| j.err("routes", "at least one route object"))?;
    let points = geometry(root, route, j)?;
    let n = points.len();
    if n < 2 {
        return Err(j.err("routes[0].geometry", format!("a route of at least 2 points (found {n})")));
    }
    let legs = j.array(route.get("legs"), &|| "routes[0].legs".into())?.unwrap_or(&[]);
    let (speeds, limits) = annotations(j, legs, n)?;
    let speeds = if speeds.is_empty() && limits.is_empty() {
        // No annotations: the route's own average over the whole geometry.
        let distance = j.non_negative(route.get("distance"), &|| "routes[0].distance".into(), "m")?;
        let duration = j.non_negative(route.get("duration"), &|| "routes[0].duration".into(), "s")?;
        match (distance, duration) {
            (Some(d), Some(t)) => speed_kmh(d, t).map(|v| Span { from: 0, to: n - 1, value: v }).into_iter().collect(),
            _ => Vec::new(),
        }
    } else {
        speeds
    };
    let summaries: Vec<&str> =
        legs.iter().filter_map(|l| l.get("summary")?.as_str()).map(str::trim).filter(|s| !s.is_empty()).collect();
    let name = (!summaries.is_empty()).then(|| summaries.join("; "));
    let stretches = combine(&[speeds], &limits, &[]);
    let gpx = planned_route(j.source, stem, name, points, RouterFormat::OsrmJson);
    Ok(RouterRoute { gpx, format: RouterFormat::OsrmJson, stretches })
}

fn geometry(root: &Value, route: &Value, j: &Json) -> Result<Vec<PolyPoint>> {
    let field = || "routes[0].geometry".to_string();
    let encoded = match route.get("geometry") {
        Some(Value::String(s)) => s,
        Some(Value::Object(line)) => {
            return j.coordinates(line.get("coordinates"), &|| "routes[0].geometry.coordinates".into());
        }
        Some(other) => {
            return Err(j.err(field(), format!("a polyline or GeoJSON LineString, found {}", super::json::kind(other))));
        }
        None => return Err(j.err(field(), "the route geometry (it is missing; request overview=full)")),
    };
    let mut readings: Vec<(f64, Vec<PolyPoint>)> = Vec::new();
    let mut first_error = None;
    for factor in [1e5, 1e6] {
        match polyline::decode(encoded, factor, None, crate::limits::MAX_POINTS) {
            Ok(points) if points.iter().all(in_range) => readings.push((factor, points)),
            Ok(_) => {}
            Err(err) => first_error = first_error.or(Some(err)),
        }
    }
    if readings.len() > 1 {
        let waypoints = waypoint_ends(root);
        let distance = route.get("distance").and_then(Value::as_f64).filter(|d| d.is_finite() && *d > 0.0);
        let score = |points: &[PolyPoint]| -> (f64, f64) {
            let ends = waypoints.map_or(0.0, |(a, b)| {
                let first = (points[0].lat_deg, points[0].lon_deg);
                let last = (points[points.len() - 1].lat_deg, points[points.len() - 1].lon_deg);
                super::haversine_m(first, a) + super::haversine_m(last, b)
            });
            let length = distance.map_or(0.0, |d| {
                let pairs: Vec<(f64, f64)> = points.iter().map(|p| (p.lat_deg, p.lon_deg)).collect();
                (super::path_length_m(&pairs).max(1e-9) / d).ln().abs()
            });
            (ends, length)
        };
        // Points differ by a factor of 10 between the readings: the ends decide by kilometres,
        // the length by a factor; within a metre and a few percent they tie and 1e5 stays first.
        readings.sort_by(|a, b| {
            let (sa, sb) = (score(&a.1), score(&b.1));
            let ends = if (sa.0 - sb.0).abs() > 1.0 { sa.0.total_cmp(&sb.0) } else { std::cmp::Ordering::Equal };
            let length = if (sa.1 - sb.1).abs() > 0.05 { sa.1.total_cmp(&sb.1) } else { std::cmp::Ordering::Equal };
            ends.then(length).then(a.0.total_cmp(&b.0))
        });
    }
    match readings.into_iter().next() {
        Some((_, points)) => Ok(points),
        None => Err(j.err(
            field(),
            match first_error {
                Some(err) => format!("an encoded polyline ({err})"),
                None => "an encoded polyline (precision 1e5 or 1e6) whose points are in range".to_string(),
            },
        )),
    }
}

/// The first and last waypoint (lat, lon), when the response lists at least two.
fn waypoint_ends(root: &Value) -> Option<((f64, f64), (f64, f64))> {
    let list = root.get("waypoints")?.as_array()?;
    let at = |w: &Value| -> Option<(f64, f64)> {
        let location = w.get("location")?.as_array()?;
        Some((location.get(1)?.as_f64()?, location.first()?.as_f64()?))
    };
    if list.len() < 2 {
        return None;
    }
    Some((at(list.first()?)?, at(list.last()?)?))
}

/// One segment of an annotation.
#[derive(Debug, Clone, Copy)]
struct Segment {
    distance_m: Option<f64>,
    duration_s: Option<f64>,
    speed_mps: Option<f64>,
    limit_kmh: Option<f64>,
}

/// Speed and limit spans (km/h) over the route's points.
type SpeedsAndLimits = (Vec<Span<f64>>, Vec<Span<f64>>);

/// The annotations of all legs as speed and limit spans over the route's points.
fn annotations(j: &Json, legs: &[Value], n: usize) -> Result<SpeedsAndLimits> {
    let annotated = legs.iter().filter(|l| l.get("annotation").is_some_and(Value::is_object)).count();
    if annotated == 0 {
        return Ok((Vec::new(), Vec::new()));
    }
    if annotated < legs.len() {
        let k = legs.iter().position(|l| !l.get("annotation").is_some_and(Value::is_object)).unwrap_or(0);
        return Err(j.err(format!("routes[0].legs[{k}].annotation"), "an annotation on every leg or on none"));
    }
    let per_leg: Vec<Vec<Segment>> =
        legs.iter().enumerate().map(|(k, leg)| leg_segments(j, &leg["annotation"], k)).collect::<Result<_>>()?;
    let total: usize = per_leg.iter().map(Vec::len).sum();
    // Legs share their boundary point (total = n - 1) or repeat it (total = n - legs).
    let shared = if total + 1 == n {
        true
    } else if total + per_leg.len() == n {
        false
    } else {
        return Err(j.err(
            "routes[0].legs[].annotation",
            format!("one entry per segment of the geometry ({} segments, found {total} entries)", n - 1),
        ));
    };
    let (mut speeds, mut limits) = (Vec::new(), Vec::new());
    let mut offset = 0usize;
    for segments in &per_leg {
        group(segments, offset, &mut speeds, &mut limits);
        offset += segments.len() + usize::from(!shared);
    }
    Ok((speeds, limits))
}

/// Runs of segments with the same speed key and limit, as spans starting at point `offset`.
fn group(segments: &[Segment], offset: usize, speeds: &mut Vec<Span<f64>>, limits: &mut Vec<Span<f64>>) {
    let key = |s: &Segment| -> Option<f64> {
        s.speed_mps.or_else(|| match (s.distance_m, s.duration_s) {
            (Some(d), Some(t)) if t > 0.0 => Some((d / t * 10.0).round() / 10.0),
            _ => None,
        })
    };
    let mut start = 0usize;
    while start < segments.len() {
        let (k0, l0) = (key(&segments[start]), segments[start].limit_kmh);
        let mut end = start + 1;
        while end < segments.len() && key(&segments[end]) == k0 && segments[end].limit_kmh == l0 {
            end += 1;
        }
        let run = &segments[start..end];
        let (from, to) = (offset + start, offset + end);
        let timed = run.iter().all(|s| s.distance_m.is_some() && s.duration_s.is_some());
        let speed = if timed {
            speed_kmh(run.iter().filter_map(|s| s.distance_m).sum(), run.iter().filter_map(|s| s.duration_s).sum())
        } else {
            k0.map(|v| v * 3.6)
        };
        if let Some(value) = speed {
            speeds.push(Span { from, to, value });
        }
        if let Some(value) = l0 {
            limits.push(Span { from, to, value });
        }
        start = end;
    }
}

/// The segments of leg `k`'s annotation; all arrays given must have one length.
fn leg_segments(j: &Json, annotation: &Value, k: usize) -> Result<Vec<Segment>> {
    let at = |name: &str| format!("routes[0].legs[{k}].annotation.{name}");
    let arrays: Vec<(&str, &[Value])> = ["distance", "duration", "speed", "maxspeed"]
        .into_iter()
        .map(|name| Ok(j.array(annotation.get(name), &|| at(name))?.map(|a| (name, a))))
        .collect::<Result<Vec<_>>>()?
        .into_iter()
        .flatten()
        .collect();
    let Some(&(_, first)) = arrays.first() else { return Ok(Vec::new()) };
    if let Some((name, other)) = arrays.iter().find(|(_, a)| a.len() != first.len()) {
        return Err(j.err(at(name), format!("{} entries like {} (found {})", first.len(), arrays[0].0, other.len())));
    }
    let get = |name: &str| arrays.iter().find(|(n, _)| *n == name).map(|(_, a)| *a);
    let (distance, duration, speed, maxspeed) = (get("distance"), get("duration"), get("speed"), get("maxspeed"));
    let mut out = Vec::with_capacity(first.len());
    for i in 0..first.len() {
        let number = |list: Option<&[Value]>, name: &str, unit: &str| -> Result<Option<f64>> {
            list.map_or(Ok(None), |l| j.non_negative(l.get(i), &|| format!("{}[{i}]", at(name)), unit))
        };
        out.push(Segment {
            distance_m: number(distance, "distance", "m")?,
            duration_s: number(duration, "duration", "s")?,
            speed_mps: number(speed, "speed", "m/s")?,
            limit_kmh: match maxspeed {
                Some(list) => limit(j, &list[i], &|| format!("{}[{i}]", at("maxspeed")))?,
                None => None,
            },
        });
    }
    Ok(out)
}

/// One `maxspeed` entry, km/h.
fn limit(j: &Json, entry: &Value, field: &dyn Fn() -> String) -> Result<Option<f64>> {
    let flag = |name: &str| entry.get(name).and_then(Value::as_bool) == Some(true);
    if flag("unknown") || flag("none") {
        return Ok(None);
    }
    let speed = j.non_negative(entry.get("speed"), &|| format!("{}.speed", field()), "")?;
    let factor = match entry.get("unit").and_then(Value::as_str) {
        None | Some("km/h") => 1.0,
        Some("mph") => KM_PER_MILE,
        Some(other) => {
            return Err(j.err(
                format!("{}.unit", field()),
                format!("\"km/h\" or \"mph\", found {}", crate::text::quote(other)),
            ));
        }
    };
    match speed {
        Some(v) => Ok(Some(v * factor)),
        None => {
            Err(j.err(field(), "{\"speed\": n, \"unit\": \"km/h\" | \"mph\"}, {\"unknown\": true} or {\"none\": true}"))
        }
    }
}
