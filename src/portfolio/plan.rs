//! The run plan: every combination of route x profile x seed x scenario x vehicle x mode, in a
//! deterministic order, minus the combinations skipped by rule; and the shard selection.
//!
//! Rules (stated on the index page):
//! - profiles and seeds apply to GPX routes only (a measured drive or cycle has its own speed
//!   trace), so other routes run once per scenario x vehicle x mode;
//! - modes that need a combustion engine (ice, hybrid, plugin) are skipped for a vehicle
//!   without one (`engine_power_kw = 0`).
//!
//! Shards split by route (all runs of a route stay together, so its report is whole): a route
//! belongs to shard `i` of `n` when the first 8 bytes of SHA-256 of its id, as a big-endian
//! integer, are `i` modulo `n`. The assignment depends only on the route's id, so it is stable
//! night over night when routes are added (each shard's cache keeps working).

use std::path::Path;
use std::str::FromStr;

use sha2::{Digest, Sha256};

use super::manifest::{Manifest, RouteEntry};
use crate::error::{Error, Result};
use crate::model::Mode;
use crate::text::hex;
use crate::vehicle::Vehicle;

/// Modes run when the manifest lists none, in the order of the thesis's mode tables.
pub const DEFAULT_MODES: [Mode; 4] = [Mode::Ice, Mode::Electric, Mode::Hybrid, Mode::Plugin];

/// `--shard i/n`: shard `i` (0-based) of `n`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl FromStr for Shard {
    type Err = Error;
    fn from_str(text: &str) -> Result<Shard> {
        let bad = || Error::input("--shard", text, "i/n with 0 <= i < n (for example 0/4 ... 3/4)");
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl Shard {
    /// Whether the route with this id belongs to the shard.
    pub fn holds(&self, route_id: &str) -> bool {
        shard_of(route_id, self.count) == self.index
    }
}

/// The shard (0-based) a route id falls in out of `count`.
pub fn shard_of(route_id: &str, count: usize) -> usize {
    let digest = Sha256::digest(route_id.as_bytes());
    let mut first = [0u8; 8];
    first.copy_from_slice(&digest[..8]);
    (u64::from_be_bytes(first) % count as u64) as usize
}

/// A vehicle of the plan; a file that cannot be read or validated is kept with its error so
/// that its runs are reported as failed while the rest go on.
#[derive(Debug, Clone)]
pub struct PlannedVehicle {
    pub label: String,
    pub vehicle: std::result::Result<Vehicle, String>,
}

impl PlannedVehicle {
    /// The modes this vehicle runs: the manifest's (or all), minus those it cannot drive.
    fn modes(&self, wanted: &[Mode]) -> (Vec<Mode>, Vec<Mode>) {
        let wanted: Vec<Mode> = if wanted.is_empty() { DEFAULT_MODES.to_vec() } else { wanted.to_vec() };
        match &self.vehicle {
            Ok(v) if !v.has_engine() => wanted.into_iter().partition(|m| !m.needs_engine()),
            _ => (wanted, Vec::new()),
        }
    }
}

/// One run: indices into the plan's lists.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// Position in the whole (unsharded) plan: the row order of the results.
    pub index: usize,
    /// Profile argument (GPX routes only).
    pub profile: Option<String>,
    /// Seed (GPX routes only, when the manifest lists seeds).
    pub seed: Option<u64>,
    /// The drive of the file (0-based; GPX files split into several drives, issue 21).
    pub part: usize,
    pub scenario: usize,
    pub vehicle: usize,
    pub mode: Mode,
}

/// All runs of one route (the unit of work, of sharding and of a report).
#[derive(Debug, Clone)]
pub struct RouteUnit {
    pub route: RouteEntry,
    /// Folder name of the route's report (sanitised stem plus a short hash of the id).
    pub folder: String,
    /// GPX route (profiles and seeds apply) or a drive with its own speed trace.
    pub gpx: bool,
    /// How many drives the file has (GPX: counted from its split; others 1).
    pub drives: usize,
    pub runs: Vec<RunSpec>,
}

