//! GPX files as drives: split into drives where the track does not continue, then each drive
//! driven with its recorded speed and/or the synthetic profiles asked for.
//!
//! Splitting (issue 12): the file's tracks, segments and routes are taken in file order; a part
//! whose first point lies within `join_distance_m` of the previous part's last point continues
//! the drive (the gap is bridged by a straight line and flagged), a larger gap starts a new
//! drive named by its part's `<name>`. A jump between two consecutive points of one part that is
//! longer than the join distance splits the same way, so no straight line longer than the join
//! distance is ever simulated. Pieces shorter than [`MIN_DRIVE_M`] are dropped with a warning.

use std::path::Path;

use super::recorded::{self, Cleaning, RecordedOptions};
use super::{Drive, DriveOptions, LoadedInput, Trace, file_stem, profile_labels};
use crate::error::{Error, Result};
use crate::ingest::gpx::{GpxPart, GpxRoute, load_gpx, parse_gpx};
use crate::ingest::source::SourceFile;
use crate::profile::{self, DEFAULT_SEED, ProfileSpec};
use crate::route::sidecar::Sidecar;
use crate::route::view::{self, RouteView};
use crate::route::{ClassSource, Route, RouteOptions, geodesic_m};

/// Drives shorter than this are dropped (a stray point or two between real drives), m.
pub const MIN_DRIVE_M: f64 = 10.0;

/// A GPX file with its sidecar `<stem>.toml` when there is one.
pub fn load_file(path: &Path, options: &DriveOptions) -> Result<LoadedInput> {
    let (mut gpx, router) = super::on_map::load_route_file(path)?;
    let heights = match &options.dem {
        Some(dir) => Some(terrain_heights(&mut gpx, dir)?),
        None => None,
    };
    let sidecar_path = path.with_extension("toml");
    let sidecar = if sidecar_path.is_file() {
        Some((Sidecar::load(&sidecar_path)?, sidecar_path.display().to_string()))
    } else {
        None
    };
    let source = SourceFile::read(path)?;
    let mut loaded = build(gpx, sidecar, Some(source), file_stem(path), options, router)?;
    if let Some(text) = heights {
        loaded.provenance.push(("Heights".to_string(), text));
    }
    Ok(loaded)
}

/// Replaces the points' elevations by the terrain model's where a tile covers them; what was
/// done, for the page.
fn terrain_heights(gpx: &mut GpxRoute, dir: &Path) -> Result<String> {
    let mut dem = crate::route::dem::Dem::open(dir)?;
    let (mut from_dem, mut had_ele) = (0usize, 0usize);
    for point in &mut gpx.points {
        had_ele += usize::from(point.elevation_m.is_some());
        if let Some(h) = dem.height_m(point.lat_deg, point.lon_deg)? {
            point.elevation_m = Some(h);
            from_dem += 1;
        }
    }
    let n = gpx.points.len();
    Ok(format!(
        "terrain model: SRTM tiles from {} for {from_dem} of {n} points (the file had elevations at {had_ele}); \
         the rest keep the file's",
        dir.display()
    ))
}

/// The number of drives of a GPX file (its split, nothing built).
pub fn count_file(path: &Path, options: &DriveOptions) -> Result<usize> {
    let gpx = load_gpx(path)?;
    Ok(split(gpx, &SplitOptions::new(options.join_distance_m, options.parking_pause_s)).drives.len())
}

/// A built-in route (embedded GPX and sidecar).
pub fn load_built_in(name: &str, gpx_text: &str, sidecar_text: &str, options: &DriveOptions) -> Result<LoadedInput> {
    let source = format!("built-in {name} (routes/nagoya.gpx, embedded)");
    let gpx = parse_gpx(gpx_text.as_bytes(), &source, "nagoya")?;
    let sidecar = Sidecar::parse(sidecar_text, "built-in routes/nagoya.toml")?;
    let file = SourceFile::from_bytes(&source, gpx_text.as_bytes());
    build(gpx, Some((sidecar, "built-in routes/nagoya.toml".to_string())), Some(file), "nagoya".into(), options, None)
}

/// How a GPX file is cut into drives (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SplitOptions {
    /// Untimed tracks: the largest gap that continues a drive, m.
    pub join_distance_m: f64,
    /// Timed tracks: a standstill or a recording pause longer than this ends a drive, s.
    pub parking_pause_s: f64,
    /// A standstill: the fixes stay within this radius of where the car stopped, m.
    pub standstill_radius_m: f64,
    /// Faster than this between two fixes is impossible for a car, m/s.
    pub max_speed_mps: f64,
    /// A recording pause longer than the parking pause continues the drive only when the car
    /// covered the gap at least this fast (it was driving while the logger was off), m/s.
    pub min_gap_speed_mps: f64,
    /// A recording pause longer than this always ends the drive, s.
    pub max_bridged_gap_s: f64,
    /// Points looked ahead for the end of an outlier (a fix or a few off the road).
    pub outlier_points: usize,
}

