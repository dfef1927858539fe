//! Command-line interface (clap derive). The names are a contract (spec/PRODUCT.md): scripts
//! and checks rely on them.

use std::path::PathBuf;

use clap::{Args, CommandFactory, Parser, Subcommand, ValueEnum};

/// Vehicle energy consumption and CO2 reports from GPS routes, measured drives and cycles.
///
/// Without a subcommand, every INPUT (GPX route or measured drive) gets a report in --out.
#[derive(Debug, Parser)]
#[command(name = "routes2report", version, args_conflicts_with_subcommands = true)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,

    #[command(flatten)]
    pub report: ReportArgs,
}

/// A name as given (a built-in name, or a file for vehicles), with the built-in names offered by
/// the shell completions (issue 25: they offered file names for `--vehicle`, `--mode`, `--grid`).
/// Nothing is refused here: the library resolves the name and says what it expected.
#[derive(Clone)]
pub struct BuiltInNames(fn() -> Vec<&'static str>);

impl clap::builder::TypedValueParser for BuiltInNames {
    type Value = String;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &std::ffi::OsStr,
    ) -> Result<String, clap::Error> {
        clap::builder::StringValueParser::new().parse_ref(cmd, arg, value)
    }

    fn possible_values(&self) -> Option<Box<dyn Iterator<Item = clap::builder::PossibleValue> + '_>> {
        Some(Box::new((self.0)().into_iter().map(clap::builder::PossibleValue::new)))
    }
}

fn vehicle_names() -> Vec<&'static str> {
    crate::vehicle::Vehicle::built_in_names()
}

fn mode_names() -> Vec<&'static str> {
    vec!["ice", "electric", "hybrid", "plugin"]
}

fn grid_names() -> Vec<&'static str> {
    let mut names = vec![crate::grid_factors::THESIS_JAPAN.code, crate::grid_factors::THESIS_AUSTRIA.code];
    names.extend(crate::grid_factors::factors().iter().map(|f| f.code));
    names
}

/// Arguments of the main job (a report per input).
#[derive(Debug, Clone, Args)]
pub struct ReportArgs {
    /// GPX routes or measured drives (CSV, XLSX).
    pub inputs: Vec<PathBuf>,
    /// Vehicles to run (built-in name or TOML file); default: the thesis vehicles leaf-ze0 and x5-40e.
    #[arg(long = "vehicle", value_parser = BuiltInNames(vehicle_names), hide_possible_values = true)]
    pub vehicles: Vec<String>,
    /// Modes to run (ice, electric, hybrid, plugin); default: all the vehicle can drive.
    #[arg(long = "mode", value_parser = BuiltInNames(mode_names), hide_possible_values = true)]
    pub modes: Vec<String>,
    /// Speed profile for GPX routes: recorded (the track's own timing), p1..p4, pN-random, a
    /// profile TOML file, a comma-separated list, or all; default: recorded when the track has
    /// timestamps, else p1.
    #[arg(long)]
    pub profile: Option<String>,
    /// Seed for random traffic stops.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Output folder.
    #[arg(long, default_value = "reports")]
    pub out: PathBuf,
    #[command(flatten)]
    pub run: RunFlags,
    #[command(flatten)]
    pub drive: DriveArgs,
}

impl ReportArgs {
    /// The main job's request in library terms (vehicle and mode names, drive options, the run
    /// flags), checked by [`crate::job::Plan::new`].
    pub fn plan_request(&self) -> crate::error::Result<crate::job::PlanRequest> {
        Ok(crate::job::PlanRequest {
            vehicles: self.vehicles.clone(),
            modes: self.modes.clone(),
            drive: self.drive.drive_options(crate::drive::ProfileChoice::parse(self.profile.as_deref()), self.seed)?,
            overrides: self.run.overrides()?,
        })
    }
}

