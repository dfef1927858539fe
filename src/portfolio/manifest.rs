//! The portfolio manifest: a TOML file naming routes, vehicles, modes, profiles, scenarios and
//! seeds; every combination is one run (see `routes/portfolio.toml` for a documented example).
//!
//! Paths and globs are relative to the manifest's folder. Unknown fields are refused with the
//! line; a value that does not parse names its field (and line where the value has a span).

use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::Spanned;

use crate::error::{Error, Result};
use crate::input_file::read_input_text;
use crate::ingest::{ColumnsNamedBy, DriveColumns, SpeedUnit, TimeUnit};
use crate::model::Mode;
use crate::scenario::{Grid, Scenario};
use crate::vehicle::toml_error;

/// Default threshold above which a change against the baseline is listed, %.
pub const DEFAULT_CHANGE_THRESHOLD_PCT: f64 = 1.0;

/// The manifest as written (before paths are resolved).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawManifest {
    /// Output folder, relative to the manifest (`--out` overrides it).
    #[serde(default)]
    output: Option<String>,
    /// Route files and glob patterns (GPX routes, measured drives, `time_s,speed_kmh` CSV).
    #[serde(default)]
    routes: Vec<Spanned<String>>,
    /// `[[route]]` tables: a file or glob with its measured-drive column names and units.
    #[serde(default, rename = "route")]
    route_tables: Vec<RawRouteTable>,
    /// Built-in vehicle names or vehicle TOML paths.
    #[serde(default)]
    vehicles: Vec<Spanned<String>>,
    /// Modes; default: every mode each vehicle can drive.
    #[serde(default)]
    modes: Vec<Spanned<String>>,
    /// Speed-profile presets (p1..p4) or profile TOML paths, for GPX routes; default p1.
    #[serde(default)]
    profiles: Vec<Spanned<String>>,
    /// Seeds for random stops on GPX routes; default: one run with the profile's default seed.
    #[serde(default)]
    seeds: Vec<u64>,
    /// Scenarios (auxiliary loads, grid mix); default: one `auto` scenario.
    #[serde(default)]
    scenarios: Vec<RawScenario>,
    /// Render a per-route report for every route (default true).
    #[serde(default)]
    reports: Option<bool>,
    /// Baseline comparison threshold, % (default 1).
    #[serde(default)]
    change_threshold_pct: Option<f64>,
    /// Simulation step, s (default 0.1, thesis section 3.1).
    #[serde(default)]
    step_s: Option<f64>,
}

/// One `[[route]]` table: `path` (file or glob) and, for measured drives, the columns.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRouteTable {
    path: Spanned<String>,
    time_col: Option<String>,
    time_unit: Option<String>,
    speed_col: Option<String>,
    speed_unit: Option<String>,
}

impl RawRouteTable {
    fn columns(&self, source: &str, field: &str) -> Result<DriveColumns> {
        let mut columns = DriveColumns {
            time: self.time_col.clone(),
            speed: self.speed_col.clone(),
            named_by: ColumnsNamedBy::Manifest,
            ..DriveColumns::default()
        };
        if let Some(unit) = &self.time_unit {
            columns.time_unit = Some(TimeUnit::parse(unit).ok_or_else(|| {
                Error::input(source, format!("{field}.time_unit"), format!("{unit:?}: one of s, ms, timestamp"))
            })?);
        }
        if let Some(unit) = &self.speed_unit {
            columns.speed_unit = Some(SpeedUnit::parse(unit).ok_or_else(|| {
                Error::input(source, format!("{field}.speed_unit"), format!("{unit:?}: one of kmh, mps, mph"))
            })?);
        }
        Ok(columns)
    }
}

/// One `[[scenarios]]` table.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: Spanned<String>,
    /// `auto` (by drive kind: test-cycle for standard cycles, real-drive for routes and measured
    /// drives), `test-cycle`, `real-drive` or a scenario TOML path.
    #[serde(default)]
    base: Option<Spanned<String>>,
    small_consumers_w: Option<f64>,
    air_conditioning_w: Option<f64>,
    big_consumers_w: Option<f64>,
    grid: Option<Spanned<String>>,
    initial_soc_pct: Option<f64>,
}

/// Where a scenario starts from.
#[derive(Debug, Clone, PartialEq)]
pub enum ScenarioBase {
    /// By drive kind (test-cycle or real-drive), as `simulate` does.
    Auto,
    /// A preset or a file, already read and validated.
    Fixed(Scenario),
}

