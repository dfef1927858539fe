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
//!
//! Memory (issue 14): a CSV is streamed from disk, each row parsed from its byte fields into
//! column arrays (`Samples`: 20-24 bytes per row) sized from the file's length; the repairs
//! above work in place; positions are thinned for the map while read ([`MapThinner`]), so a
//! days-long 10 Hz drive of 10 million rows is about 0.25 GB while it is read.

use std::path::Path;

use crate::error::{Error, Result};
use crate::text::{bounded, list, quote};
use crate::units::{MPS_PER_KMH, MPS_PER_MPH};

pub use super::MAX_ABS_ELEVATION_M;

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
    /// Spreadsheets: the sheet to read, by name or 1-based number (`--sheet`; the first when
    /// `None`).
    pub sheet: Option<String>,
    /// Gaps longer than this are bridged (standstill) or refused (moving), s.
    pub max_gap_s: f64,
    /// Moving gaps up to this long are bridged linearly (with a warning naming how many and
    /// the longest), longer ones refused, s. Unlimited by default: plain time/speed traces are
    /// often written as breakpoints (the project's own fixtures have 105 s between two), and
    /// the one reader takes every layout and kind alike (issue 20); a caller may set a limit.
    pub max_moving_gap_s: f64,
    /// The rows are a standard cycle's schedule (breakpoints): its gaps are no news, no
    /// warning about them.
    pub schedule: bool,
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
            sheet: None,
            max_gap_s: 2.0,
            max_moving_gap_s: f64::INFINITY,
            schedule: false,
            named_by: ColumnsNamedBy::Flags,
        }
    }
}

impl DriveColumns {
    /// The header convention for an input of its kind: the rules (sorting, duplicates, gaps,
    /// units, separators, errors) are the same for every kind, layout and other columns
    /// (issue 20); only the warnings differ: a standard cycle's rows are its schedule's
    /// breakpoints (piecewise linear by definition, e.g. the Japanese 10-15 mode as 54
    /// breakpoints), so its gaps are no news, while a measured drive's bridged gaps are
    /// counted in a warning.
    pub fn for_kind(standard_cycle: bool) -> DriveColumns {
        DriveColumns { schedule: standard_cycle, ..DriveColumns::default() }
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
    /// The drive's positions thinned for the map (see [`MapTrack`]); `None` without position
    /// columns or without a valid position.
    pub track: Option<MapTrack>,
    /// m; NaN where a row had no value. Single precision (0.5 mm at 8,000 m, finer than any
    /// logger): a days-long drive's column is half the size.
    pub elevation_m: Option<Vec<f32>>,
    pub warnings: Vec<String>,
}

/// Most positions a map needs (it draws a few thousand pixels); [`MapTrack`] keeps between
/// this many and twice this many.
pub const MAP_POINTS: usize = 20_000;

/// A drive's positions for the map, thinned while the file is read: every `stride`-th valid
/// position in file order (the stride doubles whenever twice [`MAP_POINTS`] are kept) and
/// the last one. Memory stays bounded whatever the drive's length; the first position also
/// gives the drive's region.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MapTrack {
    pub lat_deg: Vec<f64>,
    pub lon_deg: Vec<f64>,
}

/// Builds a [`MapTrack`] one position at a time.
#[derive(Debug, Default)]
pub struct MapThinner {
    track: MapTrack,
    stride: usize,
    seen: usize,
    last: Option<(f64, f64)>,
}

impl MapThinner {
    pub fn new() -> MapThinner {
        MapThinner { stride: 1, ..MapThinner::default() }
    }

    /// Offers one position (non-finite ones are skipped).
    #[inline]
    pub fn push(&mut self, lat_deg: f64, lon_deg: f64) {
        if !(lat_deg.is_finite() && lon_deg.is_finite()) {
            return;
        }
        if self.seen % self.stride == 0 {
            self.track.lat_deg.push(lat_deg);
            self.track.lon_deg.push(lon_deg);
            if self.track.lat_deg.len() >= 2 * MAP_POINTS {
                // Keep every other kept position: the kept indices become multiples of 2 x stride.
                for column in [&mut self.track.lat_deg, &mut self.track.lon_deg] {
                    let mut k = 0;
                    column.retain(|_| {
                        k += 1;
                        k % 2 == 1
                    });
                }
                self.stride *= 2;
            }
        }
        self.seen += 1;
        self.last = Some((lat_deg, lon_deg));
    }

