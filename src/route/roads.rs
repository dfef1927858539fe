//! What the road says along a route (issue 33): street class, posted limit and the controls a
//! driver stops or slows at, per stretch of route distance, from a matched OpenStreetMap map
//! ([`super::matching`]) or a router's export.
//!
//! - Street class from `highway=*` by one stated mapping ([`street_class_of_highway`]):
//!   motorway and trunk with their links -> `highway`; primary, secondary and tertiary with
//!   links -> `main`; residential, unclassified, living_street, service and road -> `small`.
//! - Posted limit from `maxspeed` ([`parse_maxspeed`]): numbers (km/h), `mph`, `walk`,
//!   `none`, and the implicit `XX:urban` / `XX:rural` / `XX:motorway` / `XX:living_street`
//!   codes from [`NATIONAL_DEFAULTS`]; where a way has no limit, the national default for its
//!   class ([`default_limit`]), named on the page.

use serde::Serialize;

use crate::units::mph_to_kmh;

/// The thesis's street class of an OSM `highway=*` value (issue 33's stated mapping).
pub fn street_class_of_highway(highway: &str) -> &'static str {
    match highway.trim().to_ascii_lowercase().as_str() {
        "motorway" | "motorway_link" | "trunk" | "trunk_link" => "highway",
        "primary" | "primary_link" | "secondary" | "secondary_link" | "tertiary" | "tertiary_link" => "main",
        _ => "small",
    }
}

/// National default limits, km/h: (ISO 3166 code, built-up area, outside built-up areas,
/// motorway). Sources: the national road traffic acts as summarised on the OpenStreetMap wiki
/// page "Default speed limits" (2024) and the UNECE/ETSC speed-limit tables; Germany's motorway
/// value is the advisory 130 km/h (no general limit), the United States' are common state
/// statutory values (25/55/65 mph), Japan's the Road Traffic Act's 60 km/h general and
/// 100 km/h expressway limits.
pub const NATIONAL_DEFAULTS: &[(&str, f64, f64, f64)] = &[
    ("at", 50.0, 100.0, 130.0),
    ("au", 50.0, 100.0, 110.0),
    ("be", 50.0, 90.0, 120.0),
    ("ca", 50.0, 80.0, 100.0),
    ("ch", 50.0, 80.0, 120.0),
    ("cz", 50.0, 90.0, 130.0),
    ("de", 50.0, 100.0, 130.0),
    ("dk", 50.0, 80.0, 130.0),
    ("es", 50.0, 90.0, 120.0),
    ("fi", 50.0, 80.0, 120.0),
    ("fr", 50.0, 80.0, 130.0),
    ("gb", 48.280_32, 96.560_64, 112.654_08),
    ("gr", 50.0, 90.0, 130.0),
    ("hr", 50.0, 90.0, 130.0),
    ("hu", 50.0, 90.0, 130.0),
    ("ie", 50.0, 80.0, 120.0),
    ("it", 50.0, 90.0, 130.0),
    ("jp", 60.0, 60.0, 100.0),
    ("lt", 50.0, 90.0, 130.0),
    ("lu", 50.0, 90.0, 130.0),
    ("nl", 50.0, 80.0, 100.0),
    ("nz", 50.0, 100.0, 100.0),
    ("pl", 50.0, 90.0, 140.0),
    ("pt", 50.0, 90.0, 120.0),
    ("ro", 50.0, 90.0, 130.0),
    ("se", 50.0, 70.0, 110.0),
    ("si", 50.0, 90.0, 130.0),
    ("sk", 50.0, 90.0, 130.0),
    ("us", 40.233_6, 88.513_92, 104.607_36),
];

/// Where a country is not in [`NATIONAL_DEFAULTS`]: the table's most common values.
pub const FALLBACK_DEFAULTS: (f64, f64, f64) = (50.0, 90.0, 120.0);
/// Living streets (`XX:living_street`, `highway=living_street` untagged), km/h: the common
/// national value (Finland's pihakatu, Austria's Begegnungszone; Germany's walking pace is
/// 7-10 km/h, `walk`).
pub const LIVING_STREET_KMH: f64 = 20.0;
/// `maxspeed=walk`, km/h.
pub const WALK_KMH: f64 = 7.0;
/// Service roads without a limit (parking aisles, access roads), km/h: a stated assumption,
/// no country posts one.
pub const SERVICE_KMH: f64 = 30.0;