/// One scenario of the manifest: a base plus overrides, applied per drive.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioSpec {
    pub name: String,
    pub base: ScenarioBase,
    /// The base is a scenario file (its grid is explicit and wins over the route's region).
    pub base_from_file: bool,
    pub small_consumers_w: Option<f64>,
    pub air_conditioning_w: Option<f64>,
    pub big_consumers_w: Option<f64>,
    pub grid: Option<Grid>,
    pub initial_soc_pct: Option<f64>,
}

impl ScenarioSpec {
    /// The default scenario: by drive kind, no overrides.
    pub fn auto() -> ScenarioSpec {
        ScenarioSpec {
            name: "auto".into(),
            base: ScenarioBase::Auto,
            base_from_file: false,
            small_consumers_w: None,
            air_conditioning_w: None,
            big_consumers_w: None,
            grid: None,
            initial_soc_pct: None,
        }
    }

    /// The scenario for a drive of the given kind (real drive or standard cycle) from a route
    /// whose region's grid mix is `region` (when known). The grid is, in this order: the
    /// manifest's `grid`, the grid of a scenario file given as `base`, the route's region (as
    /// the per-route report chooses it), the preset's (Japan).
    pub fn resolve(&self, real_drive: bool, region: Option<Grid>) -> Scenario {
        let mut scenario = match &self.base {
            ScenarioBase::Fixed(s) => s.clone(),
            ScenarioBase::Auto if real_drive => Scenario::real_drive(),
            ScenarioBase::Auto => Scenario::test_cycle(),
        };
        if !self.base_from_file
            && let Some(grid) = region
        {
            scenario.grid = grid;
        }
        if let Some(w) = self.small_consumers_w {
            scenario.small_consumers_w = w;
        }
        if let Some(w) = self.air_conditioning_w {
            scenario.air_conditioning_w = w;
        }
        if let Some(w) = self.big_consumers_w {
            scenario.big_consumers_w = w;
        }
        if let Some(grid) = self.grid {
            scenario.grid = grid;
        }
        if let Some(pct) = self.initial_soc_pct {
            scenario.initial_soc_pct = pct;
        }
        scenario.name = self.name.clone();
        scenario
    }

    /// A stable text for the run key: the resolved scenario for both drive kinds (the region
    /// is a function of the route file, which the key holds by its hash and name).
    pub fn key_text(&self) -> String {
        format!("{}\n--\n{}", self.resolve(true, None).to_toml(), self.resolve(false, None).to_toml())
    }
}

/// A route entry after glob expansion.
#[derive(Debug, Clone, PartialEq)]
pub struct RouteEntry {
    /// Path relative to the manifest folder, with `/` separators (the route's id).
    pub id: String,
    /// Path to open.
    pub path: PathBuf,
    /// Measured-drive column names and units (`[[route]]` tables; header convention otherwise).
    pub columns: DriveColumns,
}

impl RouteEntry {
    /// The column settings as text for the run key (empty for the header convention).
    pub fn columns_key(&self) -> String {
        let c = &self.columns;
        if c.time.is_none() && c.speed.is_none() && c.time_unit.is_none() && c.speed_unit.is_none() {
            return String::new();
        }
        format!(" columns {:?} {:?} {:?} {:?}", c.time, c.time_unit, c.speed, c.speed_unit)
    }
}

/// A vehicle entry: a built-in name or a file (read at plan time, failures become run errors).
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleEntry {
    /// As written in the manifest.
    pub label: String,
    /// The argument for `Vehicle::resolve` (a built-in name or the resolved path).
    pub arg: String,
}

/// A validated manifest.
#[derive(Debug, Clone)]
pub struct Manifest {
    /// The manifest file.
    pub path: PathBuf,
    /// SHA-256 of the manifest text (shards of different manifests refuse to merge).
    pub sha256: String,
    pub output: PathBuf,
    pub routes: Vec<RouteEntry>,
    pub vehicles: Vec<VehicleEntry>,
    /// Empty: every mode a vehicle can drive.
    pub modes: Vec<Mode>,
    /// Profile arguments for `resolve_drive` (names, or paths resolved against the manifest).
    pub profiles: Vec<String>,
    pub seeds: Vec<Option<u64>>,
    pub scenarios: Vec<ScenarioSpec>,
    pub reports: bool,
    pub change_threshold_pct: f64,
    pub step_s: f64,
}

