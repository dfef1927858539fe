//! Stage 2, route: geometry, cleaned elevation, grade over distance and street classes.
//!
//! - Distance: geodesic (WGS 84, `geo::Geodesic`, points as x = lon, y = lat) between
//!   consecutive points, summed; joined track segments are connected by a straight line.
//! - Elevation cleaning ([`clean_elevation`]): spikes rejected (a Hampel filter over a distance
//!   window), gaps filled by linear interpolation over distance, then the profile is resampled
//!   onto a uniform distance grid and smoothed with a centred moving average over a fixed
//!   DISTANCE window (not a number of points), so a dense 1 Hz log and a sparse router export of
//!   the same road give the same grade.
//! - Grade: sin(alpha) from the smoothed profile, alpha = atan(dh/dx) (thesis Eq. 8 input), as
//!   a [`GradeProfile`] over distance; totals: ascent, descent, largest height difference.
//! - Street classes per distance range ([`ClassRange`]): from a sidecar `<route>.toml` next to
//!   the GPX ([`sidecar`]), else from the GPX `<type>` of each track/route, else the stated
//!   default class [`DEFAULT_CLASS`] for the whole route.

pub mod curves;
pub mod dem;
pub mod filter;
pub mod map_roads;
pub mod matching;
pub mod roads;
pub mod sidecar;
pub mod street_class;
pub mod view;

pub use street_class::StreetClass;

use std::path::Path;

use geo::{Distance, Geodesic, Point};
use serde::Serialize;

use crate::cycle::{Cycle, DriveKind, GradeProfile};
use crate::error::{Error, Result};
use crate::ingest::{GpxRoute, MeasuredDrive};
use crate::scenario::Grid;

/// The class used where neither a sidecar nor a GPX `<type>` says anything: a main city
/// street (the thesis's middle class; a plausible reading for an unknown road).
pub const DEFAULT_CLASS: &str = "main";

/// Parameters of the elevation cleaning (documented defaults, all exposed).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RouteOptions {
    /// Width of the centred moving-average window over distance, m.
    pub smoothing_window_m: f64,
    /// Spacing of the uniform distance grid the profile is resampled to, m.
    pub grid_step_m: f64,
    /// Half-width of the spike-detection window over distance, m.
    pub spike_window_m: f64,
    /// A point further than this from the window's median elevation (and more than 3 scaled
    /// MADs) is a spike and dropped, m.
    pub spike_threshold_m: f64,
    /// The street class where neither a sidecar nor a GPX `<type>` says one
    /// (`--street-class`; [`DEFAULT_CLASS`] unless set).
    pub default_class: String,
}

impl Default for RouteOptions {
    fn default() -> Self {
        RouteOptions {
            smoothing_window_m: 200.0,
            grid_step_m: 5.0,
            spike_window_m: 100.0,
            spike_threshold_m: 10.0,
            default_class: DEFAULT_CLASS.to_string(),
        }
    }
}

/// One stretch of road with one street class.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClassRange {
    pub start_m: f64,
    pub end_m: f64,
    /// Class name, looked up in the profile's (or the sidecar's) class table.
    pub class: String,
}

/// Where the street classes came from.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ClassSource {
    /// A sidecar TOML (path).
    Sidecar(String),
    /// The GPX `<type>` tags.
    GpxType,
    /// Nothing said anything: [`DEFAULT_CLASS`] everywhere.
    Default,
    /// The roads of a matched OpenStreetMap file (path); unmatched stretches keep the default.
    Map(String),
    /// A router's export (format name): its road classes.
    Router(String),
}

/// Route totals (report tables).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RouteTotals {
    pub length_m: f64,
    /// Sum of rises of the cleaned profile, m.
    pub ascent_m: f64,
    /// Sum of falls of the cleaned profile, m (positive).
    pub descent_m: f64,
    /// Highest minus lowest point of the cleaned profile, m.
    pub height_difference_m: f64,
    pub min_elevation_m: f64,
    pub max_elevation_m: f64,
    pub start_elevation_m: f64,
    pub end_elevation_m: f64,
}