    /// The thinned track with the last position appended; `None` when no position was valid.
    pub fn finish(mut self) -> Option<MapTrack> {
        let (lat, lon) = self.last?;
        if (self.seen - 1) % self.stride != 0 {
            self.track.lat_deg.push(lat);
            self.track.lon_deg.push(lon);
        }
        Some(self.track)
    }
}

/// Reads a measured drive from CSV in one streaming pass: the file is never held whole and no
/// record is allocated per row (a days-long 10 Hz drive has tens of millions of rows).
pub fn load_csv(path: &Path, columns: &DriveColumns) -> Result<MeasuredDrive> {
    let file = crate::input_file::open_streamed(path)?;
    let size_bytes = file.metadata().map(|m| m.len()).unwrap_or(0);
    let source = path.display().to_string();
    from_csv_reader(file, size_bytes, &stem(path), &source, columns)
}

/// The CSV row loop over any byte stream (see [`load_csv`]). `size_bytes` (the stream's
/// length, 0 when unknown) sizes the columns once the first rows show the bytes per row: a
/// growing column would otherwise peak at one and a half to twice its size while it moves.
pub fn from_csv_reader<R: std::io::Read>(
    input: R,
    size_bytes: u64,
    name: &str,
    source: &str,
    columns: &DriveColumns,
) -> Result<MeasuredDrive> {
    use std::io::BufRead as _;
    let mut input = std::io::BufReader::with_capacity(1 << 16, crate::csv_input::LineGuard::new(input));
    // The separator from the header line (the first 64 KiB are enough for any header).
    let head = input.fill_buf().map_err(|err| Error::input(source, "line 1", format!("cannot read ({err})")))?;
    let head = head.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(head);
    let delimiter = detect_delimiter(head);
    let decimal_comma = delimiter != b',';
    let mut reader = csv::ReaderBuilder::new()
        .delimiter(delimiter)
        .trim(csv::Trim::Headers)
        .flexible(false)
        .buffer_capacity(1 << 16)
        .from_reader(input);
    let headers: Vec<String> = reader
        .headers()
        .map_err(|err| Error::input(source, "line 1", format!("a CSV header ({err})")))?
        .iter()
        .map(|h| h.trim_start_matches('\u{feff}').to_string())
        .collect();
    let mut layout = Layout::detect(&headers, source, columns)?;
    let mut samples = Samples::new(&layout);
    let mut record = csv::ByteRecord::new();
    let mut rows = 0usize;
    loop {
        match reader.read_byte_record(&mut record) {
            Ok(false) => break,
            Ok(true) => {}
            Err(err) => return Err(crate::csv_input::read_error(&reader, source, err)),
        }
        rows += 1;
        if rows == 1000 && size_bytes > 0 {
            let read = record.position().map(|p| p.byte()).unwrap_or(0).max(1);
            let estimate = (size_bytes as f64 / read as f64 * 1000.0 * 1.02) as usize + 16;
            samples.reserve(estimate.min(crate::limits::MAX_POINTS + 1));
        }
        let line = crate::csv_input::record_line(&record) as usize;
        // A units row under the header (`s`, `km/h`): the columns' units, not data.
        if rows == 1 {
            let text = |col: usize| record.get(col).and_then(|b| std::str::from_utf8(b).ok()).unwrap_or("");
            if layout.units_row(text(layout.time_col), text(layout.speed_col), columns) {
                continue;
            }
        }
        if record.iter().all(|f| f.trim_ascii().is_empty()) {
            samples.skipped_empty += 1;
            continue;
        }
        samples.push(&layout, &headers, source, line, |col| match record.get(col).map(<[u8]>::trim_ascii) {
            None | Some(b"") => CellRef::Empty,
            Some(bytes) => match std::str::from_utf8(bytes) {
                Ok(text) if decimal_comma => CellRef::DecimalComma(text),
                Ok(text) => CellRef::Text(text),
                Err(_) => CellRef::Text("(not UTF-8)"),
            },
        })?;
    }
    samples.finish(name, source, columns)
}