/// How files are read as drives: the flags of every command that reads a drive.
#[derive(Debug, Clone, Default, Args)]
pub struct DriveArgs {
    /// Measured drives: name of the time column (default: by header, e.g. time_s, Time [s], timestamp).
    #[arg(long = "time-col")]
    pub time_col: Option<String>,
    /// Measured drives: unit of the time column (s, ms, timestamp).
    #[arg(long = "time-unit")]
    pub time_unit: Option<String>,
    /// Measured drives: name of the speed column (default: by header, e.g. speed_kmh, Speed [km/h], speed_mps).
    #[arg(long = "speed-col")]
    pub speed_col: Option<String>,
    /// Measured drives: unit of the speed column (kmh, mps, mph).
    #[arg(long = "speed-unit")]
    pub speed_unit: Option<String>,
    /// Measured drives: name of the latitude column (default: by header, e.g. lat, Latitude [deg]).
    #[arg(long = "lat-col")]
    pub lat_col: Option<String>,
    /// Measured drives: name of the longitude column (default: by header, e.g. lon, lng).
    #[arg(long = "lon-col")]
    pub lon_col: Option<String>,
    /// Measured drives: name of the elevation column (default: by header, e.g. elevation_m, alt).
    #[arg(long = "ele-col")]
    pub ele_col: Option<String>,
    /// Spreadsheet drives (XLSX, XLSB, XLS, ODS): the sheet to read, by name or number from 1
    /// (default: the first).
    #[arg(long = "sheet")]
    pub sheet: Option<String>,
    /// GPX: largest gap between tracks, segments or routes (or between two points) that still
    /// continues one drive, m; a larger gap starts a new drive.
    #[arg(long = "join-distance-m", default_value_t = crate::drive::DEFAULT_JOIN_DISTANCE_M)]
    pub join_distance_m: f64,
    /// GPX tracks: a standstill or a recording pause longer than this ends a drive (a parking
    /// stop), s.
    #[arg(long = "parking-pause-s", default_value_t = crate::drive::DEFAULT_PARKING_PAUSE_S)]
    pub parking_pause_s: f64,
    /// GPX routes: the street class where neither a sidecar nor the file says one (small,
    /// main, highway, or a class of the profile).
    #[arg(long = "street-class")]
    pub street_class: Option<String>,
    /// GPX: a folder of SRTM .hgt tiles (N35E136.hgt, ...) whose terrain heights replace the
    /// file's elevations (or give heights to a track without them).
    #[arg(long = "dem", value_name = "DIR")]
    pub dem: Option<std::path::PathBuf>,
    /// GPX: an OpenStreetMap map (.osm.pbf or .osm) the route is matched to: street classes,
    /// posted limits, traffic signals and the road's length; untimed routes then drive
    /// profile `map` by default.
    #[arg(long = "osm", value_name = "FILE")]
    pub osm: Option<std::path::PathBuf>,
    /// The user's own class speeds, km/h, e.g. highway=120,main=60,small=30 (every profile).
    #[arg(long = "class-speed", value_name = "CLASS=KMH,...")]
    pub class_speed: Option<String>,
}

impl DriveArgs {
    /// The column flags as the reader's [`crate::ingest::DriveColumns`].
    pub fn columns(&self) -> crate::error::Result<crate::ingest::DriveColumns> {
        use crate::error::Error;
        use crate::ingest::{DriveColumns, SpeedUnit, TimeUnit};
        let mut columns = DriveColumns {
            time: self.time_col.clone(),
            speed: self.speed_col.clone(),
            lat: self.lat_col.clone(),
            lon: self.lon_col.clone(),
            elevation: self.ele_col.clone(),
            sheet: self.sheet.clone(),
            ..DriveColumns::default()
        };
        if let Some(unit) = &self.time_unit {
            columns.time_unit = Some(
                TimeUnit::parse(unit).ok_or_else(|| Error::input("--time-unit", unit, "one of: s, ms, timestamp"))?,
            );
        }
        if let Some(unit) = &self.speed_unit {
            columns.speed_unit = Some(
                SpeedUnit::parse(unit).ok_or_else(|| Error::input("--speed-unit", unit, "one of: kmh, mps, mph"))?,
            );
        }
        Ok(columns)
    }

