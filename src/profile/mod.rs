//! Stage 3, profile: a synthetic speed profile over a route (thesis section 3.2.1).
//!
//! The thesis builds the synthetic drive from a GPS route whose stretches carry street classes
//! with target velocities, adds "statistically distributed stops", converts the profile over
//! distance into a profile over time on uniform steps, and optionally adjusts the speed ramps
//! ("If the ramp is not adjusted, the acceleration depends on the controller and the available
//! power of the simulated vehicle"). Here:
//!
//! 1. Target speed over distance: each [`ClassRange`](crate::route::ClassRange) of the route
//!    gets its class's `speed_kmh`; the trace starts and ends at standstill.
//! 2. Stops ([`StopMode`]): `fixed` - in each range of a class with a stop spacing s, the number
//!    of stops is n = round(length / s) (the count the spacing implies; at least one when the
//!    range is at least s/2 long), placed evenly at the centres of n equal sub-stretches, each
//!    lasting the class's `stop_duration_s` (thesis Table 9: "stop frequency" and "stop time").
//!    `random` - stop positions form a Poisson process along the road (spacing exponentially
//!    distributed with mean s, i.e. traffic lights met at random), durations uniform in
//!    [0, 2 x stop_duration_s] (arrival at a random moment of a red phase); both have the class
//!    means, drawn from a ChaCha8 generator seeded with `seed` (reproducible).
//! 3. Ramps ([`Ramps`]): `limited` - on a 1 m distance grid the speed is capped by
//!    v^2 <= v_prev^2 + 2 a dx forwards (acceleration limit) and backwards (deceleration
//!    limit), i.e. constant-acceleration ramps into every stop and speed change; `driver` - no
//!    ramps: the target jumps, and the driver model's controller and the vehicle's power decide
//!    the acceleration (the thesis's "not adjusted" case).
//! 4. Distance -> time: with constant acceleration between grid nodes dt = 2 dx / (v0 + v1);
//!    dwell times are inserted at the stops; the result is sampled on the uniform step
//!    `step_s` (0.1 s default, thesis section 3.1) with speed linear in time and distance by
//!    the constant-acceleration formula.
//!
//! Classes and their parameters are data: the presets `p1`..`p4` are thesis Table 9 (TOML
//! files in `src/profiles/`), and any TOML file with the same layout can be passed instead.

mod gpx_out;
pub mod road;

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::cycle::{Cycle, DriveKind, KeyData};
use crate::error::{Error, Result};
use crate::route::Route;
use crate::units::kmh_to_mps;

/// Seed used when none is given (random stops stay reproducible by default).
pub const DEFAULT_SEED: u64 = 1;
/// Distance grid of the ramp computation, m (finer than one 0.1 s step at any speed above
/// 36 km/h, so stops land within half a metre of their place).
pub const GRID_M: f64 = 1.0;
/// Routes longer than `GRID_M * MAX_NODES` get a proportionally coarser grid (bounded time and
/// memory for very long routes; 2 m at 200 km).
pub const MAX_NODES: usize = 100_000;
/// Longest route a profile is built for, m (bounds the trace: about 2 million samples at
/// 0.1 s and 80 km/h).
pub const MAX_ROUTE_M: f64 = 5_000_000.0;

use crate::route::StreetClass;

/// How stops are placed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StopMode {
    /// Evenly at the class spacing (the thesis's profiles).
    Fixed,
    /// Poisson-distributed positions, uniform durations (seeded).
    Random,
}

/// The accelerations of ordinary driving, m/s² (lower, upper): the bounds every ramp of the
/// default rule keeps, at stops and at street-class changes alike. Sources: the addendum to
/// thesis section 5.1 ("about 1-3 m/s²": the thesis's profiles were driven by its car model),
/// thesis section 4.3.2 (the NEDC's maximum of 1.04 m/s², criticised as "very low"), and the
/// built-in schedules' largest 1 Hz accelerations/decelerations: WLTC 3b 1.67/1.50, UDDS
/// 1.48/1.48, HWFET 1.43/1.48, US06 (the aggressive cycle) 3.76/3.08 m/s²
/// (`examples/profile_ramp_fit.rs` prints them).
pub const ORDINARY_ACCEL_BOUNDS_MPS2: (f64, f64) = (1.0, 3.0);

