//! Valhalla responses (JSON): `route` (and `trace_route`, the same layout) and
//! `trace_attributes`.
//!
//! - Route: `trip.legs[]`, each with `shape` (polyline, precision 1e6) and `maneuvers[]`
//!   (`begin_shape_index`, `end_shape_index` into the leg's shape, `time` in s, `length` in
//!   `trip.units`: `kilometers` (the default) or `miles`). A leg starts at the point where the
//!   previous one ended; that point is kept once.
//! - trace_attributes: `shape` (polyline6) and `edges[]` (`begin_shape_index`,
//!   `end_shape_index`, `speed` and `speed_limit` in `units` per hour, `speed_limit` may be
//!   `"unlimited"`, `road_class`), `units` at the top level.

use serde_json::Value;

use super::json::Json;
use super::polyline::PolyPoint;
use super::{KM_PER_MILE, RouterFormat, RouterRoute, Span, combine, planned_route, speed_kmh};
use crate::error::Result;

/// Kilometres per unit of `units` (`kilometers`/`km` or `miles`/`mi`; absent: kilometers).
fn km_per_unit(j: &Json, units: Option<&Value>, field: &str) -> Result<f64> {
    match units.and_then(Value::as_str) {
        None | Some("kilometers" | "km") => Ok(1.0),
        Some("miles" | "mi") => Ok(KM_PER_MILE),
        Some(other) => Err(j.err(field, format!("\"kilometers\" or \"miles\", found {}", crate::text::quote(other)))),
    }
}

pub(super) fn read_trip(root: &Value, j: &Json, stem: &str) -> Result<RouterRoute> {
    let trip = &root["trip"];
    let km = km_per_unit(j, trip.get("units"), "trip.units")?;
    let legs = j.array(trip.get("legs"), &|| "trip.legs".into())?.unwrap_or(&[]);
    if legs.is_empty() {
        return Err(j.err("trip.legs", "at least one leg"));
    }
    let mut points: Vec<PolyPoint> = Vec::new();
    let mut speeds = Vec::new();
    for (k, leg) in legs.iter().enumerate() {
        let field = || format!("trip.legs[{k}].shape");
        let shape =
            j.string(leg.get("shape"), &field)?.ok_or_else(|| j.err(field(), "an encoded polyline (it is missing)"))?;
        let leg_points = j.polyline(shape, 1e6, &field)?;
        let joined = points.last().zip(leg_points.first()).is_some_and(|(a, b)| same(a, b));
        let offset = if joined { points.len() - 1 } else { points.len() };
        let count = leg_points.len();
        points.extend(leg_points.into_iter().skip(usize::from(joined)));
        crate::limits::check_points(points.len(), j.source)?;
        let maneuvers = j.array(leg.get("maneuvers"), &|| format!("trip.legs[{k}].maneuvers"))?.unwrap_or(&[]);
        for (m, maneuver) in maneuvers.iter().enumerate() {
            let at = |name: &str| format!("trip.legs[{k}].maneuvers[{m}].{name}");
            let (from, to) = shape_range(j, maneuver, count, &at)?;
            let length = j.non_negative(maneuver.get("length"), &|| at("length"), "")?;
            let time = j.non_negative(maneuver.get("time"), &|| at("time"), "s")?;
            if let (true, Some(l), Some(t)) = (to > from, length, time)
                && let Some(value) = speed_kmh(l * km * 1000.0, t)
            {
                speeds.push(Span { from: offset + from, to: offset + to, value });
            }
        }
    }
    if points.len() < 2 {
        return Err(j.err("trip.legs[0].shape", format!("a route of at least 2 points (found {})", points.len())));
    }
    let name = root.get("id").and_then(Value::as_str).map(str::to_string);
    let speeds = in_order(j, speeds, "trip.legs[].maneuvers")?;
    let stretches = combine(&[speeds], &[], &[]);
    let gpx = planned_route(j.source, stem, name, points, RouterFormat::ValhallaJson);
    Ok(RouterRoute { gpx, format: RouterFormat::ValhallaJson, stretches })
}

pub(super) fn read_trace_attributes(root: &Value, j: &Json, stem: &str) -> Result<RouterRoute> {
    let km = km_per_unit(j, root.get("units"), "units")?;
    let shape = root["shape"].as_str().unwrap_or_default();
    let points = j.polyline(shape, 1e6, &|| "shape".into())?;
    let n = points.len();
    if n < 2 {
        return Err(j.err("shape", format!("a route of at least 2 points (found {n})")));
    }
    let edges = j.array(root.get("edges"), &|| "edges".into())?.unwrap_or(&[]);
    let (mut speeds, mut limits, mut classes) = (Vec::new(), Vec::new(), Vec::new());
    for (k, edge) in edges.iter().enumerate() {
        let at = |name: &str| format!("edges[{k}].{name}");
        let (from, to) = shape_range(j, edge, n, &at)?;
        if to == from {
            continue;
        }
        if let Some(v) = j.non_negative(edge.get("speed"), &|| at("speed"), "per hour")? {
            speeds.push(Span { from, to, value: v * km });
        }
        let limit = match edge.get("speed_limit") {
            Some(Value::String(s)) if s == "unlimited" => None,
            other => j.non_negative(other, &|| at("speed_limit"), "per hour or \"unlimited\"")?.filter(|v| *v > 0.0),
        };
        if let Some(v) = limit {
            limits.push(Span { from, to, value: v * km });
        }
        if let Some(class) = j.string(edge.get("road_class"), &|| at("road_class"))? {
            classes.push(Span { from, to, value: class.to_string() });
        }
    }
    let speeds = in_order(j, speeds, "edges")?;
    let stretches = combine(&[speeds], &in_order(j, limits, "edges")?, &in_order(j, classes, "edges")?);
    let gpx = planned_route(j.source, stem, None, points, RouterFormat::ValhallaJson);
    Ok(RouterRoute { gpx, format: RouterFormat::ValhallaJson, stretches })
}

/// `begin_shape_index` .. `end_shape_index` of a maneuver or edge, in order.
fn shape_range(j: &Json, item: &Value, points: usize, at: &dyn Fn(&str) -> String) -> Result<(usize, usize)> {
    let from = j.index(item.get("begin_shape_index"), &|| at("begin_shape_index"), points)?;
    let to = j.index(item.get("end_shape_index"), &|| at("end_shape_index"), points)?;
    if to < from {
        return Err(j.err(at("end_shape_index"), format!("an index >= begin_shape_index {from} (found {to})")));
    }
    Ok((from, to))
}

/// Spans must come in order without overlap.
fn in_order<T>(j: &Json, spans: Vec<Span<T>>, field: &str) -> Result<Vec<Span<T>>> {
    if let Some(w) = spans.windows(2).find(|w| w[1].from < w[0].to) {
        return Err(j.err(
            field,
            format!(
                "shape index ranges in order without overlap ({}..{} after {}..{})",
                w[1].from, w[1].to, w[0].from, w[0].to
            ),
        ));
    }
    Ok(spans)
}

/// The same position (legs meet at a break location, encoded at 1e-6 degrees).
fn same(a: &PolyPoint, b: &PolyPoint) -> bool {
    (a.lat_deg - b.lat_deg).abs() < 5e-7 && (a.lon_deg - b.lon_deg).abs() < 5e-7
}