impl SplitOptions {
    pub fn new(join_distance_m: f64, parking_pause_s: f64) -> SplitOptions {
        SplitOptions {
            join_distance_m,
            parking_pause_s,
            standstill_radius_m: 25.0,
            max_speed_mps: 250.0 / 3.6,
            min_gap_speed_mps: 10.0 / 3.6,
            max_bridged_gap_s: 1800.0,
            outlier_points: 3,
        }
    }
}

/// Why a drive ended where it did.
#[derive(Debug, Clone, PartialEq)]
pub enum Cut {
    /// Untimed points further apart than the join distance, m.
    Gap(f64),
    /// A standstill or a recording pause longer than the parking pause, s.
    Parked(f64),
    /// The next fix is on another (local solar) day.
    NewDay,
    /// A step no car can drive, m.
    Jump(f64),
    /// A new route (`<rte>`) that does not start where the previous one ended, m.
    NewRoute(f64),
}

impl Cut {
    fn describe(&self) -> String {
        match self {
            Cut::Gap(m) => format!("gap of {:.1} km", m / 1000.0),
            Cut::Parked(s) => format!("parked {}", duration_text(*s)),
            Cut::NewDay => "new day".to_string(),
            Cut::Jump(m) => format!("impossible jump of {:.1} km", m / 1000.0),
            Cut::NewRoute(m) => format!("next route {:.1} km away", m / 1000.0),
        }
    }
}

fn duration_text(s: f64) -> String {
    if s >= 3600.0 { format!("{:.1} h", s / 3600.0) } else { format!("{:.0} min", s / 60.0) }
}

/// A GPX file split into drives, with what was removed.
#[derive(Debug, Clone)]
pub struct Split {
    pub drives: Vec<GpxRoute>,
    /// Gaps between parts bridged by a straight line, m.
    pub bridged_m: Vec<f64>,
    /// Why each drive after the first began.
    pub cuts: Vec<Cut>,
    /// Pieces too short to drive, dropped.
    pub dropped: usize,
    /// Single outlier fixes (or a few in a row) dropped.
    pub outliers: usize,
    /// Single timestamps out of line with their neighbours, dropped.
    pub time_outliers: usize,
    /// Distance not driven because of what was removed (outlier detours, short pieces), m.
    pub removed_m: f64,
    /// Time not driven: parking standstills cut out, short pieces, s.
    pub removed_s: f64,
}

impl Split {
    /// One line for the page: what was removed, in km and s.
    pub fn removed_text(&self) -> Option<String> {
        if self.outliers + self.time_outliers + self.dropped == 0 && self.removed_s <= 0.0 && self.removed_m <= 0.0 {
            return None;
        }
        Some(format!(
            "removed: {} outlier fix(es), {} timestamp(s) out of line, {} piece(s) too short to drive; {:.2} km and {:.0} s not driven",
            self.outliers,
            self.time_outliers,
            self.dropped,
            self.removed_m / 1000.0,
            self.removed_s
        ))
    }
}

fn step_m(a: &crate::ingest::GpxPoint, b: &crate::ingest::GpxPoint) -> f64 {
    geodesic_m(a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg)
}

/// Local solar day of a fix (longitude/15 hours from UTC): a day boundary without a time zone.
fn solar_day(t_s: f64, lon_deg: f64) -> i64 {
    ((t_s + lon_deg / 15.0 * 3600.0) / 86_400.0).floor() as i64
}

/// Marks single timestamps out of line with both timed neighbours (which agree with each
/// other) as dropped and counts them.
fn mark_time_outliers(gpx: &GpxRoute, keep: &mut [bool], out: &mut Split) {
    let timed = gpx.timed_points();
    for j in 1..timed.len().saturating_sub(1) {
        let (before, (k, here), after) = (timed[j - 1].1, timed[j], timed[j + 1].1);
        // Neither neighbour is itself an outlier already dropped.
        if after > before && (here < before || here > after) && keep[timed[j - 1].0] {
            keep[k] = false;
            out.time_outliers += 1;
        }
    }
}

/// Splits `gpx` into drives (module doc). A file that is one drive with nothing removed moves
/// into it whole (no copy of a 2-million-point track).
pub fn split(gpx: GpxRoute, options: &SplitOptions) -> Split {
    let mut walk = Walk::new(&gpx, options);
    // A single timestamp out of line with both neighbours, which agree with each other (an
    // hour ahead, a day behind), is the outlier, not the points after it: dropped alone first.
    if walk.timed {
        mark_time_outliers(&gpx, &mut walk.keep, &mut walk.out);
    }
    let mut k = 1usize;
    while k < gpx.points.len() {
        k = walk.step(k);
    }
    walk.finish();
    let Walk { keep, pieces, out, .. } = walk;
    assemble_pieces(gpx, pieces, &keep, out)
}