/// How speed changes are shaped.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ramps {
    pub mode: RampMode,
    /// Acceleration, m/s²: the constant acceleration (`limited`), or the upper bound of the
    /// speed-dependent one (`distance`).
    #[serde(default = "default_accel")]
    pub accel_mps2: f64,
    /// Deceleration (positive), m/s²: as `accel_mps2` for braking.
    #[serde(default = "default_decel")]
    pub decel_mps2: f64,
    /// Lower bound of the `distance` mode's acceleration and deceleration, m/s².
    #[serde(default = "default_min_accel")]
    pub min_accel_mps2: f64,
    /// Length of a ramp from or to standstill, m (`distance` only): a speed change towards a
    /// class speed v takes the constant acceleration v² / (2 L), bounded to
    /// [`min_accel_mps2`, `accel_mps2`] (braking: [`min_accel_mps2`, `decel_mps2`]), so a start
    /// or a stop takes L metres wherever the bounds allow it.
    #[serde(default = "default_ramp_distance")]
    pub distance_m: f64,
}

fn default_accel() -> f64 {
    ORDINARY_ACCEL_BOUNDS_MPS2.1
}
fn default_decel() -> f64 {
    ORDINARY_ACCEL_BOUNDS_MPS2.1
}
fn default_min_accel() -> f64 {
    ORDINARY_ACCEL_BOUNDS_MPS2.0
}
/// Fitted to thesis Table 10 (the four profiles' durations) within the bounds of ordinary
/// driving: see `examples/profile_ramp_fit.rs` and ARCHITECTURE.md.
pub const FITTED_RAMP_DISTANCE_M: f64 = 21.0;
fn default_ramp_distance() -> f64 {
    FITTED_RAMP_DISTANCE_M
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RampMode {
    /// Constant-acceleration limits (`accel_mps2`, `decel_mps2`).
    Limited,
    /// Ramps over a fixed distance (`distance_m`), the reading of the thesis's profiles built
    /// over distance in Excel (section 3.2.1), with the acceleration bounded to the range of
    /// ordinary driving (`min_accel_mps2` .. `accel_mps2` / `decel_mps2`).
    Distance,
    /// No ramps: the target jumps and the driver model decides.
    Driver,
}

impl Default for Ramps {
    /// Bounded fixed-distance ramps, L fitted to Table 10. The thesis builds its profiles over
    /// distance (Excel, section 3.2.1); a fixed ramp distance loses 2 L / v per stop, more on
    /// slow profiles (Table 10's pattern: Profile 4 loses more time per stop than Profile 1,
    /// Profile 3 less), and the bounds keep every ramp within 1-3 m/s².
    fn default() -> Self {
        Ramps {
            mode: RampMode::Distance,
            accel_mps2: default_accel(),
            decel_mps2: default_decel(),
            min_accel_mps2: default_min_accel(),
            distance_m: default_ramp_distance(),
        }
    }
}

impl Ramps {
    /// One line for pages and the terminal.
    pub fn describe(&self) -> String {
        match self.mode {
            RampMode::Limited => format!("ramps {} / -{} m/s²", self.accel_mps2, self.decel_mps2),
            RampMode::Distance => format!(
                "ramps over {} m to and from standstill, {} to {} / -{} m/s²",
                self.distance_m, self.min_accel_mps2, self.accel_mps2, self.decel_mps2
            ),
            RampMode::Driver => "ramps left to the driver model".to_string(),
        }
    }
}

/// A synthetic-profile recipe (a preset or a TOML file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProfileSpec {
    pub name: String,
    #[serde(default)]
    pub description: String,
    #[serde(default = "fixed")]
    pub stops: StopMode,
    #[serde(default)]
    pub ramps: Ramps,
    /// Output step, s.
    #[serde(default = "default_step")]
    pub step_s: f64,
    #[serde(rename = "class")]
    pub classes: Vec<StreetClass>,
    /// Drive the road's own speeds (`[road]`: a matched map's limits or a router's speeds).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub road: Option<road::RoadRule>,
    /// The user's own class speeds, km/h (`[class_speed_kmh]` table, `--class-speed`): they
    /// replace the class's `speed_kmh` (and, in a road profile, the road's speed on that class).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub class_speed_kmh: BTreeMap<String, f64>,
}

/// Where a drive's speeds came from (the results' `speed_source`, the page's "holds for").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SpeedSource {
    /// A recording's own speed (GPX times, a measured drive).
    Recorded,
    /// A standard test cycle's schedule.
    Cycle,
    /// A matched map's posted limits (`map`).
    Map,
    /// A router export's speeds (`router`).
    Router,
    /// The user's class speeds (`--class-speed`, `[class_speed_kmh]`).
    User,
    /// The thesis's class speeds on classes the route says (sidecar, GPX `<type>`, map, router).
    ThesisClasses,
    /// The thesis's class speeds on the default class everywhere.
    Default,
}

