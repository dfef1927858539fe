//! The results table: one row per run, as a polars DataFrame written to `results.parquet` and
//! `results.csv`. Rows are in plan order (the `run` column), so the same inputs give the same
//! bytes; the Parquet file doubles as the cache of the next run (f64 values read back exactly).

use std::path::Path;

use polars::prelude::*;

use crate::error::{Error, Result};
use crate::model::RunResult;

pub mod flow;
pub mod trace_csv;

pub use flow::{EnergyFlow, FLOW_COLUMNS};

/// Outcome of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    Ok,
    /// The battery ran empty: numbers are for the part driven.
    Incomplete,
    /// The run could not be done (bad route, bad vehicle file, model error).
    Failed,
}

impl Status {
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Incomplete => "incomplete",
            Status::Failed => "failed",
        }
    }

    fn parse(text: &str) -> Option<Status> {
        match text {
            "ok" => Some(Status::Ok),
            "incomplete" => Some(Status::Incomplete),
            "failed" => Some(Status::Failed),
            _ => None,
        }
    }
}

/// Names of the text columns, in table order after `run` (`seed` sits after `profile`).
/// One schema for the main job's `results.csv` / `results.parquet` and the portfolio's
/// (docs/results-schema.md): same names, same meanings.
pub const TEXT_COLUMNS: [&str; 18] = [
    "run_id",
    "route",
    "source_path",
    "source_sha256",
    "report",
    "drive",
    "profile",
    "scenario",
    "grid",
    "grid_source",
    "model",
    "vehicle",
    "mode",
    "status",
    "error",
    "run_key",
    "tool_version",
    "speed_source",
];

/// Text columns that are null (not an empty string) when they do not apply.
const NULLABLE_TEXT: [&str; 9] =
    ["source_path", "source_sha256", "report", "profile", "error", "run_key", "grid", "grid_source", "speed_source"];

/// Names of the number columns, in table order after the text columns, with their units.
pub const VALUE_COLUMNS: [(&str, &str); 37] = [
    ("distance_km", "km"),
    ("duration_s", "s"),
    ("battery_kwh", "kWh"),
    ("fuel_l", "l"),
    ("fuel_kg", "kg"),
    ("fuel_energy_kwh", "kWh"),
    ("energy_kwh", "kWh"),
    ("kwh_per_100km", "kWh/100 km"),
    ("l_per_100km", "l/100 km"),
    ("km_per_kwh", "km/kWh"),
    ("co2_japan_kg", "kg CO2-eq"),
    ("co2_austria_kg", "kg CO2-eq"),
    ("co2_selected_kg", "kg CO2-eq"),
    ("soc_start_pct", "%"),
    ("soc_end_pct", "%"),
    ("control_error_pct", "%"),
    ("co2_g_per_km", "g CO2-eq/km"),
    ("battery_kwh_per_100km", "kWh/100 km"),
    ("fuel_l_per_100km", "l/100 km"),
    ("grid_kg_per_kwh", "kg CO2-eq/kWh"),
    ("grid_year", "year"),
    ("charging_efficiency", "1"),
    ("grid_kwh", "kWh"),
    ("flow_road_load_kwh", "kWh"),
    ("flow_grade_kwh", "kWh"),
    ("flow_kinetic_kwh", "kWh"),
    ("flow_friction_brakes_kwh", "kWh"),
    ("flow_aux_kwh", "kWh"),
    ("flow_battery_base_kwh", "kWh"),
    ("flow_engine_losses_kwh", "kWh"),
    ("flow_drivetrain_losses_kwh", "kWh"),
    ("soc_correction_kwh", "kWh"),
    ("fuel_l_soc_corrected", "l"),
    ("fuel_l_per_100km_soc_corrected", "l/100 km"),
    ("kwh_per_100km_soc_corrected", "kWh/100 km"),
    ("co2_selected_kg_soc_corrected", "kg CO2-eq"),
    ("co2_g_per_km_soc_corrected", "g CO2-eq/km"),
];

