//! Measured drives from CSV and spreadsheets (XLSX/XLS/ODS via calamine).
//!
//! A measured drive is a table with a time column and a speed column, optionally latitude,
//! longitude and elevation. Columns are found by header name (case-insensitive) unless flags
//! name them ([`DriveColumns`]):
//!
//! | quantity | headers (unit by suffix) |
//! |---|---|
//! | time | `time_s`, `t_s`, `seconds`, `elapsed_s`, `cycle_sec`, `time` (s); `time_ms` (ms); `timestamp`, `datetime` (ISO 8601 date-time, or Unix seconds) |
//! | speed | `speed_kmh`, `speed_kph`, `v_kmh`; `speed_mps`, `speed_ms`, `v_mps`; `speed_mph`, `v_mph`; `speed` (km/h) |
//! | position | `lat`, `latitude`, `lat_deg`; `lon`, `lng`, `longitude`, `lon_deg` |
//! | elevation | `elevation_m`, `ele`, `elevation`, `altitude_m`, `altitude`, `alt_m`, `height_m` |
//!
//! Irregular time bases are handled explicitly, each with a warning: rows out of order are
//! sorted by time; rows with the same time are merged (speeds averaged, the first position
//! kept); a gap longer than `max_gap_s` whose both edges stand still (below
//! [`STANDSTILL_KMH`]) is bridged at standstill (loggers such as the CMAP ones drop samples
//! while the car stands); a gap whose edges move is bridged linearly up to
//! `max_moving_gap_s` and refused beyond (the drive would be invented).

use std::path::Path;

use crate::error::{Error, Result};
use crate::units::{MPS_PER_KMH, MPS_PER_MPH};

/// Speeds below this count as standstill at the edges of a gap, km/h.
pub const STANDSTILL_KMH: f64 = 1.0;

/// Unit of the speed column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpeedUnit {
    Kmh,
    Mps,
    Mph,
}

impl SpeedUnit {
    /// m/s per unit.
    pub fn to_mps(self) -> f64 {
        match self {
            SpeedUnit::Kmh => MPS_PER_KMH,
            SpeedUnit::Mps => 1.0,
            SpeedUnit::Mph => MPS_PER_MPH,
        }
    }

    pub fn parse(text: &str) -> Option<SpeedUnit> {
        match text.to_ascii_lowercase().as_str() {
            "kmh" | "km/h" | "kph" => Some(SpeedUnit::Kmh),
            "mps" | "m/s" | "ms" => Some(SpeedUnit::Mps),
            "mph" => Some(SpeedUnit::Mph),
            _ => None,
        }
    }
}

/// Unit of the time column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimeUnit {
    Seconds,
    Milliseconds,
    /// ISO 8601 date-time text (`2007-05-17 08:02:07`, `...T...Z`) or Unix seconds.
    Timestamp,
}

impl TimeUnit {
    pub fn parse(text: &str) -> Option<TimeUnit> {
        match text.to_ascii_lowercase().as_str() {
            "s" | "sec" | "seconds" => Some(TimeUnit::Seconds),
            "ms" => Some(TimeUnit::Milliseconds),
            "timestamp" | "datetime" | "iso" => Some(TimeUnit::Timestamp),
            _ => None,
        }
    }
}

/// Column names and units (flags); `None` = find by the header convention.
#[derive(Debug, Clone, PartialEq)]
pub struct DriveColumns {
    pub time: Option<String>,
    pub time_unit: Option<TimeUnit>,
    pub speed: Option<String>,
    pub speed_unit: Option<SpeedUnit>,
    pub lat: Option<String>,
    pub lon: Option<String>,
    pub elevation: Option<String>,
    /// Gaps longer than this are bridged (standstill) or refused (moving), s.
    pub max_gap_s: f64,
    /// Moving gaps up to this long are bridged linearly, s.
    pub max_moving_gap_s: f64,
    /// Where the user names columns, for the hint of a missing-column error.
    pub named_by: ColumnsNamedBy,
}

/// Where column names come from on the command at hand (error hints name only what exists).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ColumnsNamedBy {
    /// `--time-col`, `--speed-col`, `--speed-unit` flags.
    #[default]
    Flags,
    /// `time_col`, `speed_col`, `speed_unit` of a portfolio manifest route.
    Manifest,
}