impl SpeedSource {
    pub fn as_str(self) -> &'static str {
        match self {
            SpeedSource::Recorded => "recorded",
            SpeedSource::Cycle => "cycle",
            SpeedSource::Map => "map",
            SpeedSource::Router => "router",
            SpeedSource::User => "user",
            SpeedSource::ThesisClasses => "thesis classes",
            SpeedSource::Default => "default",
        }
    }

    /// Of a synthetic profile of `spec` on `route`.
    pub fn of(spec: &ProfileSpec, route: &Route) -> SpeedSource {
        match (&spec.road, &route.class_source) {
            (Some(rule), _) if rule.speeds == road::RoadSpeeds::Router => SpeedSource::Router,
            (Some(_), _) => SpeedSource::Map,
            _ if !spec.class_speed_kmh.is_empty() => SpeedSource::User,
            (None, crate::route::ClassSource::Default) => SpeedSource::Default,
            (None, _) => SpeedSource::ThesisClasses,
        }
    }
}

fn fixed() -> StopMode {
    StopMode::Fixed
}
fn default_step() -> f64 {
    crate::cycle::DEFAULT_STEP_S
}

const PRESETS: [(&str, &str); 4] = [
    ("p1", include_str!("../profiles/p1.toml")),
    ("p2", include_str!("../profiles/p2.toml")),
    ("p3", include_str!("../profiles/p3.toml")),
    ("p4", include_str!("../profiles/p4.toml")),
];

impl ProfileSpec {
    /// Names of the presets (thesis Table 9 Profiles 1-4); `<name>-random` gives the same
    /// classes with random stops.
    pub fn preset_names() -> [&'static str; 4] {
        PRESETS.map(|(n, _)| n)
    }

    /// A built-in preset by name (`p1`..`p4`, optionally `-random`; `map` and `router`: the
    /// road's own speeds, with Profile 1's classes where the road says nothing).
    pub fn preset(name: &str) -> Option<ProfileSpec> {
        let lower = name.to_ascii_lowercase();
        if let Some((speeds, description)) = match lower.as_str() {
            "map" => {
                Some((road::RoadSpeeds::Map, "the posted limits and traffic controls of a matched OpenStreetMap map"))
            }
            "router" => Some((road::RoadSpeeds::Router, "the router file's own speeds")),
            _ => None,
        } {
            let mut spec = ProfileSpec::preset("p1")?;
            spec.name = lower.clone();
            spec.description = description.to_string();
            spec.stops = StopMode::Random;
            spec.road = Some(road::RoadRule::new(speeds));
            return Some(spec);
        }
        let (base, random) = match lower.strip_suffix("-random") {
            Some(base) => (base, true),
            None => (lower.as_str(), false),
        };
        let (_, text) = PRESETS.iter().find(|(n, _)| *n == base)?;
        let mut spec = ProfileSpec::parse(text, "built-in profile").ok()?;
        if random {
            spec.stops = StopMode::Random;
            spec.name = format!("{}-random", spec.name);
        }
        Some(spec)
    }

    /// All presets with fixed stops.
    pub fn presets() -> Vec<ProfileSpec> {
        Self::preset_names().iter().filter_map(|n| ProfileSpec::preset(n)).collect()
    }

    /// A preset name or a TOML file path.
    pub fn resolve(arg: &str) -> Result<ProfileSpec> {
        if let Some(spec) = ProfileSpec::preset(arg) {
            return Ok(spec);
        }
        let path = std::path::Path::new(arg);
        if path.is_file() {
            let text = crate::input_file::read_input_text(path)?;
            return ProfileSpec::parse(&text, arg);
        }
        Err(Error::input(
            "--profile",
            arg,
            format!(
                "{}a preset (p1, p2, p3, p4, p1-random .. p4-random, map, router) or a profile TOML file",
                crate::suggest::did_you_mean(
                    arg,
                    &["p1", "p2", "p3", "p4", "p1-random", "p2-random", "p3-random", "p4-random", "map", "router"]
                )
            ),
        ))
    }

    /// Parses and validates profile TOML.
    pub fn parse(text: &str, source: &str) -> Result<ProfileSpec> {
        let spec: ProfileSpec = toml::from_str(text).map_err(|err| crate::error::toml_error(source, text, &err))?;
        spec.validate(source)?;
        Ok(spec)
    }