/// A route ready for the profile stage.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Route {
    pub name: String,
    /// File path as given.
    pub source: String,
    /// Which reader read the GPX (the one streaming pass).
    pub reader: String,
    /// Region by location (Japan, Austria) for the default grid mix; `None` elsewhere.
    pub region: Option<Grid>,
    /// Free-text note, e.g. that the route is an approximation (from the sidecar).
    pub note: Option<String>,
    pub lat_deg: Vec<f64>,
    pub lon_deg: Vec<f64>,
    /// Elevation per point as read, m (NaN where missing).
    pub elevation_m: Vec<f64>,
    /// Cumulative geodesic distance per point, m (non-decreasing).
    pub distance_m: Vec<f64>,
    /// Cleaned elevation on the uniform grid of `grade.distance_m`, m.
    pub elevation_clean_m: Vec<f64>,
    /// sin(alpha) over distance (the uniform grid).
    pub grade: GradeProfile,
    /// False when the file had no elevation (flat profile).
    pub has_elevation: bool,
    pub classes: Vec<ClassRange>,
    pub class_source: ClassSource,
    /// Class definitions from the sidecar (used for names the profile does not define).
    pub class_definitions: Vec<StreetClass>,
    pub totals: RouteTotals,
    pub warnings: Vec<String>,
    /// What the road says along the route (a matched map or a router file), over `distance_m`.
    pub road: Option<roads::RoadInfo>,
}

impl Route {
    /// Reads a GPX file and its sidecar `<stem>.toml` (when present) into a route.
    pub fn load(path: &Path) -> Result<Route> {
        let gpx = crate::ingest::gpx::load_gpx(path)?;
        Route::from_gpx(&gpx, Some(path), &RouteOptions::default())
    }

    /// Builds a route from parsed GPX; `path` locates the sidecar (none when `None`).
    pub fn from_gpx(gpx: &GpxRoute, path: Option<&Path>, options: &RouteOptions) -> Result<Route> {
        let sidecar_path = path.map(|p| p.with_extension("toml")).filter(|p| p.is_file());
        let sidecar = match &sidecar_path {
            Some(p) => Some((sidecar::Sidecar::load(p)?, p.display().to_string())),
            None => None,
        };
        Route::from_gpx_with(gpx, sidecar.as_ref().map(|(car, source)| (car, source.as_str())), options)
    }