/// Line number (1-based) of a byte offset.
fn line_of(text: &str, offset: usize) -> String {
    format!("line {}", text[..offset.min(text.len())].matches('\n').count() + 1)
}

fn has_glob_chars(pattern: &str) -> bool {
    pattern.contains(['*', '?', '['])
}

/// Relative id of `path` under `base`, with `/` separators.
fn relative_id(path: &Path, base: &Path) -> String {
    // `./` parts do not change the file: drop them so the id does not depend on the spelling.
    let clean =
        |p: &Path| -> PathBuf { p.components().filter(|c| !matches!(c, std::path::Component::CurDir)).collect() };
    let (path, base) = (clean(path), clean(base));
    let rel = path.strip_prefix(&base).unwrap_or(&path);
    rel.components().map(|c| c.as_os_str().to_string_lossy().into_owned()).collect::<Vec<_>>().join("/")
}

impl Manifest {
    /// Reads and validates a manifest file (exit 2 on any problem, naming field and line).
    pub fn from_file(path: &Path) -> Result<Manifest> {
        let text = read_input_text(path)?;
        Manifest::from_str(&text, path)
    }

    /// Parses manifest text; `path` names it and anchors relative paths.
    pub fn from_str(text: &str, path: &Path) -> Result<Manifest> {
        let source = path.display().to_string();
        let raw: RawManifest = toml::from_str(text).map_err(|err| toml_error(&source, text, &err))?;
        let base = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::new(),
        };
        let at = |span: std::ops::Range<usize>, field: String| format!("{field} ({})", line_of(text, span.start));

        if raw.routes.is_empty() && raw.route_tables.is_empty() {
            return Err(Error::input(&source, "routes", "at least one route file or glob pattern"));
        }
        let mut routes: Vec<RouteEntry> = Vec::new();
        let mut entries: Vec<(&Spanned<String>, String, DriveColumns)> = Vec::new();
        for (idx, entry) in raw.routes.iter().enumerate() {
            let columns = DriveColumns { named_by: ColumnsNamedBy::Manifest, ..DriveColumns::default() };
            entries.push((entry, at(entry.span(), format!("routes[{idx}]")), columns));
        }
        for (idx, table) in raw.route_tables.iter().enumerate() {
            let field = at(table.path.span(), format!("route[{idx}]"));
            let columns = table.columns(&source, &field)?;
            entries.push((&table.path, field, columns));
        }
        for (entry, field, columns) in entries {
            let pattern = entry.get_ref();
            let joined = base.join(pattern);
            if has_glob_chars(pattern) {
                let joined_text = joined.to_string_lossy().into_owned();
                let paths = glob::glob(&joined_text).map_err(|err| {
                    Error::input(&source, &field, format!("{pattern:?}: a valid glob pattern ({})", err.msg))
                })?;
                let mut matched = 0usize;
                for found in paths {
                    let found =
                        found.map_err(|err| Error::input(&source, &field, format!("a readable folder ({err})")))?;
                    if found.is_file() {
                        matched += 1;
                        routes.push(RouteEntry {
                            id: relative_id(&found, &base),
                            path: found,
                            columns: columns.clone(),
                        });
                    }
                }
                if matched == 0 {
                    return Err(Error::input(
                        &source,
                        &field,
                        format!("{pattern:?}: a pattern that matches at least one file"),
                    ));
                }
            } else {
                // A literal path that does not exist is a failed route (reported, the rest run).
                routes.push(RouteEntry { id: relative_id(&joined, &base), path: joined, columns });
            }
        }
        routes.sort_by(|a, b| a.id.cmp(&b.id));
        routes.dedup_by(|a, b| a.id == b.id);

        let mut vehicles: Vec<VehicleEntry> = Vec::new();
        let vehicle_entries: Vec<Spanned<String>> = if raw.vehicles.is_empty() {
            crate::job::DEFAULT_VEHICLES.iter().map(|n| Spanned::new(0..0, n.to_string())).collect()
        } else {
            raw.vehicles.clone()
        };
        for (idx, entry) in vehicle_entries.iter().enumerate() {
            let label = entry.get_ref().clone();
            if label.trim().is_empty() {
                return Err(Error::input(
                    &source,
                    at(entry.span(), format!("vehicles[{idx}]")),
                    "a built-in vehicle name or a .toml path",
                ));
            }
            let arg = if crate::vehicle::Vehicle::built_in_toml(&label).is_some() {
                label.clone()
            } else {
                base.join(&label).to_string_lossy().into_owned()
            };
            if vehicles.iter().any(|v| v.label == label) {
                return Err(Error::input(
                    &source,
                    at(entry.span(), format!("vehicles[{idx}]")),
                    format!("{label:?} listed once"),
                ));
            }
            vehicles.push(VehicleEntry { label, arg });
        }