    pub fn validate(&self, source: &str) -> Result<()> {
        if self.classes.is_empty() {
            return Err(Error::input(source, "class", "at least one [[class]]"));
        }
        for class in &self.classes {
            class.validate(source)?;
        }
        if let Some(rule) = &self.road {
            rule.validate(source)?;
        }
        for (name, &kmh) in &self.class_speed_kmh {
            if !(kmh.is_finite() && kmh > 0.0 && kmh <= 300.0) {
                return Err(Error::input(
                    source,
                    format!("class_speed_kmh.{name}"),
                    format!("{kmh}: expected a speed in (0, 300] km/h"),
                ));
            }
        }
        if !(self.step_s.is_finite() && self.step_s >= 0.01 && self.step_s <= 1.0) {
            return Err(Error::input(source, "step_s", format!("{}: expected a step in [0.01, 1] s", self.step_s)));
        }
        if self.ramps.mode == RampMode::Distance
            && !(self.ramps.distance_m.is_finite() && (1.0..=1000.0).contains(&self.ramps.distance_m))
        {
            return Err(Error::input(
                source,
                "ramps.distance_m",
                format!("{}: expected 1..1000 m", self.ramps.distance_m),
            ));
        }
        if self.ramps.mode != RampMode::Driver {
            for (name, v) in [
                ("ramps.accel_mps2", self.ramps.accel_mps2),
                ("ramps.decel_mps2", self.ramps.decel_mps2),
                ("ramps.min_accel_mps2", self.ramps.min_accel_mps2),
            ] {
                if !(v.is_finite() && (0.05..=50.0).contains(&v)) {
                    return Err(Error::input(source, name, format!("{v}: expected 0.05..50 m/s^2")));
                }
            }
        }
        Ok(())
    }

    /// The class definition for `name`: the profile's, else the route sidecar's.
    pub fn class<'a>(&'a self, name: &str, route: &'a Route) -> Option<&'a StreetClass> {
        self.classes
            .iter()
            .find(|c| c.name.eq_ignore_ascii_case(name))
            .or_else(|| route.class_definitions.iter().find(|c| c.name.eq_ignore_ascii_case(name)))
    }
}

/// One traffic stop of a synthetic profile.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stop {
    pub distance_m: f64,
    pub duration_s: f64,
    pub class: String,
}

/// A synthetic drive: the cycle the models drive plus what the report shows.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SyntheticProfile {
    /// Kind `SyntheticRoute`, with the route's grade.
    pub cycle: Cycle,
    /// Travelled distance at each sample, m.
    pub distance_m: Vec<f64>,
    /// Street class index (into `class_names`) at each sample.
    pub street_class: Vec<u16>,
    pub class_names: Vec<String>,
    /// Duration, distance, max/average speed, idle share (thesis Table 10 layout).
    pub key_data: KeyData,
    pub stops: Vec<Stop>,
    /// The recipe used (its name, ramps and classes).
    pub spec: ProfileSpec,
    pub seed: u64,
    /// Route points whose bend slowed the class speed ([`crate::route::curves`]).
    pub curve_limited: usize,
    /// The posted limit at each sample, km/h (NaN where unknown; empty when the route has no
    /// road facts).
    pub speed_limit_kmh: Vec<f32>,
    pub speed_source: SpeedSource,
    /// Where the speeds came from, with shares of the length, for the verdict's "holds for".
    pub speed_note: String,
}

impl SyntheticProfile {
    /// The street class name at sample `k`.
    pub fn class_at(&self, k: usize) -> &str {
        self.street_class.get(k).and_then(|&i| self.class_names.get(i as usize)).map(String::as_str).unwrap_or("")
    }

    /// Total stop time, s.
    pub fn stop_time_s(&self) -> f64 {
        self.stops.iter().map(|s| s.duration_s).sum::<f64>() + 0.0
    }

    /// The posted limit at sample `k`, km/h, where the road says one.
    pub fn limit_at(&self, k: usize) -> Option<f64> {
        self.speed_limit_kmh.get(k).map(|&l| l as f64).filter(|l| l.is_finite())
    }

    /// CSV with columns `time_s,speed_kmh,distance_m,grade,street_class,speed_limit_kmh`
    /// (the limit empty where the road says none).
    pub fn to_csv(&self) -> Vec<u8> {
        use std::fmt::Write;
        let grade = self.cycle.grade.as_ref();
        let mut out = String::with_capacity(self.cycle.time_s.len() * 46);
        out.push_str("time_s,speed_kmh,distance_m,grade,street_class,speed_limit_kmh\n");
        for k in 0..self.cycle.time_s.len() {
            let g = grade.map(|g| g.at(self.distance_m[k])).unwrap_or(0.0);
            let _ = write!(
                out,
                "{:.1},{:.3},{:.2},{:.6},{},",
                self.cycle.time_s[k],
                crate::units::mps_to_kmh(self.cycle.speed_mps[k]),
                self.distance_m[k],
                g,
                self.class_at(k)
            );
            if let Some(limit) = self.limit_at(k) {
                let _ = write!(out, "{limit:.1}");
            }
            out.push('\n');
        }
        out.into_bytes()
    }
}

/// A route stretch with its class: (start m, end m, index into the class names, class).
type ClassRange = (f64, f64, usize, StreetClass);