/// Index of `battery_kwh_per_100km` in [`Row::values`].
pub const BATTERY_KWH_PER_100KM: usize = 17;
/// Index of `fuel_l_per_100km` in [`Row::values`].
pub const FUEL_L_PER_100KM: usize = 18;
/// Index of the first flow column ([`FLOW_COLUMNS`], in order) in [`Row::values`].
pub const FLOW_FIRST: usize = 23;

/// Index of `fuel_l_soc_corrected` in [`Row::values`] (the SoC-corrected figures follow it:
/// l/100 km, kWh/100 km, CO2 kg, CO2 g/km).
pub const FUEL_L_SOC_CORRECTED: usize = 32;

/// Index of `distance_km` in [`Row::values`].
pub const DISTANCE_KM: usize = 0;
/// Index of `kwh_per_100km` in [`Row::values`].
pub const KWH_PER_100KM: usize = 7;
/// Index of `l_per_100km` in [`Row::values`].
pub const L_PER_100KM: usize = 8;
/// Index of `co2_selected_kg` in [`Row::values`].
pub const CO2_SELECTED_KG: usize = 12;
/// Index of `soc_end_pct` in [`Row::values`].
pub const SOC_END_PCT: usize = 14;

const N_TEXT: usize = TEXT_COLUMNS.len();
const N_VALUES: usize = VALUE_COLUMNS.len();
// Text column positions.
const T_RUN_ID: usize = 0;
const T_ROUTE: usize = 1;
const T_SOURCE_PATH: usize = 2;
const T_SOURCE_SHA: usize = 3;
const T_REPORT: usize = 4;
const T_DRIVE: usize = 5;
const T_PROFILE: usize = 6;
const T_SCENARIO: usize = 7;
const T_GRID: usize = 8;
const T_GRID_SOURCE: usize = 9;
const T_MODEL: usize = 10;
const T_VEHICLE: usize = 11;
const T_MODE: usize = 12;
const T_STATUS: usize = 13;
const T_ERROR: usize = 14;
const T_RUN_KEY: usize = 15;
const T_TOOL: usize = 16;
const T_SPEED_SOURCE: usize = 17;

/// One run's row.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Position in the whole plan (portfolio) or in the report's results (main job).
    pub run: u32,
    /// The [`TEXT_COLUMNS`] (`status` as text; empty = null for the nullable ones).
    pub text: [String; N_TEXT],
    pub seed: Option<u64>,
    /// The [`VALUE_COLUMNS`]; `None` for failed runs.
    pub values: [Option<f64>; N_VALUES],
}

impl Row {
    pub fn run_id(&self) -> &str {
        &self.text[T_RUN_ID]
    }
    pub fn route(&self) -> &str {
        &self.text[T_ROUTE]
    }
    pub fn report(&self) -> &str {
        &self.text[T_REPORT]
    }
    pub fn set_report(&mut self, report: &str) {
        self.text[T_REPORT] = report.to_string();
    }
    pub fn profile(&self) -> &str {
        &self.text[T_PROFILE]
    }
    pub fn scenario(&self) -> &str {
        &self.text[T_SCENARIO]
    }
    pub fn grid(&self) -> &str {
        &self.text[T_GRID]
    }
    pub fn vehicle(&self) -> &str {
        &self.text[T_VEHICLE]
    }
    pub fn mode(&self) -> &str {
        &self.text[T_MODE]
    }
    pub fn model(&self) -> &str {
        &self.text[T_MODEL]
    }
    pub fn status(&self) -> Status {
        Status::parse(&self.text[T_STATUS]).unwrap_or(Status::Failed)
    }
    pub fn error(&self) -> &str {
        &self.text[T_ERROR]
    }
    pub fn run_key(&self) -> &str {
        &self.text[T_RUN_KEY]
    }
    pub fn value(&self, idx: usize) -> Option<f64> {
        self.values[idx]
    }

