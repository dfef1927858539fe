//! Walking a router's JSON with errors that name the field (`routes[0].legs[1].annotation.duration[7]`)
//! and say what was expected. Field names are built only when a value is wrong.

use serde_json::Value;

use super::polyline::{self, PolyPoint};
use crate::error::{Error, Result};

/// The file the JSON came from (for messages).
pub(super) struct Json<'a> {
    pub source: &'a str,
}

impl Json<'_> {
    pub fn err(&self, field: impl Into<String>, expected: impl Into<String>) -> Error {
        Error::input(self.source, field, expected)
    }

    /// An array at `field` (absent or `null`: `None`; anything else but an array: an error).
    pub fn array<'v>(&self, value: Option<&'v Value>, field: &dyn Fn() -> String) -> Result<Option<&'v [Value]>> {
        match value {
            None | Some(Value::Null) => Ok(None),
            Some(Value::Array(items)) => Ok(Some(items)),
            Some(other) => Err(self.err(field(), format!("an array, found {}", kind(other)))),
        }
    }

    /// A finite number at `field` (absent or `null`: `None`).
    pub fn number(&self, value: Option<&Value>, field: &dyn Fn() -> String) -> Result<Option<f64>> {
        match value {
            None | Some(Value::Null) => Ok(None),
            Some(Value::Number(n)) => match n.as_f64() {
                Some(v) if v.is_finite() => Ok(Some(v)),
                _ => Err(self.err(field(), "a finite number")),
            },
            Some(other) => Err(self.err(field(), format!("a number, found {}", kind(other)))),
        }
    }

    /// A number >= 0 at `field` (a time, a length, a speed).
    pub fn non_negative(&self, value: Option<&Value>, field: &dyn Fn() -> String, unit: &str) -> Result<Option<f64>> {
        match self.number(value, field)? {
            Some(v) if v < 0.0 => {
                Err(self.err(field(), format!("a value >= 0 {unit} (found {})", crate::error::number_text(v))))
            }
            other => Ok(other),
        }
    }

    /// A point index at `field`, below `points`.
    pub fn index(&self, value: Option<&Value>, field: &dyn Fn() -> String, points: usize) -> Result<usize> {
        let expected =
            || format!("a point index from 0 to {} (the geometry has {points} points)", points.saturating_sub(1));
        match value {
            Some(Value::Number(n)) => match n.as_u64() {
                Some(i) if (i as u128) < points as u128 => Ok(i as usize),
                _ => Err(self.err(field(), format!("{}, found {n}", expected()))),
            },
            Some(other) => Err(self.err(field(), format!("{}, found {}", expected(), kind(other)))),
            None => Err(self.err(field(), format!("{} (it is missing)", expected()))),
        }
    }

    /// A string at `field` (absent or `null`: `None`).
    pub fn string<'v>(&self, value: Option<&'v Value>, field: &dyn Fn() -> String) -> Result<Option<&'v str>> {
        match value {
            None | Some(Value::Null) => Ok(None),
            Some(Value::String(s)) => Ok(Some(s)),
            Some(other) => Err(self.err(field(), format!("a string, found {}", kind(other)))),
        }
    }

    /// A polyline at `field` decoded with `factor`, every point in range.
    pub fn polyline(&self, encoded: &str, factor: f64, field: &dyn Fn() -> String) -> Result<Vec<PolyPoint>> {
        let points = polyline::decode(encoded, factor, None, crate::limits::MAX_POINTS)
            .map_err(|err| self.err(field(), format!("an encoded polyline ({err})")))?;
        if let Some(k) = points.iter().position(|p| !in_range(p)) {
            return Err(self.err(
                field(),
                format!("an encoded polyline with precision {factor:e} whose points are in range (point {k} is not)"),
            ));
        }
        Ok(points)
    }

    /// GeoJSON coordinates (`[lon, lat]` or `[lon, lat, ele]`) at `field`.
    pub fn coordinates(&self, value: Option<&Value>, field: &dyn Fn() -> String) -> Result<Vec<PolyPoint>> {
        let items =
            self.array(value, field)?.ok_or_else(|| self.err(field(), "GeoJSON coordinates (it is missing)"))?;
        crate::limits::check_points(items.len(), self.source)?;
        let mut points = Vec::with_capacity(items.len());
        for (k, item) in items.iter().enumerate() {
            let at = || format!("{}[{k}]", field());
            let pair = match item {
                Value::Array(v) if v.len() >= 2 => v,
                _ => return Err(self.err(at(), "a position [longitude, latitude] or [longitude, latitude, elevation]")),
            };
            let lon = self.number(pair.first(), &|| format!("{}[0]", at()))?;
            let lat = self.number(pair.get(1), &|| format!("{}[1]", at()))?;
            let ele = self.number(pair.get(2), &|| format!("{}[2]", at()))?;
            let point = PolyPoint { lat_deg: lat.unwrap_or(f64::NAN), lon_deg: lon.unwrap_or(f64::NAN), ele_m: ele };
            if !in_range(&point) {
                return Err(self.err(at(), "longitude in [-180, 180] and latitude in [-90, 90] degrees"));
            }
            points.push(point);
        }
        Ok(points)
    }
}

/// Whether a decoded point is a position on Earth.
pub(super) fn in_range(p: &PolyPoint) -> bool {
    p.lat_deg.abs() <= 90.0 && p.lon_deg.abs() <= 180.0
}

/// A JSON value's kind, for messages.
pub(super) fn kind(value: &Value) -> &'static str {
    match value {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}
