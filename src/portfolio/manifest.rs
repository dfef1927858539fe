//! The portfolio manifest: a TOML file naming routes, vehicles, modes, profiles, scenarios and
//! seeds; every combination is one run (see `routes/portfolio.toml` for a documented example).
//!
//! Paths and globs are relative to the manifest's folder. Unknown fields are refused with the
//! line; a value that does not parse names its field (and line where the value has a span).

use std::path::{Component, Path, PathBuf};

use serde::Deserialize;
use toml::Spanned;

use crate::error::{Error, Result, number_text, toml_error};
use crate::ingest::{ColumnsNamedBy, DriveColumns, SpeedUnit, TimeUnit};
use crate::input_file::read_input_text;
use crate::model::Mode;
use crate::scenario::{Grid, Scenario};
use crate::text::quote;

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
    /// An OpenStreetMap file (`.osm.pbf`, `.osm`) GPX routes are matched to, relative to the
    /// manifest (issue 33: classes, limits, signals; profile `map`).
    #[serde(default)]
    osm: Option<String>,
    /// The user's class speeds, km/h (`highway=120,main=60,small=30`, as `--class-speed`).
    #[serde(default)]
    class_speed: Option<String>,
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
                Error::input(source, format!("{field}.time_unit"), format!("{}: one of s, ms, timestamp", quote(unit)))
            })?);
        }
        if let Some(unit) = &self.speed_unit {
            columns.speed_unit = Some(SpeedUnit::parse(unit).ok_or_else(|| {
                Error::input(source, format!("{field}.speed_unit"), format!("{}: one of kmh, mps, mph", quote(unit)))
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
    /// Path relative to the manifest folder, with `/` separators, `../` for a file outside it
    /// (the route's id: [`relative_id`]).
    pub id: String,
    /// Path to open.
    pub path: PathBuf,
    /// Measured-drive column names and units (`[[route]]` tables; header convention otherwise).
    pub columns: DriveColumns,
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
    /// The map routes are matched to (resolved against the manifest) and its SHA-256 (in the
    /// run keys: a changed map re-runs the routes).
    pub osm: Option<(PathBuf, String)>,
    pub class_speeds: std::collections::BTreeMap<String, f64>,
}

/// Line number (1-based) of a byte offset.
fn line_of(text: &str, offset: usize) -> String {
    format!("line {}", text[..offset.min(text.len())].matches('\n').count() + 1)
}

fn has_glob_chars(pattern: &str) -> bool {
    pattern.contains(['*', '?', '['])
}

/// `path` made absolute (against the working directory) with `.` parts dropped and `..` parts
/// resolved lexically (links are not followed: the id is a function of the spelling's meaning,
/// not of the machine's folders).
fn normalized(path: &Path) -> PathBuf {
    let path = if path.as_os_str().is_empty() { Path::new(".") } else { path };
    let absolute = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    let mut out = PathBuf::new();
    for part in absolute.components() {
        match part {
            Component::CurDir => {}
            Component::ParentDir => {
                if !out.pop() {
                    out.push(part.as_os_str());
                }
            }
            other => out.push(other.as_os_str()),
        }
    }
    out
}

/// The id of the route file `path` of a manifest in folder `base`: the path relative to `base`
/// with `/` separators, `.` dropped, `..` resolved; a file outside `base` gets leading `..`
/// parts (`../data/a.csv`): never an absolute path, so ids (and results, and merges) do not
/// depend on where the folders lie or on the working directory, and the id opens the file
/// from the manifest's folder.
pub fn relative_id(path: &Path, base: &Path) -> String {
    let (path, base) = (normalized(path), normalized(base));
    let from: Vec<Component> = base.components().collect();
    let to: Vec<Component> = path.components().collect();
    let common = from.iter().zip(&to).take_while(|(a, b)| a == b).count();
    let mut parts: Vec<String> = Vec::new();
    if common == 0 {
        // No common root (another drive on Windows): the path's own parts, without the root.
        parts.extend(
            to.iter()
                .filter(|c| matches!(c, Component::Normal(_)))
                .map(|c| c.as_os_str().to_string_lossy().into_owned()),
        );
        return parts.join("/");
    }
    parts.extend(std::iter::repeat_n("..".to_string(), from.len() - common));
    parts.extend(to[common..].iter().map(|c| c.as_os_str().to_string_lossy().into_owned()));
    parts.join("/")
}

/// What every part of the parsing needs: the manifest's name, text and folder.
struct Parse<'a> {
    source: String,
    text: &'a str,
    base: PathBuf,
}

impl Parse<'_> {
    /// `field (line N)` for a value with a span.
    fn at(&self, span: std::ops::Range<usize>, field: String) -> String {
        format!("{field} ({})", line_of(self.text, span.start))
    }

    fn err(&self, location: impl Into<String>, expected: impl Into<String>) -> Error {
        Error::input(&self.source, location, expected)
    }

    /// A path of the manifest resolved against its folder.
    fn resolve(&self, relative: &str) -> String {
        self.base.join(relative).to_string_lossy().into_owned()
    }

    /// `routes` and `[[route]]` tables, globs expanded, sorted by id, each id once.
    fn routes(&self, raw: &RawManifest) -> Result<Vec<RouteEntry>> {
        if raw.routes.is_empty() && raw.route_tables.is_empty() {
            return Err(self.err("routes", "at least one route file or glob pattern"));
        }
        let mut entries: Vec<(&Spanned<String>, String, DriveColumns)> = Vec::new();
        for (idx, entry) in raw.routes.iter().enumerate() {
            let columns = DriveColumns { named_by: ColumnsNamedBy::Manifest, ..DriveColumns::default() };
            entries.push((entry, self.at(entry.span(), format!("routes[{idx}]")), columns));
        }
        for (idx, table) in raw.route_tables.iter().enumerate() {
            let field = self.at(table.path.span(), format!("route[{idx}]"));
            let columns = table.columns(&self.source, &field)?;
            entries.push((&table.path, field, columns));
        }
        let mut routes: Vec<RouteEntry> = Vec::new();
        for (entry, field, columns) in entries {
            self.expand(entry.get_ref(), &field, columns, &mut routes)?;
        }
        routes.sort_by(|a, b| a.id.cmp(&b.id));
        routes.dedup_by(|a, b| a.id == b.id);
        Ok(routes)
    }

    /// One route entry: a literal path, or a glob that must match at least one file.
    fn expand(&self, pattern: &str, field: &str, columns: DriveColumns, routes: &mut Vec<RouteEntry>) -> Result<()> {
        let joined = self.base.join(pattern);
        if !has_glob_chars(pattern) {
            // A literal path that does not exist is a failed route (reported, the rest run).
            routes.push(RouteEntry { id: relative_id(&joined, &self.base), path: joined, columns });
            return Ok(());
        }
        let joined_text = joined.to_string_lossy().into_owned();
        let paths = glob::glob(&joined_text)
            .map_err(|err| self.err(field, format!("{}: a valid glob pattern ({})", quote(pattern), err.msg)))?;
        let mut matched = 0usize;
        for found in paths {
            let found = found.map_err(|err| self.err(field, format!("a readable folder ({err})")))?;
            if found.is_file() {
                matched += 1;
                routes.push(RouteEntry { id: relative_id(&found, &self.base), path: found, columns: columns.clone() });
            }
        }
        if matched == 0 {
            return Err(self.err(field, format!("{}: a pattern that matches at least one file", quote(pattern))));
        }
        Ok(())
    }

    /// `vehicles` (default: the main job's), each once.
    fn vehicles(&self, raw: &RawManifest) -> Result<Vec<VehicleEntry>> {
        let entries: Vec<Spanned<String>> = if raw.vehicles.is_empty() {
            crate::job::DEFAULT_VEHICLES.iter().map(|n| Spanned::new(0..0, n.to_string())).collect()
        } else {
            raw.vehicles.clone()
        };
        let mut vehicles: Vec<VehicleEntry> = Vec::new();
        for (idx, entry) in entries.iter().enumerate() {
            let label = entry.get_ref().clone();
            let field = self.at(entry.span(), format!("vehicles[{idx}]"));
            if label.trim().is_empty() {
                return Err(self.err(field, "a built-in vehicle name or a .toml path"));
            }
            let arg = if crate::vehicle::Vehicle::built_in_toml(&label).is_some() {
                label.clone()
            } else {
                self.resolve(&label)
            };
            if vehicles.iter().any(|v| v.label == label) {
                return Err(self.err(field, format!("{} listed once", quote(&label))));
            }
            vehicles.push(VehicleEntry { label, arg });
        }
        Ok(vehicles)
    }

    /// `modes` (empty: every mode a vehicle can drive), each once.
    fn modes(&self, raw: &RawManifest) -> Result<Vec<Mode>> {
        let mut modes = Vec::new();
        for (idx, entry) in raw.modes.iter().enumerate() {
            let mode: Mode = entry.get_ref().parse().map_err(|_| {
                let names = ["ice", "electric", "hybrid", "plugin"];
                self.err(
                    self.at(entry.span(), format!("modes[{idx}]")),
                    format!(
                        "{}: {}one of ice, electric, hybrid, plugin",
                        quote(entry.get_ref()),
                        crate::suggest::did_you_mean(entry.get_ref(), &names)
                    ),
                )
            })?;
            if !modes.contains(&mode) {
                modes.push(mode);
            }
        }
        Ok(modes)
    }

    /// `profiles` (default p1), files resolved against the manifest, each once.
    fn profiles(&self, raw: &RawManifest) -> Result<Vec<String>> {
        let mut profiles = Vec::new();
        for (idx, entry) in raw.profiles.iter().enumerate() {
            let name = entry.get_ref().trim();
            if name.is_empty() {
                return Err(self.err(
                    self.at(entry.span(), format!("profiles[{idx}]")),
                    "a profile preset (p1..p4) or a .toml path",
                ));
            }
            let arg = if name.ends_with(".toml") { self.resolve(name) } else { name.to_string() };
            if !profiles.contains(&arg) {
                profiles.push(arg);
            }
        }
        if profiles.is_empty() {
            profiles.push("p1".to_string());
        }
        Ok(profiles)
    }

    /// `[[scenarios]]` (default: one `auto`), each validated for both drive kinds.
    fn scenarios(&self, raw: &RawManifest) -> Result<Vec<ScenarioSpec>> {
        let mut scenarios: Vec<ScenarioSpec> = Vec::new();
        for (idx, raw_s) in raw.scenarios.iter().enumerate() {
            let spec = self.scenario(idx, raw_s, &scenarios)?;
            scenarios.push(spec);
        }
        if scenarios.is_empty() {
            scenarios.push(ScenarioSpec::auto());
        }
        Ok(scenarios)
    }

    fn scenario(&self, idx: usize, raw_s: &RawScenario, earlier: &[ScenarioSpec]) -> Result<ScenarioSpec> {
        let field = |name: &str, span: std::ops::Range<usize>| self.at(span, format!("scenarios[{idx}].{name}"));
        let name = raw_s.name.get_ref().trim().to_string();
        if name.is_empty() || earlier.iter().any(|s| s.name == name) {
            return Err(self.err(field("name", raw_s.name.span()), "a non-empty name used by one scenario only"));
        }
        let scenario_base = match &raw_s.base {
            None => ScenarioBase::Auto,
            Some(b) if b.get_ref() == "auto" => ScenarioBase::Auto,
            Some(b) => {
                let arg = if b.get_ref().ends_with(".toml") { self.resolve(b.get_ref()) } else { b.get_ref().clone() };
                let preset = Scenario::resolve(&arg).map_err(|err| match err {
                    Error::Input { .. } if !arg.ends_with(".toml") => self.err(
                        field("base", b.span()),
                        format!("{}: auto, test-cycle, real-drive or a scenario .toml file", quote(b.get_ref())),
                    ),
                    other => other,
                })?;
                ScenarioBase::Fixed(preset)
            }
        };
        let grid =
            match &raw_s.grid {
                None => None,
                Some(g) => Some(g.get_ref().parse::<Grid>().map_err(|_| {
                    self.err(field("grid", g.span()), format!("{}: japan or austria", quote(g.get_ref())))
                })?),
            };
        let spec = ScenarioSpec {
            name: name.clone(),
            base: scenario_base,
            base_from_file: raw_s.base.as_ref().is_some_and(|b| b.get_ref().ends_with(".toml")),
            small_consumers_w: raw_s.small_consumers_w,
            air_conditioning_w: raw_s.air_conditioning_w,
            big_consumers_w: raw_s.big_consumers_w,
            grid,
            initial_soc_pct: raw_s.initial_soc_pct,
        };
        for real in [true, false] {
            spec.resolve(real, None).validate(&self.source).map_err(|err| match err {
                Error::Input { location, expected, .. } => {
                    self.err(format!("scenarios[{idx}] ({}).{location}", quote_plain(&name)), expected)
                }
                other => other,
            })?;
        }
        Ok(spec)
    }

    /// `change_threshold_pct`, `step_s` and `output`.
    fn settings(&self, raw: &RawManifest) -> Result<(f64, f64, PathBuf)> {
        let change_threshold_pct = raw.change_threshold_pct.unwrap_or(DEFAULT_CHANGE_THRESHOLD_PCT);
        if !(change_threshold_pct.is_finite() && change_threshold_pct >= 0.0) {
            return Err(
                self.err("change_threshold_pct", format!("{}: a number >= 0 (%)", number_text(change_threshold_pct)))
            );
        }
        let step_s = raw.step_s.unwrap_or(crate::cycle::DEFAULT_STEP_S);
        if !(step_s.is_finite() && step_s > 0.0 && step_s <= 1.0) {
            return Err(self.err("step_s", format!("{}: a step in (0, 1] s", number_text(step_s))));
        }
        let output = match &raw.output {
            Some(o) if o.trim().is_empty() => return Err(self.err("output", "a folder path")),
            Some(o) => self.base.join(o),
            None => self.base.join("portfolio"),
        };
        Ok((change_threshold_pct, step_s, output))
    }
}

/// A name inside a location: escaped and bounded, without quotes.
fn quote_plain(name: &str) -> String {
    crate::text::bounded(name, 80).into_owned()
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
        let parse = Parse { source, text, base };
        let routes = parse.routes(&raw)?;
        let vehicles = parse.vehicles(&raw)?;
        let modes = parse.modes(&raw)?;
        let profiles = parse.profiles(&raw)?;
        let mut seeds: Vec<Option<u64>> = Vec::new();
        for seed in &raw.seeds {
            if !seeds.contains(&Some(*seed)) {
                seeds.push(Some(*seed));
            }
        }
        if seeds.is_empty() {
            seeds.push(None);
        }
        let scenarios = parse.scenarios(&raw)?;
        let (change_threshold_pct, step_s, output) = parse.settings(&raw)?;
        let osm = match &raw.osm {
            Some(rel) => {
                let path = parse.base.join(rel);
                let file = crate::ingest::source::SourceFile::read(&path)?;
                Some((path, file.sha256))
            }
            None => None,
        };
        let class_speeds = match &raw.class_speed {
            Some(text) => crate::drive::parse_class_speeds(text)?,
            None => Default::default(),
        };
        use sha2::Digest;
        let sha256 = crate::text::hex(&sha2::Sha256::digest(text.as_bytes()));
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
            osm,
            class_speeds,
        })
    }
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
    fn ids_of_files_outside_the_manifest_folder_are_relative() {
        assert_eq!(relative_id(Path::new("/data/night/m/drives/a.csv"), Path::new("/data/night/m")), "drives/a.csv");
        assert_eq!(relative_id(Path::new("/data/x/a.csv"), Path::new("/data/night/m")), "../../x/a.csv");
        assert_eq!(relative_id(Path::new("m/./sub/../a.csv"), Path::new("m")), "a.csv");
        assert_eq!(relative_id(Path::new("../x/a.csv"), Path::new("")), "../x/a.csv");
        assert_eq!(relative_id(Path::new("./a.csv"), Path::new("")), "a.csv");
        let m = parse("routes = [\"/srv/data/a.csv\"]\n").unwrap();
        assert!(!m.routes[0].id.starts_with('/') && m.routes[0].id.ends_with("srv/data/a.csv"), "{}", m.routes[0].id);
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