/// The speed over the distance grid: node spacing, ramped speed, class index and dwell per node.
struct DistanceProfile {
    dx: f64,
    speed_mps: Vec<f64>,
    node_class: Vec<u16>,
    dwell_s: Vec<f64>,
    /// Posted limit per node, km/h (NaN unknown; empty without road facts).
    node_limit_kmh: Vec<f32>,
}

/// The profile over time at its nodes (a dwell is a second node at the same distance).
struct TimeNodes {
    time_s: Vec<f64>,
    speed_mps: Vec<f64>,
    /// Grid node of each time node (distance = index x dx).
    node: Vec<u32>,
    duration_s: f64,
}

/// Builds the synthetic profile of `route` with `spec` (see the module docs); `seed` drives
/// random stops (ignored for fixed stops).
pub fn build(route: &Route, spec: &ProfileSpec, seed: u64) -> Result<SyntheticProfile> {
    spec.validate(&spec.name)?;
    let length = route.length_m();
    check_route(route, length)?;
    let (class_names, range_class) = class_table(route, spec)?;
    let (stops, slow_points) = match (&spec.road, &route.road) {
        (Some(rule), Some(road)) => road::road_stops(road, rule, seed),
        (Some(_), None) => return Err(road_profile_needs_road(route, spec)),
        (None, _) => (place_stops(&range_class, spec.stops, seed), Vec::new()),
    };
    let (mut profile, curve_limited) = speed_over_distance(route, &range_class, (&stops, &slow_points), spec, length);
    let nodes = time_nodes(&profile);
    let step = spec.step_s;
    crate::limits::simulation_steps(nodes.duration_s, step, &route.source)?; // before allocating (limits.rs)
    let (time_s, speed_mps, distance_m, street_class) = sample_uniformly(&profile, &nodes, step, length);
    let speed_limit_kmh = limits_per_sample(&mut profile, &distance_m);
    crate::limits::check_moves(&time_s, &speed_mps, &route.source)?;
    let mut cycle = Cycle::new(route.name.clone(), route.source.clone(), DriveKind::SyntheticRoute, time_s, speed_mps)?
        .with_grade(route.grade.clone());
    cycle.warnings = route.warnings.clone();
    let key_data = cycle.key_data();
    Ok(SyntheticProfile {
        cycle,
        distance_m,
        street_class,
        class_names,
        key_data,
        stops,
        spec: spec.clone(),
        seed,
        curve_limited,
        speed_limit_kmh,
        speed_source: SpeedSource::of(spec, route),
        speed_note: speed_note(spec, route),
    })
}

/// "speeds: the posted limits of the OpenStreetMap map on 92 % of the length (...)".
pub fn speed_note(spec: &ProfileSpec, route: &Route) -> String {
    let length = route.length_m().max(1e-9);
    let pct = |m: f64| format!("{:.0} %", 100.0 * m / length);
    let user = if spec.class_speed_kmh.is_empty() {
        String::new()
    } else {
        let list: Vec<String> = spec.class_speed_kmh.iter().map(|(c, v)| format!("{c} {v} km/h")).collect();
        format!("; the user's class speeds ({})", list.join(", "))
    };
    match (&spec.road, &route.road) {
        (Some(rule), Some(road)) => {
            let matched = road.matched_m();
            let limits: Vec<String> = road
                .limit_lengths()
                .iter()
                .filter(|(n, _)| *n != "none")
                .map(|(n, m)| format!("{n} {}", pct(*m)))
                .collect();
            let what = match rule.speeds {
                road::RoadSpeeds::Map => format!("{:.0} % of the posted limits of the map", rule.limit_share * 100.0),
                road::RoadSpeeds::Router => "the router's speeds".to_string(),
            };
            let rest = if (length - matched) / length > 0.005 {
                format!(", class speeds of profile {} on the unmatched {}", spec.name, pct(length - matched))
            } else {
                String::new()
            };
            format!("speeds: {what} on {} of the length (limits: {}){rest}{user}", pct(matched), limits.join(", "))
        }
        _ => {
            let classes: Vec<String> = route.class_lengths().iter().map(|(c, m)| format!("{c} {}", pct(*m))).collect();
            let from = match &route.class_source {
                crate::route::ClassSource::Sidecar(_) => "the route's sidecar",
                crate::route::ClassSource::GpxType => "the file's <type> tags",
                crate::route::ClassSource::Map(_) => "the matched map",
                crate::route::ClassSource::Router(_) => "the router file",
                crate::route::ClassSource::Default => "no source (the default class everywhere)",
            };
            format!(
                "speeds: profile {}'s class speeds on classes from {from} ({}){user}",
                spec.name,
                classes.join(", ")
            )
        }
    }
}

