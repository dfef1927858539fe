//! The drive layer: turns what a user names into the drives the models run on.
//!
//! One entry point for every command ([`load`]): the main job, `simulate`, `profile`,
//! `portfolio` and `study` all hand it an argument (a file path, a built-in cycle name, the
//! built-in Nagoya route) and [`DriveOptions`] (profiles, seed, column names, join distance)
//! and get a [`LoadedInput`]: the drives in order, what the page shows of the input (map view,
//! provenance, documents) and the warnings.
//!
//! - GPX (`route_drives`): the file's parts are joined while each continues where the previous
//!   one ended (a gap up to `join_distance_m` is bridged and flagged), a larger gap starts a new
//!   drive; each drive gets the synthetic profiles asked for and, when its points carry
//!   timestamps, its recorded speed (`recorded`, the default for such files).
//! - CSV / spreadsheets (`measured`): a measured drive, its columns found by header or named.
//! - Names (`named`): built-in standard cycles and `<name>.csv` on the cycle search path.
//!
//! The scenario rule lives here too ([`default_real_drive`]): a cycle given by name runs under
//! test-cycle conditions, every file is a drive and runs under real-drive conditions.
//!
//! Below this layer: `ingest` (parsers), `route` (geometry, grade), `profile` (synthetic
//! speed), `cycle` (speed traces). Nothing here prints; commands do.

mod builtin;
mod measured;
mod named;
mod on_map;
pub mod recorded;
mod route_drives;

use std::path::Path;

pub use builtin::{BUILT_IN_ROUTES, NAGOYA_GPX, NAGOYA_SIDECAR, built_in_route};
pub use route_drives::route_view;

use crate::cycle::Cycle;
use crate::error::{Error, Result};
use crate::ingest::source::SourceFile;
use crate::ingest::{DriveColumns, InputKind};
use crate::profile::SyntheticProfile;
use crate::route::Route;
use crate::route::view::RouteView;
use crate::scenario::Grid;

/// Default largest gap between two parts of a GPX file that still joins them into one drive, m
/// (about a city block to a motorway junction; anything larger is a different drive).
pub const DEFAULT_JOIN_DISTANCE_M: f64 = 1000.0;

/// Default parking pause: a standstill or a recording pause longer than this ends a drive, s
/// (longer than a long red light or a level crossing, shorter than a stop at a shop).
pub const DEFAULT_PARKING_PAUSE_S: f64 = 300.0;

/// Which speed profiles a GPX route is driven with.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ProfileChoice {
    /// The recorded speed when the track has timestamps on most points, else Profile 1.
    Auto,
    /// The recorded speed (when there is one) and the four presets p1..p4.
    All,
    /// Exactly these (`recorded`, presets, `pN-random` or profile TOML files).
    Named(Vec<String>),
}

impl ProfileChoice {
    /// From a `--profile` value: none = auto, `all`, else a comma-separated list.
    pub fn parse(arg: Option<&str>) -> ProfileChoice {
        match arg.map(str::trim) {
            None | Some("") | Some("auto") => ProfileChoice::Auto,
            Some(a) if a.eq_ignore_ascii_case("all") => ProfileChoice::All,
            Some(a) => {
                ProfileChoice::Named(a.split(',').map(|s| s.trim().to_string()).filter(|s| !s.is_empty()).collect())
            }
        }
    }

    /// The profile names for a route with or without a recorded speed.
    pub fn resolve(&self, has_recorded: bool) -> Vec<String> {
        self.resolve_on(has_recorded, None)
    }