/// The walk over a file's points that decides where drives end (module doc).
struct Walk<'a> {
    gpx: &'a GpxRoute,
    options: &'a SplitOptions,
    timed: bool,
    segment_starts: std::collections::HashSet<usize>,
    part_starts: std::collections::HashSet<usize>,
    /// Points kept (outliers and parked fixes are not).
    keep: Vec<bool>,
    /// (first, end) point of each drive so far.
    pieces: Vec<(usize, usize)>,
    out: Split,
    /// First point of the current drive.
    begin: usize,
    /// Last kept point of the current drive.
    last: usize,
    /// Timed tracks: first fix of the current standstill candidate.
    anchor: usize,
}

impl<'a> Walk<'a> {
    fn new(gpx: &'a GpxRoute, options: &'a SplitOptions) -> Walk<'a> {
        Walk {
            gpx,
            options,
            timed: recorded::has_recorded_speed(gpx),
            segment_starts: gpx.segment_starts.iter().copied().collect(),
            part_starts: gpx.parts.iter().map(|p| p.first_point).collect(),
            keep: vec![true; gpx.points.len()],
            pieces: Vec::new(),
            out: Split {
                drives: Vec::new(),
                bridged_m: Vec::new(),
                cuts: Vec::new(),
                dropped: 0,
                outliers: 0,
                time_outliers: 0,
                removed_m: 0.0,
                removed_s: 0.0,
            },
            begin: 0,
            last: 0,
            anchor: 0,
        }
    }

    fn time(&self, k: usize) -> Option<f64> {
        self.gpx.points[k].unix_time_s.filter(|t| t.is_finite())
    }

    fn step_m(&self, a: usize, b: usize) -> f64 {
        step_m(&self.gpx.points[a], &self.gpx.points[b])
    }

    /// Whether the step from point `a` to point `b` is possible for a car.
    fn possible(&self, a: usize, b: usize) -> bool {
        let d = self.step_m(a, b);
        match (self.time(a), self.time(b)) {
            (Some(ta), Some(tb)) if self.timed => {
                d <= self.options.join_distance_m.min(50.0) || (tb > ta && d / (tb - ta) <= self.options.max_speed_mps)
            }
            _ => d <= self.options.join_distance_m,
        }
    }

    /// Ends the current drive before point `at` and starts the next one there.
    fn cut(&mut self, at: usize, why: Cut) {
        self.pieces.push((self.begin, at));
        self.out.cuts.push(why);
        self.begin = at;
    }

    /// Handles point `k`; returns the next point to look at.
    fn step(&mut self, k: usize) -> usize {
        if !self.keep[k] {
            return k + 1;
        }
        let gap = self.step_m(self.last, k);
        if self.gpx.from == crate::ingest::PointsFrom::Route {
            // Route points are one planned drive: their gaps are the route. A new route joins
            // when it starts where the previous one ended.
            if self.part_starts.contains(&k) && gap > self.options.join_distance_m {
                self.cut(k, Cut::NewRoute(gap));
            } else if self.part_starts.contains(&k) && gap > 1.0 {
                self.out.bridged_m.push(gap);
            }
            self.last = k;
            return k + 1;
        }
        if !self.possible(self.last, k) {
            return self.impossible(k, gap);
        }
        if self.timed && self.timed_step(k, gap) {
            return k + 1;
        }
        if self.segment_starts.contains(&k) && gap > 1.0 {
            self.out.bridged_m.push(gap);
        }
        self.last = k;
        k + 1
    }

    /// Point `k` cannot be reached from the last kept one: an outlier when a later point within
    /// [`SplitOptions::outlier_points`] can (dropped, its detour counted), else a jump or gap
    /// that ends the drive.
    fn impossible(&mut self, k: usize, gap: f64) -> usize {
        let n = self.gpx.points.len();
        let back = (k + 1..(k + 1 + self.options.outlier_points).min(n)).find(|&j| self.possible(self.last, j));
        if let Some(j) = back {
            let mut path = self.step_m(self.last, k);
            for i in k + 1..=j {
                path += self.step_m(i - 1, i);
            }
            let detour = path - self.step_m(self.last, j);
            self.keep[k..j].iter_mut().for_each(|flag| *flag = false);
            self.out.outliers += j - k;
            self.out.removed_m += detour.max(0.0);
            return j;
        }
        self.cut(k, if self.timed { Cut::Jump(gap) } else { Cut::Gap(gap) });
        self.last = k;
        self.anchor = k;
        k + 1
    }

    /// Timed tracks: a new day or a parking pause ends the drive at point `k` (returns true,
    /// `k` handled); a standstill longer than the parking pause that `k` leaves ends it at the
    /// departure.
    fn timed_step(&mut self, k: usize, gap: f64) -> bool {
        let (Some(ta), Some(tb)) = (self.time(self.last), self.time(k)) else {
            return false;
        };
        let (a, b) = (&self.gpx.points[self.last], &self.gpx.points[k]);
        let o = self.options;
        let dt = tb - ta;
        let new_day = solar_day(ta, a.lon_deg) != solar_day(tb, b.lon_deg) && dt > 60.0;
        let parked_gap = dt > o.parking_pause_s && (gap / dt < o.min_gap_speed_mps || dt > o.max_bridged_gap_s);
        if new_day || parked_gap {
            self.out.removed_s += dt;
            self.cut(k, if new_day { Cut::NewDay } else { Cut::Parked(dt) });
            self.last = k;
            self.anchor = k;
            return true;
        }
        // A standstill with the logger on: fixes within the radius of where the car stopped.
        if self.step_m(self.anchor, k) > o.standstill_radius_m {
            if let (Some(t_anchor), Some(t_last)) = (self.time(self.anchor), self.time(self.last))
                && t_last - t_anchor > o.parking_pause_s
            {
                // Parked from `anchor` to `last`: the drive ends at the arrival, the next one
                // starts at the departure; the standing fixes between go.
                let (anchor, last) = (self.anchor, self.last);
                self.keep.iter_mut().take(last).skip(anchor + 1).for_each(|flag| *flag = false);
                self.out.removed_s += t_last - t_anchor;
                if anchor > self.begin {
                    self.cut(last, Cut::Parked(t_last - t_anchor));
                } else {
                    self.begin = last;
                }
            }
            self.anchor = k;
        }
        false
    }

    /// The last drive: a parking standstill at the end of the recording is no driving either.
    fn finish(&mut self) {
        let n = self.gpx.points.len();
        if self.timed
            && let (Some(t_anchor), Some(t_last)) = (self.time(self.anchor), self.time(self.last))
            && t_last - t_anchor > self.options.parking_pause_s
            && self.anchor >= self.begin
        {
            self.keep[(self.anchor + 1).min(n)..].iter_mut().for_each(|flag| *flag = false);
            self.out.removed_s += t_last - t_anchor;
        }
        self.pieces.push((self.begin, n));
    }
}

