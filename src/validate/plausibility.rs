//! Checks of each test before anything is fitted: is the measured energy possible at all for the
//! vehicle as given, and does the energy channel look sound?
//!
//! Everything here uses only the measured trace and the vehicle's road load and mass, no model
//! run: per interval of the dyno samples the mean speed v̄, the acceleration a and the wheel
//! power `P_wheel = (F_road(v̄) + m λ a) v̄` (thesis Eqs. 4-7, or the coast-down polynomial),
//! split into its traction (> 0) and braking (< 0) parts; beside it the measured battery power
//! V·I split the same way. Over a whole test the kinetic terms cancel, so
//!
//! - net battery energy >= road-load work `∫ F_road v dt` for any drivetrain with η <= 1 and
//!   loads >= 0 (the braking work can at best be returned 1:1), and
//! - battery traction energy >= wheel traction work (the battery delivers what the wheels push
//!   plus losses) up to the recuperation that overlaps it, which on a dyno cycle is small.
//!
//! A test that breaks one of these is flagged `impossible`: its road load or mass overstates the
//! car, or its energy channel reads low. A test whose traction work is above 95 % of the measured
//! traction energy (a drivetrain better than any in Grunditz's 82-90 % range would be needed) is
//! flagged `suspect`, as is an energy or power channel that disagrees with ∫V·I dt by more than
//! 3 % and a current that reads about zero while the car accelerates. The dyno's tractive-effort
//! work is shown for information only: the dyno applies its set coefficients, the target ones
//! minus the car's own losses on the rolls, so on the 2013 Leaf it is about half the target
//! road-load work.

use super::d3::D3Test;
use crate::units::{GRAVITY_MPS2, kmh_to_mps};
use crate::vehicle::Vehicle;

/// Traction work above this share of the measured traction energy is suspect.
pub const SUSPECT_TRACTION_SHARE: f64 = 0.95;
/// An energy channel that differs from ∫V·I dt by more than this is suspect, %.
pub const CHANNEL_TOLERANCE_PCT: f64 = 3.0;

/// How serious a finding is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Severity {
    Suspect,
    Impossible,
}

impl Severity {
    pub fn as_str(self) -> &'static str {
        match self {
            Severity::Suspect => "suspect",
            Severity::Impossible => "impossible",
        }
    }
}

/// One finding about a test.
#[derive(Debug, Clone, PartialEq)]
pub struct Flag {
    pub severity: Severity,
    pub text: String,
}

/// The energy balance of one test before fitting (J unless noted).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Plausibility {
    pub distance_km: f64,
    /// Road-load work ∫ F_road(v) v dt over the measured trace (drag and rolling only).
    pub road_load_j: f64,
    /// Wheel work while driving, ∫ max(P_wheel, 0) dt.
    pub wheel_traction_j: f64,
    /// Wheel work while braking, ∫ max(-P_wheel, 0) dt.
    pub wheel_braking_j: f64,
    /// Braking work within the vehicle's recuperation limit, ∫ min(max(-P_wheel, 0), P_rec,max) dt.
    pub recuperable_j: f64,
    /// Measured battery energy while discharging, ∫ max(V·I, 0) dt.
    pub measured_traction_j: f64,
    /// Measured battery energy while charging, ∫ max(-V·I, 0) dt.
    pub measured_recuperation_j: f64,
    /// Measured net battery energy ∫ V·I dt.
    pub measured_net_j: f64,
    /// Mean measured battery power at standstill, W, and the standstill time, s.
    pub standstill_w: Option<f64>,
    pub standstill_s: f64,
    /// Work of the dyno's tractive-effort channel ∫ F v dt, when the file has one.
    pub tractive_j: Option<f64>,
    /// The file's energy or power channel: its name and energy.
    pub channel: Option<(String, f64)>,
    pub flags: Vec<Flag>,
}

impl Plausibility {
    /// The worst finding's severity, if any.
    pub fn worst(&self) -> Option<Severity> {
        self.flags.iter().map(|f| f.severity).max()
    }

    /// `ok`, `suspect` or `impossible`.
    pub fn status(&self) -> &'static str {
        self.worst().map(Severity::as_str).unwrap_or("ok")
    }

    /// Per km of the measured distance, Wh/km.
    pub fn per_km(&self, j: f64) -> f64 {
        j / 3600.0 / self.distance_km.max(1e-9)
    }
}

