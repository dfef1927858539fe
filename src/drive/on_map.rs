//! GPX drives on an OpenStreetMap map (`--osm`, issue 33): the map is read once per file for
//! the box around all of its drives, each drive is matched ([`crate::route::matching`]), a
//! planned route becomes its road path, and the route takes the road's classes, limits and
//! controls ([`crate::route::map_roads`]).

use std::path::Path;

use crate::error::{Error, Result};
use crate::ingest::GpxRoute;
use crate::ingest::osm::{GeoBox, RoadMap, read_road_map};
use crate::route::matching::{MatchOptions, RoadGraph};
use crate::route::{ClassSource, Route, RouteOptions, map_roads, sidecar::Sidecar};

use super::LoadedInput;

/// Margin around the drives' box that the map is read for, m (a matched road may leave the
/// box of the points; candidates reach 50 m, detours a few hundred).
pub const MAP_MARGIN_M: f64 = 1000.0;

/// A share of the route below this that the map covers is worth a warning.
pub const COVERAGE_WARNING_SHARE: f64 = 0.95;

/// Reads the roads around the drives; a map whose nodes lie nowhere near them is refused with
/// its bounds.
pub fn read_map_for(path: &Path, drives: &[GpxRoute]) -> Result<RoadMap> {
    let mut area = GeoBox::empty();
    for d in drives {
        for p in &d.points {
            area.include(p.lat_deg, p.lon_deg);
        }
    }
    let map = read_road_map(path, &area.grown(MAP_MARGIN_M))?;
    if map.ways.is_empty() {
        return Err(Error::input(
            path.display().to_string(),
            "",
            format!(
                "a map with drivable roads near the route (the route lies in {}; the map covers {})",
                area.describe(),
                map.file_bounds.describe()
            ),
        ));
    }
    Ok(map)
}