/// The pieces of a walk as drives: pieces shorter than [`MIN_DRIVE_M`] dropped and counted, the
/// cuts kept for the drives that remain.
fn assemble_pieces(gpx: GpxRoute, pieces: Vec<(usize, usize)>, keep: &[bool], mut out: Split) -> Split {
    let length_of = |piece: &GpxRoute| -> f64 { piece.points.windows(2).map(|w| step_m(&w[0], &w[1])).sum() };
    let span_of = |piece: &GpxRoute| -> f64 {
        let mut times = piece.points.iter().filter_map(|p| p.unix_time_s);
        let first = times.next();
        first.zip(times.last()).map(|(a, b)| b - a).unwrap_or(0.0)
    };
    if pieces.len() == 1 && keep.iter().all(|&k| k) {
        if gpx.points.len() < 2 || length_of(&gpx) < MIN_DRIVE_M {
            out.dropped = 1;
            return out;
        }
        let mut whole = gpx;
        whole.warnings.clear();
        out.drives.push(whole);
        return out;
    }
    let mut cuts = std::mem::take(&mut out.cuts).into_iter();
    for (index, (from, to)) in pieces.into_iter().enumerate() {
        let why = if index == 0 { None } else { cuts.next() };
        let piece = sub_route(&gpx, from, to, keep);
        let length = length_of(&piece);
        if piece.points.len() < 2 || length < MIN_DRIVE_M {
            out.dropped += 1;
            out.removed_m += length;
            out.removed_s += span_of(&piece);
        } else {
            if let Some(why) = why
                && !out.drives.is_empty()
            {
                out.cuts.push(why);
            }
            out.drives.push(piece);
        }
    }
    out
}

/// Points `from..to` of `gpx` as a route of their own, named by the part they start in.
fn sub_route(gpx: &GpxRoute, from: usize, to: usize, keep: &[bool]) -> GpxRoute {
    let first_part = gpx.points.get(from).map(|p| p.part).unwrap_or(0);
    let last_part = gpx.points.get(to.saturating_sub(1)).map(|p| p.part).unwrap_or(first_part);
    let parts: Vec<GpxPart> = (first_part..=last_part)
        .filter_map(|p| gpx.parts.get(p as usize))
        .map(|part| GpxPart { first_point: part.first_point.saturating_sub(from), ..part.clone() })
        .collect::<Vec<_>>();
    // Index in the piece of each original point (dropped points map to the next kept one).
    let mut new_index = Vec::with_capacity(to - from + 1);
    let mut points = Vec::with_capacity(to - from);
    for (k, p) in gpx.points[from..to].iter().enumerate() {
        new_index.push(points.len());
        if keep.get(from + k).copied().unwrap_or(true) {
            points.push(crate::ingest::GpxPoint { part: p.part - first_part, ..*p });
        }
    }
    new_index.push(points.len());
    let parts: Vec<GpxPart> = parts
        .into_iter()
        .map(|part| GpxPart { first_point: new_index[part.first_point.min(to - from)], ..part })
        .collect();
    let mut segment_starts: Vec<usize> = gpx
        .segment_starts
        .iter()
        .filter(|&&s| s > from && s < to)
        .map(|&s| new_index[s - from])
        .filter(|&s| s > 0 && s < points.len())
        .collect();
    segment_starts.dedup();
    segment_starts.insert(0, 0);
    let name = parts.first().and_then(|p| p.name.clone()).filter(|n| !n.trim().is_empty());
    GpxRoute {
        source: gpx.source.clone(),
        name: name.unwrap_or_else(|| gpx.name.clone()),
        version: gpx.version.clone(),
        reader: gpx.reader.clone(),
        from: gpx.from,
        points,
        parts,
        segment_starts,
        waypoints: gpx.waypoints,
        skipped: gpx.skipped.clone(),
        warnings: Vec::new(),
    }
}