/// The error for `--profile map`/`router` on a route without road facts.
fn road_profile_needs_road(route: &Route, spec: &ProfileSpec) -> Error {
    let what = match spec.road.as_ref().map(|r| r.speeds) {
        Some(road::RoadSpeeds::Router) => "a router file (GraphHopper, OSRM or Valhalla export) for profile router",
        _ => "a road map for profile map (--osm FILE.osm.pbf) or a router file",
    };
    Error::input(&route.source, format!("--profile {}", spec.name), what)
}

/// The node limits looked up at each sample's distance (moved out of the distance profile).
fn limits_per_sample(profile: &mut DistanceProfile, distance_m: &[f64]) -> Vec<f32> {
    let limits = std::mem::take(&mut profile.node_limit_kmh);
    if limits.is_empty() {
        return limits;
    }
    let last = limits.len() - 1;
    distance_m.iter().map(|&d| limits[((d / profile.dx) as usize).min(last)]).collect()
}

/// A profile needs a route of 10 m to `MAX_ROUTE_M` with street class ranges.
fn check_route(route: &Route, length: f64) -> Result<()> {
    if !(length >= 10.0) {
        return Err(Error::input(
            &route.source,
            "",
            format!("a route at least 10 m long to build a speed profile (this one is {length:.1} m)"),
        ));
    }
    if length > MAX_ROUTE_M {
        return Err(Error::input(
            &route.source,
            "",
            format!(
                "a route up to {:.0} km for a speed profile (this one is {:.0} km)",
                MAX_ROUTE_M / 1000.0,
                length / 1000.0
            ),
        ));
    }
    if route.classes.is_empty() {
        return Err(Error::input(&route.source, "", "street class ranges covering the route"));
    }
    Ok(())
}

/// The class table of this route: the class names in order of appearance and each range with
/// its class (the profile's definition, else the route sidecar's).
fn class_table(route: &Route, spec: &ProfileSpec) -> Result<(Vec<String>, Vec<ClassRange>)> {
    let mut class_names: Vec<String> = Vec::new();
    let mut range_class: Vec<ClassRange> = Vec::new();
    for range in &route.classes {
        let Some(class) = spec.class(&range.class, route) else {
            let known: Vec<&str> = spec.classes.iter().map(|c| c.name.as_str()).collect();
            return Err(Error::input(
                &route.source,
                format!("class {:?}", range.class),
                format!("a class defined by profile {} ({}) or the route's sidecar", spec.name, known.join(", ")),
            ));
        };
        let index = match class_names.iter().position(|n| *n == class.name) {
            Some(i) => i,
            None => {
                class_names.push(class.name.clone());
                class_names.len() - 1
            }
        };
        let mut class = class.clone();
        if let Some(&kmh) = spec.class_speed_kmh.get(&class.name) {
            class.speed_kmh = kmh;
        }
        range_class.push((range.start_m, range.end_m, index, class));
    }
    Ok((class_names, range_class))
}

/// Speed caps on the distance grid (class speeds, the slower class at a boundary, the curve
/// speed in bends, standstill at the ends and the stops), then the ramps of `spec.ramps`; and
/// how many route points a bend slowed.
fn speed_over_distance(
    route: &Route,
    range_class: &[ClassRange],
    (stops, slow_points): (&[Stop], &[(f64, f64)]),
    spec: &ProfileSpec,
    length: f64,
) -> (DistanceProfile, usize) {
    let nodes = ((length / GRID_M).ceil() as usize).min(MAX_NODES) + 1;
    let dx = length / (nodes - 1) as f64;
    let mut cap = vec![0.0f64; nodes];
    let mut node_class = vec![0u16; nodes];
    let mut r = 0usize;
    for i in 0..nodes {
        let x = i as f64 * dx;
        while r + 1 < range_class.len() && x >= range_class[r].1 {
            r += 1;
        }
        cap[i] = kmh_to_mps(range_class[r].3.speed_kmh);
        node_class[i] = range_class[r].2 as u16;
    }
    // At a class boundary the slower class's speed applies at the boundary node, so that the
    // car has slowed down on entering a slower stretch.
    for w in range_class.windows(2) {
        let i = ((w[0].1 / dx).round() as usize).min(nodes - 1);
        cap[i] = cap[i].min(kmh_to_mps(w[0].3.speed_kmh)).min(kmh_to_mps(w[1].3.speed_kmh));
    }
    let node_limit_kmh = match &route.road {
        Some(road_info) => road_caps(road_info, spec, dx, &mut cap),
        None => Vec::new(),
    };
    for &(s, v) in slow_points {
        let i = ((s / dx).round() as usize).min(nodes - 1);
        cap[i] = cap[i].min(v);
    }
    // Bends (issue 21): routes whose classes the file or the default gave (not a sidecar: the
    // thesis's routes keep the thesis's profiles) are slowed to the curve speed at each point.
    let mut curve_limited = 0usize;
    if !matches!(route.class_source, crate::route::ClassSource::Sidecar(_)) {
        for (s, v_curve) in crate::route::curves::curve_speeds(route, &crate::route::curves::CurveOptions::default()) {
            let i = ((s / dx).round() as usize).min(nodes - 1);
            if v_curve < cap[i] {
                cap[i] = v_curve;
                curve_limited += 1;
            }
        }
    }
    cap[0] = 0.0;
    cap[nodes - 1] = 0.0;
    let mut dwell_s = vec![0.0f64; nodes];
    for stop in stops {
        let i = ((stop.distance_m / dx).round() as usize).clamp(1, nodes - 2);
        cap[i] = 0.0;
        dwell_s[i] += stop.duration_s;
    }
    let mut v = cap;
    match spec.ramps.mode {
        RampMode::Limited => limit_ramps(&mut v, dx, spec.ramps.accel_mps2, spec.ramps.decel_mps2),
        RampMode::Distance => distance_ramps(&mut v, dx, &spec.ramps),
        RampMode::Driver => {}
    }
    (DistanceProfile { dx, speed_mps: v, node_class, dwell_s, node_limit_kmh }, curve_limited)
}