/// Runs the checks on one test for one vehicle.
pub fn check(test: &D3Test, vehicle: &Vehicle, air_density_kg_per_m3: f64) -> Plausibility {
    let mass = vehicle.mass_kg;
    let mass_inertia = mass * vehicle.inertia_factor;
    let (c0, c1, c2) = match vehicle.road_load {
        Some(r) => (r.f0_n, r.f1_n_per_mps, r.f2_n_per_mps2),
        None => (
            mass * GRAVITY_MPS2 * vehicle.rolling_resistance_coefficient,
            0.0,
            0.5 * air_density_kg_per_m3 * vehicle.drag_coefficient * vehicle.frontal_area_m2,
        ),
    };
    let rec_max_w = vehicle.max_recuperation_power_kw * 1e3;
    let idle_mps = kmh_to_mps(crate::cycle::IDLE_SPEED_KMH);
    let power = test.battery_power_w();
    let mut out = Plausibility { distance_km: test.distance_m() / 1000.0, ..Plausibility::default() };
    let mut standstill_j = 0.0;
    let mut tractive_j = 0.0;
    let (mut accelerating, mut dead_current) = (0usize, 0usize);
    for k in 1..test.time_s.len() {
        let dt = test.time_s[k] - test.time_s[k - 1];
        let v = 0.5 * (test.speed_mps[k] + test.speed_mps[k - 1]);
        let a = (test.speed_mps[k] - test.speed_mps[k - 1]) / dt;
        // Road load only while moving: the polynomial's constant term is rolling resistance.
        let road_n = if v > 0.0 { c0 + c1 * v + c2 * v * v } else { 0.0 };
        let wheel_w = (road_n + mass_inertia * a) * v;
        out.road_load_j += road_n * v * dt;
        out.wheel_traction_j += wheel_w.max(0.0) * dt;
        let braking = (-wheel_w).max(0.0);
        out.wheel_braking_j += braking * dt;
        out.recuperable_j += braking.min(rec_max_w) * dt;
        let p = 0.5 * (power[k] + power[k - 1]);
        out.measured_traction_j += p.max(0.0) * dt;
        out.measured_recuperation_j += (-p).max(0.0) * dt;
        out.measured_net_j += p * dt;
        if test.speed_mps[k] < idle_mps && test.speed_mps[k - 1] < idle_mps {
            standstill_j += p * dt;
            out.standstill_s += dt;
        }
        if !test.tractive_n.is_empty() {
            tractive_j += 0.5 * (test.tractive_n[k] + test.tractive_n[k - 1]) * v * dt;
        }
        if a > 0.5 && v > 2.0 {
            accelerating += 1;
            if p.abs() < 50.0 {
                dead_current += 1;
            }
        }
    }
    out.standstill_w = (out.standstill_s > 0.0).then(|| standstill_j / out.standstill_s);
    out.tractive_j = (!test.tractive_n.is_empty()).then_some(tractive_j);
    out.channel = test.energy_channel.as_ref().map(|c| (c.name.clone(), c.energy_j(&test.time_s)));

    out.flags = flags_of(&out, accelerating, dead_current);
    out
}