/// Reads a measured drive from the first sheet of a spreadsheet (the same row loop as CSV,
/// over the sheet's cells as they are: nothing is copied per row).
pub fn load_spreadsheet(path: &Path, columns: &DriveColumns) -> Result<MeasuredDrive> {
    use calamine::Data;
    let source = path.display().to_string();
    // Streamed within the sheet limits before the dense range is built (ingest::sheet).
    let (range, sheet) = crate::ingest::sheet::sheet_range(path, &source, columns.sheet.as_deref())?;
    let source = format!("{source}: sheet {sheet}");
    let mut rows = range.rows();
    let headers: Vec<String> = rows
        .next()
        .ok_or_else(|| Error::input(&source, "row 1", "a header row"))?
        .iter()
        .map(|c| c.to_string().trim().to_string())
        .collect();
    let mut layout = Layout::detect(&headers, &source, columns)?;
    let mut samples = Samples::new(&layout);
    let start_row = range.start().map(|(r, _)| r as usize).unwrap_or(0) + 1;
    for (k, row) in rows.enumerate() {
        let cell = |col: usize| match row.get(col) {
            Some(Data::Int(i)) => CellRef::Number(*i as f64),
            Some(Data::Float(f)) => CellRef::Number(*f),
            Some(Data::DateTime(d)) => CellRef::Number(d.as_f64() * 86_400.0 - EXCEL_EPOCH_UNIX_S),
            Some(Data::String(s) | Data::DateTimeIso(s) | Data::DurationIso(s)) if s.trim().is_empty() => {
                CellRef::Empty
            }
            Some(Data::String(s) | Data::DateTimeIso(s) | Data::DurationIso(s)) => CellRef::Text(s.trim()),
            Some(Data::Bool(b)) => CellRef::Text(if *b { "TRUE" } else { "FALSE" }),
            Some(Data::Error(_)) => CellRef::Text("#ERROR"),
            Some(Data::Empty) | None => CellRef::Empty,
        };
        if k == 0 {
            let text = |col: usize| match row.get(col) {
                Some(Data::String(s)) => s.as_str(),
                _ => "",
            };
            if layout.units_row(text(layout.time_col), text(layout.speed_col), columns) {
                continue;
            }
        }
        if (0..row.len()).all(|c| matches!(cell(c), CellRef::Empty)) {
            samples.skipped_empty += 1;
            continue;
        }
        samples.push(&layout, &headers, &source, start_row + k + 1, cell)?;
    }
    samples.finish(&stem(path), &source, columns)
}

/// Excel serial day 0 (1899-12-30) as Unix seconds: serial * 86400 - this = Unix time.
const EXCEL_EPOCH_UNIX_S: f64 = 2_209_161_600.0;