/// A road profile's target speeds replace the class caps where the road says one; the posted
/// limit per node either way (for the CSV and the speed chart).
fn road_caps(road_info: &crate::route::roads::RoadInfo, spec: &ProfileSpec, dx: f64, cap: &mut [f64]) -> Vec<f32> {
    let mut limits = vec![f32::NAN; cap.len()];
    let mut hint = 0usize;
    for (i, c) in cap.iter_mut().enumerate() {
        let x = i as f64 * dx;
        match &spec.road {
            Some(rule) => {
                let (target, limit) = road::road_target(road_info, rule, &spec.class_speed_kmh, x, &mut hint);
                if let Some(t) = target {
                    *c = t;
                }
                limits[i] = limit.map(|l| l as f32).unwrap_or(f32::NAN);
            }
            None => {
                limits[i] =
                    road_info.stretch_at(x, &mut hint).and_then(|s| s.limit_kmh).map(|l| l as f32).unwrap_or(f32::NAN);
            }
        }
    }
    limits
}

/// Distance -> time at the nodes: constant acceleration between grid nodes,
/// dt = 2 dx / (v0 + v1); a dwell adds a second node at the same distance.
fn time_nodes(profile: &DistanceProfile) -> TimeNodes {
    let (v, dx) = (&profile.speed_mps, profile.dx);
    let capacity = v.len() + profile.dwell_s.iter().filter(|&&d| d > 0.0).count();
    let mut nodes = TimeNodes {
        time_s: Vec::with_capacity(capacity),
        speed_mps: Vec::with_capacity(capacity),
        node: Vec::with_capacity(capacity),
        duration_s: 0.0,
    };
    let mut t = 0.0;
    for i in 0..v.len() {
        if i > 0 {
            let sum = v[i - 1] + v[i];
            // Two consecutive standstill nodes (driver mode, adjacent stops): creep at 0.5 m/s.
            t += 2.0 * dx / sum.max(1.0);
        }
        nodes.time_s.push(t);
        nodes.speed_mps.push(v[i]);
        nodes.node.push(i as u32);
        if profile.dwell_s[i] > 0.0 {
            t += profile.dwell_s[i];
            nodes.time_s.push(t);
            nodes.speed_mps.push(v[i]);
            nodes.node.push(i as u32);
        }
    }
    nodes.duration_s = t;
    nodes
}

