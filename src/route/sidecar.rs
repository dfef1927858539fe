//! The sidecar `<route>.toml` next to a GPX file: street class per distance range, and
//! optionally the classes' parameters, a display name, a region and a note.
//!
//! ```toml
//! name = "Nagoya (thesis synthetic drive, approximation)"
//! region = "japan"          # grid mix default; optional
//! note = "hand-placed approximation"
//! default_class = "main"    # for distance not covered by a range; optional
//!
//! [[range]]
//! from_m = 0
//! to_m = 1100               # omit on the last range: to the end of the route
//! class = "small"
//!
//! [[class]]                 # optional: parameters for classes the profile does not define
//! name = "residential"
//! speed_kmh = 30
//! stop_spacing_m = 100
//! stop_duration_s = 2
//! ```
//!
//! Ranges must be sorted and must not overlap; uncovered distance gets `default_class`
//! (else [`super::DEFAULT_CLASS`]) and a warning. A range may end up to 2 % beyond the route's
//! length (hand-measured distances; it is cut at the end); further is an error.

use std::path::Path;

use serde::Deserialize;

use super::StreetClass;
use super::{ClassRange, DEFAULT_CLASS};
use crate::error::{Error, Result};
use crate::scenario::Grid;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sidecar {
    pub name: Option<String>,
    #[serde(default, deserialize_with = "grid_opt")]
    pub region: Option<Grid>,
    pub note: Option<String>,
    pub default_class: Option<String>,
    #[serde(default, rename = "range")]
    pub ranges: Vec<RangeSpec>,
    #[serde(default, rename = "class")]
    pub classes: Vec<StreetClass>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RangeSpec {
    pub from_m: f64,
    pub to_m: Option<f64>,
    pub class: String,
}

fn grid_opt<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Option<Grid>, D::Error> {
    let text: Option<String> = Option::deserialize(d)?;
    text.map(|t| t.parse::<Grid>().map_err(serde::de::Error::custom)).transpose()
}

impl Sidecar {
    pub fn load(path: &Path) -> Result<Sidecar> {
        let text = crate::input_file::read_input_text(path)?;
        Sidecar::parse(&text, &path.display().to_string())
    }

    pub fn parse(text: &str, source: &str) -> Result<Sidecar> {
        let car: Sidecar = toml::from_str(text).map_err(|err| crate::error::toml_error(source, text, &err))?;
        for class in &car.classes {
            class.validate(source)?;
        }
        Ok(car)
    }

    /// The class ranges over a route of `length_m`, gaps filled with the default class.
    pub fn ranges(&self, length_m: f64, source: &str, warnings: &mut Vec<String>) -> Result<Vec<ClassRange>> {
        let source = source.to_string();
        let default = self.default_class.clone().unwrap_or_else(|| DEFAULT_CLASS.to_string());
        let mut out: Vec<ClassRange> = Vec::new();
        let mut cursor = 0.0f64;
        let mut filled = 0.0;
        for (k, range) in self.ranges.iter().enumerate() {
            let field = format!("range {}", k + 1);
            let end = range.to_m.unwrap_or(length_m);
            if !(range.from_m.is_finite() && end.is_finite() && range.from_m >= 0.0 && end > range.from_m) {
                return Err(Error::input(
                    &source,
                    field,
                    format!("from_m {} .. to_m {end}: expected 0 <= from_m < to_m", range.from_m),
                ));
            }
            if range.from_m < cursor - 1e-6 {
                return Err(Error::input(
                    &source,
                    field,
                    format!(
                        "from_m {}: expected ranges sorted and not overlapping (previous ends at {cursor})",
                        range.from_m
                    ),
                ));
            }
            if end > length_m * 1.02 + 1.0 {
                return Err(Error::input(
                    &source,
                    field,
                    format!("to_m {end}: expected at most the route length {length_m:.0} m (+2 %)"),
                ));
            }
            if range.class.trim().is_empty() {
                return Err(Error::input(&source, field, "a class name"));
            }
            if range.from_m > cursor {
                filled += range.from_m - cursor;
                out.push(ClassRange { start_m: cursor, end_m: range.from_m.min(length_m), class: default.clone() });
            }
            let start = range.from_m.min(length_m);
            let end = end.min(length_m);
            if end > start {
                out.push(ClassRange { start_m: start, end_m: end, class: range.class.clone() });
            }
            cursor = end;
        }
        if cursor < length_m {
            filled += length_m - cursor;
            out.push(ClassRange { start_m: cursor, end_m: length_m, class: default.clone() });
        }
        if filled > 1.0 && !self.ranges.is_empty() {
            warnings.push(format!("{source}: {filled:.0} m not covered by a range: class {default:?}"));
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_fill_gaps_and_refuse_overlaps() {
        let car = Sidecar::parse(
            "[[range]]\nfrom_m = 0\nto_m = 100\nclass = \"small\"\n[[range]]\nfrom_m = 200\nclass = \"highway\"\n",
            "r.toml",
        )
        .unwrap();
        let mut warnings = Vec::new();
        let ranges = car.ranges(1000.0, "r.toml", &mut warnings).unwrap();
        let classes: Vec<&str> = ranges.iter().map(|r| r.class.as_str()).collect();
        assert_eq!(classes, ["small", "main", "highway"]);
        assert_eq!(ranges[2].end_m, 1000.0);
        assert_eq!(warnings.len(), 1);
        let bad = Sidecar::parse(
            "[[range]]\nfrom_m = 0\nto_m = 300\nclass = \"small\"\n[[range]]\nfrom_m = 200\nclass = \"main\"\n",
            "r.toml",
        )
        .unwrap();
        let err = bad.ranges(1000.0, "r.toml", &mut warnings).unwrap_err().to_string();
        assert!(err.contains("range 2") && err.contains("overlapping"), "{err}");
        let err = Sidecar::parse("[[range]]\nfrom = 0\n", "r.toml").unwrap_err().to_string();
        assert!(err.contains("r.toml"), "{err}");
    }
}