    /// Builds a route from parsed GPX and an already read sidecar `(sidecar, its source name)`
    /// (embedded built-in routes have no file beside them).
    pub fn from_gpx_with(
        gpx: &GpxRoute,
        sidecar: Option<(&sidecar::Sidecar, &str)>,
        options: &RouteOptions,
    ) -> Result<Route> {
        validate_options(options, &gpx.source)?;
        let lat_deg: Vec<f64> = gpx.points.iter().map(|p| p.lat_deg).collect();
        let lon_deg: Vec<f64> = gpx.points.iter().map(|p| p.lon_deg).collect();
        let elevation_m: Vec<f64> = gpx.points.iter().map(|p| p.elevation_m.unwrap_or(f64::NAN)).collect();
        let distance_m = cumulative_distance(&lat_deg, &lon_deg);
        let length_m = distance_m.last().copied().unwrap_or(0.0);
        let mut warnings = gpx.warnings.clone();
        for &start in gpx.segment_starts.iter().skip(1) {
            let jump = distance_m[start] - distance_m[start - 1];
            if jump > 1000.0 {
                warnings.push(format!(
                    "{}: {:.1} km straight line between joined segments at {:.1} km",
                    gpx.source,
                    jump / 1000.0,
                    distance_m[start - 1] / 1000.0
                ));
            }
        }
        if length_m <= 0.0 {
            warnings.push(format!("{}: the route has zero length", gpx.source));
        }
        crate::limits::check_grid(length_m, options.grid_step_m, &gpx.source)?;
        let cleaned = clean_elevation(&distance_m, &elevation_m, options);
        if cleaned.spikes > 0 {
            warnings.push(format!("{}: {} elevation spikes rejected", gpx.source, cleaned.spikes));
        }
        // Street classes.
        let mut note = None;
        let mut class_definitions = Vec::new();
        let mut name = gpx.name.clone();
        let mut region = region_of(lat_deg.first().copied().unwrap_or(0.0), lon_deg.first().copied().unwrap_or(0.0));
        let (classes, class_source) = if let Some((car, sidecar_source)) = sidecar {
            let ranges = car.ranges(length_m, sidecar_source, &mut warnings)?;
            note = car.note.clone();
            class_definitions = car.classes.clone();
            if let Some(n) = &car.name {
                name = n.clone();
            }
            if let Some(r) = car.region {
                region = Some(r);
            }
            (ranges, ClassSource::Sidecar(sidecar_source.to_string()))
        } else if let Some(ranges) = classes_from_types(gpx, &distance_m, &options.default_class, &mut warnings) {
            (ranges, ClassSource::GpxType)
        } else {
            (
                vec![ClassRange { start_m: 0.0, end_m: length_m, class: options.default_class.clone() }],
                ClassSource::Default,
            )
        };
        let totals = totals_of(length_m, &cleaned.elevation_m);
        Ok(Route {
            name,
            source: gpx.source.clone(),
            reader: gpx.reader.to_string(),
            region,
            note,
            lat_deg,
            lon_deg,
            elevation_m,
            distance_m,
            elevation_clean_m: cleaned.elevation_m,
            grade: cleaned.grade,
            has_elevation: gpx.points.iter().any(|p| p.elevation_m.is_some()),
            classes,
            class_source,
            class_definitions,
            totals,
            warnings,
            road: None,
        })
    }

    /// Takes the street classes from what the road says: each stretch with a class keeps it,
    /// the rest (unmatched) keeps the route's default class.
    pub fn apply_road(&mut self, road: roads::RoadInfo, default_class: &str) {
        let mut classes: Vec<ClassRange> = Vec::new();
        for s in &road.stretches {
            let class = s.class.unwrap_or(default_class);
            match classes.last_mut() {
                Some(last) if last.class == class => last.end_m = s.end_m,
                _ => classes.push(ClassRange { start_m: s.start_m, end_m: s.end_m, class: class.to_string() }),
            }
        }
        if let Some(last) = classes.last_mut() {
            last.end_m = self.length_m();
        }
        if !classes.is_empty() {
            self.classes = classes;
        }
        self.class_source = match &road.source {
            roads::RoadSource::Map(file) => ClassSource::Map(file.clone()),
            roads::RoadSource::Router(format) => ClassSource::Router(format.clone()),
        };
        self.road = Some(road);
    }

    /// Route length, m.
    pub fn length_m(&self) -> f64 {
        self.totals.length_m
    }

    /// Length per class name, m, in first-appearance order.
    pub fn class_lengths(&self) -> Vec<(String, f64)> {
        let mut out: Vec<(String, f64)> = Vec::new();
        for range in &self.classes {
            let len = range.end_m - range.start_m;
            match out.iter_mut().find(|(n, _)| *n == range.class) {
                Some(entry) => entry.1 += len,
                None => out.push((range.class.clone(), len)),
            }
        }
        out
    }
}

fn validate_options(o: &RouteOptions, source: &str) -> Result<()> {
    for (name, v) in [
        ("smoothing_window_m", o.smoothing_window_m),
        ("grid_step_m", o.grid_step_m),
        ("spike_window_m", o.spike_window_m),
        ("spike_threshold_m", o.spike_threshold_m),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(Error::input(source, name, format!("{v}: expected a positive number of metres")));
        }
    }
    Ok(())
}

/// Region (grid mix) of a point: the country of the grid-factor table whose box contains it
/// ([`crate::grid_factors::country_at`]); `None` where the table has no country.
pub fn region_of(lat_deg: f64, lon_deg: f64) -> Option<Grid> {
    crate::grid_factors::country_at(lat_deg, lon_deg).and_then(|f| Grid::country(f.code))
}