/// Which of a country's defaults applies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LimitZone {
    Urban,
    Rural,
    Motorway,
    LivingStreet,
}

impl LimitZone {
    pub fn name(self) -> &'static str {
        match self {
            LimitZone::Urban => "urban",
            LimitZone::Rural => "rural",
            LimitZone::Motorway => "motorway",
            LimitZone::LivingStreet => "living street",
        }
    }
}

/// Where a stretch's limit came from.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LimitSource {
    /// A number on the way (`maxspeed=50`, `30 mph`, `walk`).
    Tagged,
    /// An implicit code on the way (`DE:urban`), resolved from the table.
    Implicit,
    /// Untagged: the national default for the class (country code, zone).
    NationalDefault,
    /// The router's own figure.
    Router,
}

/// A national default: (km/h, country code used or "other", zone).
pub fn national_limit(country: Option<&str>, zone: LimitZone) -> (f64, String) {
    let code = country.map(|c| c.to_ascii_lowercase());
    let row = code.as_deref().and_then(|c| NATIONAL_DEFAULTS.iter().find(|r| r.0 == c));
    let (urban, rural, motorway) = row.map(|r| (r.1, r.2, r.3)).unwrap_or(FALLBACK_DEFAULTS);
    let kmh = match zone {
        LimitZone::Urban => urban,
        LimitZone::Rural => rural,
        LimitZone::Motorway => motorway,
        LimitZone::LivingStreet => LIVING_STREET_KMH,
    };
    (kmh, row.map(|r| r.0.to_string()).unwrap_or_else(|| "other".to_string()))
}

/// The zone an untagged way of class `highway` is assumed to be in: motorways (and their
/// links) -> motorway; trunk roads -> outside built-up areas; everything else -> built-up
/// (a stated reading: well-mapped rural roads carry `maxspeed`, untagged ones are mostly
/// town streets); living streets their own.
pub fn zone_of_highway(highway: &str) -> LimitZone {
    match highway {
        "motorway" | "motorway_link" => LimitZone::Motorway,
        "trunk" | "trunk_link" => LimitZone::Rural,
        "living_street" => LimitZone::LivingStreet,
        _ => LimitZone::Urban,
    }
}

/// The limit of an untagged way: the national default for its class (service roads
/// [`SERVICE_KMH`]), km/h.
pub fn default_limit(country: Option<&str>, highway: &str) -> f64 {
    if highway == "service" {
        return SERVICE_KMH.min(national_limit(country, LimitZone::Urban).0);
    }
    national_limit(country, zone_of_highway(highway)).0
}

/// Parses a `maxspeed` value: `Some((km/h, source))`, `None` for values that say nothing
/// usable (`signals`, `variable`, garbage: the class default applies). `none` (no limit) gives
/// the country's motorway value (Germany: the advisory 130 km/h).
pub fn parse_maxspeed(value: &str, country: Option<&str>) -> Option<(f64, LimitSource)> {
    let v = value.split(';').next().unwrap_or("").trim().to_ascii_lowercase();
    if v.is_empty() {
        return None;
    }
    match v.as_str() {
        "walk" => return Some((WALK_KMH, LimitSource::Tagged)),
        "none" => return Some((national_limit(country, LimitZone::Motorway).0, LimitSource::Implicit)),
        "signals" | "variable" | "unknown" => return None,
        _ => {}
    }
    if let Some((code, kind)) = v.split_once(':') {
        return implicit_limit(code, kind).map(|kmh| (kmh, LimitSource::Implicit));
    }
    let (number, mph) = match v.strip_suffix("mph") {
        Some(n) => (n.trim(), true),
        None => (v.trim_end_matches("km/h").trim_end_matches("kmh").trim(), false),
    };
    let n: f64 = number.parse().ok()?;
    if !(n.is_finite() && n > 0.0 && n <= 300.0) {
        return None;
    }
    Some((if mph { mph_to_kmh(n) } else { n }, LimitSource::Tagged))
}