    /// The profile names for a route with or without a recorded speed and road facts
    /// (`Some("map")` or `Some("router")`: an untimed route drives the road's own speeds by
    /// default, and `all` adds them to p1..p4).
    pub fn resolve_on(&self, has_recorded: bool, road_profile: Option<&str>) -> Vec<String> {
        let presets = || ["p1", "p2", "p3", "p4"].iter().map(|s| s.to_string());
        match self {
            ProfileChoice::Auto if has_recorded => vec![recorded::PROFILE_NAME.to_string()],
            ProfileChoice::Auto => vec![road_profile.unwrap_or("p1").to_string()],
            ProfileChoice::All => {
                let mut out: Vec<String> =
                    if has_recorded { vec![recorded::PROFILE_NAME.to_string()] } else { Vec::new() };
                out.extend(road_profile.map(str::to_string));
                out.extend(presets());
                out
            }
            ProfileChoice::Named(list) => {
                let mut out: Vec<String> = Vec::new();
                for name in list {
                    if !out.iter().any(|o| o.eq_ignore_ascii_case(name)) {
                        out.push(name.clone());
                    }
                }
                out
            }
        }
    }

    /// The names given more than once (case-insensitive), each once: [`Self::resolve_on`]
    /// folds them into one drive (issue 32: a repeat is the same drive, never summed).
    pub fn duplicates(&self) -> Vec<String> {
        let ProfileChoice::Named(list) = self else { return Vec::new() };
        let mut out: Vec<String> = Vec::new();
        for (k, name) in list.iter().enumerate() {
            let repeated = list[..k].iter().any(|o| o.eq_ignore_ascii_case(name));
            if repeated && !out.iter().any(|o| o.eq_ignore_ascii_case(name)) {
                out.push(name.clone());
            }
        }
        out
    }

    /// The page's note on folded repeats, when there are any.
    pub fn duplicates_note(&self) -> Option<String> {
        let repeated = self.duplicates();
        (!repeated.is_empty()).then(|| {
            format!(
                "--profile names {} more than once: each profile is driven once (a repeat is the same drive, not another one)",
                repeated.join(", ")
            )
        })
    }

    /// Words for the report header.
    pub fn describe(&self) -> String {
        match self {
            ProfileChoice::Auto => {
                "auto (recorded speed when the track has times, else map or router speeds when known, else p1)"
                    .to_string()
            }
            ProfileChoice::All => "all (recorded when available, map or router when known, p1..p4)".to_string(),
            ProfileChoice::Named(list) => list.join(","),
        }
    }
}

/// How inputs become drives: the flags every drive-reading command shares.
#[derive(Debug, Clone, PartialEq)]
pub struct DriveOptions {
    pub profiles: ProfileChoice,
    /// Seed of random stops (profile stage default when `None`).
    pub seed: Option<u64>,
    /// Measured-drive column names and units (`--time-col`, `--speed-col`, `--speed-unit`).
    pub columns: DriveColumns,
    /// Largest gap between GPX parts joined into one drive, m.
    pub join_distance_m: f64,
    /// A standstill or recording pause longer than this ends a GPX track's drive, s.
    pub parking_pause_s: f64,
    /// Street class of GPX routes where nothing says one (`None`: [`crate::route::DEFAULT_CLASS`]).
    pub street_class: Option<String>,
    /// A folder of SRTM `.hgt` tiles whose heights replace the GPX file's (`--dem`).
    pub dem: Option<std::path::PathBuf>,
    /// An OpenStreetMap file GPX drives are matched to (`--osm`).
    pub osm: Option<std::path::PathBuf>,
    /// The user's class speeds, km/h (`--class-speed`), applied to every profile.
    pub class_speeds: std::collections::BTreeMap<String, f64>,
}

/// Parses `--class-speed highway=120,main=60,small=30` (km/h per class name).
pub fn parse_class_speeds(text: &str) -> Result<std::collections::BTreeMap<String, f64>> {
    let mut out = std::collections::BTreeMap::new();
    for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let parsed = item.split_once('=').and_then(|(name, kmh)| {
            let kmh: f64 = kmh.trim().parse().ok()?;
            let name = name.trim();
            (!name.is_empty() && kmh.is_finite() && kmh > 0.0 && kmh <= 300.0).then(|| (name.to_ascii_lowercase(), kmh))
        });
        let Some((name, kmh)) = parsed else {
            return Err(Error::input(
                "--class-speed",
                crate::text::quote(item),
                "CLASS=KMH pairs separated by commas, e.g. highway=120,main=60,small=30 (speeds in (0, 300] km/h)",
            ));
        };
        out.insert(name, kmh);
    }
    if out.is_empty() {
        return Err(Error::input("--class-speed", crate::text::quote(text), "at least one CLASS=KMH pair"));
    }
    Ok(out)
}