    /// Labels shared by every row of a run, whatever its outcome. `route` is the route's id
    /// (the input path as given, or manifest-relative in a portfolio), `source_sha256` the
    /// SHA-256 of the file's bytes; `profile` empty when the drive has its own speed trace.
    /// The row starts as an AVM run on the drive named after the profile (`SDP1` for `p1`,
    /// `RWD` without a profile); see [`Row::on_drive`] and [`Row::with_model`].
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        run: u32,
        run_id: String,
        route: &str,
        source_sha256: &str,
        profile: &str,
        seed: Option<u64>,
        scenario: &str,
        vehicle: &str,
        mode: &str,
        run_key: &str,
    ) -> Row {
        let profile = if profile == "-" { "" } else { profile };
        let mut text: [String; N_TEXT] = Default::default();
        text[T_RUN_ID] = run_id;
        text[T_ROUTE] = route.to_string();
        text[T_SOURCE_PATH] = route.to_string();
        text[T_SOURCE_SHA] = source_sha256.to_string();
        text[T_DRIVE] = drive_label(profile);
        text[T_PROFILE] = profile.to_string();
        text[T_SCENARIO] = scenario.to_string();
        text[T_MODEL] = "avm".to_string();
        text[T_VEHICLE] = vehicle.to_string();
        text[T_MODE] = mode.to_string();
        text[T_STATUS] = Status::Failed.as_str().to_string();
        text[T_RUN_KEY] = run_key.to_string();
        text[T_TOOL] = env!("CARGO_PKG_VERSION").to_string();
        Row { run, text, seed, values: [None; N_VALUES] }
    }

    /// Where the drive's speeds came from (`recorded`, `cycle`, `map`, `router`, `user`,
    /// `thesis classes`, `default`).
    pub fn with_speed_source(mut self, source: &str) -> Row {
        self.text[T_SPEED_SOURCE] = source.to_string();
        self
    }

    pub fn speed_source(&self) -> &str {
        &self.text[T_SPEED_SOURCE]
    }

    /// The file the route was read from (when it differs from the route id).
    pub fn with_source_path(mut self, path: &str) -> Row {
        self.text[T_SOURCE_PATH] = path.to_string();
        self
    }

    /// The drive's label (`SDP1`, `RWD`, a cycle name).
    pub fn on_drive(mut self, drive: &str) -> Row {
        self.text[T_DRIVE] = drive.to_string();
        self
    }

    /// The model (`avm`, `ltm`).
    pub fn with_model(mut self, model: &str) -> Row {
        self.text[T_MODEL] = model.to_string();
        self
    }

    /// Marks the row failed with a one-line error.
    pub fn failed(mut self, error: &str) -> Row {
        self.text[T_STATUS] = Status::Failed.as_str().to_string();
        self.text[T_ERROR] = error.replace('\n', " ");
        self
    }

    /// Fills the row from a model result.
    pub fn with_result(mut self, r: &RunResult) -> Row {
        self.text[T_GRID] = r.grid.as_str().to_string();
        self.text[T_GRID_SOURCE] = r.grid_factor.source.to_string();
        self.text[T_MODEL] = r.model.as_str().to_string();
        if r.completed {
            self.text[T_STATUS] = Status::Ok.as_str().to_string();
        } else {
            self.text[T_STATUS] = Status::Incomplete.as_str().to_string();
            self.text[T_ERROR] = r.shortfall.clone().unwrap_or_else(|| {
                format!("battery empty after {:.2} km ({:.0} s): the drive was cut short", r.distance_km, r.duration_s)
            });
        }
        let flow = EnergyFlow::of(r);
        let part = |k: usize| flow.parts[k].kwh;
        self.values = [
            r.distance_km,
            r.duration_s,
            r.battery_kwh,
            r.fuel_l,
            r.fuel_kg,
            r.fuel_energy_kwh,
            r.energy_kwh,
            r.kwh_per_100km,
            r.l_per_100km,
            r.km_per_kwh,
            r.co2_kg.japan,
            r.co2_kg.austria,
            r.co2_selected_kg,
            r.soc_start_pct,
            r.soc_end_pct,
            r.relative_control_error * 100.0,
            r.co2_g_per_km,
            r.battery_kwh_per_100km,
            r.l_per_100km,
            r.grid_factor.kg_per_kwh,
            if r.grid_factor.year > 0 { r.grid_factor.year as f64 } else { f64::NAN },
            if r.grid.per_grid_kwh() { r.charging_efficiency } else { f64::NAN },
            r.grid_kwh,
            part(0),
            part(1),
            part(2),
            part(3),
            part(4),
            part(5),
            part(6),
            part(7),
            r.soc_correction_kwh,
            r.fuel_l_soc_corrected,
            r.l_per_100km_soc_corrected,
            r.kwh_per_100km_soc_corrected,
            r.co2_selected_kg_soc_corrected,
            r.co2_g_per_km_soc_corrected,
        ]
        .map(|v| if v.is_finite() { Some(v) } else { None });
        self
    }

    /// The row with the labels of `labels` (a fresh plan position and id) and the outcome of
    /// `self` (a cached row with the same run key).
    pub fn reused_as(&self, labels: &Row) -> Row {
        let mut row = self.clone();
        row.run = labels.run;
        for idx in [T_RUN_ID, T_ROUTE, T_SOURCE_PATH, T_DRIVE, T_PROFILE, T_SCENARIO, T_VEHICLE, T_TOOL] {
            row.text[idx] = labels.text[idx].clone();
        }
        row
    }
}