        let mut modes = Vec::new();
        for (idx, entry) in raw.modes.iter().enumerate() {
            let mode: Mode = entry.get_ref().parse().map_err(|_| {
                Error::input(
                    &source,
                    at(entry.span(), format!("modes[{idx}]")),
                    format!(
                        "{:?}: {}one of ice, electric, hybrid, plugin",
                        entry.get_ref(),
                        crate::suggest::did_you_mean(entry.get_ref(), &["ice", "electric", "hybrid", "plugin"])
                    ),
                )
            })?;
            if !modes.contains(&mode) {
                modes.push(mode);
            }
        }

        let mut profiles = Vec::new();
        for (idx, entry) in raw.profiles.iter().enumerate() {
            let name = entry.get_ref().trim();
            if name.is_empty() {
                return Err(Error::input(
                    &source,
                    at(entry.span(), format!("profiles[{idx}]")),
                    "a profile preset (p1..p4) or a .toml path",
                ));
            }
            let arg =
                if name.ends_with(".toml") { base.join(name).to_string_lossy().into_owned() } else { name.to_string() };
            if !profiles.contains(&arg) {
                profiles.push(arg);
            }
        }
        if profiles.is_empty() {
            profiles.push("p1".to_string());
        }

        let mut seeds: Vec<Option<u64>> = Vec::new();
        for seed in &raw.seeds {
            if !seeds.contains(&Some(*seed)) {
                seeds.push(Some(*seed));
            }
        }
        if seeds.is_empty() {
            seeds.push(None);
        }

        let mut scenarios = Vec::new();
        for (idx, raw_s) in raw.scenarios.iter().enumerate() {
            let field = |name: &str, span: std::ops::Range<usize>| at(span, format!("scenarios[{idx}].{name}"));
            let name = raw_s.name.get_ref().trim().to_string();
            if name.is_empty() || scenarios.iter().any(|s: &ScenarioSpec| s.name == name) {
                return Err(Error::input(
                    &source,
                    field("name", raw_s.name.span()),
                    "a non-empty name used by one scenario only",
                ));
            }
            let scenario_base = match &raw_s.base {
                None => ScenarioBase::Auto,
                Some(b) if b.get_ref() == "auto" => ScenarioBase::Auto,
                Some(b) => {
                    let arg = if b.get_ref().ends_with(".toml") {
                        base.join(b.get_ref()).to_string_lossy().into_owned()
                    } else {
                        b.get_ref().clone()
                    };
                    let preset = Scenario::resolve(&arg).map_err(|err| match err {
                        Error::Input { .. } if !arg.ends_with(".toml") => Error::input(
                            &source,
                            field("base", b.span()),
                            format!("{:?}: auto, test-cycle, real-drive or a scenario .toml file", b.get_ref()),
                        ),
                        other => other,
                    })?;
                    ScenarioBase::Fixed(preset)
                }
            };
            let grid = match &raw_s.grid {
                None => None,
                Some(g) => Some(g.get_ref().parse::<Grid>().map_err(|_| {
                    Error::input(&source, field("grid", g.span()), format!("{:?}: japan or austria", g.get_ref()))
                })?),
            };
            let base_from_file = raw_s.base.as_ref().is_some_and(|b| b.get_ref().ends_with(".toml"));
            let spec = ScenarioSpec {
                name: name.clone(),
                base: scenario_base,
                base_from_file,
                small_consumers_w: raw_s.small_consumers_w,
                air_conditioning_w: raw_s.air_conditioning_w,
                big_consumers_w: raw_s.big_consumers_w,
                grid,
                initial_soc_pct: raw_s.initial_soc_pct,
            };
            for real in [true, false] {
                spec.resolve(real, None).validate(&source).map_err(|err| match err {
                    Error::Input { location, expected, .. } => {
                        Error::input(&source, format!("scenarios[{idx}] ({name}).{location}"), expected)
                    }
                    other => other,
                })?;
            }
            scenarios.push(spec);
        }
        if scenarios.is_empty() {
            scenarios.push(ScenarioSpec::auto());
        }