/// Geodesic distance between two points given in degrees, m.
pub fn geodesic_m(lat1_deg: f64, lon1_deg: f64, lat2_deg: f64, lon2_deg: f64) -> f64 {
    Geodesic.distance(Point::new(lon1_deg, lat1_deg), Point::new(lon2_deg, lat2_deg))
}

/// The position at distance `s` along a polyline with cumulative distances `distance_m`
/// (linear between its points; clamped to the ends), degrees.
pub fn position_at(distance_m: &[f64], lat_deg: &[f64], lon_deg: &[f64], s: f64) -> (f64, f64) {
    let n = distance_m.len().min(lat_deg.len()).min(lon_deg.len());
    if n < 2 {
        return (lat_deg.first().copied().unwrap_or(0.0), lon_deg.first().copied().unwrap_or(0.0));
    }
    let k = distance_m[..n].partition_point(|&d| d < s).clamp(1, n - 1);
    let span = distance_m[k] - distance_m[k - 1];
    let w = if span > 0.0 { ((s - distance_m[k - 1]) / span).clamp(0.0, 1.0) } else { 0.0 };
    (lat_deg[k - 1] + w * (lat_deg[k] - lat_deg[k - 1]), lon_deg[k - 1] + w * (lon_deg[k] - lon_deg[k - 1]))
}

/// Cumulative geodesic distance along the points, m (first = 0).
pub fn cumulative_distance(lat_deg: &[f64], lon_deg: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(lat_deg.len());
    let mut total = 0.0;
    for k in 0..lat_deg.len() {
        if k > 0 {
            let (a, b) = ((lat_deg[k - 1], lon_deg[k - 1]), (lat_deg[k], lon_deg[k]));
            if a != b {
                total += geodesic_m(a.0, a.1, b.0, b.1);
            }
        }
        out.push(total);
    }
    out
}

/// A cleaned elevation profile on a uniform distance grid, with its grade.
#[derive(Debug, Clone, PartialEq)]
pub struct CleanedElevation {
    /// Smoothed elevation at `grade.distance_m`, m (0 everywhere when nothing was known).
    pub elevation_m: Vec<f64>,
    pub grade: GradeProfile,
    /// Points dropped as spikes.
    pub spikes: usize,
}

