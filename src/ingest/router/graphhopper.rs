//! GraphHopper routing API responses (`/route`, JSON): `paths[0]` is the route.
//!
//! - `points`: an encoded polyline (`points_encoded`, the default; precision
//!   `points_encoded_multiplier`, default 1e5; with `elevation=true` a third value per point, the
//!   elevation in cm), or GeoJSON `{"coordinates": [[lon, lat, ele?], ..]}` with
//!   `points_encoded: false`.
//! - `details`: per-point-interval values `[from, to, value]` for `average_speed` (km/h),
//!   `max_speed` (km/h, `null` where unknown) and `road_class`.
//! - `instructions[]`: `interval` `[from, to]`, `distance` (m), `time` (ms): the travel speed where
//!   `average_speed` is not given.
//!
//! The response does not say whether the polyline carries elevation: the values are counted, and
//! a reading must put every point in valid ranges (elevations within 20 km). When both two and
//! three values per point fit, the reading whose point count matches the highest index the
//! instruction and detail intervals use wins; then the one whose length is clearly (5 %) closer
//! to `paths[0].distance`; then two (GraphHopper's default, `elevation=false`).

use serde_json::Value;

use super::json::{Json, in_range};
use super::polyline::{self, PolyPoint};
use super::{RouterFormat, RouterRoute, Span, combine, planned_route, speed_kmh};
use crate::error::Result;

/// GraphHopper's elevation factor in its polyline (cm).
const ELEVATION_FACTOR: f64 = 100.0;

pub(super) fn read(root: &Value, j: &Json, stem: &str) -> Result<RouterRoute> {
    let paths = j.array(root.get("paths"), &|| "paths".into())?.unwrap_or(&[]);
    let path = paths.first().filter(|p| p.is_object()).ok_or_else(|| j.err("paths", "at least one path object"))?;
    let points = geometry(path, j)?;
    let n = points.len();
    if n < 2 {
        return Err(j.err("paths[0].points", format!("a route of at least 2 points (found {n})")));
    }
    let details = path.get("details");
    let average = detail_numbers(j, details, "average_speed", n)?;
    let max_speed = detail_numbers(j, details, "max_speed", n)?;
    let road_class = detail_strings(j, details, n)?;
    let instructions = instruction_speeds(j, path.get("instructions"), n)?;
    let stretches = combine(&[average, instructions], &max_speed, &road_class);
    let gpx = planned_route(j.source, stem, None, points, RouterFormat::GraphHopperJson);
    Ok(RouterRoute { gpx, format: RouterFormat::GraphHopperJson, stretches })
}

fn geometry(path: &Value, j: &Json) -> Result<Vec<PolyPoint>> {
    let field = || "paths[0].points".to_string();
    match path.get("points") {
        Some(Value::String(encoded)) => {
            let factor = j
                .number(path.get("points_encoded_multiplier"), &|| "paths[0].points_encoded_multiplier".into())?
                .unwrap_or(1e5);
            if factor <= 0.0 {
                return Err(j.err("paths[0].points_encoded_multiplier", "a precision factor > 0 (1e5 or 1e6)"));
            }
            let distance = path.get("distance").and_then(Value::as_f64).filter(|d| d.is_finite() && *d > 0.0);
            decode_encoded(encoded, factor, referenced_points(path), distance, j)
        }
        Some(Value::Object(line)) => j.coordinates(line.get("coordinates"), &|| "paths[0].points.coordinates".into()),
        Some(other) => {
            Err(j.err(field(), format!("an encoded polyline or GeoJSON, found {}", super::json::kind(other))))
        }
        None => Err(j.err(field(), "the route geometry (it is missing)")),
    }
}

/// Decodes with two or three values per point, by the rule of the module documentation.
fn decode_encoded(
    encoded: &str,
    factor: f64,
    referenced: Option<usize>,
    distance_m: Option<f64>,
    j: &Json,
) -> Result<Vec<PolyPoint>> {
    let field = "paths[0].points";
    let values = polyline::value_count(encoded).map_err(|err| j.err(field, format!("an encoded polyline ({err})")))?;
    let max = crate::limits::MAX_POINTS;
    let valid = |points: &[PolyPoint]| points.iter().all(|p| in_range(p) && p.ele_m.is_none_or(|e| e.abs() < 20_000.0));
    let layouts = [(2, None), (3, Some(ELEVATION_FACTOR))];
    // The usual case decodes once: the intervals' point count fits one layout.
    if let Some(n) = referenced
        && let Some(&(_, third)) = layouts.iter().find(|(dims, _)| values % dims == 0 && values / dims == n)
        && let Ok(points) = polyline::decode(encoded, factor, third, max)
        && valid(&points)
    {
        return Ok(points);
    }
    let mut readings = Vec::new();
    let mut first_error = None;
    for (dims, third) in layouts {
        if values % dims != 0 {
            continue;
        }
        match polyline::decode(encoded, factor, third, max) {
            Ok(points) if valid(&points) => readings.push(points),
            Ok(_) => {}
            Err(err) => first_error = first_error.or(Some(err)),
        }
    }
    if readings.is_empty() {
        let what = match first_error {
            Some(err) => format!("an encoded polyline ({err})"),
            None => format!(
                "an encoded polyline of points in range, 2 or 3 values each (precision {factor:e}; {values} values)"
            ),
        };
        return Err(j.err(field, what));
    }
    if readings.len() > 1
        && let Some(n) = referenced
        && let Some(k) = readings.iter().position(|r| r.len() == n)
    {
        return Ok(readings.swap_remove(k));
    }
    if readings.len() > 1
        && let Some(distance) = distance_m
    {
        let misfit = |r: &Vec<PolyPoint>| -> f64 {
            let pairs: Vec<(f64, f64)> = r.iter().map(|p| (p.lat_deg, p.lon_deg)).collect();
            (super::path_length_m(&pairs).max(1e-9) / distance).ln().abs()
        };
        // Within a few percent both fit: the default (no elevation) stays first.
        if misfit(&readings[1]) + 0.05 < misfit(&readings[0]) {
            return Ok(readings.swap_remove(1));
        }
    }
    Ok(readings.swap_remove(0))
}