        let change_threshold_pct = raw.change_threshold_pct.unwrap_or(DEFAULT_CHANGE_THRESHOLD_PCT);
        if !(change_threshold_pct.is_finite() && change_threshold_pct >= 0.0) {
            return Err(Error::input(
                &source,
                "change_threshold_pct",
                format!("{change_threshold_pct}: a number >= 0 (%)"),
            ));
        }
        let step_s = raw.step_s.unwrap_or(crate::model::DEFAULT_STEP_S);
        if !(step_s.is_finite() && step_s > 0.0 && step_s <= 1.0) {
            return Err(Error::input(&source, "step_s", format!("{step_s}: a step in (0, 1] s")));
        }
        let output = match &raw.output {
            Some(o) if o.trim().is_empty() => return Err(Error::input(&source, "output", "a folder path")),
            Some(o) => base.join(o),
            None => base.join("portfolio"),
        };

        use sha2::Digest;
        let sha256 = hex(&sha2::Sha256::digest(text.as_bytes()));
        Ok(Manifest {
            path: path.to_path_buf(),
            sha256,
            output,
            routes,
            vehicles,
            modes,
            profiles,
            seeds,
            scenarios,
            reports: raw.reports.unwrap_or(true),
            change_threshold_pct,
            step_s,
        })
    }
}

/// Lower-case hex of bytes.
pub fn hex(bytes: &[u8]) -> String {
    use std::fmt::Write;
    let mut out = String::with_capacity(bytes.len() * 2);
    for b in bytes {
        let _ = write!(out, "{b:02x}");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Manifest> {
        Manifest::from_str(text, Path::new("m/portfolio.toml"))
    }

    #[test]
    fn defaults_fill_in() {
        let m = parse("routes = [\"a.csv\"]\n").unwrap();
        assert_eq!(m.routes[0].id, "a.csv");
        assert_eq!(m.vehicles.len(), 2);
        assert_eq!(m.profiles, vec!["p1".to_string()]);
        assert_eq!(m.seeds, vec![None]);
        assert_eq!(m.scenarios[0].name, "auto");
        assert_eq!(m.output, Path::new("m/portfolio"));
        assert_eq!(m.change_threshold_pct, 1.0);
    }

    #[test]
    fn errors_name_field_and_line() {
        let err = parse("routes = [\"a.csv\"]\nmodez = [\"ice\"]\n").unwrap_err().to_string();
        assert!(err.contains("m/portfolio.toml") && err.contains("line 2") && err.contains("modez"), "{err}");
        let err = parse("routes = [\"a.csv\"]\nmodes = [\"ice\", \"warp\"]\n").unwrap_err().to_string();
        assert!(err.contains("modes[1]") && err.contains("line 2"), "{err}");
        let err = parse("routes = []\n").unwrap_err().to_string();
        assert!(err.contains("routes"), "{err}");
        let err = parse("routes = [\"a.csv\"]\n[[scenarios]]\nname = \"hot\"\nair_conditioning_w = -5\n")
            .unwrap_err()
            .to_string();
        assert!(err.contains("scenarios[0] (hot).air_conditioning_w"), "{err}");
        let err =
            parse("routes = [\"a.csv\"]\n[[scenarios]]\nname = \"x\"\ngrid = \"mars\"\n").unwrap_err().to_string();
        assert!(err.contains("scenarios[0].grid (line 4)"), "{err}");
    }

    #[test]
    fn scenario_overrides_apply_per_drive_kind() {
        let m =
            parse("routes = [\"a.csv\"]\n[[scenarios]]\nname = \"cold\"\nbig_consumers_w = 1500\ngrid = \"austria\"\n")
                .unwrap();
        let s = &m.scenarios[0];
        assert_eq!(s.resolve(true, None).aux_total_w(), 750.0 + 1000.0 + 1500.0);
        assert_eq!(s.resolve(false, None).aux_total_w(), 350.0 + 1500.0);
        assert_eq!(s.resolve(false, Some(Grid::Japan)).grid, Grid::Austria, "the manifest's grid wins");
        assert_eq!(s.resolve(false, None).name, "cold");
        let auto = ScenarioSpec::auto();
        assert_eq!(auto.resolve(false, Some(Grid::Austria)).grid, Grid::Austria, "the route's region");
        assert_eq!(auto.resolve(false, None).grid, Grid::Japan);
    }
}
