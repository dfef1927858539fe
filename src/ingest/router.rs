//! Router exports as route inputs (issue 33 item 5): the geometry of a planned route plus what
//! the router said about each stretch of it (travel speed, posted limit, road class).
//!
//! Five layouts are recognised by content, each read from its documented form:
//!
//! | format | geometry | per stretch |
//! |---|---|---|
//! | GraphHopper GPX | `<trk>` (else the `<rte>`) | `<rtept>` instructions: `gh:distance` / `gh:time` |
//! | OsmAnd GPX | `<trk>` | `<trkseg><extensions><route><segment>`: `speed` or `segmentTime`, `types` -> `highway`, `maxspeed` |
//! | GraphHopper JSON | `paths[0].points` (polyline 1e5 [+ elevation] or GeoJSON) | `details` `average_speed`, `max_speed`, `road_class`; else `instructions[]` `distance` / `time` |
//! | OSRM JSON | `routes[0].geometry` (polyline, polyline6 or GeoJSON) | `legs[].annotation` `distance` / `duration` / `speed`, `maxspeed` |
//! | Valhalla JSON | `trip.legs[].shape` (polyline6), or `shape` of `trace_attributes` | `maneuvers[]` `length` / `time`; `edges[]` `speed`, `speed_limit`, `road_class` |
//!
//! The route is a planned drive ([`PointsFrom::Route`], no timestamps: a GraphHopper track's
//! `<time>` values are the router's own estimate, already in the stretches). Road classes stay
//! the router's words; the route layer maps them to the thesis's street classes. A file that
//! claims a layout but breaks it (a broken polyline, an index out of range, a negative time) is
//! an input error naming the field; JSON in none of the layouts is `Ok(None)`.

pub mod polyline;

mod gpx_export;
mod graphhopper;
mod json;
mod osrm;
mod valhalla;

use std::path::Path;

use crate::error::{Error, Result};
use crate::ingest::gpx::{GpxPart, GpxPoint, GpxRoute, PointsFrom, RouterExtensions};

/// Kilometres per statute mile (international mile, exact).
pub const KM_PER_MILE: f64 = 1.609_344;

/// Which router wrote the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RouterFormat {
    GraphHopperGpx,
    OsmAndGpx,
    GraphHopperJson,
    OsrmJson,
    ValhallaJson,
}

impl RouterFormat {
    /// The format's name for messages and pages ("GraphHopper GPX", ...).
    pub fn name(&self) -> &'static str {
        match self {
            RouterFormat::GraphHopperGpx => "GraphHopper GPX",
            RouterFormat::OsmAndGpx => "OsmAnd GPX",
            RouterFormat::GraphHopperJson => "GraphHopper JSON",
            RouterFormat::OsrmJson => "OSRM JSON",
            RouterFormat::ValhallaJson => "Valhalla JSON",
        }
    }
}

/// One stretch of the route between two point indices of `gpx.points` (from < to), with what the
/// router said about it. Stretches are in order, do not overlap, and cover the route where the
/// router said anything (neighbours that say the same are one stretch).
#[derive(Debug, Clone, PartialEq)]
pub struct RouterStretch {
    pub from_point: usize,
    pub to_point: usize,
    /// The router's travel speed: distance / time of the stretch, or its average speed, km/h.
    pub speed_kmh: Option<f64>,
    /// The posted limit where the router gives one (`max_speed`, `maxspeed`, `speed_limit`),
    /// km/h; "no limit" (`maxspeed=none`, Valhalla's `unlimited`) is `None` too.
    pub speed_limit_kmh: Option<f64>,
    /// The router's own road-class word ("motorway", "primary", "residential", ...).
    pub road_class: Option<String>,
}

/// A router file: the planned route and the router's stretches over its points.
#[derive(Debug, Clone, PartialEq)]
pub struct RouterRoute {
    pub gpx: GpxRoute,
    pub format: RouterFormat,
    pub stretches: Vec<RouterStretch>,
}