/// Cleans an elevation series given over (non-decreasing) distance: spikes out, gaps filled,
/// resampled to `grid_step_m`, smoothed over `smoothing_window_m`; grade sin(alpha) from the
/// smoothed profile by central differences over a baseline of `smoothing_window_m`. NaN marks a missing value; all missing gives a
/// flat profile at 0 m.
pub fn clean_elevation<E: Copy + Into<f64>>(
    distance_m: &[f64],
    elevation_m: &[E],
    options: &RouteOptions,
) -> CleanedElevation {
    // Nothing per point is copied (a days-long drive has tens of millions of points): spikes
    // are flags, and the known points are read in place.
    let n = distance_m.len().min(elevation_m.len());
    let length = distance_m.get(n.wrapping_sub(1)).copied().unwrap_or(0.0);
    let ele = |k: usize| -> f64 { elevation_m[k].into() };
    let spike = spike_flags(distance_m, elevation_m, options);
    let spikes = spike.iter().filter(|&&s| s).count();
    let known = |k: usize| !spike[k] && ele(k).is_finite();
    let step = options.grid_step_m;
    let nodes = ((length / step).ceil() as usize).max(1) + 1;
    let grid = |i: usize| (i as f64 * step).min(length);
    // Linear resample over the known points in one forward sweep (distance is sorted): `below`
    // is the last known point before x (or the first known one), `above` the next known one.
    let mut raw = Vec::with_capacity(nodes);
    let next_known = |from: usize| (from..n).find(|&k| known(k));
    let mut below = next_known(0);
    let mut above = below.and_then(|k| next_known(k + 1));
    for i in 0..nodes {
        let x = grid(i);
        let Some(mut b) = below else {
            raw.push(0.0);
            continue;
        };
        while let Some(a) = above
            && distance_m[a] < x
        {
            b = a;
            above = next_known(a + 1);
        }
        below = Some(b);
        raw.push(match above {
            _ if x <= distance_m[b] => ele(b),
            None => ele(b),
            Some(a) if distance_m[a] <= x => ele(a),
            Some(a) => ele(b) + (ele(a) - ele(b)) * ((x - distance_m[b]) / (distance_m[a] - distance_m[b])),
        });
    }
    drop(spike);
    let smooth = moving_average(&raw, step, options.smoothing_window_m);
    drop(raw);
    // Slope over a baseline as long as the smoothing window (a second, difference-based
    // smoothing: a 1-step difference of a box average still carries the noise of the points
    // entering and leaving the window).
    let half = ((options.smoothing_window_m / step / 2.0).round() as usize).max(1);
    let mut grade = Vec::with_capacity(nodes);
    for i in 0..nodes {
        let (a, b) = (i.saturating_sub(half), (i + half).min(nodes - 1));
        let dx = grid(b) - grid(a);
        let tan = if dx > 0.0 { (smooth[b] - smooth[a]) / dx } else { 0.0 };
        grade.push(tan / (1.0 + tan * tan).sqrt());
    }
    // GradeProfile needs strictly increasing distance: a zero-length route has two nodes at 0.
    let mut distance: Vec<f64> = (0..nodes).map(grid).collect();
    let mut smooth = smooth;
    if nodes >= 2 && distance[nodes - 1] <= distance[nodes - 2] {
        distance.pop();
        grade.pop();
        smooth.pop();
    }
    CleanedElevation { elevation_m: smooth, grade: GradeProfile { distance_m: distance, grade }, spikes }
}

/// Hampel filter over distance: a value further than `spike_threshold_m` and 3 scaled MADs
/// from the median of its neighbours within +-`spike_window_m` (at most 32 each side) is a
/// spike. Returns a flag per point (the neighbours are always the original values).
pub(crate) fn spike_flags<E: Copy + Into<f64>>(
    distance_m: &[f64],
    elevation_m: &[E],
    options: &RouteOptions,
) -> Vec<bool> {
    const MAX_SIDE: usize = 32;
    let n = distance_m.len().min(elevation_m.len());
    let value = |k: usize| -> f64 { elevation_m[k].into() };
    let mut flags = vec![false; n];
    let mut window = Vec::with_capacity(2 * MAX_SIDE + 1);
    for i in 0..n {
        let here = value(i);
        if !here.is_finite() {
            continue;
        }
        window.clear();
        let lo = i.saturating_sub(MAX_SIDE);
        let hi = (i + MAX_SIDE + 1).min(n);
        for j in lo..hi {
            let there = value(j);
            if j != i && there.is_finite() && (distance_m[j] - distance_m[i]).abs() <= options.spike_window_m {
                window.push(there);
            }
        }
        if window.len() < 2 {
            continue;
        }
        let median = median_of(&mut window);
        let deviation = (here - median).abs();
        if deviation <= options.spike_threshold_m {
            continue;
        }
        for v in window.iter_mut() {
            *v = (*v - median).abs();
        }
        let mad = median_of(&mut window) * 1.4826;
        if deviation > 3.0 * mad {
            flags[i] = true;
        }
    }
    flags
}

fn median_of(values: &mut [f64]) -> f64 {
    let m = values.len() / 2;
    let even = values.len() % 2 == 0;
    let (low, upper, _) = values.select_nth_unstable_by(m, f64::total_cmp);
    let upper = *upper;
    if even {
        let lower = low.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        0.5 * (lower + upper)
    } else {
        upper
    }
}