/// The plan of a portfolio (or of one shard of it).
#[derive(Debug, Clone)]
pub struct Plan {
    pub manifest: Manifest,
    pub vehicles: Vec<PlannedVehicle>,
    /// Route units of this shard, in route-id order.
    pub units: Vec<RouteUnit>,
    /// Runs in the whole plan (all shards).
    pub total_runs: usize,
    /// Rules that removed combinations, one sentence each.
    pub skipped: Vec<String>,
    pub shard: Option<Shard>,
    /// Profile text for the run key (the name, or the file's SHA-256).
    pub profile_keys: Vec<(String, String)>,
    /// Each scenario's text for the run key (resolved for both drive kinds).
    pub scenario_keys: Vec<String>,
    /// Each vehicle's text for the run key (its resolved TOML), or its load error.
    pub vehicle_keys: Vec<std::result::Result<String, String>>,
}

/// A folder name that cannot leave the output folder: the report's sanitised file stem, then
/// 8 hex digits of the id's SHA-256 (unique for distinct ids, e.g. `a/x.gpx` and `b/x.gpx`).
pub fn folder_name(route_id: &str) -> String {
    let stem = Path::new(route_id).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let mut clean = crate::report::write::sanitize_name(&stem);
    clean.truncate(60);
    let digest = hex(&Sha256::digest(route_id.as_bytes()));
    crate::report::write::sanitize_name(&format!("{clean}-{}", &digest[..8]))
}

/// `text` (an error message) with the manifest's folder, as it was spelled on the command line,
/// removed from every path it quotes: `../nightly/drives/a.csv: line 4` becomes
/// `drives/a.csv: line 4`, whatever the working directory. A path counts where it starts the
/// text or follows a space, quote, parenthesis, `=` or `:`.
pub fn portable_text(manifest_path: &Path, text: &str) -> String {
    let base = match manifest_path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.display().to_string(),
        _ => return text.to_string(),
    };
    let needle = format!("{base}{}", std::path::MAIN_SEPARATOR);
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(pos) = rest.find(&needle) {
        out.push_str(&rest[..pos]);
        let at_boundary = out.chars().last().is_none_or(|c| matches!(c, ' ' | '"' | '\'' | '(' | '=' | ':' | '['));
        if !at_boundary {
            out.push_str(&needle);
        }
        rest = &rest[pos + needle.len()..];
    }
    out.push_str(rest);
    out
}

/// SHA-256 of a route file, and for a GPX route also of its street-class sidecar
/// `<stem>.toml` when there is one (the drive depends on both). Read through the bounded input
/// reader: a device, FIFO or oversized file is an error, never an unbounded read.
pub fn route_content_hash(route: &RouteEntry) -> std::result::Result<String, String> {
    let bytes = crate::input_file::read_input_file(&route.path).map_err(|err| match err {
        Error::Input { expected, .. } => format!("{}: {expected}", route.id),
        other => format!("{}: {other}", route.id),
    })?;
    let mut hasher = Sha256::new();
    hasher.update(&bytes);
    if is_gpx(&route.path) {
        let sidecar = route.path.with_extension("toml");
        if let Ok(side) = crate::input_file::read_input_file(&sidecar) {
            hasher.update(b"\nsidecar\n");
            hasher.update(&side);
        }
    }
    Ok(hex(&hasher.finalize()))
}

/// Whether a route path is a GPX route (profiles apply).
pub fn is_gpx(path: &Path) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case("gpx"))
}