/// JSON route files (GraphHopper, OSRM, Valhalla route or trace_attributes responses):
/// `Ok(None)` when the JSON is not one of the three router layouts; invalid JSON, or a layout
/// that is broken, is an input error.
pub fn read_router_json(bytes: &[u8], source: &str, stem: &str) -> Result<Option<RouterRoute>> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let root: serde_json::Value = serde_json::from_slice(bytes).map_err(|err| {
        Error::input(source, format!("line {} column {}", err.line(), err.column()), format!("valid JSON ({err})"))
    })?;
    let j = json::Json { source };
    if root.get("paths").is_some_and(|v| v.is_array()) {
        return graphhopper::read(&root, &j, stem).map(Some);
    }
    if root.get("routes").is_some_and(|v| v.is_array()) {
        return osrm::read(&root, &j, stem).map(Some);
    }
    if root.get("trip").is_some_and(|v| v.is_object()) {
        return valhalla::read_trip(&root, &j, stem).map(Some);
    }
    if root.get("edges").is_some_and(|v| v.is_array()) && root.get("shape").is_some_and(|v| v.is_string()) {
        return valhalla::read_trace_attributes(&root, &j, stem).map(Some);
    }
    Ok(None)
}

/// GPX files: `Some` when the parsed GPX carries GraphHopper instructions (`gh:distance` /
/// `gh:time`) or OsmAnd route segments, fed from the one GPX pass
/// ([`crate::ingest::gpx::load_gpx_with_extensions`]). A file whose extensions contradict its
/// points (a segment beyond the track, a type index beyond the list) is an input error.
pub fn router_gpx(gpx: &GpxRoute, extensions: &RouterExtensions) -> Result<Option<RouterRoute>> {
    gpx_export::read(gpx, extensions)
}

/// A router file by its content: JSON (`{`) through [`read_router_json`], GPX (`<`, or UTF-16)
/// through the GPX pass and [`router_gpx`]; `Ok(None)` for anything else, for JSON in none of
/// the layouts and for GPX without router extensions.
pub fn load_router_file(path: &Path) -> Result<Option<RouterRoute>> {
    use std::io::Read as _;
    crate::input_file::check_regular_file(path)?;
    let cannot = |err: std::io::Error| Error::input_file(path, "", format!("cannot read file ({err})"));
    let mut head = Vec::with_capacity(4096);
    std::fs::File::open(path).map_err(cannot)?.take(4096).read_to_end(&mut head).map_err(cannot)?;
    let head = head.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(&head);
    let first = head.iter().copied().find(|b| !b.is_ascii_whitespace());
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    match (head, first) {
        ([0xFF, 0xFE, ..] | [0xFE, 0xFF, ..], _) | (_, Some(b'<')) => {
            let (gpx, extensions) = crate::ingest::gpx::load_gpx_with_extensions(path)?;
            router_gpx(&gpx, &extensions)
        }
        (_, Some(b'{')) => {
            let bytes = crate::input_file::read_input_file(path)?;
            read_router_json(&bytes, &path.display().to_string(), &stem)
        }
        _ => Ok(None),
    }
}

/// What a source says over `[from, to]` (point indices, from < to): spans of one layer are in
/// order and do not overlap.
#[derive(Debug, Clone, PartialEq)]
struct Span<T> {
    pub from: usize,
    pub to: usize,
    pub value: T,
}

/// The layers of one file, combined into stretches: speed layers by priority (the first that
/// covers a piece gives its speed), one limit layer and one class layer. The pieces are cut at
/// every span boundary; neighbouring pieces that say the same are merged.
fn combine(speeds: &[Vec<Span<f64>>], limits: &[Span<f64>], classes: &[Span<String>]) -> Vec<RouterStretch> {
    let mut cuts: Vec<usize> = speeds
        .iter()
        .flatten()
        .flat_map(|s| [s.from, s.to])
        .chain(limits.iter().flat_map(|s| [s.from, s.to]))
        .chain(classes.iter().flat_map(|s| [s.from, s.to]))
        .collect();
    cuts.sort_unstable();
    cuts.dedup();
    let mut speed_at = vec![0usize; speeds.len()];
    let (mut limit_at, mut class_at) = (0usize, 0usize);
    let mut out: Vec<RouterStretch> = Vec::new();
    for w in cuts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let speed = speeds.iter().zip(speed_at.iter_mut()).find_map(|(layer, at)| covering(layer, at, a, b).copied());
        let limit = covering(limits, &mut limit_at, a, b).copied();
        let class = covering(classes, &mut class_at, a, b).cloned();
        if speed.is_none() && limit.is_none() && class.is_none() {
            continue;
        }
        if let Some(last) = out.last_mut()
            && last.to_point == a
            && last.speed_kmh == speed
            && last.speed_limit_kmh == limit
            && last.road_class == class
        {
            last.to_point = b;
            continue;
        }
        out.push(RouterStretch {
            from_point: a,
            to_point: b,
            speed_kmh: speed,
            speed_limit_kmh: limit,
            road_class: class,
        });
    }
    out
}