impl Default for DriveOptions {
    fn default() -> Self {
        DriveOptions {
            profiles: ProfileChoice::Auto,
            seed: None,
            columns: DriveColumns::default(),
            join_distance_m: DEFAULT_JOIN_DISTANCE_M,
            parking_pause_s: DEFAULT_PARKING_PAUSE_S,
            street_class: None,
            dem: None,
            osm: None,
            class_speeds: Default::default(),
        }
    }
}

/// The speed trace of a drive, with what built it.
#[derive(Debug, Clone)]
pub enum Trace {
    /// A synthetic profile on a route (its street classes and distances for the CSV).
    Synthetic(Box<SyntheticProfile>),
    /// A recorded, measured or standard-cycle trace.
    Plain(Cycle),
}

/// One drive of an input: the unit the report groups its runs by.
#[derive(Debug, Clone)]
pub struct Drive {
    /// Row-group label ("Profile 1", "Recorded", "NEDC", "Part 2 · Profile 1").
    pub label: String,
    /// Short column name for the tables ("SDP1", "REC", "NEDC").
    pub column: String,
    /// The profile argument (GPX routes only).
    pub profile: Option<String>,
    /// Index of the GPX drive (part group) this belongs to, 0 for everything else.
    pub part: usize,
    pub trace: Trace,
}

impl Drive {
    /// Where this drive's speeds came from (the results' `speed_source`).
    pub fn speed_source(&self) -> crate::profile::SpeedSource {
        use crate::cycle::DriveKind;
        use crate::profile::SpeedSource;
        match &self.trace {
            Trace::Synthetic(built) => built.speed_source,
            Trace::Plain(cycle) if cycle.kind == DriveKind::StandardCycle => SpeedSource::Cycle,
            Trace::Plain(_) => SpeedSource::Recorded,
        }
    }

    /// Where this drive's speeds came from, in words (the verdict's "holds for").
    pub fn speed_note(&self) -> String {
        match &self.trace {
            Trace::Synthetic(built) => built.speed_note.clone(),
            Trace::Plain(cycle) if cycle.kind == crate::cycle::DriveKind::StandardCycle => {
                "speeds: the cycle's schedule".to_string()
            }
            Trace::Plain(_) => "speeds: as recorded".to_string(),
        }
    }

    pub fn cycle(&self) -> &Cycle {
        match &self.trace {
            Trace::Synthetic(built) => &built.cycle,
            Trace::Plain(cycle) => cycle,
        }
    }
}

impl Trace {
    /// The cycle, moved out (no copy of a long drive; a synthetic profile's per-sample
    /// distance and class columns are freed).
    pub fn into_cycle(self) -> Cycle {
        match self {
            Trace::Synthetic(built) => built.cycle,
            Trace::Plain(cycle) => cycle,
        }
    }
}

/// One input turned into drives, before simulation.
#[derive(Debug, Clone)]
pub struct LoadedInput {
    pub title: String,
    /// Folder name before sanitising (the file stem).
    pub stem: String,
    pub source: Option<SourceFile>,
    pub drives: Vec<Drive>,
    /// GPX inputs: the route of each drive (part group), in order.
    pub routes: Vec<Route>,
    pub route: Option<RouteView>,
    /// Grid mix of the input's region, when known.
    pub region_grid: Option<Grid>,
    pub notes: Vec<String>,
    pub provenance: Vec<(String, String)>,
    /// Inputs shown verbatim in the provenance (title, text).
    pub documents: Vec<(String, String)>,
    pub warnings: Vec<String>,
}