    /// The drive-layer options of these flags with the command's profile choice and seed.
    pub fn drive_options(
        &self,
        profiles: crate::drive::ProfileChoice,
        seed: Option<u64>,
    ) -> crate::error::Result<crate::drive::DriveOptions> {
        Ok(crate::drive::DriveOptions {
            profiles,
            seed,
            columns: self.columns()?,
            join_distance_m: self.join_distance()?,
            parking_pause_s: self.parking_pause()?,
            street_class: self.street_class.clone(),
            dem: self.dem.clone(),
            osm: self.osm.clone(),
            class_speeds: match &self.class_speed {
                Some(text) => crate::drive::parse_class_speeds(text)?,
                None => Default::default(),
            },
        })
    }

    /// The parking pause, checked.
    pub fn parking_pause(&self) -> crate::error::Result<f64> {
        let p = self.parking_pause_s;
        if !(p.is_finite() && p > 0.0) {
            return Err(crate::error::Error::input("--parking-pause-s", p.to_string(), "a duration > 0 s"));
        }
        Ok(p)
    }

    /// The join distance, checked.
    pub fn join_distance(&self) -> crate::error::Result<f64> {
        let d = self.join_distance_m;
        if !(d.is_finite() && d >= 0.0) {
            return Err(crate::error::Error::input("--join-distance-m", d.to_string(), "a distance >= 0 m"));
        }
        Ok(d)
    }
}

