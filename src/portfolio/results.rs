//! The results table: one row per run, as a polars DataFrame written to `results.parquet` and
//! `results.csv`. Rows are in plan order (the `run` column), so the same inputs give the same
//! bytes; the Parquet file doubles as the cache of the next run (f64 values read back exactly).

use std::path::Path;

use polars::prelude::*;

use crate::error::{Error, Result};
use crate::model::RunResult;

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

/// Names of the text columns, in table order after `run`.
pub const TEXT_COLUMNS: [&str; 12] = [
    "run_id",
    "route",
    "route_sha256",
    "report",
    "profile",
    "scenario",
    "grid",
    "vehicle",
    "mode",
    "status",
    "error",
    "run_key",
];

/// Names of the number columns, in table order after `seed`.
pub const VALUE_COLUMNS: [&str; 15] = [
    "distance_km",
    "duration_s",
    "battery_kwh",
    "fuel_l",
    "fuel_kg",
    "energy_kwh",
    "kwh_per_100km",
    "l_per_100km",
    "km_per_kwh",
    "co2_japan_kg",
    "co2_austria_kg",
    "co2_selected_kg",
    "soc_start_pct",
    "soc_end_pct",
    "relative_control_error",
];

/// Index of `kwh_per_100km` in [`Row::values`].
pub const KWH_PER_100KM: usize = 6;
/// Index of `l_per_100km` in [`Row::values`].
pub const L_PER_100KM: usize = 7;
/// Index of `co2_selected_kg` in [`Row::values`].
pub const CO2_SELECTED_KG: usize = 11;
/// Index of `distance_km` in [`Row::values`].
pub const DISTANCE_KM: usize = 0;

/// One run's row.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Position in the whole plan.
    pub run: u32,
    /// The [`TEXT_COLUMNS`] (`status` as text).
    pub text: [String; 12],
    pub seed: Option<u64>,
    /// The [`VALUE_COLUMNS`]; `None` for failed runs.
    pub values: [Option<f64>; 15],
}

impl Row {
    pub fn run_id(&self) -> &str {
        &self.text[0]
    }
    pub fn route(&self) -> &str {
        &self.text[1]
    }
    pub fn report(&self) -> &str {
        &self.text[3]
    }
    pub fn set_report(&mut self, report: &str) {
        self.text[3] = report.to_string();
    }
    pub fn vehicle(&self) -> &str {
        &self.text[7]
    }
    pub fn mode(&self) -> &str {
        &self.text[8]
    }
    pub fn status(&self) -> Status {
        Status::parse(&self.text[9]).unwrap_or(Status::Failed)
    }
    pub fn error(&self) -> &str {
        &self.text[10]
    }
    pub fn run_key(&self) -> &str {
        &self.text[11]
    }
    pub fn value(&self, idx: usize) -> Option<f64> {
        self.values[idx]
    }

    /// Labels shared by every row of a run, whatever its outcome.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        run: u32,
        run_id: String,
        route: &str,
        route_sha256: &str,
        profile: &str,
        seed: Option<u64>,
        scenario: &str,
        vehicle: &str,
        mode: &str,
        run_key: &str,
    ) -> Row {
        Row {
            run,
            text: [
                run_id,
                route.to_string(),
                route_sha256.to_string(),
                String::new(),
                profile.to_string(),
                scenario.to_string(),
                String::new(),
                vehicle.to_string(),
                mode.to_string(),
                Status::Failed.as_str().to_string(),
                String::new(),
                run_key.to_string(),
            ],
            seed,
            values: [None; 15],
        }
    }

    /// Marks the row failed with a one-line error.
    pub fn failed(mut self, error: &str) -> Row {
        self.text[9] = Status::Failed.as_str().to_string();
        self.text[10] = error.replace('\n', " ");
        self
    }

    /// Fills the row from a model result.
    pub fn with_result(mut self, r: &RunResult) -> Row {
        self.text[6] = r.grid.as_str().to_string();
        if r.completed {
            self.text[9] = Status::Ok.as_str().to_string();
        } else {
            self.text[9] = Status::Incomplete.as_str().to_string();
            self.text[10] =
                format!("battery empty after {:.2} km ({:.0} s): the drive was cut short", r.distance_km, r.duration_s);
        }
        self.values = [
            r.distance_km,
            r.duration_s,
            r.battery_kwh,
            r.fuel_l,
            r.fuel_kg,
            r.energy_kwh,
            r.kwh_per_100km,
            r.l_per_100km,
            r.km_per_kwh,
            r.co2_kg.japan,
            r.co2_kg.austria,
            r.co2_selected_kg,
            r.soc_start_pct,
            r.soc_end_pct,
            r.relative_control_error,
        ]
        .map(|v| if v.is_finite() { Some(v) } else { None });
        self
    }

    /// The row with the labels of `labels` (a fresh plan position and id) and the outcome of
    /// `self` (a cached row with the same run key).
    pub fn reused_as(&self, labels: &Row) -> Row {
        let mut row = self.clone();
        row.run = labels.run;
        row.text[0] = labels.text[0].clone();
        row.text[1] = labels.text[1].clone();
        row.text[4] = labels.text[4].clone();
        row.text[5] = labels.text[5].clone();
        row.text[7] = labels.text[7].clone();
        row
    }
}