/// `DE:urban`, `FI:rural`, `AT:motorway`, `DE:living_street`, `DE:zone30` / `DE:30`,
/// `GB:nsl_single` (60 mph), `GB:nsl_dual` (70 mph), `GB:nsl_restricted` (30 mph), km/h.
fn implicit_limit(code: &str, kind: &str) -> Option<f64> {
    let country = Some(code);
    let kind = kind.trim();
    let zone = match kind {
        "urban" => Some(LimitZone::Urban),
        "rural" | "trunk" => Some(LimitZone::Rural),
        "motorway" => Some(LimitZone::Motorway),
        "living_street" | "pedestrian_zone" => Some(LimitZone::LivingStreet),
        _ => None,
    };
    if let Some(zone) = zone {
        return Some(national_limit(country, zone).0);
    }
    match kind {
        "nsl_single" => Some(mph_to_kmh(60.0)),
        "nsl_dual" => Some(mph_to_kmh(70.0)),
        "nsl_restricted" => Some(mph_to_kmh(30.0)),
        "walk" => Some(WALK_KMH),
        _ => {
            let digits = kind.trim_start_matches("zone").trim_start_matches(':').trim();
            digits.parse::<f64>().ok().filter(|n| n.is_finite() && *n > 0.0 && *n <= 300.0)
        }
    }
}

/// A control on the road that a profile stops or slows at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Control {
    TrafficSignals,
    Stop,
    GiveWay,
}

/// A control at a route distance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RoadControl {
    pub distance_m: f64,
    pub control: Control,
}

/// A stretch of route distance with what the road says about it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RoadStretch {
    pub start_m: f64,
    pub end_m: f64,
    /// The thesis's street class (`highway`, `main`, `small`); `None` where unmatched.
    pub class: Option<&'static str>,
    /// The road's own word (`primary`, a router's class), for the page.
    pub road_type: Option<String>,
    pub limit_kmh: Option<f64>,
    pub limit_source: Option<LimitSource>,
    /// The router's travel speed, km/h (router files only).
    pub router_speed_kmh: Option<f64>,
}

impl RoadStretch {
    /// A stretch the road (or router) says nothing about.
    pub fn unmatched(start_m: f64, end_m: f64) -> RoadStretch {
        RoadStretch { start_m, end_m, class: None, road_type: None, limit_kmh: None, limit_source: None, router_speed_kmh: None }
    }
}

/// Where a route's road facts came from.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum RoadSource {
    /// An OpenStreetMap file (path as given).
    Map(String),
    /// A router export (its format's name).
    Router(String),
}

/// What the road says along a route, over the route's distance.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RoadInfo {
    pub source: RoadSource,
    /// In route order, contiguous from 0 to the route's length.
    pub stretches: Vec<RoadStretch>,
    pub controls: Vec<RoadControl>,
    /// Route length no road was matched to, m.
    pub unmatched_m: f64,
    /// The country whose defaults filled untagged limits (ISO code or "other").
    pub country: String,
}

impl RoadInfo {
    /// Length the road (or the router) said something about, m.
    pub fn matched_m(&self) -> f64 {
        self.stretches.iter().filter(|s| s.class.is_some() || s.router_speed_kmh.is_some()).map(|s| s.end_m - s.start_m).sum()
    }