fn stem(path: &Path) -> String {
    path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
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
const LAT: &[&str] = &["lat", "latitude", "lat_deg", "latitude_deg"];
const LON: &[&str] = &["lon", "lng", "long", "longitude", "lon_deg", "longitude_deg", "lng_deg"];
const ELEVATION: &[&str] = &["elevation_m", "ele", "elevation", "altitude_m", "altitude", "alt_m", "alt", "height_m"];

/// The unit a speed header states in its last word (`Dyno_Speed[mph]`, `speed_mps`,
/// `Speed [m/s]`, `v (km/h)`), after [`normalize_header`].
fn speed_unit_in(header: &str) -> Option<SpeedUnit> {
    match normalize_header(header).rsplit('_').next()? {
        "kmh" => Some(SpeedUnit::Kmh),
        "mps" | "ms" => Some(SpeedUnit::Mps),
        "mph" => Some(SpeedUnit::Mph),
        _ => None,
    }
}

/// The unit a time header states in its last word (`Time[sec]`, `time_ms`, `Time [s]`).
fn time_unit_in(header: &str) -> Option<TimeUnit> {
    match normalize_header(header).rsplit('_').next()? {
        "s" | "sec" | "secs" | "seconds" => Some(TimeUnit::Seconds),
        "ms" => Some(TimeUnit::Milliseconds),
        _ => None,
    }
}

/// The first header with one of the `words` in it and a unit in its last word (`Dyno_Speed[mph]`:
/// the word `speed`, unit mph), for files whose columns the name tables do not list.
fn find_with_unit<U>(headers: &[String], words: &[&str], unit: fn(&str) -> Option<U>) -> Option<(usize, U)> {
    headers.iter().enumerate().find_map(|(k, h)| {
        let normalized = normalize_header(h);
        let mut parts: Vec<&str> = normalized.split('_').collect();
        parts.pop();
        if parts.iter().any(|p| words.contains(p)) { unit(h).map(|u| (k, u)) } else { None }
    })
}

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
            Error::input(
                source,
                "line 1",
                format!("a {what} column named {}, found: {}", quote(name), list(headers, ",")),
            )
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

/// A number in a `;`- or tab-separated file, where `12,5` is 12.5 (a decimal comma; parsed
/// from a copy on the stack, no allocation).
fn parse_decimal_comma(text: &str) -> Option<f64> {
    let bytes = text.as_bytes();
    let comma = bytes.iter().position(|&b| b == b',');
    match comma {
        Some(at) if !bytes.contains(&b'.') && !bytes[at + 1..].contains(&b',') && bytes.len() <= 64 => {
            let mut copy = [0u8; 64];
            copy[..bytes.len()].copy_from_slice(bytes);
            copy[at] = b'.';
            crate::csv_input::parse_number(&copy[..bytes.len()])
        }
        _ => crate::csv_input::parse_number(bytes),
    }
}

/// A cell as the row loop sees it (borrowed: nothing is copied per row).
#[derive(Debug, Clone, Copy)]
enum CellRef<'a> {
    Number(f64),
    Text(&'a str),
    /// Text of a file whose separator is `;` or a tab: a comma may be the decimal mark.
    DecimalComma(&'a str),
    Empty,
}

impl CellRef<'_> {
    /// The cell as a finite number, if it is one.
    #[inline]
    fn number(self) -> Option<f64> {
        let value = match self {
            CellRef::Number(v) => Some(v),
            CellRef::Text(s) => crate::csv_input::parse_number(s.as_bytes()),
            CellRef::DecimalComma(s) => parse_decimal_comma(s),
            CellRef::Empty => None,
        };
        value.filter(|v: &f64| v.is_finite())
    }
}

/// Where the quantities are: the columns found by header detection, with their units.
struct Layout {
    time_col: usize,
    time_unit: TimeUnit,
    speed_col: usize,
    speed_unit: SpeedUnit,
    position: Option<(usize, usize)>,
    ele_col: Option<usize>,
}

impl Layout {
    /// The first data row as a units row (`s` / `ms` and `km/h` / `m/s` / `mph` under the
    /// header, as spreadsheet exports write them): true when both cells are units, which then
    /// apply where no flag gave one.
    fn units_row(&mut self, time: &str, speed: &str, columns: &DriveColumns) -> bool {
        let clean = |t: &str| t.trim().trim_matches(|c| matches!(c, '[' | ']' | '(' | ')')).to_string();
        let (Some(time_unit), Some(speed_unit)) = (TimeUnit::parse(&clean(time)), SpeedUnit::parse(&clean(speed)))
        else {
            return false;
        };
        if columns.time_unit.is_none() {
            self.time_unit = time_unit;
        }
        if columns.speed_unit.is_none() {
            self.speed_unit = speed_unit;
        }
        true
    }

    /// Header detection: the flags' names, else the header conventions above.
    fn detect(headers: &[String], source: &str, columns: &DriveColumns) -> Result<Layout> {
        let (time_col, time_unit) = match &columns.time {
            Some(n) => {
                let c = named(headers, n, source, "time")?;
                (c, columns.time_unit.or_else(|| time_unit_in(&headers[c])).unwrap_or(TimeUnit::Seconds))
            }
            None => {
                if let Some(c) = find(headers, TIME_S) {
                    (c, columns.time_unit.unwrap_or(TimeUnit::Seconds))
                } else if let Some(c) = find(headers, TIME_MS) {
                    (c, columns.time_unit.unwrap_or(TimeUnit::Milliseconds))
                } else if let Some(c) = find(headers, TIMESTAMP) {
                    (c, columns.time_unit.unwrap_or(TimeUnit::Timestamp))
                } else if let Some((c, unit)) = find_with_unit(headers, &["time", "t", "elapsed", "zeit"], time_unit_in)
                {
                    (c, columns.time_unit.unwrap_or(unit))
                } else {
                    return Err(Error::input(
                        source,
                        "line 1",
                        format!(
                            "a time column (time_s, Time [s], time_ms, timestamp, ... or {}), found: {}",
                            columns.named_by.hint("time"),
                            list(headers, ",")
                        ),
                    ));
                }
            }
        };
        let (speed_col, speed_unit) = match &columns.speed {
            Some(n) => {
                let c = named(headers, n, source, "speed")?;
                (c, columns.speed_unit.or_else(|| speed_unit_in(&headers[c])).unwrap_or(SpeedUnit::Kmh))
            }
            None => {
                if let Some(c) = find(headers, SPEED_MPS) {
                    (c, columns.speed_unit.unwrap_or(SpeedUnit::Mps))
                } else if let Some(c) = find(headers, SPEED_MPH) {
                    (c, columns.speed_unit.unwrap_or(SpeedUnit::Mph))
                } else if let Some(c) = find(headers, SPEED_KMH) {
                    (c, columns.speed_unit.unwrap_or(SpeedUnit::Kmh))
                } else if let Some((c, unit)) = find_with_unit(headers, &["speed", "velocity", "v"], speed_unit_in) {
                    (c, columns.speed_unit.unwrap_or(unit))
                } else {
                    return Err(Error::input(
                        source,
                        "line 1",
                        format!(
                            "a speed column (speed_kmh, Speed [km/h], speed_mps, speed_mph, v_kmh, ... or {}), found: {}",
                            columns.named_by.hint("speed"),
                            list(headers, ",")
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
        Ok(Layout { time_col, time_unit, speed_col, speed_unit, position: lat_col.zip(lon_col), ele_col })
    }
}

/// A drive's samples as read, one column per quantity (struct of arrays: 20 bytes per row,
/// 24 with elevation; positions go to the map thinner, not into a column).
struct Samples {
    /// 1-based line (row) of each sample, for messages.
    line: Vec<u32>,
    t: Vec<f64>,
    v: Vec<f64>,
    ele: Vec<f32>,
    has_ele: bool,
    map: MapThinner,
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
            ele: Vec::new(),
            has_ele: layout.ele_col.is_some(),
            map: MapThinner::new(),
            clamped: 0,
            skipped_empty: 0,
            missing_ele: 0,
        }
    }

    /// Parses one row (`cell(col)` gives its fields) into the columns; errors name the line
    /// and are built only on the error path.
    fn push<'c>(
        &mut self,
        layout: &Layout,
        headers: &[String],
        source: &str,
        line: usize,
        cell: impl Fn(usize) -> CellRef<'c>,
    ) -> Result<()> {
        if self.t.len() >= crate::limits::MAX_POINTS {
            return Err(Error::input(
                source,
                format!("line {line}"),
                format!("a drive of at most {} rows", crate::limits::MAX_POINTS),
            ));
        }
        let header = |col: usize| bounded(headers.get(col).map(String::as_str).unwrap_or("?"), 80);
        let bad = |col: usize| -> Error {
            match cell(col) {
                CellRef::Text(s) | CellRef::DecimalComma(s) => Error::input(
                    source,
                    format!("line {line}"),
                    format!("{} = {}: expected a number", header(col), quote(s)),
                ),
                _ => Error::input(source, format!("line {line}"), format!("{}: expected a finite number", header(col))),
            }
        };
        let required = |col: usize| -> Result<f64> { cell(col).number().ok_or_else(|| bad(col)) };
        let optional = |col: usize| -> Result<Option<f64>> {
            match cell(col) {
                CellRef::Empty => Ok(None),
                c => c.number().map(Some).ok_or_else(|| bad(col)),
            }
        };
        let time_col = layout.time_col;
        let t = match layout.time_unit {
            TimeUnit::Seconds => required(time_col)?,
            TimeUnit::Milliseconds => required(time_col)? * 1e-3,
            TimeUnit::Timestamp => match cell(time_col) {
                CellRef::Number(v) if v.is_finite() => v,
                CellRef::Text(s) | CellRef::DecimalComma(s) => {
                    super::timestamp::parse_timestamp(s).ok_or_else(|| {
                        Error::input(
                            source,
                            format!("line {line}"),
                            format!(
                                "{} = {}: expected an ISO 8601 date-time or Unix seconds",
                                header(time_col),
                                quote(s)
                            ),
                        )
                    })?
                }
                _ => {
                    return Err(Error::input(
                        source,
                        format!("line {line}"),
                        format!("{}: expected a timestamp", header(time_col)),
                    ));
                }
            },
        };
        let (speed_col, speed_unit) = (layout.speed_col, layout.speed_unit);
        let mut v = required(speed_col)? * speed_unit.to_mps();
        if v < 0.0 {
            if v < super::NEGATIVE_NOISE_KMH * MPS_PER_KMH {
                return Err(Error::input(
                    source,
                    format!("line {line}"),
                    format!("{} = {}: expected a speed >= 0", header(speed_col), v / speed_unit.to_mps()),
                ));
            }
            self.clamped += 1;
            v = 0.0;
        }
        if let Some((la, lo)) = layout.position
            && let (Some(a), Some(o)) = (optional(la)?, optional(lo)?)
        {
            if a.abs() > 90.0 || o.abs() > 180.0 {
                return Err(Error::input(
                    source,
                    format!("line {line}"),
                    format!("lat {a}, lon {o}: expected degrees in range"),
                ));
            }
            self.map.push(a, o);
        }
        if let Some(c) = layout.ele_col {
            // Beyond +-20 km is a logger's no-fix sentinel (-32768, 99999), as in GPX: missing.
            // (It also keeps every value finite in single precision.)
            let ele = optional(c)?.filter(|e| e.abs() < MAX_ABS_ELEVATION_M).unwrap_or(f64::NAN);
            if ele.is_nan() {
                self.missing_ele += 1;
            }
            self.ele.push(ele as f32);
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
        apply(&mut self.ele, order);
    }

    /// Copies row `from` to row `to` in every column the drive has (not the line numbers).
    fn copy_row(&mut self, from: usize, to: usize) {
        self.t[to] = self.t[from];
        self.v[to] = self.v[from];
        if self.has_ele {
            self.ele[to] = self.ele[from];
        }
    }

    /// Repairs the time base in place (sort, merge duplicates, bridge gaps; see the module
    /// doc) and returns the drive.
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
        let out_of_order = self.sort_by_time();
        if out_of_order > 0 {
            warnings.push(format!("{source}: {out_of_order} rows out of time order: sorted by time"));
        }
        let duplicates = self.merge_duplicates();
        if duplicates > 0 {
            warnings.push(format!("{source}: {duplicates} rows with a repeated time merged (speeds averaged)"));
        }
        if self.t.len() < 2 {
            return Err(Error::input(source, "", "at least two distinct times"));
        }
        let gaps = self.check_gaps(source, columns)?;
        // The line numbers were for the messages above only.
        drop(std::mem::take(&mut self.line));
        // A schedule (standard cycle) is written as breakpoints: its gaps are no news.
        let gaps_are_news = !columns.schedule;
        if gaps.standstill > 0 {
            self.bridge_standstill_gaps(gaps.standstill, columns.max_gap_s);
            if gaps_are_news {
                warnings.push(format!(
                    "{source}: {} time gaps (total {:.0} s) with standstill at both edges bridged at standstill",
                    gaps.standstill, gaps.standstill_s
                ));
            }
        }
        if gaps.moving > 0 && gaps_are_news {
            warnings.push(format!(
                "{source}: {} gaps while moving (the longest {:.1} s) bridged by linear interpolation",
                gaps.moving, gaps.longest_moving_s
            ));
        }
        let t0 = self.t[0];
        for t in &mut self.t {
            *t -= t0;
        }
        let has_elevation = self.has_ele && self.ele.iter().any(|v| v.is_finite());
        Ok(MeasuredDrive {
            name: name.to_string(),
            source: source.to_string(),
            time_s: self.t,
            speed_mps: self.v,
            track: self.map.finish(),
            elevation_m: has_elevation.then_some(self.ele),
            warnings,
        })
    }

    /// Sorts rows out of time order (stable, so equal times keep their file order); the number
    /// of rows that were out of order.
    fn sort_by_time(&mut self) -> usize {
        let out_of_order = self.t.windows(2).filter(|w| w[1] < w[0]).count();
        if out_of_order > 0 {
            let mut order: Vec<u32> = (0..self.t.len() as u32).collect();
            order.sort_by(|&a, &b| self.t[a as usize].total_cmp(&self.t[b as usize]));
            self.permute(&order);
        }
        out_of_order
    }

    /// Merges rows of a repeated time into the first, averaging speed (compacted in place); the
    /// number of rows merged away.
    fn merge_duplicates(&mut self) -> usize {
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
        self.t.truncate(n);
        self.v.truncate(n);
        self.ele.truncate(n);
        self.line.truncate(n);
        duplicates
    }

    /// Whether the gap before row `k` is bridged at standstill (longer than the sample gap,
    /// standing at both edges).
    fn standstill_gap(&self, k: usize, max_gap_s: f64) -> bool {
        let standstill = STANDSTILL_KMH * MPS_PER_KMH;
        self.t[k] - self.t[k - 1] > max_gap_s && self.v[k - 1] < standstill && self.v[k] < standstill
    }

    /// Counts the gaps longer than a sample step; a moving gap beyond `max_moving_gap_s` is an
    /// error naming its line.
    fn check_gaps(&self, source: &str, columns: &DriveColumns) -> Result<GapCounts> {
        let mut gaps = GapCounts::default();
        for k in 1..self.t.len() {
            let gap = self.t[k] - self.t[k - 1];
            if gap <= columns.max_gap_s {
                continue;
            }
            if self.standstill_gap(k, columns.max_gap_s) {
                gaps.standstill += 1;
                gaps.standstill_s += gap;
            } else if gap <= columns.max_moving_gap_s {
                gaps.moving += 1;
                gaps.longest_moving_s = gaps.longest_moving_s.max(gap);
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
        Ok(gaps)
    }

    /// Bridges the `count` standstill gaps: zero speed held from just after the previous sample
    /// to just before the next one (two samples per gap), rows moved back to front in place.
    fn bridge_standstill_gaps(&mut self, count: usize, max_gap_s: f64) {
        let n = self.t.len();
        let total = n + 2 * count;
        self.t.resize(total, f64::NAN);
        self.v.resize(total, f64::NAN);
        if self.has_ele {
            self.ele.resize(total, f32::NAN);
        }
        let mut dst = total;
        for k in (0..n).rev() {
            // Decide before row k moves: rows below k are still in place.
            let bridge = k > 0 && self.standstill_gap(k, max_gap_s);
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
    }
}

/// The gaps of a drive's time base, by kind.
#[derive(Debug, Default)]
struct GapCounts {
    standstill: usize,
    standstill_s: f64,
    moving: usize,
    longest_moving_s: f64,
}

#[cfg(test)]
mod tests;
