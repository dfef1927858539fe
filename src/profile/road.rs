//! Profiles that drive the real road (issue 33): `map` (the posted limits of a matched
//! OpenStreetMap map, stops at its traffic signals and stop signs, slowing at give-way signs)
//! and `router` (a router export's own speeds per stretch).
//!
//! - Target speed: `limit_share` x the posted limit (`map`), the router's speed (`router`,
//!   else the limit, else the class speed); a class with a user speed (`--class-speed`) takes
//!   that speed instead; unmatched stretches keep their class's speed.
//! - Traffic signals: a stop with probability `signal_stop_probability` (the red share of a
//!   two-phase signal), waiting uniform in [0, `signal_red_s`] (arrival at a random moment of
//!   the red phase of a 90 s cycle); stop signs: a full stop of `stop_sign_s`; give-way signs:
//!   slowing to `give_way_kmh`. Seeded (ChaCha8) like the `pN-random` profiles, so Monte Carlo
//!   runs differ by seed and a run is reproducible.
//! - Ramps and bends as every synthetic profile (1-3 m/s², lateral acceleration bound).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::route::roads::{Control, RoadInfo};
use crate::units::kmh_to_mps;

use super::Stop;

/// Whose speeds a road profile drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RoadSpeeds {
    /// The matched map's posted limits.
    Map,
    /// The router file's speeds.
    Router,
}

/// The rule of a road profile (a `[road]` table in a profile TOML; presets `map` and `router`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoadRule {
    pub speeds: RoadSpeeds,
    /// Target speed as a share of the posted limit (1 = at the limit).
    #[serde(default = "one")]
    pub limit_share: f64,
    /// Probability of stopping at a traffic signal.
    #[serde(default = "half")]
    pub signal_stop_probability: f64,
    /// Longest wait at a red signal, s (waits are uniform in [0, this]).
    #[serde(default = "red_s")]
    pub signal_red_s: f64,
    /// Standstill at a stop sign, s.
    #[serde(default = "stop_sign_s")]
    pub stop_sign_s: f64,
    /// Speed at a give-way sign, km/h.
    #[serde(default = "give_way_kmh")]
    pub give_way_kmh: f64,
}

fn one() -> f64 {
    1.0
}
fn half() -> f64 {
    0.5
}
fn red_s() -> f64 {
    45.0
}
fn stop_sign_s() -> f64 {
    2.0
}
fn give_way_kmh() -> f64 {
    20.0
}

impl RoadRule {
    pub fn new(speeds: RoadSpeeds) -> RoadRule {
        RoadRule {
            speeds,
            limit_share: one(),
            signal_stop_probability: half(),
            signal_red_s: red_s(),
            stop_sign_s: stop_sign_s(),
            give_way_kmh: give_way_kmh(),
        }
    }

    pub fn validate(&self, source: &str) -> Result<()> {
        for (name, v, lo, hi) in [
            ("road.limit_share", self.limit_share, 0.1, 1.5),
            ("road.signal_stop_probability", self.signal_stop_probability, 0.0, 1.0),
            ("road.signal_red_s", self.signal_red_s, 0.0, 600.0),
            ("road.stop_sign_s", self.stop_sign_s, 0.0, 60.0),
            ("road.give_way_kmh", self.give_way_kmh, 1.0, 100.0),
        ] {
            if !(v.is_finite() && (lo..=hi).contains(&v)) {
                return Err(Error::input(source, name, format!("{v}: expected a value in [{lo}, {hi}]")));
            }
        }
        Ok(())
    }

    /// One line for the page.
    pub fn describe(&self) -> String {
        let speeds = match self.speeds {
            RoadSpeeds::Map => format!("{:.0} % of the posted limit", self.limit_share * 100.0),
            RoadSpeeds::Router => "the router's speeds".to_string(),
        };
        format!(
            "{speeds}; traffic signals: stop with probability {} for up to {} s; stop signs {} s; give way at {} km/h",
            self.signal_stop_probability, self.signal_red_s, self.stop_sign_s, self.give_way_kmh
        )
    }
}

/// Target speed of the road at route distance `x`, m/s, and the posted limit there, km/h
/// (`None` where the road says nothing: the class speed stays).
pub fn road_target(
    road: &RoadInfo,
    rule: &RoadRule,
    user_kmh: &BTreeMap<String, f64>,
    x: f64,
    hint: &mut usize,
) -> (Option<f64>, Option<f64>) {
    let Some(s) = road.stretch_at(x, hint) else { return (None, None) };
    if let Some(class) = s.class
        && let Some(&kmh) = user_kmh.get(class)
    {
        return (Some(kmh_to_mps(kmh)), s.limit_kmh);
    }
    let target_kmh = match rule.speeds {
        RoadSpeeds::Map => s.limit_kmh.map(|l| l * rule.limit_share),
        RoadSpeeds::Router => s.router_speed_kmh.or(s.limit_kmh.map(|l| l * rule.limit_share)),
    };
    (target_kmh.map(kmh_to_mps), s.limit_kmh)
}