/// The median speed between consecutive timed fixes, km/h (`None` for an untimed file).
fn typical_step_speed_kmh(gpx: &GpxRoute) -> Option<f64> {
    let mut speeds: Vec<f64> = gpx
        .points
        .windows(2)
        .filter_map(|w| {
            let dt = w[1].unix_time_s? - w[0].unix_time_s?;
            (dt > 0.0)
                .then(|| crate::route::geodesic_m(w[0].lat_deg, w[0].lon_deg, w[1].lat_deg, w[1].lon_deg) / dt * 3.6)
        })
        .collect();
    if speeds.is_empty() {
        return None;
    }
    let mid = speeds.len() / 2;
    Some(*speeds.select_nth_unstable_by(mid, f64::total_cmp).1)
}

fn build(
    gpx: GpxRoute,
    sidecar: Option<(Sidecar, String)>,
    source: Option<SourceFile>,
    stem: String,
    options: &DriveOptions,
    router: Option<crate::route::roads::RoadInfo>,
) -> Result<LoadedInput> {
    let (gpx_source, gpx_name) = (gpx.source.clone(), gpx.name.clone());
    let (gpx_reader, gpx_warnings) = (gpx.reader.to_string(), gpx.warnings.clone());
    let split_options = SplitOptions::new(options.join_distance_m, options.parking_pause_s);
    let typical_speed_kmh = typical_step_speed_kmh(&gpx);
    let pieces = split(gpx, &split_options);
    crate::limits::check_drives(pieces.drives.len(), &gpx_source)?;
    if pieces.drives.is_empty()
        && let Some(speed_kmh) = typical_speed_kmh
    {
        // Every step impossible for a car: say so with the bound, not only that nothing is left.
        crate::limits::SPEED_KMH.check(speed_kmh, &gpx_source, "the track's median speed between fixes")?;
    }
    if pieces.drives.is_empty() {
        return Err(Error::input(
            &gpx_source,
            "",
            format!("a track or route at least {MIN_DRIVE_M} m long (all parts are shorter)"),
        ));
    }
    let several = pieces.drives.len() > 1;
    let mut out = LoadedInput {
        title: if gpx_name.trim().is_empty() { stem.clone() } else { gpx_name },
        stem,
        source,
        drives: Vec::new(),
        routes: Vec::new(),
        route: None,
        region_grid: None,
        notes: Vec::new(),
        provenance: vec![("GPX reader".to_string(), gpx_reader)],
        documents: Vec::new(),
        warnings: gpx_warnings,
    };
    note_pieces(&pieces, &split_options, &gpx_source, options, &mut out);
    let seed = options.seed.unwrap_or(DEFAULT_SEED);
    let route_options = RouteOptions { default_class: default_class(options), ..RouteOptions::default() };
    let road_map = options.osm.as_ref().map(|path| super::on_map::read_map_for(path, &pieces.drives)).transpose()?;
    let graph = road_map.as_ref().map(crate::route::matching::RoadGraph::new);
    let mut on_map = super::on_map::Coverage::default();
    for (index, piece) in pieces.drives.into_iter().enumerate() {
        // The sidecar's distance ranges describe the file's first drive.
        let car = if index == 0 { sidecar.as_ref().map(|(c, s)| (c, s.as_str())) } else { None };
        let timed = recorded::has_recorded_speed(&piece);
        let on = graph.as_ref().zip(road_map.as_ref());
        let (mut piece, mut route) = super::on_map::route_on_map(piece, car, &route_options, on, timed, &mut on_map)?;
        if let (0, None, Some(info)) = (index, &road_map, &router) {
            route.apply_road(info.clone(), &route_options.default_class);
        }
        let road_profile = super::on_map::road_profile(&route);
        if !options
            .profiles
            .resolve_on(timed, road_profile)
            .iter()
            .any(|arg| arg.eq_ignore_ascii_case(recorded::PROFILE_NAME))
        {
            // Only the recorded speed needs the points once the route is built: the synthetic
            // profiles drive the route (a 2-million-point track is 110 MB nothing else needs).
            piece.points = Vec::new();
        }
        let prefix = if several { format!("Drive {} ({}) · ", index + 1, piece.name) } else { String::new() };
        let column_prefix = if several { format!("D{} ", index + 1) } else { String::new() };
        if index == 0 {
            describe_route(&route, options.street_class.is_some(), &mut out);
            out.region_grid = route.region;
            out.route = Some(route_view(&route).thinned(view::VIEW_POINTS));
            if let Some(note) = &route.note {
                out.notes.push(note.clone());
            }
            if !several {
                out.title = if route.name.trim().is_empty() { out.title.clone() } else { route.name.clone() };
            }
        }
        out.warnings.extend(route.warnings.iter().filter(|w| !out.warnings.contains(w)).cloned().collect::<Vec<_>>());
        let naming = Naming { index, prefix: &prefix, column_prefix: &column_prefix };
        piece_drives(&mut out, &piece, &route, timed, &naming, options, seed)?;
        if timed && !out.drives.iter().any(|d| d.part == index && d.profile.as_deref() == Some(recorded::PROFILE_NAME))
        {
            out.notes.push(format!(
                "{} has timestamps: its recorded speed is available as profile `recorded` (the default without --profile)",
                piece.name
            ));
        }
        out.routes.push(route);
    }
    check_some_drive(&out, &gpx_source)?;
    if let Some(map) = &road_map {
        on_map.finish(map, &mut out)?;
    }
    Ok(out)
}

