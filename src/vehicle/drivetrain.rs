//! The LTM's drivetrain as data: the `[ltm]` section of a vehicle TOML (thesis section 3.3:
//! gear, N-T curve, motor efficiency over speed and torque, inverter losses, regeneration).
//!
//! The motor maps are look-up tables. Built-in vehicles get them GENERATED from a loss model
//! ([`MotorLossModel`]: copper ~ T², iron ~ ω^1.5, friction ~ ω, windage ~ ω³, a constant)
//! whose coefficients are scaled by one factor so that the best point of the N-T envelope has a
//! published peak efficiency. They are not measured maps of the motor. Users can replace them
//! with CSV maps ([`MapFiles`], format in `model::ltm::maps`).

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Motor losses as a function of speed and torque, W: the model the default maps are generated
/// from. `P_loss = s (P_cu (T/T_max)² + P_fe (ω/ω_max)^1.5 + P_fr ω/ω_max + P_wi (ω/ω_max)³ + P_0)`.
/// The coefficients give the shape; when `peak_efficiency` is set, the scale `s` is solved so that
/// the highest efficiency ωT / (ωT + P_loss) inside the N-T envelope equals it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorLossModel {
    /// Copper (I²R) loss at maximum torque, W; scales with T² (current ~ torque).
    pub copper_w_at_max_torque: f64,
    /// Iron (hysteresis + eddy current) loss at maximum speed, W; scales with ω^1.5.
    pub iron_w_at_max_speed: f64,
    /// Bearing friction at maximum speed, W; scales with ω (constant friction torque).
    pub friction_w_at_max_speed: f64,
    /// Windage at maximum speed, W; scales with ω³.
    pub windage_w_at_max_speed: f64,
    /// Constant loss while the motor is energised (control, sensors), W.
    pub constant_w: f64,
    /// Calibration target: peak efficiency inside the envelope, fraction (None: use the
    /// coefficients as they are).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peak_efficiency: Option<f64>,
}

impl MotorLossModel {
    /// Uncalibrated loss at `speed_fraction` = ω/ω_max and `torque_fraction` = |T|/T_max, W.
    pub fn shape_w(&self, speed_fraction: f64, torque_fraction: f64) -> f64 {
        let x = speed_fraction.max(0.0);
        self.copper_w_at_max_torque * torque_fraction * torque_fraction
            + self.iron_w_at_max_speed * x * x.sqrt()
            + self.friction_w_at_max_speed * x
            + self.windage_w_at_max_speed * x * x * x
            + self.constant_w
    }
}

/// Inverter losses from the phase current, estimated from the torque (I = |T| × a):
/// `P_inv = P_standby + V_eq I + R_eq I²` while the motor carries torque. `V_eq` lumps the
/// switch and diode threshold voltages and the switching energy per ampere (both ~ I at a fixed
/// DC voltage and switching frequency); `R_eq` the on-state slope resistances of the three phases.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InverterLossModel {
    /// Gate drives, control board, DC-link losses while switching, W.
    pub standby_w: f64,
    /// Phase current per N m of motor torque, A/(N m) (1 / torque constant).
    pub phase_current_a_per_nm: f64,
    /// Losses proportional to the current (conduction thresholds + switching), W/A.
    pub linear_w_per_a: f64,
    /// Losses proportional to the current squared, Ω.
    pub resistance_ohm: f64,
}

/// Optional CSV maps replacing the generated ones (relative paths are read from the vehicle
/// file's folder). Efficiency maps are in percent over (speed rpm, torque N m).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapFiles {
    /// Motor efficiency while motoring (mechanical out / electrical in).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motor_motoring_csv: Option<PathBuf>,
    /// Motor efficiency while generating (electrical out / mechanical in); default: the
    /// motoring map's values.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motor_generating_csv: Option<PathBuf>,
    /// Inverter efficiency while motoring (AC out / DC in) over motor speed and torque;
    /// replaces the inverter loss model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inverter_motoring_csv: Option<PathBuf>,
    /// Inverter efficiency while generating (DC out / AC in); default: the motoring map's values.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inverter_generating_csv: Option<PathBuf>,
}

impl MapFiles {
    pub fn is_empty(&self) -> bool {
        self == &MapFiles::default()
    }

    /// Makes relative paths relative to `folder` (the vehicle file's folder).
    pub fn resolve_relative_to(&mut self, folder: &Path) {
        for path in [
            &mut self.motor_motoring_csv,
            &mut self.motor_generating_csv,
            &mut self.inverter_motoring_csv,
            &mut self.inverter_generating_csv,
        ]
        .into_iter()
        .flatten()
        {
            if path.is_relative() {
                *path = folder.join(&*path);
            }
        }
    }
}

fn yes() -> bool {
    true
}