/// The value of the span of `layer` that covers `[a, b]` (pieces come in order, so the cursor
/// `at` only moves forward).
fn covering<'a, T>(layer: &'a [Span<T>], at: &mut usize, a: usize, b: usize) -> Option<&'a T> {
    while *at < layer.len() && layer[*at].to <= a {
        *at += 1;
    }
    layer.get(*at).filter(|s| s.from <= a && s.to >= b).map(|s| &s.value)
}

/// A planned route from router geometry: one part named `name` (else the stem), elevations where
/// the format gives them, warnings as the GPX reader gives them for a route file.
fn planned_route(
    source: &str,
    stem: &str,
    name: Option<String>,
    points: Vec<polyline::PolyPoint>,
    format: RouterFormat,
) -> GpxRoute {
    let name = name.map(|n| n.trim().to_string()).filter(|n| !n.is_empty()).unwrap_or_else(|| stem.to_string());
    let points: Vec<GpxPoint> = points
        .into_iter()
        .map(|p| GpxPoint {
            lat_deg: p.lat_deg,
            lon_deg: p.lon_deg,
            elevation_m: p.ele_m.filter(|e| e.is_finite() && e.abs() < super::MAX_ABS_ELEVATION_M),
            unix_time_s: None,
            speed_mps: None,
            part: 0,
        })
        .collect();
    let mut warnings = Vec::new();
    let with_ele = points.iter().filter(|p| p.elevation_m.is_some()).count();
    if with_ele == 0 {
        warnings.push(format!("{source}: no elevation in the file: the route is treated as flat"));
    } else if with_ele < points.len() {
        warnings.push(format!(
            "{source}: {} of {} points without elevation: filled by interpolation over distance",
            points.len() - with_ele,
            points.len()
        ));
    }
    GpxRoute {
        source: source.to_string(),
        name: name.clone(),
        version: format.name().to_string(),
        reader: "router export reader (JSON)".to_string(),
        from: PointsFrom::Route,
        points,
        parts: vec![GpxPart { name: Some(name), type_: None, first_point: 0 }],
        segment_starts: vec![0],
        waypoints: 0,
        skipped: Default::default(),
        warnings,
    }
}

/// Great-circle distance on the mean Earth sphere (IUGG mean radius 6,371,008.8 m), m: for the
/// length of a stretch whose router gave a time but no distance.
fn haversine_m(a: (f64, f64), b: (f64, f64)) -> f64 {
    const R: f64 = 6_371_008.8;
    let (la1, la2) = (a.0.to_radians(), b.0.to_radians());
    let dlat = la2 - la1;
    let dlon = (b.1 - a.1).to_radians();
    let h = (dlat / 2.0).sin().powi(2) + la1.cos() * la2.cos() * (dlon / 2.0).sin().powi(2);
    2.0 * R * h.sqrt().min(1.0).asin()
}

/// Length along `points[from..=to]` (lat, lon in degrees), m.
fn path_length_m(points: &[(f64, f64)]) -> f64 {
    points.windows(2).map(|w| haversine_m(w[0], w[1])).sum()
}

/// Speed of `distance_m` in `time_s`, km/h (`None` for no time).
fn speed_kmh(distance_m: f64, time_s: f64) -> Option<f64> {
    (time_s > 0.0).then(|| distance_m / time_s * 3.6)
}

#[cfg(test)]
mod tests;