impl Plan {
    /// Builds the plan of a manifest, for one shard or all of it.
    pub fn new(manifest: Manifest, shard: Option<Shard>) -> Plan {
        let vehicles: Vec<PlannedVehicle> = manifest
            .vehicles
            .iter()
            .map(|entry| PlannedVehicle {
                label: entry.label.clone(),
                // The error text names the vehicle as the manifest wrote it, not as the path to
                // the manifest was spelled (shards started elsewhere merge to the same bytes).
                vehicle: Vehicle::resolve(&entry.arg).map_err(|err| portable_text(&manifest.path, &err.to_string())),
            })
            .collect();
        let mut skipped = Vec::new();
        let modes_per_vehicle: Vec<Vec<Mode>> = vehicles
            .iter()
            .map(|v| {
                let (run, skip) = v.modes(&manifest.modes);
                if !skip.is_empty() {
                    let names: Vec<&str> = skip.iter().map(|m| m.as_str()).collect();
                    skipped.push(format!(
                        "{}: {} not run (no combustion engine: engine_power_kw = 0)",
                        v.label,
                        names.join(", ")
                    ));
                }
                run
            })
            .collect();
        if manifest.profiles.len() > 1 || manifest.seeds.len() > 1 || manifest.seeds[0].is_some() {
            skipped.push(
                "profiles and seeds apply to GPX routes only: measured drives and cycles run once per scenario, vehicle and mode"
                    .to_string(),
            );
        }
        let mut units = Vec::new();
        let mut index = 0usize;
        for route in &manifest.routes {
            let gpx = is_gpx(&route.path);
            let drives: Vec<(Option<String>, Option<u64>)> = if gpx {
                manifest
                    .profiles
                    .iter()
                    .flat_map(|p| manifest.seeds.iter().map(move |s| (Some(p.clone()), *s)))
                    .collect()
            } else {
                vec![(None, None)]
            };
            // Every drive of the file runs (issue 21): the file is read and split once here to
            // count them (every shard plans every route, so the row numbers agree).
            let parts = if gpx {
                let options = crate::drive::DriveOptions { columns: route.columns.clone(), ..Default::default() };
                crate::drive::count_drives(&route.path, &options)
            } else {
                1
            };
            let mut runs = Vec::new();
            for part in 0..parts {
                for (profile, seed) in &drives {
                    for scenario in 0..manifest.scenarios.len() {
                        for (vehicle, modes) in modes_per_vehicle.iter().enumerate() {
                            for &mode in modes {
                                runs.push(RunSpec {
                                    index,
                                    profile: profile.clone(),
                                    seed: *seed,
                                    part,
                                    scenario,
                                    vehicle,
                                    mode,
                                });
                                index += 1;
                            }
                        }
                    }
                }
            }
            if shard.is_none_or(|s| s.holds(&route.id)) {
                units.push(RouteUnit { folder: folder_name(&route.id), route: route.clone(), gpx, drives: parts, runs });
            }
        }
        let profile_keys = manifest
            .profiles
            .iter()
            .map(|p| {
                let key = if p.ends_with(".toml") {
                    match std::fs::read(p) {
                        Ok(bytes) => format!("file sha256 {}", hex(&Sha256::digest(&bytes))),
                        Err(_) => format!("unreadable {p}"),
                    }
                } else {
                    p.clone()
                };
                (p.clone(), key)
            })
            .collect();
        let scenario_keys = manifest.scenarios.iter().map(|s| s.key_text()).collect();
        let vehicle_keys =
            vehicles.iter().map(|v| v.vehicle.as_ref().map(|v| v.to_toml()).map_err(|e| e.clone())).collect();
        Plan { manifest, vehicles, units, total_runs: index, skipped, shard, profile_keys, scenario_keys, vehicle_keys }
    }

    /// How the route of `unit` becomes drives with `seed`: the manifest's profiles (GPX), the
    /// route's column settings and units, the drive layer's splitting options. The run key
    /// holds every part of it that can change a result ([`Plan::drive_key`]).
    pub fn drive_options(&self, unit: &RouteUnit, seed: Option<u64>) -> crate::drive::DriveOptions {
        crate::drive::DriveOptions {
            profiles: crate::drive::ProfileChoice::Named(if unit.gpx {
                self.manifest.profiles.clone()
            } else {
                Vec::new()
            }),
            seed,
            columns: unit.route.columns.clone(),
            osm: self.manifest.osm.as_ref().map(|(path, _)| path.clone()),
            class_speeds: self.manifest.class_speeds.clone(),
            ..crate::drive::DriveOptions::default()
        }
    }

    /// The drive options of a unit as text for the run key: every column setting and unit,
    /// the gap rules and the join distance (the profile and seed are keyed on their own).
    pub fn drive_key(&self, unit: &RouteUnit) -> String {
        let options = self.drive_options(unit, None);
        let c = &options.columns;
        format!(
            "time {:?} {:?} speed {:?} {:?} lat {:?} lon {:?} elevation {:?} max_gap_s {:?} max_moving_gap_s {:?} join_distance_m {:?} osm {:?} class_speeds {:?}",
            c.time,
            c.time_unit,
            c.speed,
            c.speed_unit,
            c.lat,
            c.lon,
            c.elevation,
            c.max_gap_s,
            c.max_moving_gap_s,
            options.join_distance_m,
            self.manifest.osm.as_ref().map(|(_, sha)| sha),
            options.class_speeds
        )
    }