impl ColumnsNamedBy {
    fn hint(self, quantity: &str) -> String {
        match self {
            ColumnsNamedBy::Flags => format!("--{quantity}-col"),
            ColumnsNamedBy::Manifest => format!("{quantity}_col in the manifest's route entry"),
        }
    }
}

impl Default for DriveColumns {
    fn default() -> Self {
        DriveColumns {
            time: None,
            time_unit: None,
            speed: None,
            speed_unit: None,
            lat: None,
            lon: None,
            elevation: None,
            max_gap_s: 2.0,
            max_moving_gap_s: 5.0,
            named_by: ColumnsNamedBy::Flags,
        }
    }
}

/// A measured drive: samples on its own (now strictly increasing) time base.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredDrive {
    pub name: String,
    pub source: String,
    /// s from the first sample.
    pub time_s: Vec<f64>,
    pub speed_mps: Vec<f64>,
    pub lat_deg: Option<Vec<f64>>,
    pub lon_deg: Option<Vec<f64>>,
    /// m; NaN where a row had no value.
    pub elevation_m: Option<Vec<f64>>,
    pub warnings: Vec<String>,
}

/// One cell as read from CSV or a spreadsheet.
#[derive(Debug, Clone)]
pub(crate) enum Cell {
    Number(f64),
    Text(String),
    Empty,
}

/// A table: header names and rows with their 1-based line/row numbers.
pub(crate) struct Table {
    pub headers: Vec<String>,
    pub rows: Vec<(usize, Vec<Cell>)>,
}

/// Reads a measured drive from CSV.
pub fn load_csv(path: &Path, columns: &DriveColumns) -> Result<MeasuredDrive> {
    let bytes = crate::error::read_input_file(path)?;
    let source = path.display().to_string();
    let (headers, rows) = csv_rows(&bytes, &source)?;
    from_rows(headers, rows, &stem(path), &source, columns)
}

/// Reads a measured drive from the first sheet of a spreadsheet.
pub fn load_spreadsheet(path: &Path, columns: &DriveColumns) -> Result<MeasuredDrive> {
    use calamine::Data;
    let source = path.display().to_string();
    // Streamed within the sheet limits before the dense range is built (ingest::sheet).
    let range = crate::ingest::sheet::first_sheet_range(path, &source)?;
    let mut rows = range.rows();
    let headers: Vec<String> = rows
        .next()
        .ok_or_else(|| Error::input(&source, "sheet 1 row 1", "a header row"))?
        .iter()
        .map(|c| c.to_string().trim().to_string())
        .collect();
    let start_row = range.start().map(|(r, _)| r as usize).unwrap_or(0) + 1;
    let rows = rows
        .enumerate()
        .map(|(k, row)| {
            let cells = row
                .iter()
                .map(|c| match c {
                    Data::Int(i) => Cell::Number(*i as f64),
                    Data::Float(f) => Cell::Number(*f),
                    Data::DateTime(d) => Cell::Number(d.as_f64() * 86_400.0 - EXCEL_EPOCH_UNIX_S),
                    Data::Empty => Cell::Empty,
                    other => Cell::Text(other.to_string()),
                })
                .collect();
            (start_row + k + 1, cells)
        })
        .collect();
    from_table(Table { headers, rows }, &stem(path), &format!("{source}: sheet 1"), columns)
}

/// Excel serial day 0 (1899-12-30) as Unix seconds: serial * 86400 - this = Unix time.
const EXCEL_EPOCH_UNIX_S: f64 = 2_209_161_600.0;

fn stem(path: &Path) -> String {
    path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
}

/// The rows of a CSV as they are read: one row's cells at a time, never the whole table (a
/// days-long drive has millions of rows).
type RowItem = Result<(usize, Vec<Cell>)>;