/// What the map covered of a file's drives (for the warning and the page).
#[derive(Debug, Default)]
pub struct Coverage {
    pub length_m: f64,
    pub matched_m: f64,
    pub controls: (usize, usize, usize),
    pub oneway_ignored: usize,
    pub limit_lengths: Vec<(&'static str, f64)>,
    pub country: String,
}

impl Coverage {
    /// The warning for a partial cover, the refusal for none, and the page's provenance.
    pub fn finish(&self, map: &RoadMap, out: &mut LoadedInput) -> Result<()> {
        if self.matched_m <= 0.0 {
            return Err(Error::input(
                &map.source,
                "",
                format!(
                    "a map covering the route (no road of it is within 50 m of the route; the map covers {})",
                    map.file_bounds.describe()
                ),
            ));
        }
        let share = self.matched_m / self.length_m.max(1e-9);
        if share < COVERAGE_WARNING_SHARE {
            out.warnings.push(format!(
                "{}: the map covers {:.0} % of the route ({:.2} of {:.2} km); the rest keeps the default class",
                map.source,
                share * 100.0,
                self.matched_m / 1000.0,
                self.length_m / 1000.0
            ));
        }
        let limits: Vec<String> = self
            .limit_lengths
            .iter()
            .map(|(name, m)| format!("{name} {:.0} %", 100.0 * m / self.length_m.max(1e-9)))
            .collect();
        out.provenance.push((
            "Road map".to_string(),
            format!(
                "{} (© OpenStreetMap contributors, ODbL): matched {:.1} of {:.1} km ({:.0} %), unmatched {:.2} km; limits: {}; \
                 untagged limits from the national defaults of {}; {} traffic signals, {} stop signs, {} give-way signs on the route{}",
                map.source,
                self.matched_m / 1000.0,
                self.length_m / 1000.0,
                share * 100.0,
                (self.length_m - self.matched_m).max(0.0) / 1000.0,
                limits.join(", "),
                self.country,
                self.controls.0,
                self.controls.1,
                self.controls.2,
                if self.oneway_ignored > 0 {
                    format!("; one-way streets ignored at {} steps where no legal path fit", self.oneway_ignored)
                } else {
                    String::new()
                }
            ),
        ));
        Ok(())
    }
}

/// The route of one drive, on the map when there is one: a planned route becomes the matched
/// road path, a recording keeps its fixes; either way the road's facts are attached.
pub fn route_on_map(
    piece: GpxRoute,
    sidecar: Option<(&Sidecar, &str)>,
    options: &RouteOptions,
    on: Option<(&RoadGraph<'_>, &RoadMap)>,
    timed: bool,
    coverage: &mut Coverage,
) -> Result<(GpxRoute, Route)> {
    let Some((graph, map)) = on else {
        let route = Route::from_gpx_with(&piece, sidecar, options)?;
        return Ok((piece, route));
    };
    let matched = map_roads::match_drive(graph, &piece, &MatchOptions::default());
    let piece = if timed { piece } else { map_roads::matched_route(&piece, &matched) };
    let mut route = Route::from_gpx_with(&piece, sidecar, options)?;
    let basis = if timed { matched.path.original_m.clone() } else { route.distance_m.clone() };
    let start = (route.lat_deg.first().copied().unwrap_or(0.0), route.lon_deg.first().copied().unwrap_or(0.0));
    let country = crate::grid_factors::country_at(start.0, start.1).map(|f| f.code.to_string());
    let info = map_roads::road_info(&matched, map, &basis, country.as_deref());
    coverage.length_m += route.length_m();
    coverage.matched_m += info.matched_m();
    let (a, b, c) = info.control_counts();
    coverage.controls = (coverage.controls.0 + a, coverage.controls.1 + b, coverage.controls.2 + c);
    coverage.oneway_ignored += matched.path.oneway_ignored;
    for (name, m) in info.limit_lengths() {
        match coverage.limit_lengths.iter_mut().find(|(n, _)| *n == name) {
            Some(e) => e.1 += m,
            None => coverage.limit_lengths.push((name, m)),
        }
    }
    coverage.country = info.country.clone();
    route.apply_road(info, &options.default_class);
    Ok((piece, route))
}

/// The road profile a route's facts allow by default (`map`, `router`), if any.
pub fn road_profile(route: &Route) -> Option<&'static str> {
    match route.class_source {
        ClassSource::Map(_) => Some("map"),
        ClassSource::Router(_) => Some("router"),
        _ => None,
    }
}

/// A route file (GPX or a router's JSON) with what its router said, when it is a router export
/// (GraphHopper, OsmAnd, OSRM, Valhalla): the route and the router's stretches as road facts.
pub fn load_route_file(path: &Path) -> Result<(GpxRoute, Option<crate::route::roads::RoadInfo>)> {
    use crate::ingest::InputKind;
    if InputKind::of(path) == Some(InputKind::RouterJson) {
        return match crate::ingest::router::load_router_file(path)? {
            Some(r) => {
                let info = router_road(&r);
                Ok((r.gpx, Some(info)))
            }
            None => Err(crate::ingest::router_json_expected(path)),
        };
    }
    let (gpx, extensions) = crate::ingest::gpx::load_gpx_with_extensions(path)?;
    match crate::ingest::router::router_gpx(&gpx, &extensions)? {
        Some(r) => {
            let info = router_road(&r);
            Ok((r.gpx, Some(info)))
        }
        None => Ok((gpx, None)),
    }
}

/// The router's stretches over the route's distance: its speeds, limits and road classes
/// (mapped to the thesis's classes like OpenStreetMap's `highway` words); what it says nothing
/// about keeps the default class.
pub fn router_road(r: &crate::ingest::router::RouterRoute) -> crate::route::roads::RoadInfo {
    use crate::route::roads::{LimitSource, RoadInfo, RoadSource, RoadStretch, street_class_of_highway};
    let lat: Vec<f64> = r.gpx.points.iter().map(|p| p.lat_deg).collect();
    let lon: Vec<f64> = r.gpx.points.iter().map(|p| p.lon_deg).collect();
    let d = crate::route::cumulative_distance(&lat, &lon);
    let length = d.last().copied().unwrap_or(0.0);
    let at = |k: usize| d.get(k).copied().unwrap_or(length);
    let gap = RoadStretch::unmatched;
    let mut stretches = Vec::new();
    let mut covered_to = 0.0;
    let mut unmatched_m = 0.0;
    for s in &r.stretches {
        let (start_m, end_m) = (at(s.from_point), at(s.to_point));
        if start_m > covered_to {
            stretches.push(gap(covered_to, start_m));
            unmatched_m += start_m - covered_to;
        }
        stretches.push(RoadStretch {
            start_m: start_m.max(covered_to),
            end_m,
            class: s.road_class.as_deref().map(street_class_of_highway),
            road_type: s.road_class.clone(),
            limit_kmh: s.speed_limit_kmh,
            limit_source: s.speed_limit_kmh.map(|_| LimitSource::Router),
            router_speed_kmh: s.speed_kmh,
        });
        covered_to = covered_to.max(end_m);
    }
    if covered_to < length {
        stretches.push(gap(covered_to, length));
        unmatched_m += length - covered_to;
    }
    let mut info = RoadInfo {
        source: RoadSource::Router(r.format.name().to_string()),
        stretches,
        controls: Vec::new(),
        unmatched_m,
        country: "router".to_string(),
    };
    info.merge_adjacent();
    info
}