    /// The run keys of a unit's runs (empty where the route or the vehicle could not be read),
    /// from the route's content hash: what `portfolio` records and `merge` recomputes.
    pub fn run_keys(&self, unit: &RouteUnit, route_sha: &std::result::Result<String, String>) -> Vec<String> {
        let drive_key = self.drive_key(unit);
        unit.runs
            .iter()
            .map(|run| match (route_sha, &self.vehicle_keys[run.vehicle]) {
                // The file name is part of the key: a cycle's name (and so its region) comes from it.
                (Ok(sha), Ok(vehicle_key)) => super::cache::run_key(
                    self.manifest.step_s,
                    &format!("{sha} {}\n[drive] {drive_key}", unit.route.id),
                    &self.run_profile_key(run),
                    run.seed,
                    &self.scenario_keys[run.scenario],
                    vehicle_key,
                    run.mode,
                ),
                _ => String::new(),
            })
            .collect()
    }

    /// The profile part of a run key: the profile's key, and the drive of a multi-drive file
    /// (a one-drive file's keys are what they were before files had several drives).
    fn run_profile_key(&self, run: &RunSpec) -> String {
        let key = run.profile.as_deref().map(|p| self.profile_key(p)).unwrap_or("-");
        if run.part == 0 { key.to_string() } else { format!("{key} drive {}", run.part + 1) }
    }

    /// The input identity of the whole portfolio (all shards): SHA-256 over the tool version,
    /// the manifest's text, the step, every route's id and content hash (with its sidecar), every
    /// vehicle as resolved (or its error), every scenario as resolved, the profiles (a profile
    /// file by its hash) and the seeds. Every shard records it; `merge` recomputes it from the
    /// manifest and refuses a shard whose value differs (one not rerun after an input changed).
    pub fn input_identity(&self) -> String {
        let mut h = Sha256::new();
        let mut line = |key: &str, value: &str| {
            h.update(key.as_bytes());
            h.update(b" ");
            h.update(value.len().to_string().as_bytes());
            h.update(b":");
            h.update(value.as_bytes());
            h.update(b"\n");
        };
        line("tool", env!("CARGO_PKG_VERSION"));
        line("manifest", &self.manifest.sha256);
        line("step_s", &format!("{:?}", self.manifest.step_s));
        line("reports", &self.manifest.reports.to_string());
        for route in &self.manifest.routes {
            line("route", &route.id);
            line("content", &route_content_hash(route).unwrap_or_else(|_| "unreadable".to_string()));
        }
        for vehicle in &self.vehicles {
            line("vehicle", &vehicle.label);
            match &vehicle.vehicle {
                Ok(v) => line("resolved", &v.to_toml()),
                Err(err) => line("error", err),
            }
        }
        for scenario in &self.manifest.scenarios {
            line("scenario", &scenario.key_text());
        }
        for (profile, key) in &self.profile_keys {
            line("profile", &format!("{} {key}", Plan::profile_label(profile)));
        }
        for seed in &self.manifest.seeds {
            line("seed", &format!("{seed:?}"));
        }
        drop(line);
        hex(&h.finalize())
    }

    /// `text` with the manifest's folder removed from the paths it quotes ([`portable_text`]).
    pub fn portable(&self, text: &str) -> String {
        portable_text(&self.manifest.path, text)
    }

    /// Runs in this shard.
    pub fn shard_runs(&self) -> usize {
        self.units.iter().map(|u| u.runs.len()).sum()
    }

    /// Profile key text for the run key.
    pub fn profile_key<'a>(&'a self, profile: &'a str) -> &'a str {
        self.profile_keys.iter().find(|(p, _)| p == profile).map(|(_, k)| k.as_str()).unwrap_or(profile)
    }

    /// The label of a profile for tables: the preset name or the file name.
    pub fn profile_label(profile: &str) -> String {
        if profile.ends_with(".toml") {
            Path::new(profile).file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default()
        } else {
            profile.to_string()
        }
    }

