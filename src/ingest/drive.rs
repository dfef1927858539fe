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

/// Reads a measured drive from CSV in one streaming pass: the file is never held whole and no
/// row is allocated; each row's fields are parsed in place into the sample columns.
pub fn load_csv(path: &Path, columns: &DriveColumns) -> Result<MeasuredDrive> {
    let file = crate::csv_input::open_file(path)?;
    let size_bytes = file.metadata().map(|m| m.len()).unwrap_or(0);
    let source = path.display().to_string();
    from_csv_reader(file, size_bytes, &stem(path), &source, columns)
}

/// The CSV row loop over any byte stream (see [`load_csv`]).
/// `size_bytes` (the file's length, 0 when unknown) sizes the columns once the first rows show
/// the bytes per row: a growing column would otherwise peak at twice its size while it moves.
pub(crate) fn from_csv_reader<R: std::io::Read>(
    input: R,
    size_bytes: u64,
    name: &str,
    source: &str,
    columns: &DriveColumns,
) -> Result<MeasuredDrive> {
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .flexible(false)
        .buffer_capacity(1 << 16)
        .from_reader(input);
    let headers: Vec<String> = reader
        .headers()
        .map_err(|err| Error::input(source, "line 1", format!("a CSV header ({err})")))?
        .iter()
        .map(str::to_string)
        .collect();
    let layout = Layout::detect(&headers, source, columns)?;
    let mut samples = Samples::new(&layout);
    let mut record = csv::ByteRecord::new();
    loop {
        match reader.read_byte_record(&mut record) {
            Ok(false) => break,
            Ok(true) => {}
            Err(err) => {
                let line = err.position().map(|p| p.line()).unwrap_or(0);
                return Err(Error::input(source, format!("line {line}"), format!("a CSV row ({err})")));
            }
        }
        let line = crate::csv_input::record_line(&record) as usize;
        if line == 1001 && size_bytes > 0 {
            let read = record.position().map(|p| p.byte()).unwrap_or(0).max(1);
            let estimate = (size_bytes as f64 / read as f64 * 1000.0 * 1.02) as usize + 16;
            samples.reserve(estimate);
        }
        if record.iter().all(<[u8]>::is_empty) {
            samples.skipped_empty += 1;
            continue;
        }
        samples.push(&layout, &headers, source, line, |col| match record.get(col) {
            None | Some(b"") => CellRef::Empty,
            Some(bytes) => match std::str::from_utf8(bytes) {
                Ok(text) => CellRef::Text(text),
                Err(_) => CellRef::Text("(not UTF-8)"),
            },
        })?;
    }
    samples.finish(name, source, columns)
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

const TIME_S: &[&str] = &["time_s", "t_s", "seconds", "elapsed_s", "cycle_sec", "time", "t"];
const TIME_MS: &[&str] = &["time_ms", "t_ms"];
const TIMESTAMP: &[&str] = &["timestamp", "datetime", "date_time", "utc"];
const SPEED_KMH: &[&str] = &["speed_kmh", "speed_kph", "v_kmh", "speed_km_h", "speed"];
const SPEED_MPS: &[&str] = &["speed_mps", "speed_ms", "speed_m_s", "v_mps"];
const SPEED_MPH: &[&str] = &["speed_mph", "v_mph"];
const LAT: &[&str] = &["lat", "latitude", "lat_deg"];
const LON: &[&str] = &["lon", "lng", "long", "longitude", "lon_deg"];
const ELEVATION: &[&str] = &["elevation_m", "ele", "elevation", "altitude_m", "altitude", "alt_m", "alt", "height_m"];

fn find(headers: &[String], names: &[&str]) -> Option<usize> {
    names.iter().find_map(|n| headers.iter().position(|h| h.eq_ignore_ascii_case(n)))
}

fn named(headers: &[String], name: &str, source: &str, what: &str) -> Result<usize> {
    headers.iter().position(|h| h.eq_ignore_ascii_case(name)).ok_or_else(|| {
        Error::input(source, "line 1", format!("a {what} column named {name:?}, found: {}", headers.join(",")))
    })
}

/// A cell as the row loop sees it (borrowed: nothing is copied per row).
#[derive(Debug, Clone, Copy)]
pub(crate) enum CellRef<'a> {
    Number(f64),
    Text(&'a str),
    Empty,
}

/// Where the quantities are: the columns found by header detection, with their units.
pub(crate) struct Layout {
    time_col: usize,
    time_unit: TimeUnit,
    speed_col: usize,
    speed_unit: SpeedUnit,
    position: Option<(usize, usize)>,
    ele_col: Option<usize>,
}

impl Layout {
    /// Header detection: the flags' names, else the header conventions above.
    pub(crate) fn detect(headers: &[String], source: &str, columns: &DriveColumns) -> Result<Layout> {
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
                            "a time column (time_s, time_ms, timestamp, ... or --time-col), found: {}",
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
                            "a speed column (speed_kmh, speed_mps, speed_mph, ... or --speed-col), found: {}",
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
        Ok(Layout { time_col, time_unit, speed_col, speed_unit, position, ele_col })
    }
}

/// A drive's samples as read, one column per quantity (struct of arrays: 20 bytes per row
/// for time and speed, 44 with position and elevation; columns the file lacks stay empty).
struct Samples {
    /// 1-based line (row) of each sample, for messages.
    line: Vec<u32>,
    t: Vec<f64>,
    v: Vec<f64>,
    lat: Vec<f64>,
    lon: Vec<f64>,
    ele: Vec<f64>,
    has_position: bool,
    has_ele: bool,
    clamped: usize,
    skipped_empty: usize,
    missing_ele: usize,
}

impl Samples {
    fn new(layout: &Layout) -> Samples {
        Samples {
            line: Vec::new(),
            t: Vec::new(),
            v: Vec::new(),
            lat: Vec::new(),
            lon: Vec::new(),
            ele: Vec::new(),
            has_position: layout.position.is_some(),
            has_ele: layout.ele_col.is_some(),
            clamped: 0,
            skipped_empty: 0,
            missing_ele: 0,
        }
    }

    /// Parses one row (`cell(col)` gives its fields) into the columns; errors name the line.
    fn push<'c>(
        &mut self,
        layout: &Layout,
        headers: &[String],
        source: &str,
        line: usize,
        cell: impl Fn(usize) -> CellRef<'c>,
    ) -> Result<()> {
        let header = |col: usize| headers.get(col).map(String::as_str).unwrap_or("?");
        let number = |col: usize, required: bool| -> Result<Option<f64>> {
            match cell(col) {
                CellRef::Number(v) if v.is_finite() => Ok(Some(v)),
                CellRef::Text(s) => match s.trim().parse::<f64>() {
                    Ok(v) if v.is_finite() => Ok(Some(v)),
                    _ => Err(Error::input(
                        source,
                        format!("line {line}"),
                        format!("{} = {s:?}: expected a number", header(col)),
                    )),
                },
                CellRef::Empty if !required => Ok(None),
                _ => Err(Error::input(
                    source,
                    format!("line {line}"),
                    format!("{}: expected a finite number", header(col)),
                )),
            }
        };
        let time_col = layout.time_col;
        let t = match layout.time_unit {
            TimeUnit::Seconds => number(time_col, true)?.unwrap_or(0.0),
            TimeUnit::Milliseconds => number(time_col, true)?.unwrap_or(0.0) * 1e-3,
            TimeUnit::Timestamp => match cell(time_col) {
                CellRef::Number(v) => v,
                CellRef::Text(s) => parse_timestamp(s.trim()).ok_or_else(|| {
                    Error::input(
                        source,
                        format!("line {line}"),
                        format!("{} = {s:?}: expected an ISO 8601 date-time or Unix seconds", header(time_col)),
                    )
                })?,
                CellRef::Empty => {
                    return Err(Error::input(
                        source,
                        format!("line {line}"),
                        format!("{}: expected a timestamp", header(time_col)),
                    ));
                }
            },
        };
        let (speed_col, speed_unit) = (layout.speed_col, layout.speed_unit);
        let mut v = number(speed_col, true)?.unwrap_or(0.0) * speed_unit.to_mps();
        if v < 0.0 {
            if v < crate::cycle::NEGATIVE_NOISE_KMH * MPS_PER_KMH {
                return Err(Error::input(
                    source,
                    format!("line {line}"),
                    format!("{} = {}: expected a speed >= 0", header(speed_col), v / speed_unit.to_mps()),
                ));
            }
            self.clamped += 1;
            v = 0.0;
        }
        if let Some((la, lo)) = layout.position {
            let (mut lat, mut lon) = (f64::NAN, f64::NAN);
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
            self.lat.push(lat);
            self.lon.push(lon);
        }
        if let Some(c) = layout.ele_col {
            let ele = number(c, false)?.unwrap_or(f64::NAN);
            if ele.is_nan() {
                self.missing_ele += 1;
            }
            self.ele.push(ele);
        }
        self.line.push(u32::try_from(line).unwrap_or(u32::MAX));
        self.t.push(t);
        self.v.push(v);
        Ok(())
    }

    /// Room for `rows` rows in the columns the drive has.
    fn reserve(&mut self, rows: usize) {
        let more = rows.saturating_sub(self.t.len());
        self.line.reserve_exact(more);
        self.t.reserve_exact(more);
        self.v.reserve_exact(more);
        if self.has_position {
            self.lat.reserve_exact(more);
            self.lon.reserve_exact(more);
        }
        if self.has_ele {
            self.ele.reserve_exact(more);
        }
    }

    /// Applies `order` (a permutation of the rows) to every column.
    fn permute(&mut self, order: &[u32]) {
        fn apply<T: Copy>(column: &mut Vec<T>, order: &[u32]) {
            if column.len() == order.len() {
                let sorted: Vec<T> = order.iter().map(|&k| column[k as usize]).collect();
                *column = sorted;
            }
        }
        apply(&mut self.line, order);
        apply(&mut self.t, order);
        apply(&mut self.v, order);
        apply(&mut self.lat, order);
        apply(&mut self.lon, order);
        apply(&mut self.ele, order);
    }

    /// Copies row `from` to row `to` in every column the drive has (not the line numbers).
    fn copy_row(&mut self, from: usize, to: usize) {
        self.t[to] = self.t[from];
        self.v[to] = self.v[from];
        if self.has_position {
            self.lat[to] = self.lat[from];
            self.lon[to] = self.lon[from];
        }
        if self.has_ele {
            self.ele[to] = self.ele[from];
        }
    }

    /// Repairs the time base (sort, merge duplicates, bridge gaps; in place) and returns the
    /// drive.
    fn finish(mut self, name: &str, source: &str, columns: &DriveColumns) -> Result<MeasuredDrive> {
        if self.t.len() < 2 {
            return Err(Error::input(source, "", "at least two data rows"));
        }
        let mut warnings = Vec::new();
        if self.skipped_empty > 0 {
            warnings.push(format!("{source}: {} empty rows skipped", self.skipped_empty));
        }
        if self.clamped > 0 {
            warnings.push(format!("{source}: {} small negative speeds clamped to 0", self.clamped));
        }
        if self.missing_ele > 0 {
            warnings.push(format!("{source}: {} rows without elevation: filled over distance", self.missing_ele));
        }
        // Out of order: sort (stable, so equal times keep their file order).
        let out_of_order = self.t.windows(2).filter(|w| w[1] < w[0]).count();
        if out_of_order > 0 {
            let mut order: Vec<u32> = (0..self.t.len() as u32).collect();
            order.sort_by(|&a, &b| self.t[a as usize].total_cmp(&self.t[b as usize]));
            self.permute(&order);
            warnings.push(format!("{source}: {out_of_order} rows out of time order: sorted by time"));
        }
        // Duplicates: merge into the first, averaging speed (compacted in place).
        let mut duplicates = 0usize;
        let mut group = 1.0;
        let mut w = 0usize;
        for r in 1..self.t.len() {
            if self.t[r] == self.t[w] {
                duplicates += 1;
                self.v[w] = (self.v[w] * group + self.v[r]) / (group + 1.0);
                group += 1.0;
                if self.has_ele && self.ele[w].is_nan() {
                    self.ele[w] = self.ele[r];
                }
                continue;
            }
            group = 1.0;
            w += 1;
            if w != r {
                self.line[w] = self.line[r];
                self.copy_row(r, w);
            }
        }
        let n = w + 1;
        for column in [&mut self.t, &mut self.v, &mut self.lat, &mut self.lon, &mut self.ele] {
            column.truncate(n);
        }
        self.line.truncate(n);
        if duplicates > 0 {
            warnings.push(format!("{source}: {duplicates} rows with a repeated time merged (speeds averaged)"));
        }
        if n < 2 {
            return Err(Error::input(source, "", "at least two distinct times"));
        }
        // Gaps: check them all first, then insert the standstill bridges in place.
        let standstill = STANDSTILL_KMH * MPS_PER_KMH;
        let bridged = |t: &[f64], v: &[f64], k: usize| {
            t[k] - t[k - 1] > columns.max_gap_s && v[k - 1] < standstill && v[k] < standstill
        };
        let (mut standstill_gaps, mut standstill_s, mut moving_gaps) = (0usize, 0.0, 0usize);
        for k in 1..n {
            let gap = self.t[k] - self.t[k - 1];
            if gap <= columns.max_gap_s {
                continue;
            }
            if bridged(&self.t, &self.v, k) {
                standstill_gaps += 1;
                standstill_s += gap;
            } else if gap <= columns.max_moving_gap_s {
                moving_gaps += 1;
            } else {
                return Err(Error::input(
                    source,
                    format!("line {}", self.line[k]),
                    format!(
                        "a gap of {gap:.1} s while moving ({:.1} -> {:.1} km/h): expected gaps at standstill or up to {} s",
                        self.v[k - 1] / MPS_PER_KMH,
                        self.v[k] / MPS_PER_KMH,
                        columns.max_moving_gap_s
                    ),
                ));
            }
        }
        let t0 = self.t[0];
        if standstill_gaps > 0 {
            // Bridge at standstill: hold zero from just after the previous sample to just
            // before the next one (two samples per gap), moving rows back to front.
            let total = n + 2 * standstill_gaps;
            let (has_position, has_ele) = (self.has_position, self.has_ele);
            for (column, used) in [
                (&mut self.t, true),
                (&mut self.v, true),
                (&mut self.lat, has_position),
                (&mut self.lon, has_position),
                (&mut self.ele, has_ele),
            ] {
                if used {
                    column.resize(total, f64::NAN);
                }
            }
            let mut dst = total;
            for k in (0..n).rev() {
                // Decide before row k moves: rows below k are still in place.
                let bridge = k > 0 && bridged(&self.t, &self.v, k);
                let (prev_t, this_t) = (if k > 0 { self.t[k - 1] } else { 0.0 }, self.t[k]);
                dst -= 1;
                if dst != k {
                    self.copy_row(k, dst);
                }
                if bridge {
                    let gap = this_t - prev_t;
                    for t in [this_t - 1e-3 * gap, prev_t + 1e-3 * gap] {
                        dst -= 1;
                        self.copy_row(k - 1, dst);
                        self.t[dst] = t;
                        self.v[dst] = 0.0;
                    }
                }
            }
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
        for t in &mut self.t {
            *t -= t0;
        }
        let has_position = self.has_position && self.lat.iter().any(|v| v.is_finite());
        let has_elevation = self.has_ele && self.ele.iter().any(|v| v.is_finite());
        Ok(MeasuredDrive {
            name: name.to_string(),
            source: source.to_string(),
            time_s: self.t,
            speed_mps: self.v,
            lat_deg: has_position.then_some(self.lat),
            lon_deg: if has_position { Some(self.lon) } else { None },
            elevation_m: has_elevation.then_some(self.ele),
            warnings,
        })
    }
}

/// A drive from a table already in memory (spreadsheets): the same row loop as CSV.
pub(crate) fn from_table(table: Table, name: &str, source: &str, columns: &DriveColumns) -> Result<MeasuredDrive> {
    let layout = Layout::detect(&table.headers, source, columns)?;
    let mut samples = Samples::new(&layout);
    for (line, cells) in &table.rows {
        if cells.iter().all(|c| matches!(c, Cell::Empty)) {
            samples.skipped_empty += 1;
            continue;
        }
        samples.push(&layout, &table.headers, source, *line, |col| match cells.get(col) {
            Some(Cell::Number(v)) => CellRef::Number(*v),
            Some(Cell::Text(s)) => CellRef::Text(s),
            Some(Cell::Empty) | None => CellRef::Empty,
        })?;
    }
    samples.finish(name, source, columns)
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
        from_csv_reader(text.as_bytes(), text.len() as u64, "d", "d.csv", &DriveColumns::default())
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
    fn moving_gap_is_refused_with_the_line() {
        let err = drive("time_s,speed_kmh\n0,30\n1,30\n30,30\n").unwrap_err().to_string();
        assert!(err.contains("line 4") && err.contains("moving"), "{err}");
        let err = drive("time,velocity\n0,1\n").unwrap_err().to_string();
        assert!(err.contains("line 1") && err.contains("speed column"), "{err}");
        let err = drive("time_s,speed_kmh\n0,1\nx,2\n").unwrap_err().to_string();
        assert!(err.contains("line 3"), "{err}");
    }
}