pub(crate) fn csv_rows<'a>(
    bytes: &'a [u8],
    source: &'a str,
) -> Result<(Vec<String>, impl Iterator<Item = RowItem> + 'a)> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let delimiter = detect_delimiter(bytes);
    let mut reader =
        csv::ReaderBuilder::new().delimiter(delimiter).trim(csv::Trim::All).flexible(false).from_reader(bytes);
    let headers: Vec<String> = reader
        .headers()
        .map_err(|err| Error::input(source, "line 1", format!("a CSV header ({err})")))?
        .iter()
        .map(str::to_string)
        .collect();
    let rows = reader.into_records().map(move |record| {
        let record = record.map_err(crate::csv_input::row_error(source))?;
        let line = record.position().map(|p| p.line() as usize).unwrap_or(0);
        let cells = record
            .iter()
            .map(|s| match s {
                "" => Cell::Empty,
                s if delimiter != b',' => Cell::Text(decimal_comma(s).into_owned()),
                s => match s.parse::<f64>() {
                    Ok(v) => Cell::Number(v),
                    Err(_) => Cell::Text(s.to_string()),
                },
            })
            .collect();
        Ok((line, cells))
    });
    Ok((headers, rows))
}

// Names after `normalize_header` (so `Time [s]` is `time_s`, `Speed [km/h]` is `speed_kmh`).
const TIME_S: &[&str] = &[
    "time_s",
    "t_s",
    "seconds",
    "elapsed_s",
    "elapsed_time_s",
    "cycle_sec",
    "time_sec",
    "zeit_s",
    "time",
    "t",
    "elapsed",
];
const TIME_MS: &[&str] = &["time_ms", "t_ms", "timestamp_ms", "elapsed_ms"];
const TIMESTAMP: &[&str] = &["timestamp", "datetime", "date_time", "utc", "time_utc", "gps_time", "timestamp_utc"];
const SPEED_KMH: &[&str] =
    &["speed_kmh", "v_kmh", "velocity_kmh", "vehicle_speed_kmh", "gps_speed_kmh", "geschwindigkeit_kmh", "speed"];
const SPEED_MPS: &[&str] =
    &["speed_mps", "speed_ms", "speed_m_s", "v_mps", "v_ms", "velocity_mps", "vehicle_speed_mps", "gps_speed_mps"];
const SPEED_MPH: &[&str] = &["speed_mph", "v_mph", "velocity_mph", "vehicle_speed_mph"];
const LAT: &[&str] = &["lat", "latitude", "lat_deg"];
const LON: &[&str] = &["lon", "lng", "long", "longitude", "lon_deg"];
const ELEVATION: &[&str] = &["elevation_m", "ele", "elevation", "altitude_m", "altitude", "alt_m", "alt", "height_m"];

fn find(headers: &[String], names: &[&str]) -> Option<usize> {
    let normalized: Vec<String> = headers.iter().map(|h| normalize_header(h)).collect();
    names.iter().find_map(|n| normalized.iter().position(|h| h == n))
}

fn named(headers: &[String], name: &str, source: &str, what: &str) -> Result<usize> {
    let wanted = normalize_header(name);
    headers
        .iter()
        .position(|h| h.eq_ignore_ascii_case(name))
        .or_else(|| headers.iter().position(|h| normalize_header(h) == wanted))
        .ok_or_else(|| {
            Error::input(source, "line 1", format!("a {what} column named {name:?}, found: {}", headers.join(",")))
        })
}

/// A header as the convention tables spell it: lower case, units folded (`km/h`, `kph` ->
/// `kmh`, `m/s` -> `mps`, `mi/h` -> `mph`), every run of other characters one `_`, so that
/// `Speed [km/h]`, `speed (km/h)` and `speed_kmh` are one name and `Time [s]` is `time_s`.
pub fn normalize_header(header: &str) -> String {
    let lower = header.trim().trim_start_matches('\u{feff}').to_lowercase();
    let folded = lower
        .replace("km/h", "kmh")
        .replace("km_h", "kmh")
        .replace("kph", "kmh")
        .replace("m/s", "mps")
        .replace("mi/h", "mph");
    let mut out = String::with_capacity(folded.len());
    for c in folded.chars() {
        if c.is_alphanumeric() {
            out.push(c);
        } else if !out.ends_with('_') {
            out.push('_');
        }
    }
    out.trim_matches('_').to_string()
}