/// Builds the DataFrame of the rows (in the given order).
pub fn to_frame(rows: &[Row]) -> Result<DataFrame> {
    let mut columns: Vec<Column> = Vec::with_capacity(2 + TEXT_COLUMNS.len() + VALUE_COLUMNS.len());
    columns.push(Column::new("run".into(), rows.iter().map(|r| r.run).collect::<Vec<u32>>()));
    for (idx, name) in TEXT_COLUMNS.iter().enumerate() {
        if idx == 5 {
            columns.push(Column::new("seed".into(), rows.iter().map(|r| r.seed).collect::<Vec<Option<u64>>>()));
        }
        columns.push(Column::new((*name).into(), rows.iter().map(|r| r.text[idx].as_str()).collect::<Vec<&str>>()));
    }
    for (idx, name) in VALUE_COLUMNS.iter().enumerate() {
        columns.push(Column::new((*name).into(), rows.iter().map(|r| r.values[idx]).collect::<Vec<Option<f64>>>()));
    }
    DataFrame::new(columns).map_err(|err| Error::Model(format!("results table: {err}")))
}

/// `results.csv` bytes: header, one line per row; floats in the shortest form that reads back
/// to the same f64 (polars' default), empty cells for missing values.
pub fn csv_bytes(frame: &mut DataFrame) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    CsvWriter::new(&mut out)
        .include_header(true)
        .finish(frame)
        .map_err(|err| Error::Model(format!("results.csv: {err}")))?;
    Ok(out)
}

/// `results.parquet` bytes (polars defaults, zstd; no column statistics: the file is small and
/// read whole). The bytes depend only on the rows (and the polars version).
pub fn parquet_bytes(frame: &mut DataFrame) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    ParquetWriter::new(&mut out)
        .with_statistics(StatisticsOptions::empty())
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
    let mut text_cols = Vec::new();
    for name in TEXT_COLUMNS {
        text_cols.push(column(name)?.str().map_err(|err| bad(err.to_string()))?.clone());
    }
    let mut value_cols = Vec::new();
    for name in VALUE_COLUMNS {
        value_cols.push(column(name)?.f64().map_err(|err| bad(err.to_string()))?.clone());
    }
    let mut rows = Vec::with_capacity(n);
    for k in 0..n {
        let run = run_col.get(k).ok_or_else(|| bad(format!("row {k}: run missing")))?;
        let text: [String; 12] = std::array::from_fn(|c| text_cols[c].get(k).unwrap_or("").to_string());
        let values: [Option<f64>; 15] = std::array::from_fn(|c| value_cols[c].get(k));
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

/// Writes only `results.csv` of the rows into `dir`.
pub fn write_results_csv(dir: &Path, rows: &[Row]) -> Result<()> {
    let mut frame = to_frame(rows)?;
    crate::output::write_atomic(&dir.join("results.csv"), &csv_bytes(&mut frame)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(run: u32, value: f64) -> Row {
        let mut r = Row::new(run, format!("id{run}"), "a.csv", "abc", "-", None, "auto", "leaf-ze0", "electric", "key");
        r.text[9] = "ok".into();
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
        assert!(csv.lines().next().unwrap().starts_with("run,run_id,route,route_sha256,report,profile,seed,scenario"));
        assert!(csv.contains("a.csv: line 3: bad row"), "{csv}");
    }
}