/// The end of the note on a piece skipped as a parked device.
const PARKED_SKIPPED: &str = "(a parked device, not a drive): skipped";

/// Refuses a file whose every piece was skipped as a parked device, naming the way out.
fn check_some_drive(out: &LoadedInput, source: &str) -> Result<()> {
    if !out.drives.is_empty() || !out.notes.iter().any(|n| n.ends_with(PARKED_SKIPPED)) {
        return Ok(());
    }
    Err(Error::input(
        source,
        "time",
        "a piece that drives (every piece of the file is a parked device); --profile p1 (or p2-p4) drives the \
         track's path with a synthetic speed profile instead",
    ))
}

/// What the split did, for the page's provenance and the warnings.
fn note_pieces(pieces: &Split, split_options: &SplitOptions, gpx_source: &str, options: &DriveOptions, out: &mut LoadedInput) {
    out.provenance.push(("Drives in the file".to_string(), split_text(pieces, split_options)));
    if let Some(removed) = pieces.removed_text() {
        out.warnings.push(format!("{gpx_source}: {removed}"));
    }
    if !pieces.bridged_m.is_empty() {
        out.warnings.push(format!(
            "{}: {} gap(s) between parts bridged by a straight line (largest {:.0} m, join distance {:.0} m)",
            gpx_source,
            pieces.bridged_m.len(),
            pieces.bridged_m.iter().copied().fold(0.0, f64::max),
            options.join_distance_m
        ));
    }
}

/// The class of route stretches nothing classifies: `--street-class` (a router's or OSM's
/// road class is mapped to small/main/highway, a profile's own class name kept), else
/// [`crate::route::DEFAULT_CLASS`].
fn default_class(options: &DriveOptions) -> String {
    match options.street_class.as_deref().map(str::trim).filter(|c| !c.is_empty()) {
        Some(class) => crate::route::class_for_type(class).map(str::to_string).unwrap_or_else(|| class.to_string()),
        None => crate::route::DEFAULT_CLASS.to_string(),
    }
}

/// Names of a drive's rows: prefixes when the file has several drives.
struct Naming<'a> {
    index: usize,
    prefix: &'a str,
    column_prefix: &'a str,
}