/// The flags of a test's energy balance (impossible first, then suspect), each saying why.
/// `accelerating`: samples while the car accelerates; `dead_current`: those of them with a
/// battery power of about zero.
fn flags_of(out: &Plausibility, accelerating: usize, dead_current: usize) -> Vec<Flag> {
    let wh_km = |j: f64| format!("{:.1} Wh/km", out.per_km(j));
    let mut flags = Vec::new();
    if out.road_load_j > out.measured_net_j {
        flags.push(Flag {
            severity: Severity::Impossible,
            text: format!(
                "the road-load work over the measured trace ({}) exceeds the measured net battery energy ({}): no drivetrain can do that; the road-load coefficients or the test mass overstate the car, or the battery channels read low",
                wh_km(out.road_load_j),
                wh_km(out.measured_net_j)
            ),
        });
    }
    if out.wheel_traction_j > out.measured_traction_j {
        flags.push(Flag {
            severity: Severity::Impossible,
            text: format!(
                "the wheel work while driving ({}) exceeds the measured battery traction energy ({})",
                wh_km(out.wheel_traction_j),
                wh_km(out.measured_traction_j)
            ),
        });
    } else if out.wheel_traction_j > SUSPECT_TRACTION_SHARE * out.measured_traction_j {
        flags.push(Flag {
            severity: Severity::Suspect,
            text: format!(
                "the wheel work while driving ({}) is {:.0} % of the measured battery traction energy ({}): the drivetrain would have to be better than {:.0} % efficient",
                wh_km(out.wheel_traction_j),
                100.0 * out.wheel_traction_j / out.measured_traction_j,
                wh_km(out.measured_traction_j),
                100.0 * SUSPECT_TRACTION_SHARE
            ),
        });
    }
    if out.measured_recuperation_j > out.wheel_braking_j {
        flags.push(Flag {
            severity: Severity::Impossible,
            text: format!(
                "the battery took in more energy while charging ({}) than the wheels could brake ({})",
                wh_km(out.measured_recuperation_j),
                wh_km(out.wheel_braking_j)
            ),
        });
    }
    if let Some((name, channel_j)) = &out.channel {
        let diff_pct = (channel_j - out.measured_net_j) / out.measured_net_j.abs().max(1.0) * 100.0;
        if diff_pct.abs() > CHANNEL_TOLERANCE_PCT {
            flags.push(Flag {
                severity: Severity::Suspect,
                text: format!(
                    "the energy channel {name} gives {} against {} from ∫V·I dt ({diff_pct:+.1} %): one of the channels is bad (scale, sign or dropped samples)",
                    wh_km(*channel_j),
                    wh_km(out.measured_net_j)
                ),
            });
        }
    }
    if accelerating > 20 && dead_current * 4 > accelerating {
        flags.push(Flag {
            severity: Severity::Suspect,
            text: format!(
                "the battery power reads about zero (|V·I| < 50 W) in {dead_current} of {accelerating} samples while the car accelerates: the current or voltage channel looks dead"
            ),
        });
    }
    if let Some(w) = out.standstill_w
        && w < 0.0
    {
        flags.push(Flag {
            severity: Severity::Suspect,
            text: format!(
                "the battery is charged at standstill ({w:.0} W): the current sign or the test may be unusual"
            ),
        });
    }
    flags
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::validate::d3;

    fn test_with(power_w: f64) -> D3Test {
        // 0 -> 20 m/s in 20 s, 100 s at 20 m/s, 20 -> 0 m/s in 20 s, 10 s standing; 10 Hz.
        let mut t = Vec::new();
        let mut v = Vec::new();
        for k in 0..=1500 {
            let time = k as f64 * 0.1;
            t.push(time);
            v.push(if time < 20.0 {
                time
            } else if time < 120.0 {
                20.0
            } else if time < 140.0 {
                20.0 - (time - 120.0)
            } else {
                0.0
            });
        }
        D3Test::made_up(t, v, 400.0, power_w / 400.0)
    }

    #[test]
    fn road_load_work_by_hand_and_impossible_input_flagged() {
        let mut vehicle = Vehicle::resolve("leaf-2013-d3").unwrap();
        vehicle.road_load = Some(crate::vehicle::RoadLoad { f0_n: 100.0, f1_n_per_mps: 0.0, f2_n_per_mps2: 0.0 });
        // 0.2 + 2.0 + 0.2 km at a constant 100 N: 240 kJ of road-load work.
        let low = check(&test_with(1000.0), &vehicle, 1.2);
        assert!((low.road_load_j - 100.0 * 2400.0).abs() < 1.0, "{}", low.road_load_j);
        // Kinetic energy cancels over the test: traction - braking = road load.
        assert!((low.wheel_traction_j - low.wheel_braking_j - low.road_load_j).abs() < 1.0);
        // 1 kW for 150 s = 150 kJ < 240 kJ: impossible.
        assert_eq!(low.worst(), Some(Severity::Impossible), "{:?}", low.flags);
        assert!(low.flags[0].text.contains("road-load work"), "{:?}", low.flags);
        // 10 kW for 150 s = 1.5 MJ: possible (traction work is about 0.24 MJ + ½ m λ v²).
        let ok = check(&test_with(10_000.0), &vehicle, 1.2);
        assert_eq!(ok.status(), "ok", "{:?}", ok.flags);
        assert!((ok.standstill_w.unwrap() - 10_000.0).abs() < 1e-6);
        assert!((ok.standstill_s - 10.0).abs() < 0.11, "{}", ok.standstill_s);
    }

    #[test]
    fn energy_channel_that_disagrees_is_suspect() {
        let vehicle = Vehicle::resolve("leaf-2013-d3").unwrap();
        let mut test = test_with(10_000.0);
        let n = test.time_s.len();
        test.energy_channel = Some(d3::EnergyChannel {
            name: "HV_Battery_Power[kW]".into(),
            kind: d3::ChannelKind::Power,
            values: vec![8_000.0; n],
        });
        let p = check(&test, &vehicle, 1.2);
        assert!(
            p.flags.iter().any(|f| f.text.contains("HV_Battery_Power[kW]") && f.text.contains("-20.0 %")),
            "{:?}",
            p.flags
        );
        test.energy_channel.as_mut().unwrap().values = vec![10_000.0; n];
        assert_eq!(check(&test, &vehicle, 1.2).status(), "ok");
    }
}
