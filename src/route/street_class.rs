//! A street class: the target speed and traffic stops of one kind of road (thesis Table 9
//! columns). Route data (sidecars and profiles name them), so it lives below the profile stage.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// A street class: target speed and traffic stops (thesis Table 9 columns).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StreetClass {
    pub name: String,
    /// Target speed, km/h.
    pub speed_kmh: f64,
    /// Mean distance between stops, m ("stop frequency" in Table 9); none = no stops.
    #[serde(default)]
    pub stop_spacing_m: Option<f64>,
    /// Mean stop duration, s.
    #[serde(default)]
    pub stop_duration_s: f64,
}

impl StreetClass {
    pub fn validate(&self, source: &str) -> Result<()> {
        let field = format!("class {}", self.name);
        if !(self.speed_kmh.is_finite() && self.speed_kmh > 0.0 && self.speed_kmh <= 300.0) {
            return Err(Error::input(
                source,
                field,
                format!("speed_kmh = {}: expected a speed in (0, 300]", self.speed_kmh),
            ));
        }
        if let Some(s) = self.stop_spacing_m
            && !(s.is_finite() && s >= 10.0)
        {
            return Err(Error::input(source, field, format!("stop_spacing_m = {s}: expected at least 10 m")));
        }
        if !(self.stop_duration_s.is_finite() && (0.0..=3600.0).contains(&self.stop_duration_s)) {
            return Err(Error::input(
                source,
                field,
                format!("stop_duration_s = {}: expected 0..3600 s", self.stop_duration_s),
            ));
        }
        Ok(())
    }
}