/// The drives of one GPX drive (part group): its recorded speed and/or synthetic profiles.
fn piece_drives(
    out: &mut LoadedInput,
    piece: &GpxRoute,
    route: &Route,
    timed: bool,
    naming: &Naming<'_>,
    options: &DriveOptions,
    seed: u64,
) -> Result<()> {
    let (index, prefix, column_prefix) = (naming.index, naming.prefix, naming.column_prefix);
    let profiles = options.profiles.resolve_on(timed, super::on_map::road_profile(route));
    let is_recorded = |arg: &str| arg.eq_ignore_ascii_case(recorded::PROFILE_NAME);
    for arg in profiles {
        let (label, column) = profile_labels(&arg);
        let (label, column) = (format!("{prefix}{label}"), format!("{column_prefix}{column}"));
        if is_recorded(&arg) {
            if !timed {
                return Err(Error::input(
                    &piece.source,
                    "--profile recorded",
                    format!(
                        "timestamps on at least {:.0} % of the points of {}",
                        recorded::MIN_TIMED_SHARE * 100.0,
                        piece.name
                    ),
                ));
            }
            let ropts = RecordedOptions::default();
            // A piece of a file of several drives that covers nothing (a parked device) is
            // skipped with a note; a file that is only that is refused naming the way out.
            let (cycle, cleaning) = match recorded::recorded_cycle_if_moving(piece, &ropts)? {
                Some(found) => found,
                None if !prefix.is_empty() => {
                    out.notes.push(format!(
                        "{label}: its timestamps cover less than {} m {PARKED_SKIPPED}",
                        recorded::MIN_RECORDED_M
                    ));
                    continue;
                }
                None => recorded::recorded_cycle(piece, &ropts)?,
            };
            out.provenance.push((format!("Recorded speed {column}"), cleaning.describe(&ropts)));
            out.provenance.push((format!("Recorded heights {column}"), cleaning.describe_heights(&ropts)));
            note_cleaning(out, &column, &cleaning);
            out.warnings.extend(cycle.warnings.iter().cloned());
            out.drives.push(Drive {
                label,
                column,
                profile: Some(recorded::PROFILE_NAME.to_string()),
                part: index,
                trace: Trace::Plain(cycle),
            });
            continue;
        }
        let mut spec = ProfileSpec::resolve(&arg)?;
        spec.class_speed_kmh.extend(options.class_speeds.iter().map(|(k, v)| (k.clone(), *v)));
        if index == 0
            && let Ok(text) = toml::to_string(&spec)
        {
            out.documents.push((format!("Profile {} (TOML)", spec.name), text));
        }
        let built = profile::build(route, &spec, seed)?;
        out.provenance.push((format!("Profile {column}"), profile_text(&spec, &built)));
        out.warnings.extend(built.cycle.warnings.iter().cloned());
        out.drives.push(Drive {
            label,
            column,
            profile: Some(arg.to_ascii_lowercase()),
            part: index,
            trace: Trace::Synthetic(Box::new(built)),
        });
    }
    Ok(())
}

fn note_cleaning(out: &mut LoadedInput, column: &str, cleaning: &Cleaning) {
    let faults =
        cleaning.without_time + cleaning.repeated_time + cleaning.time_outliers + cleaning.backwards + cleaning.jumps;
    if faults > 0 {
        out.notes.push(format!(
            "{column}: the recording was cleaned: {} without time, {} repeated timestamps, {} timestamps out of line, {} backward steps, {} fixes needing an impossible acceleration",
            cleaning.without_time, cleaning.repeated_time, cleaning.time_outliers, cleaning.backwards, cleaning.jumps
        ));
    }
}

fn split_text(pieces: &Split, options: &SplitOptions) -> String {
    let mut text = format!(
        "{} drive(s): route points are one planned drive; tracks end at a standstill or recording pause longer than {:.0} s, a new day or a step faster than {:.0} km/h, and continue across gaps covered at road speed (untimed tracks: gaps up to {:.0} m, {} bridged)",
        pieces.drives.len(),
        options.parking_pause_s,
        options.max_speed_mps * 3.6,
        options.join_distance_m,
        pieces.bridged_m.len()
    );
    if !pieces.cuts.is_empty() {
        let cuts: Vec<String> = pieces.cuts.iter().map(Cut::describe).collect();
        text.push_str(&format!("; new drive after: {}", cuts.join(", ")));
    }
    if let Some(removed) = pieces.removed_text() {
        text.push_str(&format!("; {removed}"));
    }
    text
}

fn profile_text(spec: &ProfileSpec, built: &profile::SyntheticProfile) -> String {
    let classes: Vec<String> = spec
        .classes
        .iter()
        .map(|c| match c.stop_spacing_m {
            Some(spacing) => {
                format!("{} {} km/h, stop every {spacing} m for {} s", c.name, c.speed_kmh, c.stop_duration_s)
            }
            None => format!("{} {} km/h, no stops", c.name, c.speed_kmh),
        })
        .collect();
    format!(
        "{} ({}): {}; stops {:?} ({} stops, {:.0} s), {}, seed {}",
        spec.name,
        if spec.description.is_empty() { "profile" } else { spec.description.as_str() },
        classes.join("; "),
        spec.stops,
        built.stops.len(),
        built.stop_time_s(),
        spec.ramps.describe(),
        built.seed
    ) + &if built.curve_limited > 0 {
        format!("; {} route points slowed for bends", built.curve_limited)
    } else {
        String::new()
    }
}

fn route_default_class(route: &Route) -> &str {
    route.classes.first().map(|c| c.class.as_str()).unwrap_or(crate::route::DEFAULT_CLASS)
}