/// The field separator of a CSV file from its header line: `;` or a tab when the line has
/// more of them than commas (spreadsheet exports in locales with a decimal comma), else `,`.
pub fn detect_delimiter(bytes: &[u8]) -> u8 {
    let first = bytes.split(|&b| b == b'\n').next().unwrap_or(&[]);
    let count = |c: u8| first.iter().filter(|&&b| b == c).count();
    let (commas, semicolons, tabs) = (count(b','), count(b';'), count(b'\t'));
    if semicolons > commas && semicolons >= tabs {
        b';'
    } else if tabs > commas && tabs > semicolons {
        b'\t'
    } else {
        b','
    }
}

/// A cell of a `;`-separated file with a decimal comma (`12,5`) as a number text (`12.5`).
fn decimal_comma(cell: &str) -> std::borrow::Cow<'_, str> {
    if cell.contains(',') && !cell.contains('.') && cell.matches(',').count() == 1 {
        std::borrow::Cow::Owned(cell.replace(',', "."))
    } else {
        std::borrow::Cow::Borrowed(cell)
    }
}

pub(crate) fn from_table(table: Table, name: &str, source: &str, columns: &DriveColumns) -> Result<MeasuredDrive> {
    from_rows(table.headers, table.rows.into_iter().map(Ok), name, source, columns)
}