/// Centred moving average over a distance window on a uniform grid (prefix sums, O(n)); the
/// window is cut symmetrically at the ends so that the ends keep their level.
pub fn moving_average(values: &[f64], step_m: f64, window_m: f64) -> Vec<f64> {
    let n = values.len();
    let half = ((window_m / step_m) / 2.0).round() as usize;
    let mut prefix = Vec::with_capacity(n + 1);
    prefix.push(0.0);
    for &v in values {
        prefix.push(prefix[prefix.len() - 1] + v);
    }
    (0..n)
        .map(|i| {
            let h = half.min(i).min(n - 1 - i);
            let (a, b) = (i - h, i + h + 1);
            (prefix[b] - prefix[a]) / (b - a) as f64
        })
        .collect()
}

fn totals_of(length_m: f64, smooth: &[f64]) -> RouteTotals {
    let (mut ascent, mut descent) = (0.0, 0.0);
    for w in smooth.windows(2) {
        let d = w[1] - w[0];
        if d > 0.0 {
            ascent += d;
        } else {
            descent -= d;
        }
    }
    let min = smooth.iter().copied().fold(f64::INFINITY, f64::min);
    let max = smooth.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    RouteTotals {
        length_m,
        ascent_m: ascent,
        descent_m: descent,
        height_difference_m: if smooth.is_empty() { 0.0 } else { max - min },
        min_elevation_m: if smooth.is_empty() { 0.0 } else { min },
        max_elevation_m: if smooth.is_empty() { 0.0 } else { max },
        start_elevation_m: smooth.first().copied().unwrap_or(0.0),
        end_elevation_m: smooth.last().copied().unwrap_or(0.0),
    }
}

/// Maps a GPX `<type>` (or OSM highway tag) to a built-in class name.
pub fn class_for_type(tag: &str) -> Option<&'static str> {
    let t = tag.trim().to_ascii_lowercase().replace(['-', '_'], " ");
    match t.as_str() {
        "small" | "small street" | "small city street" | "residential" | "living street" | "service"
        | "unclassified" | "tertiary" => Some("small"),
        "main" | "main street" | "main city street" | "primary" | "secondary" | "trunk" => Some("main"),
        "highway" | "city highway" | "expressway" | "urban expressway" | "motorway" | "freeway" | "interstate" => {
            Some("highway")
        }
        // Routers' road classes (OSM highway=*, GraphHopper road_class, OSRM/Valhalla classes).
        "motorway link" | "trunk link" | "primary link" | "secondary link" | "road" => Some("main"),
        "tertiary link" | "track" | "living" | "service road" => Some("small"),
        _ => None,
    }
}

fn classes_from_types(
    gpx: &GpxRoute,
    distance_m: &[f64],
    default_class: &str,
    warnings: &mut Vec<String>,
) -> Option<Vec<ClassRange>> {
    let mapped: Vec<Option<&'static str>> =
        gpx.parts.iter().map(|p| p.type_.as_deref().and_then(class_for_type)).collect();
    if mapped.iter().all(Option::is_none) {
        let unknown: Vec<&str> = gpx.parts.iter().filter_map(|p| p.type_.as_deref()).collect();
        if !unknown.is_empty() {
            warnings.push(format!(
                "{}: <type> {} is not a street class (small, main, highway): default class {default_class:?} used",
                gpx.source,
                crate::text::quote(unknown.first().copied().unwrap_or_default())
            ));
        }
        return None;
    }
    let length = distance_m.last().copied().unwrap_or(0.0);
    let mut ranges: Vec<ClassRange> = Vec::new();
    for (k, part) in gpx.parts.iter().enumerate() {
        let start = distance_m.get(part.first_point).copied().unwrap_or(length);
        let end = gpx.parts.get(k + 1).and_then(|p| distance_m.get(p.first_point).copied()).unwrap_or(length);
        if end <= start {
            continue;
        }
        let class = mapped[k].unwrap_or(default_class).to_string();
        match ranges.last_mut() {
            Some(last) if last.class == class => last.end_m = end,
            _ => ranges.push(ClassRange { start_m: start, end_m: end, class }),
        }
    }
    if ranges.is_empty() { None } else { Some(ranges) }
}