/// Samples the time nodes on the uniform step: speed linear in time, distance by the
/// constant-acceleration formula; ends exactly at the finish, standing.
fn sample_uniformly(
    profile: &DistanceProfile,
    nodes: &TimeNodes,
    step: f64,
    length: f64,
) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<u16>) {
    let (nt, nv, nd, dx) = (&nodes.time_s, &nodes.speed_mps, &nodes.node, profile.dx);
    let last_node = profile.node_class.len() - 1;
    let t = nodes.duration_s;
    let samples = (t / step).floor() as usize + 1;
    let mut time_s = Vec::with_capacity(samples + 1);
    let mut speed_mps = Vec::with_capacity(samples + 1);
    let mut distance_m = Vec::with_capacity(samples + 1);
    let mut street_class = Vec::with_capacity(samples + 1);
    let mut seg = 0usize;
    for k in 0..samples {
        let tk = k as f64 * step;
        while seg + 2 < nt.len() && nt[seg + 1] <= tk {
            seg += 1;
        }
        let (t0, t1) = (nt[seg], nt[seg + 1]);
        let (v0, v1) = (nv[seg], nv[seg + 1]);
        let tau = (tk - t0).clamp(0.0, (t1 - t0).max(0.0));
        let (d0, d1) = (nd[seg] as f64 * dx, nd[seg + 1] as f64 * dx);
        let (vk, dk) = if t1 > t0 {
            let a = (v1 - v0) / (t1 - t0);
            (v0 + a * tau, (d0 + v0 * tau + 0.5 * a * tau * tau).min(d1))
        } else {
            (v1, d1)
        };
        time_s.push(tk);
        speed_mps.push(vk.max(0.0));
        distance_m.push(dk);
        street_class.push(profile.node_class[((dk / dx) as usize).min(last_node)]);
    }
    if time_s.last().is_some_and(|&last| t - last > 1e-9) {
        time_s.push(time_s.len() as f64 * step);
        speed_mps.push(0.0);
        distance_m.push(length);
        street_class.push(profile.node_class[last_node]);
    }
    (time_s, speed_mps, distance_m, street_class)
}

/// Forward (acceleration) and backward (deceleration) passes over the speed caps:
/// v_i^2 <= v_{i-1}^2 + 2 a dx and v_i^2 <= v_{i+1}^2 + 2 d dx.
/// `v` holds the caps on entry and the limited speeds on return.
pub fn limit_ramps(v: &mut [f64], dx: f64, accel_mps2: f64, decel_mps2: f64) {
    for i in 1..v.len() {
        v[i] = v[i].min((v[i - 1] * v[i - 1] + 2.0 * accel_mps2 * dx).sqrt());
    }
    for i in (0..v.len().saturating_sub(1)).rev() {
        v[i] = v[i].min((v[i + 1] * v[i + 1] + 2.0 * decel_mps2 * dx).sqrt());
    }
}

/// Ramps over a fixed distance, bounded: forward and backward passes with
/// v_i² <= v_{i-1}² + 2 a_i dx (and the same backwards with the deceleration), where
/// a_i = cap_i² / (2 L) clamped to [`min_accel_mps2`, `accel_mps2`] (`decel_mps2` backwards):
/// the constant acceleration that reaches the class speed cap from standstill in L metres, as
/// far as ordinary driving allows. A change between two class speeds takes the acceleration
/// of the node's class speed, hence less than L.
pub fn distance_ramps(v: &mut [f64], dx: f64, ramps: &Ramps) {
    let inv_2l = 0.5 / ramps.distance_m;
    let accel = |cap: f64, max: f64| (cap * cap * inv_2l).clamp(ramps.min_accel_mps2, max.max(ramps.min_accel_mps2));
    let caps = v.to_vec();
    for i in 1..v.len() {
        let a = accel(caps[i], ramps.accel_mps2);
        v[i] = v[i].min((v[i - 1] * v[i - 1] + 2.0 * a * dx).sqrt());
    }
    for i in (0..v.len().saturating_sub(1)).rev() {
        let d = accel(caps[i], ramps.decel_mps2);
        v[i] = v[i].min((v[i + 1] * v[i + 1] + 2.0 * d * dx).sqrt());
    }
}

fn place_stops(ranges: &[(f64, f64, usize, StreetClass)], mode: StopMode, seed: u64) -> Vec<Stop> {
    use rand::SeedableRng;
    use rand_distr::{Distribution, Exp, Uniform};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut stops = Vec::new();
    for (start, end, _, class) in ranges {
        let Some(spacing) = class.stop_spacing_m else { continue };
        let len = end - start;
        match mode {
            StopMode::Fixed => {
                let n = (len / spacing).round() as usize;
                let sub = len / n.max(1) as f64;
                for k in 0..n {
                    stops.push(Stop {
                        distance_m: start + (k as f64 + 0.5) * sub,
                        duration_s: class.stop_duration_s,
                        class: class.name.clone(),
                    });
                }
            }
            StopMode::Random => {
                // Validated spacing >= 10 m, so the rate is finite and positive.
                let Ok(gap) = Exp::new(1.0 / spacing) else { continue };
                let duration = Uniform::new_inclusive(0.0, 2.0 * class.stop_duration_s).ok();
                let mut x = *start + gap.sample(&mut rng);
                while x < *end {
                    stops.push(Stop {
                        distance_m: x,
                        duration_s: duration.map(|d| d.sample(&mut rng)).unwrap_or(0.0),
                        class: class.name.clone(),
                    });
                    x += gap.sample(&mut rng);
                }
            }
        }
    }
    stops
}

#[cfg(test)]
mod tests;