/// A measured drive from its header and its rows as they come (see [`csv_rows`]).
pub(crate) fn from_rows(
    headers: Vec<String>,
    rows_in: impl Iterator<Item = RowItem>,
    name: &str,
    source: &str,
    columns: &DriveColumns,
) -> Result<MeasuredDrive> {
    let headers = &headers;
    let (time_col, time_unit) = match &columns.time {
        Some(n) => (named(headers, n, source, "time")?, columns.time_unit.unwrap_or(TimeUnit::Seconds)),
        None => {
            if let Some(c) = find(headers, TIME_S) {
                (c, columns.time_unit.unwrap_or(TimeUnit::Seconds))
            } else if let Some(c) = find(headers, TIME_MS) {
                (c, columns.time_unit.unwrap_or(TimeUnit::Milliseconds))
            } else if let Some(c) = find(headers, TIMESTAMP) {
                (c, columns.time_unit.unwrap_or(TimeUnit::Timestamp))
            } else {
                return Err(Error::input(
                    source,
                    "line 1",
                    format!(
                        "a time column (time_s, Time [s], time_ms, timestamp, ... or {}), found: {}",
                        columns.named_by.hint("time"),
                        headers.join(",")
                    ),
                ));
            }
        }
    };
    let (speed_col, speed_unit) = match &columns.speed {
        Some(n) => (named(headers, n, source, "speed")?, columns.speed_unit.unwrap_or(SpeedUnit::Kmh)),
        None => {
            if let Some(c) = find(headers, SPEED_MPS) {
                (c, columns.speed_unit.unwrap_or(SpeedUnit::Mps))
            } else if let Some(c) = find(headers, SPEED_MPH) {
                (c, columns.speed_unit.unwrap_or(SpeedUnit::Mph))
            } else if let Some(c) = find(headers, SPEED_KMH) {
                (c, columns.speed_unit.unwrap_or(SpeedUnit::Kmh))
            } else {
                return Err(Error::input(
                    source,
                    "line 1",
                    format!(
                        "a speed column (speed_kmh, Speed [km/h], speed_mps, speed_mph, v_kmh, ... or {}), found: {}",
                        columns.named_by.hint("speed"),
                        headers.join(",")
                    ),
                ));
            }
        }
    };
    let optional = |flag: &Option<String>, names: &[&str], what: &str| -> Result<Option<usize>> {
        match flag {
            Some(n) => named(headers, n, source, what).map(Some),
            None => Ok(find(headers, names)),
        }
    };
    let lat_col = optional(&columns.lat, LAT, "latitude")?;
    let lon_col = optional(&columns.lon, LON, "longitude")?;
    let ele_col = optional(&columns.elevation, ELEVATION, "elevation")?;
    let position = lat_col.zip(lon_col);

    struct Row {
        line: usize,
        t: f64,
        v: f64,
        lat: f64,
        lon: f64,
        ele: f64,
    }
    let mut rows: Vec<Row> = Vec::with_capacity(rows_in.size_hint().0);
    let mut clamped = 0usize;
    let mut skipped_empty = 0usize;
    let mut missing_ele = 0usize;
    for item in rows_in {
        let (line, cells) = item?;
        if cells.iter().all(|c| matches!(c, Cell::Empty)) {
            skipped_empty += 1;
            continue;
        }
        let header = |col: usize| headers.get(col).map(String::as_str).unwrap_or("?");
        let number = |col: usize, required: bool| -> Result<Option<f64>> {
            match cells.get(col).unwrap_or(&Cell::Empty) {
                Cell::Number(v) if v.is_finite() => Ok(Some(*v)),
                Cell::Text(s) => match s.trim().parse::<f64>() {
                    Ok(v) if v.is_finite() => Ok(Some(v)),
                    _ => Err(Error::input(
                        source,
                        format!("line {line}"),
                        format!("{} = {s:?}: expected a number", header(col)),
                    )),
                },
                Cell::Empty if !required => Ok(None),
                _ => Err(Error::input(
                    source,
                    format!("line {line}"),
                    format!("{}: expected a finite number", header(col)),
                )),
            }
        };
        let t = match time_unit {
            TimeUnit::Seconds => number(time_col, true)?.unwrap_or(0.0),
            TimeUnit::Milliseconds => number(time_col, true)?.unwrap_or(0.0) * 1e-3,
            TimeUnit::Timestamp => match cells.get(time_col).unwrap_or(&Cell::Empty) {
                Cell::Number(v) => *v,
                Cell::Text(s) => parse_timestamp(s.trim()).ok_or_else(|| {
                    Error::input(
                        source,
                        format!("line {line}"),
                        format!("{} = {s:?}: expected an ISO 8601 date-time or Unix seconds", header(time_col)),
                    )
                })?,
                Cell::Empty => {
                    return Err(Error::input(
                        source,
                        format!("line {line}"),
                        format!("{}: expected a timestamp", header(time_col)),
                    ));
                }
            },
        };
        let mut v = number(speed_col, true)?.unwrap_or(0.0) * speed_unit.to_mps();
        if v < 0.0 {
            if v < crate::cycle::NEGATIVE_NOISE_KMH * MPS_PER_KMH {
                return Err(Error::input(
                    source,
                    format!("line {line}"),
                    format!("{} = {}: expected a speed >= 0", header(speed_col), v / speed_unit.to_mps()),
                ));
            }
            clamped += 1;
            v = 0.0;
        }
        let (mut lat, mut lon) = (f64::NAN, f64::NAN);
        if let Some((la, lo)) = position {
            if let (Some(a), Some(o)) = (number(la, false)?, number(lo, false)?) {
                if a.abs() > 90.0 || o.abs() > 180.0 {
                    return Err(Error::input(
                        source,
                        format!("line {line}"),
                        format!("lat {a}, lon {o}: expected degrees in range"),
                    ));
                }
                lat = a;
                lon = o;
            }
        }
        let ele = match ele_col {
            Some(c) => number(c, false)?.unwrap_or_else(|| {
                missing_ele += 1;
                f64::NAN
            }),
            None => f64::NAN,
        };
        rows.push(Row { line, t, v, lat, lon, ele });
    }
    if rows.len() < 2 {
        return Err(Error::input(source, "", "at least two data rows"));
    }
    let mut warnings = Vec::new();
    if skipped_empty > 0 {
        warnings.push(format!("{source}: {skipped_empty} empty rows skipped"));
    }
    if clamped > 0 {
        warnings.push(format!("{source}: {clamped} small negative speeds clamped to 0"));
    }
    if missing_ele > 0 {
        warnings.push(format!("{source}: {missing_ele} rows without elevation: filled over distance"));
    }
    // Out of order: sort (stable, so equal times keep their file order).
    let out_of_order = rows.windows(2).filter(|w| w[1].t < w[0].t).count();
    if out_of_order > 0 {
        rows.sort_by(|a, b| a.t.total_cmp(&b.t));
        warnings.push(format!("{source}: {out_of_order} rows out of time order: sorted by time"));
    }
    // Duplicates: merge into the first, averaging speed.
    let mut merged: Vec<Row> = Vec::with_capacity(rows.len());
    let mut duplicates = 0usize;
    let mut group = 1.0;
    for row in rows {
        if let Some(last) = merged.last_mut()
            && row.t == last.t
        {
            duplicates += 1;
            last.v = (last.v * group + row.v) / (group + 1.0);
            group += 1.0;
            if last.ele.is_nan() {
                last.ele = row.ele;
            }
            continue;
        }
        group = 1.0;
        merged.push(row);
    }
    if duplicates > 0 {
        warnings.push(format!("{source}: {duplicates} rows with a repeated time merged (speeds averaged)"));
    }
    if merged.len() < 2 {
        return Err(Error::input(source, "", "at least two distinct times"));
    }
    // Gaps.
    let standstill = STANDSTILL_KMH * MPS_PER_KMH;
    let (mut standstill_gaps, mut standstill_s, mut moving_gaps) = (0usize, 0.0, 0usize);
    let mut time_s = Vec::with_capacity(merged.len());
    let mut speed_mps = Vec::with_capacity(merged.len());
    let mut lat_deg = Vec::with_capacity(merged.len());
    let mut lon_deg = Vec::with_capacity(merged.len());
    let mut elevation_m = Vec::with_capacity(merged.len());
    let t0 = merged[0].t;
    for k in 0..merged.len() {
        let row = &merged[k];
        if k > 0 {
            let prev = &merged[k - 1];
            let gap = row.t - prev.t;
            if gap > columns.max_gap_s {
                if prev.v < standstill && row.v < standstill {
                    // Bridge at standstill: hold zero from just after the previous sample to
                    // just before this one.
                    standstill_gaps += 1;
                    standstill_s += gap;
                    for t in [prev.t + 1e-3 * gap, row.t - 1e-3 * gap] {
                        time_s.push(t - t0);
                        speed_mps.push(0.0);
                        lat_deg.push(prev.lat);
                        lon_deg.push(prev.lon);
                        elevation_m.push(prev.ele);
                    }
                } else if gap <= columns.max_moving_gap_s {
                    moving_gaps += 1;
                } else {
                    return Err(Error::input(
                        source,
                        format!("line {}", row.line),
                        format!(
                            "a gap of {gap:.1} s while moving ({:.1} -> {:.1} km/h): expected gaps at standstill or up to {} s",
                            prev.v / MPS_PER_KMH,
                            row.v / MPS_PER_KMH,
                            columns.max_moving_gap_s
                        ),
                    ));
                }
            }
        }
        time_s.push(row.t - t0);
        speed_mps.push(row.v);
        lat_deg.push(row.lat);
        lon_deg.push(row.lon);
        elevation_m.push(row.ele);
    }
    if standstill_gaps > 0 {
        warnings.push(format!(
            "{source}: {standstill_gaps} time gaps (total {standstill_s:.0} s) with standstill at both edges bridged at standstill"
        ));
    }
    if moving_gaps > 0 {
        warnings.push(format!(
            "{source}: {moving_gaps} gaps while moving (up to {} s) bridged by linear interpolation",
            columns.max_moving_gap_s
        ));
    }
    let has_position = lat_deg.iter().any(|v| v.is_finite());
    let has_elevation = elevation_m.iter().any(|v| v.is_finite());
    Ok(MeasuredDrive {
        name: name.to_string(),
        source: source.to_string(),
        time_s,
        speed_mps,
        lat_deg: has_position.then(|| lat_deg.clone()),
        lon_deg: has_position.then_some(lon_deg),
        elevation_m: has_elevation.then_some(elevation_m),
        warnings,
    })
}