// Parsed once per process: the size of the argument structs does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Simulate one vehicle in one mode on one cycle, route or measured drive.
    Simulate(SimulateArgs),
    /// Build the synthetic speed profile of a GPX route (or resample a measured drive) and
    /// write it as CSV (time_s, speed_kmh, distance_m, grade, street_class); prints key data.
    Profile(ProfileArgs),
    /// List the built-in cycles with their key data.
    Cycles,
    /// List the grid CO2 factors (`--grid` codes): country, factor, year and source.
    Grids,
    /// List the built-in vehicles, or print one as editable TOML.
    Vehicles {
        #[command(subcommand)]
        action: Option<VehiclesAction>,
    },
    /// Run every combination of a portfolio manifest (routes x vehicles x modes x profiles x
    /// scenarios x seeds) in parallel; write results.parquet, results.csv and index.html.
    Portfolio(PortfolioArgs),
    /// Combine the shard folders of one manifest (`portfolio --shard i/n`) into one output.
    Merge(MergeArgs),
    /// Run the AVM and the look-up-table model (LTM) on the same drive; one table side by side.
    Compare(CompareArgs),
    /// Run one of the thesis's parameter studies (or all) and write its tables, CSV and page.
    Study(StudyArgs),
    /// Print a scenario preset (test-cycle, real-drive) as editable TOML.
    Scenario {
        /// Preset name.
        #[arg(default_value = "real-drive")]
        name: String,
    },
    /// Compare simulated with measured battery energy on Argonne D3 dynamometer tests.
    Validate(ValidateArgs),
    /// Print a shell completion script on stdout, e.g.
    /// `routes2report completions bash > /etc/bash_completion.d/routes2report`.
    Completions {
        /// Shell to complete in.
        #[arg(value_enum)]
        shell: clap_complete::Shell,
    },
    /// Print the man page (roff) on stdout, e.g. `routes2report man > routes2report.1`;
    /// with --out DIR, write it and one page per subcommand into DIR.
    Man {
        /// Folder for routes2report.1 and routes2report-SUBCOMMAND.1.
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

/// Arguments of `validate`.
#[derive(Debug, Clone, Args)]
pub struct ValidateArgs {
    /// Folder of D3 test files named <id>_<cycle>_test_data.txt (tab-separated, 10 Hz).
    #[arg(long = "d3", required_unless_present_any = ["tests", "epa"], conflicts_with_all = ["tests", "epa"])]
    pub d3: Option<PathBuf>,
    /// EPA Test Car List (CSV): every test vehicle's fuel model fitted on its FTP bags (and
    /// HWFET) and judged on the tests it has not seen; writes epa-validation.csv and index.html.
    #[arg(long = "epa", conflicts_with = "tests")]
    pub epa: Option<PathBuf>,
    /// With --epa: only vehicles whose make contains this text (case-insensitive).
    #[arg(long, requires = "epa")]
    pub make: Option<String>,
    /// With --epa: only vehicles whose model contains this text (case-insensitive).
    #[arg(long, requires = "epa")]
    pub model: Option<String>,
    /// Manifest of tests (TOML or CSV: file, phases, cycle, role fit/holdout, id) that picks
    /// cycles out of multi-phase D3 files by their Phase_# column; paths relative to it.
    #[arg(long = "tests")]
    pub tests: Option<PathBuf>,
    /// Output folder for validation.csv, index.html and calibrated-vehicle.toml.
    #[arg(long, default_value = "reports/validation")]
    pub out: PathBuf,
    /// Vehicle: built-in name or TOML file.
    #[arg(long, default_value = "leaf-2013-d3")]
    pub vehicle: String,
    /// Cycles the calibration is fitted on (comma-separated labels from the file names); the
    /// other tests are hold-out tests.
    #[arg(long = "fit-cycles", value_delimiter = ',', default_values_t = ["UDDS".to_string(), "HWFET".to_string()])]
    pub fit_cycles: Vec<String>,
    /// Calibration method: series (least squares of the measured battery power time series over
    /// the standstill power, traction and recuperation efficiency and a loss growing with the
    /// square of the power), energy (least squares of the fit tests' energies over η_ep and the
    /// time-dependent load) or idle (load from the measured standstill power, then η_ep).
    #[arg(long = "fit-method", default_value = "series")]
    pub fit_method: String,
    /// LTM auxiliary loads: on (the scenario's loads and the base load as DC loads, like the
    /// measured energy) or off (none, as the thesis's LTM).
    #[arg(long = "ltm-aux", default_value = "on", value_parser = ["on", "off"])]
    pub ltm_aux: String,
    /// FASTSim results (CSV with columns test, fastsim_wh) from bench/fastsim_validation.py.
    #[arg(long)]
    pub fastsim: Option<PathBuf>,
    /// Simulation step, s.
    #[arg(long = "step-s", default_value_t = crate::cycle::DEFAULT_STEP_S)]
    pub step_s: f64,
}

#[derive(Debug, Subcommand)]
pub enum VehiclesAction {
    /// Print a vehicle as TOML that can be edited and passed back with --vehicle FILE.toml.
    Show { name: String },
    /// Write a vehicle TOML in SI from coast-down data in the units EPA and ANL D3 sheets use
    /// (test weight in lb, target coefficients A, B, C in lbf, lbf/mph, lbf/mph²).
    FromCoastdown(FromCoastdownArgs),
    /// Write a vehicle TOML for one test vehicle of the EPA Test Car List: test mass, road
    /// load, engine power and powertrain from the list, the fuel model fitted on the vehicle's
    /// own FTP bags and HWFET (under the conditions `simulate --cycle NAME` uses).
    FromEpa(FromEpaArgs),
    /// List the test vehicles of an EPA Test Car List whose year, make, model or id contain
    /// every word of TEXT, with their ids for `vehicles from-epa`.
    Search {
        /// Words to look for, e.g. "2016 X5 40e".
        text: String,
        /// EPA Test Car List (CSV).
        #[arg(long)]
        epa: PathBuf,
    },
}

/// Arguments of `vehicles from-epa`.
#[derive(Debug, Clone, Args)]
pub struct FromEpaArgs {
    /// EPA Test Car List (CSV).
    pub file: PathBuf,
    /// The list's `Test Vehicle ID`.
    #[arg(long = "vehicle-id")]
    pub vehicle_id: String,
    /// The list's `Test Veh Configuration #` (needed when the id has several).
    #[arg(long)]
    pub config: Option<String>,
    /// Battery, motor and electric-path efficiency from this vehicle (built-in name or TOML
    /// file) instead of the stated defaults (hybrids and plug-ins; the list has neither).
    #[arg(long = "electric-from")]
    pub electric_from: Option<String>,
    /// Write to this file (atomically) instead of stdout.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Arguments of `vehicles from-coastdown`.
#[derive(Debug, Clone, Args)]
pub struct FromCoastdownArgs {
    /// Test weight (the dyno's inertia setting), lb.
    #[arg(long = "test-weight-lb")]
    pub test_weight_lb: f64,
    /// Target coefficient A, lbf.
    #[arg(long = "a-lbf", allow_negative_numbers = true)]
    pub a_lbf: f64,
    /// Target coefficient B, lbf/mph.
    #[arg(long = "b-lbf-per-mph", allow_negative_numbers = true)]
    pub b_lbf_per_mph: f64,
    /// Target coefficient C, lbf/mph².
    #[arg(long = "c-lbf-per-mph2", allow_negative_numbers = true)]
    pub c_lbf_per_mph2: f64,
    /// Vehicle the other parameters come from (built-in name or TOML file).
    #[arg(long, default_value = "leaf-2013-d3")]
    pub base: String,
    /// Name of the new vehicle (default: the base's name with "-coastdown").
    #[arg(long)]
    pub name: Option<String>,
    /// Write to this file (atomically) instead of stdout.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OutputFormat {
    Table,
    Json,
}

/// Arguments of `simulate`.
#[derive(Debug, Clone, Args)]
pub struct SimulateArgs {
    /// Vehicle: built-in name or TOML file.
    #[arg(long, value_parser = BuiltInNames(vehicle_names), hide_possible_values = true)]
    pub vehicle: String,
    /// Mode: ice, electric, hybrid, plugin (default: electric).
    #[arg(long, default_value = "electric", value_parser = BuiltInNames(mode_names), hide_possible_values = true)]
    pub mode: String,
    /// Model: avm (averaged value model) or ltm (look-up-table EV model).
    #[arg(long, default_value = "avm")]
    pub model: String,
    /// Write the per-step trace to this CSV file.
    #[arg(long)]
    pub trace: Option<PathBuf>,
    #[command(flatten)]
    pub run: RunArgs,
}

/// The scenario and parameter flags of every command that runs the model (the main job,
/// `simulate`, `compare`): parsed into one [`crate::overrides::RunOverrides`].
#[derive(Debug, Clone, Default, Args)]
pub struct RunFlags {
    /// Scenario preset (test-cycle, real-drive) or TOML file; default: real-drive for every
    /// file, test-cycle for a cycle given by name.
    #[arg(long)]
    pub scenario: Option<String>,
    /// Small auxiliary consumers, W.
    #[arg(long = "aux-w")]
    pub aux_w: Option<f64>,
    /// Air conditioning, W (0-3000).
    #[arg(long = "ac-w")]
    pub ac_w: Option<f64>,
    /// Other big consumers, W (0-1500).
    #[arg(long = "big-w")]
    pub big_w: Option<f64>,
    /// Initial state of charge, %.
    #[arg(long = "soc0")]
    pub soc0_pct: Option<f64>,
    /// Grid mix for the selected CO2 figure: a country code (de, fr, jp, ...: Ember data), the
    /// thesis's japan or austria, see `routes2report grids`; default: the drive's country,
    /// else the scenario's.
    #[arg(long, value_parser = BuiltInNames(grid_names), hide_possible_values = true)]
    pub grid: Option<String>,
    /// Grid CO2 factor, kg CO2-eq per kWh (overrides --grid).
    #[arg(long = "grid-kg-per-kwh")]
    pub grid_kg_per_kwh: Option<f64>,
    /// Electric-path efficiency η_ep (fraction, e.g. 0.85).
    #[arg(long = "eta-ep")]
    pub eta_ep: Option<f64>,
    /// Specific fuel consumption b_e, g/kWh.
    #[arg(long = "be")]
    pub be_g_per_kwh: Option<f64>,
    /// Maximum recuperation power, kW.
    #[arg(long = "rec-max-kw")]
    pub rec_max_kw: Option<f64>,
    /// Vehicle mass, kg.
    #[arg(long = "mass-kg")]
    pub mass_kg: Option<f64>,
    /// PI driver proportional gain.
    #[arg(long = "p-gain")]
    pub p_gain: Option<f64>,
    /// PI driver integral gain.
    #[arg(long = "i-gain")]
    pub i_gain: Option<f64>,
    /// Charger and battery efficiency, wall to battery (fraction; default 0.86): CO2 on a
    /// country's grid counts the energy drawn from the grid.
    #[arg(long = "charging-efficiency")]
    pub charging_efficiency: Option<f64>,
    /// Price of one kWh from the grid (any currency): the report ranks the options by cost.
    #[arg(long = "price-kwh")]
    pub price_kwh: Option<f64>,
    /// Price of one litre of fuel (same currency as --price-kwh).
    #[arg(long = "price-l")]
    pub price_l: Option<f64>,
}

impl RunFlags {
    /// The flags as the library's run overrides (non-finite numbers refused).
    pub fn overrides(&self) -> crate::error::Result<crate::overrides::RunOverrides> {
        let overrides = crate::overrides::RunOverrides {
            scenario: self.scenario.clone(),
            soc0_pct: self.soc0_pct,
            aux_w: self.aux_w,
            ac_w: self.ac_w,
            big_w: self.big_w,
            grid: self.grid.clone(),
            grid_kg_per_kwh: self.grid_kg_per_kwh,
            eta_ep: self.eta_ep,
            be_g_per_kwh: self.be_g_per_kwh,
            rec_max_kw: self.rec_max_kw,
            mass_kg: self.mass_kg,
            p_gain: self.p_gain,
            i_gain: self.i_gain,
            charging_efficiency: self.charging_efficiency,
            price_kwh: self.price_kwh,
            price_l: self.price_l,
        };
        overrides.check_finite()?;
        Ok(overrides)
    }
}

/// The drive, scenario and parameter flags shared by `simulate` and `compare`.
#[derive(Debug, Clone, Args)]
pub struct RunArgs {
    /// Cycle name (nedc, a name on the search path), a time_s,speed_kmh CSV, a GPX route or a
    /// measured drive.
    #[arg(long)]
    pub cycle: String,
    #[command(flatten)]
    pub flags: RunFlags,
    /// Simulation step, s.
    #[arg(long = "step-s", default_value_t = crate::cycle::DEFAULT_STEP_S)]
    pub step_s: f64,
    /// Output format.
    #[arg(long, value_enum, default_value_t = OutputFormat::Table)]
    pub format: OutputFormat,
    /// Speed profile for GPX routes: recorded, p1..p4, pN-random or a TOML file (default:
    /// recorded when the track has timestamps, else p1).
    #[arg(long)]
    pub profile: Option<String>,
    /// Seed for random traffic stops on GPX routes.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Which drive of a file with several (GPX parts far apart), from 1.
    #[arg(long, default_value_t = 1)]
    pub drive: usize,
    #[command(flatten)]
    pub columns: DriveArgs,
    #[command(flatten)]
    pub ltm: LtmArgs,
}

/// Options of the look-up-table model (`--model ltm`, `compare`).
#[derive(Debug, Clone, Default, Args)]
pub struct LtmArgs {
    /// LTM: draw the auxiliary loads and the battery base load from the battery (the thesis's
    /// LTM has none).
    #[arg(long = "ltm-aux")]
    pub ltm_aux: bool,
    /// LTM: leave out the inverter losses (the thesis's older LTM version).
    #[arg(long = "no-inverter-losses")]
    pub no_inverter_losses: bool,
    /// LTM: motor efficiency map CSV (motoring, also used for generating), replacing the
    /// generated default.
    #[arg(long = "motor-map")]
    pub motor_map: Option<PathBuf>,
    /// LTM: motor efficiency map CSV for generating.
    #[arg(long = "motor-map-generating")]
    pub motor_map_generating: Option<PathBuf>,
    /// LTM: inverter efficiency map CSV (motoring, also used for generating), replacing the loss
    /// model.
    #[arg(long = "inverter-map")]
    pub inverter_map: Option<PathBuf>,
    /// LTM: inverter efficiency map CSV for generating.
    #[arg(long = "inverter-map-generating")]
    pub inverter_map_generating: Option<PathBuf>,
}

/// Arguments of `compare`.
#[derive(Debug, Clone, Args)]
pub struct CompareArgs {
    /// Vehicle with an [ltm] section: built-in name (leaf-ze0) or TOML file.
    #[arg(long, default_value = "leaf-ze0")]
    pub vehicle: String,
    #[command(flatten)]
    pub run: RunArgs,
}

/// Arguments of `portfolio`.
#[derive(Debug, Clone, Args)]
pub struct PortfolioArgs {
    /// The manifest (TOML; see routes/portfolio.toml).
    pub manifest: PathBuf,
    /// Output folder (default: the manifest's `output`; with --shard, that plus -shard-I-of-N).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Run only shard I of N (0 <= I < N), split by route: `--shard 0/4`.
    #[arg(long)]
    pub shard: Option<String>,
    /// Recompute every run instead of reusing unchanged ones from the previous output.
    #[arg(long)]
    pub force: bool,
    /// A previous output folder: list runs whose consumption or CO2 moved by more than the
    /// manifest's change_threshold_pct (and reuse its unchanged runs when --out is new).
    #[arg(long)]
    pub baseline: Option<PathBuf>,
}

/// Arguments of `merge`.
#[derive(Debug, Clone, Args)]
pub struct MergeArgs {
    /// Shard folders (all shards of one manifest).
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Output folder.
    #[arg(long, default_value = "portfolio")]
    pub out: PathBuf,
    /// A previous output folder to compare against.
    #[arg(long)]
    pub baseline: Option<PathBuf>,
    /// The manifest the shards were run from: merge recomputes the input identity from it and
    /// refuses stale shards (default: the path each shard recorded relative to itself).
    #[arg(long)]
    pub manifest: Option<PathBuf>,
}

/// Arguments of `profile`.
#[derive(Debug, Clone, Args)]
pub struct ProfileArgs {
    /// GPX route (street classes from ROUTE.toml beside it, or GPX <type>), or a measured drive
    /// (CSV, XLSX).
    pub route: PathBuf,
    /// Speed profile: recorded (the track's own timing), p1..p4, p1-random..p4-random or a
    /// profile TOML file (default: recorded when the track has timestamps, else p1).
    #[arg(long)]
    pub profile: Option<String>,
    /// Seed for random traffic stops (default 1).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Output file: CSV, or a timed GPX track with --format gpx (also chosen by a .gpx name).
    #[arg(long)]
    pub out: PathBuf,
    /// Output format: csv (time, speed, distance, grade, class, limit per sample) or gpx (a
    /// timed track of the profile on the route, class and limit per point).
    #[arg(long, value_parser = ["csv", "gpx"])]
    pub format: Option<String>,
    /// Which drive of a file with several (GPX parts far apart), from 1.
    #[arg(long, default_value_t = 1)]
    pub drive: usize,
    #[command(flatten)]
    pub columns: DriveArgs,
}

/// Arguments of `study`.
#[derive(Debug, Clone, Args)]
pub struct StudyArgs {
    /// Study: vehicles, modes, efficiency, mass, aux, traffic, height, driver, recuperation,
    /// speed, or all.
    pub name: String,
    /// Route of the synthetic drive SDP1-4 (default: routes/nagoya.gpx).
    #[arg(long)]
    pub route: Option<String>,
    /// JC08 trace (a time_s,speed_kmh CSV or a cycle name).
    #[arg(long)]
    pub cycle: Option<String>,
    /// Measured real-world drive for the RWD column (time_s,speed_kmh CSV).
    #[arg(long)]
    pub measured: Option<PathBuf>,
    /// Runs per synthetic-drive cell with random stops (seeds SEED, SEED+1, ...): median and
    /// 5th/95th percentile.
    #[arg(long, default_value_t = 1)]
    pub samples: usize,
    /// Seed for random stops on the synthetic drive (without it: the thesis's fixed stops;
    /// with --samples: the first seed, default 1).
    #[arg(long)]
    pub seed: Option<u64>,
    #[command(flatten)]
    pub columns: DriveArgs,
    /// Report CO2 per drive (kg) instead of per 100 km.
    #[arg(long = "co2-per-drive")]
    pub co2_per_drive: bool,
    /// Output folder.
    #[arg(long, default_value = "reports/studies")]
    pub out: PathBuf,
}

// ---- conventions around the parser: one error prefix, help, completions, man page ----

/// The prefix of every error line, the tool's own and clap's (`error: ...`), so scripts and
/// readers see one format; warnings start with `warning: `.
pub const ERROR_PREFIX: &str = "error: ";

/// Prints an error of the tool on stderr in the one format (`error: ` then the message chain).
pub fn print_error(err: &anyhow::Error) {
    // One line whatever the input quoted: control characters are escaped (error.rs).
    eprintln!("{ERROR_PREFIX}{}", crate::text::escape_controls(&format!("{err:#}")));
}

/// Parses the process arguments. A bare `routes2report` prints the full help (every
/// subcommand and option) on stderr and exits 2, as clap does for usage errors; `--help` prints
/// it on stdout and exits 0.
pub fn parse() -> Cli {
    if std::env::args_os().len() <= 1 {
        let help = Cli::command().render_long_help();
        eprint!("{help}");
        std::process::exit(2);
    }
    Cli::parse()
}

/// Writes the completion script for `shell` (clap_complete) to `out`.
pub fn write_completions(shell: clap_complete::Shell, out: &mut dyn std::io::Write) -> std::io::Result<()> {
    let mut cmd = Cli::command();
    clap_complete::generate(shell, &mut cmd, "routes2report", out);
    out.flush()
}

/// Writes the main man page (clap_mangen, roff: name, synopsis, description, options, the
/// list of subcommands, version) to `out`.
pub fn write_man(out: &mut dyn std::io::Write) -> std::io::Result<()> {
    clap_mangen::Man::new(Cli::command()).render(out)?;
    out.flush()
}

/// Writes `routes2report.1` and one `routes2report-SUBCOMMAND.1` per subcommand into `dir`;
/// returns the files written.
pub fn write_man_pages(dir: &std::path::Path) -> std::io::Result<Vec<std::path::PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let cmd = Cli::command();
    clap_mangen::generate_to(cmd.clone(), dir)?;
    let mut names = vec!["routes2report.1".to_string()];
    names.extend(cmd.get_subcommands().map(|s| format!("routes2report-{}.1", s.get_name())));
    Ok(names.into_iter().map(|n| dir.join(n)).filter(|p| p.is_file()).collect())
}