impl LoadedInput {
    /// Whether any drive is a synthetic profile (then the seed and profile flags matter).
    pub fn uses_profiles(&self) -> bool {
        self.drives.iter().any(|d| matches!(d.trace, Trace::Synthetic(_)))
    }
}

/// The scenario rule: real-drive conditions for every file (routes, recorded and measured
/// drives, CSV traces whatever their column names), test-cycle conditions for a standard
/// cycle named by its name. `--scenario` overrides it.
pub fn default_real_drive(cycle: &Cycle) -> bool {
    cycle.kind.is_real_drive()
}

/// Reads one input: a file (GPX route, measured drive, CSV trace), a built-in cycle or a
/// cycle on the search path, or the built-in Nagoya route (`nagoya`).
pub fn load(arg: &Path, options: &DriveOptions) -> Result<LoadedInput> {
    if arg.is_dir() {
        return Err(Error::input_file(
            arg,
            "",
            "a file (this is a folder): a .gpx route, a measured drive (.csv, .xlsx) or a cycle name",
        ));
    }
    // Something that exists but is no regular file (a device, a FIFO): refused, never read.
    if arg.exists() && !arg.is_file() {
        crate::input_file::check_regular_file(arg)?;
    }
    if arg.is_file() {
        return match InputKind::of(arg) {
            Some(InputKind::Gpx | InputKind::RouterJson) => {
                route_drives::load_file(arg, options).map(|loaded| with_duplicates_note(loaded, options))
            }
            Some(InputKind::Csv | InputKind::Spreadsheet) => {
                measured::load(arg, options).map(|l| without_dem(l, options))
            }
            None => Err(Error::input_file(
                arg,
                "",
                "a .gpx route, a router's .json route or a measured drive (.csv, .xlsx, .xls, .ods)",
            )),
        };
    }
    let name = arg.to_string_lossy();
    if let Some((gpx, sidecar)) = built_in_route(&name) {
        return route_drives::load_built_in(&name, gpx, sidecar, options)
            .map(|loaded| with_duplicates_note(loaded, options));
    }
    named::load(arg, options).map(|l| without_dem(l, options))
}

/// A drive without coordinates (a measured CSV/spreadsheet drive, a cycle) cannot use `--dem`:
/// said as a warning (stderr and the page) instead of ignoring the flag silently.
/// What a measured drive or a cycle cannot use is said, not ignored: `--dem` and `--osm`.
fn without_dem(mut loaded: LoadedInput, options: &DriveOptions) -> LoadedInput {
    if options.dem.is_some() {
        loaded.warnings.push(
            "--dem is not used: this input has no coordinates (a measured drive or a cycle); its grade is its own or flat"
                .to_string(),
        );
    }
    if options.osm.is_some() {
        loaded.warnings.push(
            "--osm is not used: it is for GPX routes and router files; this measured drive or cycle keeps its own speed"
                .to_string(),
        );
    }
    loaded
}

/// Adds the note on `--profile` repeats folded into one drive.
fn with_duplicates_note(mut loaded: LoadedInput, options: &DriveOptions) -> LoadedInput {
    if let Some(note) = options.profiles.duplicates_note() {
        loaded.notes.push(note);
    }
    loaded
}

/// How many drives (GPX part groups, [`LoadedInput::routes`]) an input has, without building
/// their profiles: a GPX file is read and split ([`route_drives`]), anything else is one
/// drive. The portfolio plans a row per drive from it (issue 21). A file that cannot be read
/// counts as one drive: its runs then fail with the reader's error.
pub fn count_drives(arg: &Path, options: &DriveOptions) -> usize {
    match InputKind::of(arg) {
        Some(InputKind::Gpx) if arg.is_file() => route_drives::count_file(arg, options).unwrap_or(1).max(1),
        _ => 1,
    }
}