/// The point count the intervals imply (highest `to` + 1), when any interval is given.
fn referenced_points(path: &Value) -> Option<usize> {
    let ends = |items: Option<&Value>, at: usize| -> Option<u64> {
        items?.as_array()?.iter().filter_map(|i| i.as_array()?.get(at)?.as_u64()).max()
    };
    let from_instructions = path
        .get("instructions")
        .and_then(Value::as_array)
        .and_then(|list| list.iter().filter_map(|i| i.get("interval")?.as_array()?.get(1)?.as_u64()).max());
    let from_details = path
        .get("details")
        .and_then(Value::as_object)
        .and_then(|details| details.values().filter_map(|d| ends(Some(d), 1)).max());
    from_instructions.into_iter().chain(from_details).max().map(|m| m as usize + 1)
}

/// One `details` entry `[from, to, value]`: checked indices and the raw value.
fn intervals<'v>(j: &Json, details: Option<&'v Value>, key: &str, n: usize) -> Result<Vec<(usize, usize, &'v Value)>> {
    let field = || format!("paths[0].details.{key}");
    let Some(items) = j.array(details.and_then(|d| d.get(key)), &field)? else { return Ok(Vec::new()) };
    let mut out = Vec::with_capacity(items.len());
    let mut previous_end = 0usize;
    for (k, item) in items.iter().enumerate() {
        let at = || format!("{}[{k}]", field());
        let triple = item.as_array().filter(|t| t.len() == 3).ok_or_else(|| j.err(at(), "[from, to, value]"))?;
        let from = j.index(triple.first(), &|| format!("{}[0]", at()), n)?;
        let to = j.index(triple.get(1), &|| format!("{}[1]", at()), n)?;
        if to < from || from < previous_end {
            return Err(
                j.err(at(), format!("intervals in order without overlap (from {from} to {to} after {previous_end})"))
            );
        }
        previous_end = to;
        if to > from {
            out.push((from, to, &triple[2]));
        }
    }
    Ok(out)
}

/// A numeric detail (km/h): `null` is no value, negative or not a number an error.
fn detail_numbers(j: &Json, details: Option<&Value>, key: &str, n: usize) -> Result<Vec<Span<f64>>> {
    let mut out = Vec::new();
    for (k, (from, to, value)) in intervals(j, details, key, n)?.into_iter().enumerate() {
        if let Some(v) = j.non_negative(Some(value), &|| format!("paths[0].details.{key}[{k}][2]"), "km/h")? {
            out.push(Span { from, to, value: v });
        }
    }
    Ok(out)
}

fn detail_strings(j: &Json, details: Option<&Value>, n: usize) -> Result<Vec<Span<String>>> {
    let mut out = Vec::new();
    for (k, (from, to, value)) in intervals(j, details, "road_class", n)?.into_iter().enumerate() {
        if let Some(s) = j.string(Some(value), &|| format!("paths[0].details.road_class[{k}][2]"))? {
            out.push(Span { from, to, value: s.to_string() });
        }
    }
    Ok(out)
}

/// `instructions[]`: distance / time over each interval, km/h.
fn instruction_speeds(j: &Json, instructions: Option<&Value>, n: usize) -> Result<Vec<Span<f64>>> {
    let field = || "paths[0].instructions".to_string();
    let Some(items) = j.array(instructions, &field)? else { return Ok(Vec::new()) };
    let mut out = Vec::with_capacity(items.len());
    let mut previous_end = 0usize;
    for (k, item) in items.iter().enumerate() {
        let at = |name: &str| format!("paths[0].instructions[{k}].{name}");
        let interval = j.array(item.get("interval"), &|| at("interval"))?.filter(|i| i.len() == 2);
        let interval = interval.ok_or_else(|| j.err(at("interval"), "[from, to] point indices"))?;
        let from = j.index(interval.first(), &|| format!("{}[0]", at("interval")), n)?;
        let to = j.index(interval.get(1), &|| format!("{}[1]", at("interval")), n)?;
        if to < from || from < previous_end {
            return Err(j.err(
                at("interval"),
                format!("intervals in order without overlap (from {from} to {to} after {previous_end})"),
            ));
        }
        previous_end = to;
        let distance = j.non_negative(item.get("distance"), &|| at("distance"), "m")?;
        let time_ms = j.non_negative(item.get("time"), &|| at("time"), "ms")?;
        if let (true, Some(d), Some(t)) = (to > from, distance, time_ms)
            && let Some(v) = speed_kmh(d, t / 1000.0)
        {
            out.push(Span { from, to, value: v });
        }
    }
    Ok(out)
}