    /// The readable id of a run: route | profile | seed | scenario | vehicle | mode; the route
    /// is `route · drive N` when the file has several drives (unique per row, issue 21).
    pub fn run_id(&self, unit: &RouteUnit, run: &RunSpec) -> String {
        format!(
            "{} | {} | {} | {} | {} | {}",
            crate::results::drive_name(&unit.route.id, run.part, unit.drives),
            run.profile.as_deref().map(Plan::profile_label).unwrap_or_else(|| "-".into()),
            run.seed.map(|s| s.to_string()).unwrap_or_else(|| "-".into()),
            self.manifest.scenarios[run.scenario].name,
            self.vehicles[run.vehicle].label,
            run.mode
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn manifest(text: &str) -> Manifest {
        Manifest::from_str(text, Path::new("portfolio.toml")).unwrap()
    }

    #[test]
    fn combinations_and_skip_rules() {
        let m = manifest("routes = [\"a.csv\", \"b.gpx\"]\nprofiles = [\"p1\", \"p2\"]\nseeds = [1, 2]\n");
        let plan = Plan::new(m, None);
        // a.csv: 1 drive x (x5: 4 modes + leaf: electric) = 5; b.gpx: 4 drives x 5 = 20.
        assert_eq!(plan.total_runs, 25);
        assert_eq!(plan.units[0].runs.len(), 5);
        assert_eq!(plan.units[1].runs.len(), 20);
        assert!(plan.skipped.iter().any(|s| s.starts_with("leaf-ze0: ice, hybrid, plugin")), "{:?}", plan.skipped);
        let indices: Vec<usize> = plan.units.iter().flat_map(|u| u.runs.iter().map(|r| r.index)).collect();
        assert_eq!(indices, (0..25).collect::<Vec<_>>());
    }

    #[test]
    fn shards_partition_the_routes() {
        let text = "routes = [\"a.csv\", \"b.csv\", \"c.csv\", \"d.csv\", \"e.csv\"]\n";
        let whole = Plan::new(manifest(text), None);
        let mut seen: Vec<usize> = Vec::new();
        for i in 0..3 {
            let plan = Plan::new(manifest(text), Some(Shard { index: i, count: 3 }));
            assert_eq!(plan.total_runs, whole.total_runs);
            seen.extend(plan.units.iter().flat_map(|u| u.runs.iter().map(|r| r.index)));
        }
        seen.sort();
        assert_eq!(seen, (0..whole.total_runs).collect::<Vec<_>>());
        assert!("3/3".parse::<Shard>().is_err() && "1/0".parse::<Shard>().is_err() && "x".parse::<Shard>().is_err());
        assert_eq!("1/3".parse::<Shard>().unwrap(), Shard { index: 1, count: 3 });
    }

    #[test]
    fn error_text_does_not_depend_on_the_manifest_spelling() {
        let sep = std::path::MAIN_SEPARATOR;
        let text = format!("..{sep}night{sep}drives/a.csv: line 4: speed; vehicle \"..{sep}night{sep}v.toml\"");
        let portable = portable_text(Path::new(&format!("..{sep}night{sep}portfolio.toml")), &text);
        assert_eq!(portable, "drives/a.csv: line 4: speed; vehicle \"v.toml\"");
        assert_eq!(portable_text(Path::new("portfolio.toml"), "drives/a.csv: x"), "drives/a.csv: x");
        // Not at a path boundary: kept.
        let kept = portable_text(Path::new("ab/p.toml"), &format!("cab{sep}x"));
        assert_eq!(kept, format!("cab{sep}x"));
    }

    #[test]
    fn input_identity_follows_every_route() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("a.csv"), "time_s,speed_kmh\n0,0\n1,1\n").unwrap();
        std::fs::write(dir.path().join("b.csv"), "time_s,speed_kmh\n0,0\n1,2\n").unwrap();
        let path = dir.path().join("portfolio.toml");
        let text = "routes = [\"a.csv\", \"b.csv\"]\nvehicles = [\"leaf-ze0\"]\n";
        let identity = |shard| Plan::new(Manifest::from_str(text, &path).unwrap(), shard).input_identity();
        let whole = identity(None);
        assert_eq!(whole, identity(Some(Shard { index: 1, count: 2 })), "the same for every shard");
        std::fs::write(dir.path().join("b.csv"), "time_s,speed_kmh\n0,0\n1,3\n").unwrap();
        assert_ne!(whole, identity(None));
    }

    #[test]
    fn folder_names_stay_inside() {
        let name = folder_name("../../etc/<script>.gpx");
        assert!(name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.'), "{name}");
        assert!(!name.starts_with('.') && !name.contains(".."), "{name}");
        assert_ne!(folder_name("a/x.gpx"), folder_name("b/x.gpx"));
    }
}