/// Drivetrain data of the look-up-table model (`[ltm]` in a vehicle TOML). The battery is the
/// vehicle's: its usable capacity is `battery_capacity_kwh` (Leaf: 22 kWh net, Table 6), so the
/// two models always see the same battery; its internal losses are not modelled (as in the AVM's
/// Eq. 10 they are part of the path efficiency there, and absent here).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Drivetrain {
    /// Single reduction ratio, motor revolutions per wheel revolution.
    pub gear_ratio: f64,
    /// Dynamic (rolling) radius of the driven wheels, m.
    pub wheel_dynamic_radius_m: f64,
    /// Gear efficiency, fraction (same in both directions of power flow).
    pub gear_efficiency: f64,
    /// N-T curve: constant torque up to the base speed ...
    pub motor_max_torque_nm: f64,
    /// ... then constant power ...
    pub motor_max_power_kw: f64,
    /// ... up to the maximum speed, rpm (no torque above it).
    pub motor_max_speed_rpm: f64,
    /// Regenerative braking limit: wheel braking power the generator may take, kW (the same
    /// quantity as the AVM's `max_recuperation_power_kw`). The generating torque is also limited
    /// by the N-T curve.
    pub regen_max_power_kw: f64,
    /// Loss model for the generated default motor maps.
    pub motor_loss: MotorLossModel,
    /// Inverter loss model (used unless an inverter map is given).
    pub inverter: InverterLossModel,
    /// Whether inverter losses count (off reproduces the thesis's older LTM version).
    #[serde(default = "yes")]
    pub inverter_losses: bool,
    /// CSV maps that replace the generated ones.
    #[serde(default, skip_serializing_if = "MapFiles::is_empty")]
    pub maps: MapFiles,
}

/// Revolutions per minute -> rad/s.
pub const RAD_PER_S_PER_RPM: f64 = 2.0 * PI / 60.0;

impl Drivetrain {
    pub fn max_speed_rad_per_s(&self) -> f64 {
        self.motor_max_speed_rpm * RAD_PER_S_PER_RPM
    }

    /// Maximum torque at motor speed `omega` rad/s (motoring and generating): the N-T curve.
    pub fn max_torque_nm(&self, omega_rad_per_s: f64) -> f64 {
        if omega_rad_per_s > self.max_speed_rad_per_s() {
            return 0.0;
        }
        self.motor_max_torque_nm.min(self.motor_max_power_kw * 1e3 / omega_rad_per_s.abs())
    }

    /// Range checks; errors name the field as `ltm.<field>`.
    pub fn validate(&self, source: &str) -> Result<()> {
        let positive = [
            ("ltm.gear_ratio", self.gear_ratio),
            ("ltm.wheel_dynamic_radius_m", self.wheel_dynamic_radius_m),
            ("ltm.motor_max_torque_nm", self.motor_max_torque_nm),
            ("ltm.motor_max_power_kw", self.motor_max_power_kw),
            ("ltm.motor_max_speed_rpm", self.motor_max_speed_rpm),
        ];
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(Error::input(source, field, format!("{field} = {value}: expected a number > 0")));
            }
        }
        let m = &self.motor_loss;
        let i = &self.inverter;
        let non_negative = [
            ("ltm.regen_max_power_kw", self.regen_max_power_kw),
            ("ltm.motor_loss.copper_w_at_max_torque", m.copper_w_at_max_torque),
            ("ltm.motor_loss.iron_w_at_max_speed", m.iron_w_at_max_speed),
            ("ltm.motor_loss.friction_w_at_max_speed", m.friction_w_at_max_speed),
            ("ltm.motor_loss.windage_w_at_max_speed", m.windage_w_at_max_speed),
            ("ltm.motor_loss.constant_w", m.constant_w),
            ("ltm.inverter.standby_w", i.standby_w),
            ("ltm.inverter.phase_current_a_per_nm", i.phase_current_a_per_nm),
            ("ltm.inverter.linear_w_per_a", i.linear_w_per_a),
            ("ltm.inverter.resistance_ohm", i.resistance_ohm),
        ];
        for (field, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(Error::input(source, field, format!("{field} = {value}: expected a number >= 0")));
            }
        }
        if !(self.gear_efficiency > 0.0 && self.gear_efficiency <= 1.0) {
            return Err(Error::input(
                source,
                "ltm.gear_efficiency",
                format!("ltm.gear_efficiency = {}: expected a fraction in (0, 1]", self.gear_efficiency),
            ));
        }
        if let Some(peak) = m.peak_efficiency
            && !(peak > 0.0 && peak < 1.0)
        {
            return Err(Error::input(
                source,
                "ltm.motor_loss.peak_efficiency",
                format!("ltm.motor_loss.peak_efficiency = {peak}: expected a fraction in (0, 1)"),
            ));
        }
        if m.shape_w(1.0, 1.0) <= 0.0 && self.maps.motor_motoring_csv.is_none() {
            return Err(Error::input(
                source,
                "ltm.motor_loss",
                "at least one loss coefficient > 0 (or a motor_motoring_csv map)",
            ));
        }
        Ok(())
    }
}