/// A measured drive as a [`Cycle`] (kind `MeasuredDrive`): its own speed trace on its own
/// time base (models resample it to their step); grade from its elevation over the travelled
/// distance (trapezoid integral of speed), cleaned like a route's, when the file has elevation.
pub fn measured_cycle(drive: &MeasuredDrive, options: &RouteOptions) -> Result<Cycle> {
    validate_options(options, &drive.source)?;
    let cycle = Cycle::new(
        drive.name.clone(),
        drive.source.clone(),
        DriveKind::MeasuredDrive,
        drive.time_s.clone(),
        drive.speed_mps.clone(),
    )?;
    with_measured_grade(cycle, drive.elevation_m.as_deref(), &drive.warnings, options)
}

/// [`measured_cycle`] consuming the drive: its time and speed columns become the cycle's
/// without a copy, and its elevation column is freed once the grade is built (days-long
/// drives: hundreds of MB).
pub fn measured_cycle_owned(drive: MeasuredDrive, options: &RouteOptions) -> Result<Cycle> {
    validate_options(options, &drive.source)?;
    let MeasuredDrive { name, source, time_s, speed_mps, elevation_m, warnings, .. } = drive;
    let cycle = Cycle::new(name, source, DriveKind::MeasuredDrive, time_s, speed_mps)?;
    with_measured_grade(cycle, elevation_m.as_deref(), &warnings, options)
}