/// The drive number `index` (0-based) of an input, for commands that run one drive
/// (`simulate`, `profile --drive N`, studies).
pub fn load_one(arg: &Path, options: &DriveOptions, index: usize) -> Result<(LoadedInput, usize)> {
    let loaded = load(arg, options)?;
    if index >= loaded.drives.len() {
        return Err(Error::input(
            "--drive",
            (index + 1).to_string(),
            format!(
                "a drive number from 1 to {} ({} has {} drives)",
                loaded.drives.len(),
                arg.display(),
                loaded.drives.len()
            ),
        ));
    }
    Ok((loaded, index))
}

/// The cycle of the first drive of an input (what `simulate --cycle` and the studies run).
pub fn first_cycle(arg: &str, options: &DriveOptions) -> Result<Cycle> {
    let (loaded, index) = load_one(Path::new(arg), options, 0)?;
    let mut drives = loaded.drives;
    let drive = drives.swap_remove(index);
    let mut cycle = match drive.trace {
        Trace::Synthetic(built) => built.cycle,
        Trace::Plain(cycle) => cycle,
    };
    cycle.warnings.extend(loaded.warnings.iter().filter(|w| !cycle.warnings.contains(w)).cloned().collect::<Vec<_>>());
    Ok(cycle)
}

/// Table labels of a profile: "Profile 1" / "SDP1" (the thesis's synthetic drive profiles)
/// for the presets, "Recorded" / "REC" for the recorded speed, the spec's name otherwise.
pub fn profile_labels(name: &str) -> (String, String) {
    let lower = name.to_ascii_lowercase();
    if lower == recorded::PROFILE_NAME {
        return ("Recorded".to_string(), "REC".to_string());
    }
    match lower.as_str() {
        "map" => return ("Map speeds".to_string(), "MAP".to_string()),
        "router" => return ("Router speeds".to_string(), "ROUTER".to_string()),
        _ => {}
    }
    let (base, random) = match lower.strip_suffix("-random") {
        Some(base) => (base.to_string(), true),
        None => (lower.clone(), false),
    };
    match base.strip_prefix('p').and_then(|n| n.parse::<u8>().ok()) {
        Some(n) if random => (format!("Profile {n} (random stops)"), format!("SDP{n}r")),
        Some(n) => (format!("Profile {n}"), format!("SDP{n}")),
        None => (name.to_string(), name.to_string()),
    }
}

fn file_stem(path: &Path) -> String {
    path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profile_choice_by_flag_and_recorded_speed() {
        assert_eq!(ProfileChoice::parse(None).resolve(true), vec!["recorded"]);
        assert_eq!(ProfileChoice::parse(None).resolve(false), vec!["p1"]);
        assert_eq!(ProfileChoice::parse(Some("all")).resolve(true), vec!["recorded", "p1", "p2", "p3", "p4"]);
        assert_eq!(ProfileChoice::parse(Some("all")).resolve(false).len(), 4);
        assert_eq!(ProfileChoice::parse(Some("p2,recorded")).resolve(false), vec!["p2", "recorded"]);
        let repeated = ProfileChoice::parse(Some("p1,P1,p2,p1"));
        assert_eq!(repeated.resolve(false), vec!["p1", "p2"]);
        assert_eq!(repeated.duplicates(), vec!["P1"]);
        assert!(ProfileChoice::parse(Some("p1,p2")).duplicates_note().is_none());
        assert_eq!(profile_labels("recorded").1, "REC");
        assert_eq!(profile_labels("p3-random").1, "SDP3r");
    }

    #[test]
    fn built_in_route_loads_from_any_folder() {
        let loaded = load(Path::new("nagoya"), &DriveOptions::default()).unwrap();
        assert_eq!(loaded.drives.len(), 1);
        assert_eq!(loaded.drives[0].column, "SDP1");
        assert!((loaded.routes[0].length_m() - 10_223.0).abs() < 50.0, "{}", loaded.routes[0].length_m());
    }
}