/// The drive label of a synthetic profile, as the report's tables name it: `p1` -> `SDP1`,
/// `p2-random` -> `SDP2r`, a profile file by its name; no profile -> `RWD` (the drive's own
/// speed trace).
pub fn drive_label(profile: &str) -> String {
    if profile.is_empty() {
        return "RWD".to_string();
    }
    let lower = profile.to_ascii_lowercase();
    let (base, random) = match lower.strip_suffix("-random") {
        Some(base) => (base, true),
        None => (lower.as_str(), false),
    };
    match base.strip_prefix('p').and_then(|n| n.parse::<u8>().ok()) {
        Some(n) if random => format!("SDP{n}r"),
        Some(n) => format!("SDP{n}"),
        None => profile.to_string(),
    }
}

/// Builds the DataFrame of the rows (in the given order).
pub fn to_frame(rows: &[Row]) -> Result<DataFrame> {
    let mut columns: Vec<Column> = Vec::with_capacity(2 + TEXT_COLUMNS.len() + VALUE_COLUMNS.len());
    columns.push(Column::new("run".into(), rows.iter().map(|r| r.run).collect::<Vec<u32>>()));
    for (idx, name) in TEXT_COLUMNS.iter().enumerate() {
        if idx == T_SCENARIO {
            columns.push(Column::new("seed".into(), rows.iter().map(|r| r.seed).collect::<Vec<Option<u64>>>()));
        }
        let column = if NULLABLE_TEXT.contains(name) {
            let cells: Vec<Option<&str>> =
                rows.iter().map(|r| Some(r.text[idx].as_str()).filter(|t| !t.is_empty())).collect();
            Column::new((*name).into(), cells)
        } else {
            Column::new((*name).into(), rows.iter().map(|r| r.text[idx].as_str()).collect::<Vec<&str>>())
        };
        columns.push(column);
    }
    for (idx, (name, _)) in VALUE_COLUMNS.iter().enumerate() {
        columns.push(Column::new((*name).into(), rows.iter().map(|r| r.values[idx]).collect::<Vec<Option<f64>>>()));
    }
    DataFrame::new(columns).map_err(|err| Error::Model(format!("results table: {err}")))
}