/// Grade over travelled distance from the drive's elevation (flat without one).
fn with_measured_grade(
    mut cycle: Cycle,
    elevation: Option<&[f32]>,
    warnings: &[String],
    options: &RouteOptions,
) -> Result<Cycle> {
    // A drive that never moves has no consumption per distance (limits.rs).
    crate::limits::check_moves(&cycle.time_s, &cycle.speed_mps, &cycle.source)?;
    cycle.warnings = warnings.to_vec();
    if let Some(elevation) = elevation {
        let (time_s, speed_mps) = (&cycle.time_s, &cycle.speed_mps);
        let mut travelled = Vec::with_capacity(time_s.len());
        let mut total = 0.0;
        for k in 0..time_s.len() {
            if k > 0 {
                total += 0.5 * (speed_mps[k] + speed_mps[k - 1]) * (time_s[k] - time_s[k - 1]);
            }
            travelled.push(total);
        }
        crate::limits::check_grid(total, options.grid_step_m, &cycle.source)?;
        let cleaned = clean_elevation(&travelled, elevation, options);
        drop(travelled);
        if cleaned.spikes > 0 {
            cycle.warnings.push(format!("{}: {} elevation spikes rejected", cycle.source, cleaned.spikes));
        }
        cycle = cycle.with_grade(cleaned.grade);
    } else {
        cycle.warnings.push(format!("{}: no elevation column: the drive is treated as flat", cycle.source));
    }
    Ok(cycle)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn geodesic_distance_of_known_arcs() {
        // One degree of latitude at the equator is 110,574 m on WGS 84.
        assert!((geodesic_m(0.0, 0.0, 1.0, 0.0) - 110_574.4).abs() < 1.0);
        // One degree of longitude at the equator is 111,319.5 m.
        assert!((geodesic_m(0.0, 0.0, 0.0, 1.0) - 111_319.5).abs() < 1.0);
        let d = cumulative_distance(&[35.0, 35.001, 35.001, 35.002], &[136.0; 4]);
        assert_eq!(d.len(), 4);
        assert_eq!(d[1], d[2]);
        assert!((d[3] - 2.0 * d[1]).abs() < 0.01);
    }

    /// Smooth hill: 20 m high, 2 km long, on a 6 km road.
    fn hill(x: f64) -> f64 {
        if (2000.0..4000.0).contains(&x) {
            10.0 * (1.0 - ((x - 2000.0) / 2000.0 * std::f64::consts::TAU).cos())
        } else {
            0.0
        }
    }

    #[test]
    fn noisy_dense_and_clean_sparse_profiles_give_the_same_grade() {
        // Tolerance: grades agree within 0.004 (0.4 % grade) everywhere away from the ends.
        const TOLERANCE: f64 = 0.004;
        let options = RouteOptions::default();
        let sparse_x: Vec<f64> = (0..=60).map(|k| k as f64 * 100.0).collect();
        let sparse_e: Vec<f64> = sparse_x.iter().map(|&x| hill(x)).collect();
        let clean = clean_elevation(&sparse_x, &sparse_e, &options);
        // Dense 2 m spacing with +-1.5 m pseudo-random noise and a few 40 m spikes.
        let dense_x: Vec<f64> = (0..=3000).map(|k| k as f64 * 2.0).collect();
        let mut state = 12345u64;
        let dense_e: Vec<f64> = dense_x
            .iter()
            .enumerate()
            .map(|(k, &x)| {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                let noise = ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 3.0;
                hill(x) + noise + if k % 700 == 350 { 40.0 } else { 0.0 }
            })
            .collect();
        let noisy = clean_elevation(&dense_x, &dense_e, &options);
        assert!(noisy.spikes >= 4, "{}", noisy.spikes);
        let mut worst = 0.0f64;
        for x in (200..5800).step_by(10) {
            let x = x as f64;
            worst = worst.max((clean.grade.at(x) - noisy.grade.at(x)).abs());
        }
        assert!(worst < TOLERANCE, "worst grade difference {worst}");
        // The hill's true maximum slope is pi*20/2000 = 0.0314; smoothing over 200 m keeps
        // most of it.
        let max = clean.grade.grade.iter().copied().fold(0.0f64, f64::max);
        assert!((max - 0.0314).abs() < 0.004, "{max}");
    }

    #[test]
    fn grade_is_sine_of_the_slope_and_totals_add_up() {
        // 10 % ramp over 1 km, then flat.
        let x: Vec<f64> = (0..=20).map(|k| k as f64 * 100.0).collect();
        let e: Vec<f64> = x.iter().map(|&x| if x <= 1000.0 { 0.1 * x } else { 100.0 }).collect();
        let cleaned = clean_elevation(&x, &e, &RouteOptions::default());
        let expected = 0.1 / (1.0f64 + 0.01).sqrt();
        assert!((cleaned.grade.at(500.0) - expected).abs() < 1e-9, "{}", cleaned.grade.at(500.0));
        assert!(cleaned.grade.at(1800.0).abs() < 1e-9);
        let totals = totals_of(2000.0, &cleaned.elevation_m);
        assert!((totals.ascent_m - 100.0).abs() < 1e-6 && totals.descent_m < 1e-9, "{totals:?}");
        assert!((totals.height_difference_m - 100.0).abs() < 1e-6);
    }

    #[test]
    fn missing_elevation_is_filled_and_none_is_flat() {
        let x = [0.0, 100.0, 200.0, 300.0];
        let cleaned = clean_elevation(&x, &[0.0, f64::NAN, f64::NAN, 30.0], &RouteOptions::default());
        let k = cleaned.grade.distance_m.iter().position(|&d| d >= 150.0).unwrap();
        assert!(cleaned.elevation_m[k] > 5.0 && cleaned.elevation_m[k] < 25.0);
        let flat = clean_elevation(&x, &[f64::NAN; 4], &RouteOptions::default());
        assert!(flat.grade.grade.iter().all(|&g| g == 0.0));
    }

    #[test]
    fn type_tags_map_to_classes() {
        assert_eq!(class_for_type("Motorway"), Some("highway"));
        assert_eq!(class_for_type("main_street"), Some("main"));
        assert_eq!(class_for_type("hiking"), None);
        assert_eq!(region_of(35.157, 136.926).map(Grid::as_str), Some("jp"));
        assert_eq!(region_of(48.2, 16.37).map(Grid::as_str), Some("at"));
        assert_eq!(region_of(51.3, 12.4).map(Grid::as_str), Some("de"));
        assert_eq!(region_of(30.0, -40.0), None);
    }
}