fn describe_route(route: &Route, class_given: bool, out: &mut LoadedInput) {
    out.provenance.push((
        "Street classes".to_string(),
        match &route.class_source {
            ClassSource::Sidecar(file) => format!("sidecar {file}"),
            ClassSource::GpxType => format!(
                "GPX <type> tags (untagged parts: the default class, --street-class), bends slowed to a lateral acceleration of {} m/s²",
                crate::route::curves::CurveOptions::default().lateral_accel_mps2
            ),
            ClassSource::Map(file) => format!(
                "OpenStreetMap {file} (matched; unmatched stretches: the default class), bends slowed to a lateral acceleration of {} m/s²",
                crate::route::curves::CurveOptions::default().lateral_accel_mps2
            ),
            ClassSource::Router(format) => format!("{format} road classes"),
            ClassSource::Default => format!(
                "none in the file: class {:?} everywhere ({}; set --street-class small, main or highway), bends slowed to a lateral acceleration of {} m/s²",
                route_default_class(route),
                if class_given { "--street-class" } else { "the stated default" },
                crate::route::curves::CurveOptions::default().lateral_accel_mps2
            ),
        },
    ));
    out.provenance.push((
        "Class lengths".to_string(),
        route.class_lengths().iter().map(|(n, m)| format!("{n} {m:.0} m")).collect::<Vec<_>>().join(", "),
    ));
    out.provenance.push((
        "Elevation".to_string(),
        if route.has_elevation {
            let o = RouteOptions::default();
            format!(
                "cleaned: spikes beyond {} m from the median of a ±{} m window rejected, resampled every {} m, \
                 moving average over {} m; ascent {:.1} m, descent {:.1} m",
                o.spike_threshold_m,
                o.spike_window_m,
                o.grid_step_m,
                o.smoothing_window_m,
                route.totals.ascent_m,
                route.totals.descent_m
            )
        } else {
            "none in the file: flat road".to_string()
        },
    ));
    let ranges: Vec<String> =
        route.classes.iter().map(|r| format!("{:>8.0} m - {:>8.0} m  {}", r.start_m, r.end_m, r.class)).collect();
    out.documents.push(("Street classes by distance".to_string(), ranges.join("\n")));
}

/// The report's view of a route: track points with their street class, and the cleaned
/// height profile with its grade on the route stage's uniform grid.
pub fn route_view(route: &Route) -> RouteView {
    let mut class_names: Vec<String> = Vec::new();
    for range in &route.classes {
        if !class_names.contains(&range.class) {
            class_names.push(range.class.clone());
        }
    }
    let street_class = route
        .distance_m
        .iter()
        .map(|&d| {
            let range = route.classes.iter().find(|r| d >= r.start_m && d < r.end_m).or(route.classes.last());
            range.and_then(|r| class_names.iter().position(|n| *n == r.class)).unwrap_or(0)
        })
        .collect();
    RouteView {
        lat_deg: route.lat_deg.clone(),
        lon_deg: route.lon_deg.clone(),
        street_class,
        class_names,
        profile_distance_m: route.grade.distance_m.clone(),
        elevation_m: route.elevation_clean_m.clone(),
        grade: route.grade.grade.clone(),
        length_m: route.length_m(),
        profile_facts: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gpx(parts: &[(&str, &[(f64, f64)])]) -> GpxRoute {
        let mut xml = String::from(
            r#"<?xml version="1.0"?><gpx version="1.1" creator="t" xmlns="http://www.topografix.com/GPX/1/1">"#,
        );
        for (name, pts) in parts {
            xml.push_str(&format!("<trk><name>{name}</name><trkseg>"));
            for (lat, lon) in *pts {
                xml.push_str(&format!(r#"<trkpt lat="{lat}" lon="{lon}"/>"#));
            }
            xml.push_str("</trkseg></trk>");
        }
        xml.push_str("</gpx>");
        parse_gpx(xml.as_bytes(), "t.gpx", "t").unwrap()
    }

    #[test]
    fn parts_join_across_small_gaps_and_split_at_large_ones() {
        // A: 48.000-48.010 N; B starts 111 m after A's end; C starts 3.3 km after B's end.
        let a: Vec<(f64, f64)> = (0..=10).map(|k| (48.0 + k as f64 * 0.001, 16.0)).collect();
        let b: Vec<(f64, f64)> = (0..=10).map(|k| (48.011 + k as f64 * 0.001, 16.0)).collect();
        let c: Vec<(f64, f64)> = (0..=10).map(|k| (48.051 + k as f64 * 0.001, 16.0)).collect();
        let file = gpx(&[("A", &a), ("B", &b), ("C", &c)]);
        let pieces = split(file.clone(), &SplitOptions::new(1000.0, 300.0));
        assert_eq!(pieces.drives.len(), 2);
        assert_eq!(pieces.drives[0].name, "A");
        assert_eq!(pieces.drives[1].name, "C");
        assert_eq!(pieces.drives[0].points.len(), 22);
        assert_eq!(pieces.bridged_m.len(), 1);
        assert!(matches!(pieces.cuts[0], Cut::Gap(m) if (m - 3336.0).abs() < 10.0), "{:?}", pieces.cuts);
        // No step inside a drive is longer than the join distance.
        for d in &pieces.drives {
            for w in d.points.windows(2) {
                assert!(geodesic_m(w[0].lat_deg, w[0].lon_deg, w[1].lat_deg, w[1].lon_deg) <= 1000.0);
            }
        }
        // A larger join distance keeps one drive.
        assert_eq!(split(file, &SplitOptions::new(5000.0, 300.0)).drives.len(), 1);
    }
}