/// `results.csv` bytes: header, one line per row; floats in the shortest form that reads back
/// to the same f64 (polars' default), empty cells for missing values. Text cells (route, source
/// path, drive, vehicle, error, ...) from input go through `text::escape_controls` first, so no
/// raw control character, line separator or bidirectional control reaches the CSV
/// (`results.parquet` keeps the text as it is: its strings are length-prefixed, not lines).
pub fn csv_bytes(frame: &mut DataFrame) -> Result<Vec<u8>> {
    let fail = |err: PolarsError| Error::Model(format!("results.csv: {err}"));
    let mut escaped = escaped_text(frame).map_err(fail)?;
    let mut out = Vec::new();
    CsvWriter::new(&mut out).include_header(true).finish(escaped.as_mut().unwrap_or(frame)).map_err(fail)?;
    Ok(out)
}

/// A copy of `frame` with every text cell escaped, or `None` when no cell needs it.
fn escaped_text(frame: &DataFrame) -> PolarsResult<Option<DataFrame>> {
    let needs =
        |c: &Column| c.str().is_ok_and(|s| s.into_iter().flatten().any(|v| v.chars().any(crate::text::needs_escape)));
    if !frame.get_columns().iter().any(needs) {
        return Ok(None);
    }
    let columns = frame
        .get_columns()
        .iter()
        .map(|c| match c.str() {
            Ok(s) if needs(c) => {
                let cells: Vec<Option<String>> =
                    s.into_iter().map(|v| v.map(|v| crate::text::escape_controls(v).into_owned())).collect();
                Column::new(c.name().clone(), cells)
            }
            _ => c.clone(),
        })
        .collect();
    DataFrame::new(columns).map(Some)
}

/// The key-value metadata of `results.parquet`: `unit:COLUMN` = unit for every number column
/// (polars 0.51's writer has no per-column metadata, so the units sit in the file's key-value
/// metadata, readable with pyarrow's `read_metadata(path).metadata` or duckdb's `parquet_kv_metadata`),
/// and `routes2report:schema` naming the schema document.
pub fn units_metadata() -> Vec<(String, String)> {
    let mut kv: Vec<(String, String)> =
        VALUE_COLUMNS.iter().map(|(name, unit)| (format!("unit:{name}"), unit.to_string())).collect();
    kv.push(("routes2report:schema".into(), SCHEMA_VERSION.into()));
    kv
}

/// Names the schema of the results files (docs/results-schema.md); bumped when a column's
/// name or meaning changes.
pub const SCHEMA_VERSION: &str = "routes2report results 4";

/// `results.parquet` bytes (polars defaults, zstd; no column statistics: the file is small and
/// read whole), with the units as key-value metadata ([`units_metadata`]). The bytes depend
/// only on the rows (and the polars version).
pub fn parquet_bytes(frame: &mut DataFrame) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    ParquetWriter::new(&mut out)
        .with_statistics(StatisticsOptions::empty())
        .with_key_value_metadata(Some(KeyValueMetadata::from_static(units_metadata())))
        .finish(frame)
        .map_err(|err| Error::Model(format!("results.parquet: {err}")))?;
    Ok(out)
}