    /// Length per limit source, m, for the page ("posted 62 %, national default 38 %").
    pub fn limit_lengths(&self) -> Vec<(&'static str, f64)> {
        let mut out: Vec<(&'static str, f64)> = Vec::new();
        for s in &self.stretches {
            let name = match &s.limit_source {
                Some(LimitSource::Tagged) => "posted",
                Some(LimitSource::Implicit) => "implicit code",
                Some(LimitSource::NationalDefault) => "national default",
                Some(LimitSource::Router) => "router",
                None => "none",
            };
            match out.iter_mut().find(|(n, _)| *n == name) {
                Some(e) => e.1 += s.end_m - s.start_m,
                None => out.push((name, s.end_m - s.start_m)),
            }
        }
        out
    }

    /// The stretch at distance `s` (the last one past the end).
    pub fn stretch_at(&self, s: f64, hint: &mut usize) -> Option<&RoadStretch> {
        while *hint + 1 < self.stretches.len() && self.stretches[*hint].end_m <= s {
            *hint += 1;
        }
        self.stretches.get(*hint)
    }

    /// Counts of each control kind.
    pub fn control_counts(&self) -> (usize, usize, usize) {
        let count = |c: Control| self.controls.iter().filter(|x| x.control == c).count();
        (count(Control::TrafficSignals), count(Control::Stop), count(Control::GiveWay))
    }

    /// Adjacent stretches with equal facts merged (fewer ranges for the page and the profile).
    pub fn merge_adjacent(&mut self) {
        let mut out: Vec<RoadStretch> = Vec::with_capacity(self.stretches.len());
        for s in self.stretches.drain(..) {
            if s.end_m <= s.start_m {
                continue;
            }
            match out.last_mut() {
                Some(last)
                    if last.class == s.class
                        && last.limit_kmh == s.limit_kmh
                        && last.limit_source == s.limit_source
                        && last.router_speed_kmh == s.router_speed_kmh
                        && last.road_type == s.road_type =>
                {
                    last.end_m = s.end_m
                }
                _ => out.push(s),
            }
        }
        self.stretches = out;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn highway_values_map_to_the_stated_classes() {
        for (h, c) in [
            ("motorway", "highway"),
            ("trunk_link", "highway"),
            ("primary", "main"),
            ("tertiary_link", "main"),
            ("secondary", "main"),
            ("residential", "small"),
            ("living_street", "small"),
            ("service", "small"),
            ("unclassified", "small"),
            ("road", "small"),
        ] {
            assert_eq!(street_class_of_highway(h), c, "{h}");
        }
    }

    #[test]
    fn maxspeed_values_parse() {
        assert_eq!(parse_maxspeed("50", None), Some((50.0, LimitSource::Tagged)));
        assert_eq!(parse_maxspeed("30 mph", None).map(|x| (x.0 * 1e6).round() / 1e6), Some(48.28032));
        assert_eq!(parse_maxspeed("40;30", None).map(|x| x.0), Some(40.0));
        assert_eq!(parse_maxspeed("FI:urban", None), Some((50.0, LimitSource::Implicit)));
        assert_eq!(parse_maxspeed("DE:rural", None).map(|x| x.0), Some(100.0));
        assert_eq!(parse_maxspeed("AT:motorway", None).map(|x| x.0), Some(130.0));
        assert_eq!(parse_maxspeed("DE:zone30", None).map(|x| x.0), Some(30.0));
        assert_eq!(parse_maxspeed("DE:30", None).map(|x| x.0), Some(30.0));
        assert!((parse_maxspeed("GB:nsl_single", None).unwrap().0 - 96.56064).abs() < 1e-9);
        assert_eq!(parse_maxspeed("none", Some("de")).map(|x| x.0), Some(130.0));
        assert_eq!(parse_maxspeed("walk", None).map(|x| x.0), Some(WALK_KMH));
        assert_eq!(parse_maxspeed("signals", None), None);
        assert_eq!(parse_maxspeed("fast", None), None);
        assert_eq!(parse_maxspeed("-5", None), None);
        assert_eq!(parse_maxspeed("1e9", None), None);
    }

    #[test]
    fn untagged_ways_get_the_national_default_of_their_class() {
        assert_eq!(default_limit(Some("fi"), "residential"), 50.0);
        assert_eq!(default_limit(Some("fi"), "motorway"), 120.0);
        assert_eq!(default_limit(Some("de"), "trunk"), 100.0);
        assert_eq!(default_limit(Some("us"), "motorway"), mph_to_kmh(65.0));
        assert_eq!(default_limit(Some("zz"), "motorway"), FALLBACK_DEFAULTS.2);
        assert_eq!(default_limit(Some("fi"), "service"), SERVICE_KMH);
        assert_eq!(default_limit(None, "living_street"), LIVING_STREET_KMH);
    }
}