/// The stops the road's controls give (seeded) and the give-way points: (distance m, cap m/s).
pub fn road_stops(road: &RoadInfo, rule: &RoadRule, seed: u64) -> (Vec<Stop>, Vec<(f64, f64)>) {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut stops = Vec::new();
    let mut slow = Vec::new();
    for c in &road.controls {
        match c.control {
            Control::TrafficSignals => {
                // Two draws per signal whatever the outcome, so one signal's result does not
                // shift every later one when the probability changes.
                let (red, wait): (f64, f64) = (rng.random(), rng.random());
                if red < rule.signal_stop_probability {
                    stops.push(Stop {
                        distance_m: c.distance_m,
                        duration_s: wait * rule.signal_red_s,
                        class: "traffic signals".into(),
                    });
                }
            }
            Control::Stop => {
                stops.push(Stop { distance_m: c.distance_m, duration_s: rule.stop_sign_s, class: "stop sign".into() })
            }
            Control::GiveWay => slow.push((c.distance_m, kmh_to_mps(rule.give_way_kmh))),
        }
    }
    (stops, slow)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::route::roads::{LimitSource, RoadControl, RoadSource, RoadStretch};

    fn road(controls: Vec<RoadControl>) -> RoadInfo {
        RoadInfo {
            source: RoadSource::Map("m.osm".into()),
            stretches: vec![
                RoadStretch {
                    start_m: 0.0,
                    end_m: 500.0,
                    class: Some("main"),
                    road_type: Some("primary".into()),
                    limit_kmh: Some(60.0),
                    limit_source: Some(LimitSource::Tagged),
                    router_speed_kmh: None,
                },
                RoadStretch {
                    start_m: 500.0,
                    end_m: 1000.0,
                    class: None,
                    road_type: None,
                    limit_kmh: None,
                    limit_source: None,
                    router_speed_kmh: None,
                },
            ],
            controls,
            unmatched_m: 500.0,
            country: "fi".into(),
        }
    }

    #[test]
    fn target_is_the_share_of_the_limit_or_the_users_class_speed() {
        let r = road(Vec::new());
        let mut rule = RoadRule::new(RoadSpeeds::Map);
        rule.limit_share = 0.9;
        let mut hint = 0;
        let (target, limit) = road_target(&r, &rule, &BTreeMap::new(), 100.0, &mut hint);
        assert!((target.unwrap() - kmh_to_mps(54.0)).abs() < 1e-12);
        assert_eq!(limit, Some(60.0));
        let (target, limit) = road_target(&r, &rule, &BTreeMap::new(), 700.0, &mut hint);
        assert_eq!((target, limit), (None, None));
        let user = BTreeMap::from([("main".to_string(), 45.0)]);
        let mut hint = 0;
        assert!((road_target(&r, &rule, &user, 10.0, &mut hint).0.unwrap() - kmh_to_mps(45.0)).abs() < 1e-12);
    }

    #[test]
    fn signals_stop_with_the_stated_probability_and_stop_signs_always() {
        let controls: Vec<RoadControl> = (0..4000)
            .map(|k| RoadControl { distance_m: 10.0 + k as f64 * 0.2, control: Control::TrafficSignals })
            .collect();
        let rule = RoadRule::new(RoadSpeeds::Map);
        let (stops, _) = road_stops(&road(controls), &rule, 7);
        // Binomial(4000, 0.5): sd 31.6; 5 sd either side.
        assert!((stops.len() as f64 - 2000.0).abs() < 160.0, "{}", stops.len());
        let mean = stops.iter().map(|s| s.duration_s).sum::<f64>() / stops.len() as f64;
        // Uniform [0, 45]: mean 22.5, sd of the mean 13/sqrt(2000) = 0.29.
        assert!((mean - 22.5).abs() < 1.5, "{mean}");
        let signs = vec![
            RoadControl { distance_m: 100.0, control: Control::Stop },
            RoadControl { distance_m: 200.0, control: Control::GiveWay },
        ];
        let (stops, slow) = road_stops(&road(signs), &rule, 1);
        assert_eq!(stops.len(), 1);
        assert_eq!(stops[0].duration_s, 2.0);
        assert_eq!(slow, vec![(200.0, kmh_to_mps(20.0))]);
        let mut never = rule.clone();
        never.signal_stop_probability = 0.0;
        let one = vec![RoadControl { distance_m: 50.0, control: Control::TrafficSignals }];
        assert!(road_stops(&road(one), &never, 3).0.is_empty());
    }
}