/// ISO 8601 date-time (`2007-05-17 08:02:07`, `2007-05-17T08:02:07Z`, with offset) or Unix
/// seconds -> Unix seconds. Without an offset the time is taken as UTC (only differences
/// matter).
fn parse_timestamp(text: &str) -> Option<f64> {
    if let Ok(v) = text.parse::<f64>() {
        return v.is_finite().then_some(v);
    }
    use time::format_description::well_known::Rfc3339;
    if let Ok(t) = time::OffsetDateTime::parse(text, &Rfc3339) {
        return Some(t.unix_timestamp_nanos() as f64 * 1e-9);
    }
    let normalized = text.replacen(' ', "T", 1);
    if let Ok(t) = time::OffsetDateTime::parse(&normalized, &Rfc3339) {
        return Some(t.unix_timestamp_nanos() as f64 * 1e-9);
    }
    let format = time::macros::format_description!(
        version = 2,
        "[year]-[month]-[day][first [T][ ]][hour]:[minute]:[second][optional [.[subsecond]]]"
    );
    time::PrimitiveDateTime::parse(text, &format).ok().map(|t| t.assume_utc().unix_timestamp_nanos() as f64 * 1e-9)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn drive(text: &str) -> Result<MeasuredDrive> {
        let (headers, rows) = csv_rows(text.as_bytes(), "d.csv")?;
        from_rows(headers, rows, "d", "d.csv", &DriveColumns::default())
    }

    #[test]
    fn units_by_header() {
        let d = drive("timestamp,speed_mph\n2007-05-17 08:02:07,0\n2007-05-17 08:02:08,10\n").unwrap();
        assert_eq!(d.time_s, vec![0.0, 1.0]);
        assert!((d.speed_mps[1] - 4.4704).abs() < 1e-9);
        let d = drive("time_ms,speed_mps,ele\n0,0,10\n500,2,11\n").unwrap();
        assert_eq!(d.time_s, vec![0.0, 0.5]);
        assert_eq!(d.elevation_m.unwrap(), vec![10.0, 11.0]);
    }

    #[test]
    fn irregular_time_bases_are_repaired_with_warnings() {
        let d = drive("time_s,speed_kmh\n0,0\n2,10\n1,5\n1,7\n3,0\n20,0\n21,3\n").unwrap();
        assert_eq!(d.time_s[..4], [0.0, 1.0, 2.0, 3.0]);
        assert!((d.speed_mps[1] - 6.0 / 3.6).abs() < 1e-9);
        assert!(d.warnings.iter().any(|w| w.contains("sorted")), "{:?}", d.warnings);
        assert!(d.warnings.iter().any(|w| w.contains("merged")), "{:?}", d.warnings);
        assert!(d.warnings.iter().any(|w| w.contains("bridged at standstill")), "{:?}", d.warnings);
        // Standstill kept through the gap.
        let k = d.time_s.iter().position(|&t| t > 10.0).unwrap();
        assert_eq!(d.speed_mps[k], 0.0);
    }

    #[test]
    fn common_header_spellings_and_semicolons_are_recognised() {
        for (text, v_mps) in [
            ("Time [s];Speed [km/h]\n0;36,0\n1;36,0\n", 10.0),
            ("time_s,speed_mps\n0,10\n1,10\n", 10.0),
            ("t_s,v_kmh\n0,36\n1,36\n", 10.0),
            ("Time (s)\tSpeed (m/s)\n0\t10\n1\t10\n", 10.0),
            ("timestamp,Speed [mph]\n2024-01-01T00:00:00Z,10\n2024-01-01T00:00:01Z,10\n", 4.4704),
        ] {
            let d = drive(text).unwrap_or_else(|e| panic!("{text:?}: {e}"));
            assert!((d.speed_mps[1] - v_mps).abs() < 1e-9, "{text:?}: {:?}", d.speed_mps);
            assert_eq!(d.time_s, vec![0.0, 1.0], "{text:?}");
        }
        assert_eq!(normalize_header("Speed [km/h]"), "speed_kmh");
        assert_eq!(normalize_header(" Time [s] "), "time_s");
        assert_eq!(detect_delimiter(b"a;b;c\n1,2;3;4"), b';');
    }

    #[test]
    fn moving_gap_is_refused_with_the_line() {
        let err = drive("time_s,speed_kmh\n0,30\n1,30\n30,30\n").unwrap_err().to_string();
        assert!(err.contains("line 4") && err.contains("moving"), "{err}");
        let err = drive("time,rpm\n0,1\n").unwrap_err().to_string();
        assert!(err.contains("line 1") && err.contains("speed column"), "{err}");
        let err = drive("time_s,speed_kmh\n0,1\nx,2\n").unwrap_err().to_string();
        assert!(err.contains("line 3"), "{err}");
    }
}