/// Reads the rows of a `results.parquet` written by this tool. Errors name the file.
pub fn read_rows(path: &Path) -> Result<Vec<Row>> {
    let bad =
        |what: String| Error::input_file(path, "", format!("a results.parquet written by routes2report ({what})"));
    let file =
        std::fs::File::open(path).map_err(|err| Error::input_file(path, "", format!("cannot read file ({err})")))?;
    let frame = ParquetReader::new(file).finish().map_err(|err| bad(err.to_string()))?;
    let n = frame.height();
    let column = |name: &str| frame.column(name).map_err(|_| bad(format!("column {name} missing")));
    let run_col = column("run")?.u32().map_err(|err| bad(err.to_string()))?.clone();
    let seed_col = column("seed")?.u64().map_err(|err| bad(err.to_string()))?.clone();
    // Columns added by a later schema (issue 25: grid source, per-100-km, flow; issue 30: the
    // SoC-corrected figures; issue 33: speed_source) read as missing from an older file; the
    // others must be there.
    let added =
        |name: &str| name == "grid_source" || name == "speed_source" || VALUE_COLUMNS[BATTERY_KWH_PER_100KM..].iter().any(|c| c.0 == name);
    let mut text_cols = Vec::new();
    for name in TEXT_COLUMNS {
        text_cols.push(match frame.column(name) {
            Ok(c) => Some(c.str().map_err(|err| bad(err.to_string()))?.clone()),
            Err(_) if added(name) => None,
            Err(_) => return Err(bad(format!("column {name} missing"))),
        });
    }
    let mut value_cols = Vec::new();
    for (name, _) in VALUE_COLUMNS {
        value_cols.push(match frame.column(name) {
            Ok(c) => Some(c.f64().map_err(|err| bad(err.to_string()))?.clone()),
            Err(_) if added(name) => None,
            Err(_) => return Err(bad(format!("column {name} missing"))),
        });
    }
    let mut rows = Vec::with_capacity(n);
    for k in 0..n {
        let run = run_col.get(k).ok_or_else(|| bad(format!("row {k}: run missing")))?;
        let text: [String; N_TEXT] =
            std::array::from_fn(|c| text_cols[c].as_ref().and_then(|col| col.get(k)).unwrap_or("").to_string());
        let values: [Option<f64>; N_VALUES] =
            std::array::from_fn(|c| value_cols[c].as_ref().and_then(|col| col.get(k)));
        rows.push(Row { run, text, seed: seed_col.get(k), values });
    }
    Ok(rows)
}

/// Writes both results files into `dir`.
pub fn write_results(dir: &Path, rows: &[Row]) -> Result<()> {
    let mut frame = to_frame(rows)?;
    crate::output::write_atomic(&dir.join("results.parquet"), &parquet_bytes(&mut frame)?)?;
    crate::output::write_atomic(&dir.join("results.csv"), &csv_bytes(&mut frame)?)?;
    Ok(())
}

/// A route's name in a `run_id` for one of its drives: the route alone for a one-drive file,
/// else `route · drive N` (1-based), so every row's id is unique (issue 21); the main job and
/// the portfolio write the same form.
pub fn drive_name(route: &str, part: usize, drives: usize) -> String {
    if drives > 1 { format!("{route} · drive {}", part + 1) } else { route.to_string() }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(run: u32, value: f64) -> Row {
        let mut r = Row::new(run, format!("id{run}"), "a.csv", "abc", "-", None, "auto", "leaf-ze0", "electric", "key");
        r.text[T_STATUS] = "ok".into();
        r.values[KWH_PER_100KM] = Some(value);
        r
    }

    #[test]
    fn parquet_round_trip_is_exact() {
        let dir = tempfile::tempdir().unwrap();
        let mut rows = vec![row(0, 0.1 + 0.2), row(1, 1.0 / 3.0), row(2, 12.345678901234567)];
        rows[1].seed = Some(7);
        rows[2] = rows[2].clone().failed("a.csv: line 3: bad\nrow");
        write_results(dir.path(), &rows).unwrap();
        let back = read_rows(&dir.path().join("results.parquet")).unwrap();
        assert_eq!(back, rows);
        let csv = std::fs::read_to_string(dir.path().join("results.csv")).unwrap();
        assert_eq!(csv.lines().count(), 4);
        assert!(
            csv.lines().next().unwrap().starts_with(
                "run,run_id,route,source_path,source_sha256,report,drive,profile,seed,scenario,grid,grid_source,model,vehicle,mode,status"
            ),
            "{csv}"
        );
        let file = std::fs::File::open(dir.path().join("results.parquet")).unwrap();
        let mut reader = ParquetReader::new(file);
        let meta = reader.get_metadata().unwrap().key_value_metadata.clone().unwrap_or_default();
        assert!(meta.iter().any(|kv| kv.key == "unit:kwh_per_100km" && kv.value.as_deref() == Some("kWh/100 km")));
        assert!(meta.iter().any(|kv| kv.key == "unit:control_error_pct" && kv.value.as_deref() == Some("%")));
        assert!(csv.contains("a.csv: line 3: bad row"), "{csv}");
    }
}
