//! Reader for Argonne D3 (Downloadable Dynamometer Database) test files.
//!
//! A D3 test file is tab-separated text: one header line of `Name[unit]` columns, then one row
//! per 0.1 s sample from t = -10 s to the end of the test. The columns differ between vehicles
//! and test series, so they are found by name, never by position:
//! - time: the column whose name starts with `time` (unit s or sec),
//! - speed: a column with `speed` or `spd` in its name (a `dyno` one preferred), unit mph, km/h
//!   or m/s,
//! - battery voltage and current: columns naming `batt` and `volt`, or `batt` and `curr` (an
//!   `hv` one preferred), units V and A,
//! - state of charge (optional): `batt` and `soc`, unit %,
//! - phase (optional): `phase` (`Phase_#`), the number of the cycle or bag a sample belongs to,
//! - dyno tractive effort (optional): `tractive` or `effort`, unit N,
//! - a battery energy or power channel (optional): `batt` and `energy` (Wh, kWh, J) or `batt` and
//!   `power` (W, kW), used only to cross-check the V·I integral ([`D3Test::energy_channel`]).
//!
//! Only samples with t >= 0 are kept (the 10 s before the start are the pre-test idle). Battery
//! current follows the D3 convention, positive while the battery is discharged: on the 2013 Leaf
//! tests it is positive while the car accelerates and negative while it brakes. The reader
//! checks the sign on the data and warns when the opposite convention is likely.

use std::path::Path;

use crate::ingest::NEGATIVE_NOISE_KMH;
use crate::error::{Error, Result};
use crate::input_file::read_input_text;
use crate::text::{bounded, quote};
use crate::units::{MPS_PER_KMH, MPS_PER_MPH};

/// One dynamometer test: the measured signals for t >= 0, SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct D3Test {
    /// Test id (the file name's first `_`-separated part, e.g. `61403013`).
    pub id: String,
    /// Cycle label detected from the file name (`UDDS`, `HWFET`, `JC08`, `NEDC`, ...).
    pub cycle: String,
    /// Where the data came from (path as given).
    pub source: String,
    /// Names of the columns used, for the report's provenance.
    pub columns: D3Columns,
    pub time_s: Vec<f64>,
    /// Dyno speed, m/s (small negative noise clamped to 0).
    pub speed_mps: Vec<f64>,
    /// HV battery voltage, V.
    pub voltage_v: Vec<f64>,
    /// HV battery current, A, positive = discharge.
    pub current_a: Vec<f64>,
    /// State of charge at the first sample with a plausible value (0 < SoC <= 100), %.
    pub initial_soc_pct: Option<f64>,
    /// State of charge at each sample, % (empty without the column).
    pub soc_pct: Vec<f64>,
    /// Phase number of each sample (empty without a phase column); see [`assign_phases`].
    pub phase: Vec<u32>,
    /// Measured dyno tractive effort, N (empty without the column).
    pub tractive_n: Vec<f64>,
    /// A battery energy or power channel of the file, for the cross-check against V·I.
    pub energy_channel: Option<EnergyChannel>,
    /// Things the user should know (clamped noise, sign doubts).
    pub warnings: Vec<String>,
}

/// Header names of the columns the reader used.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct D3Columns {
    pub time: String,
    pub speed: String,
    pub voltage: String,
    pub current: String,
    pub soc: Option<String>,
    pub phase: Option<String>,
    pub tractive: Option<String>,
}

/// A battery energy or power channel recorded by the test cell, kept to cross-check ∫V·I dt.
#[derive(Debug, Clone, PartialEq)]
pub struct EnergyChannel {
    /// Header name as in the file.
    pub name: String,
    /// What the channel holds.
    pub kind: ChannelKind,
    /// Values in SI: J for an energy channel (cumulative), W for a power channel.
    pub values: Vec<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChannelKind {
    /// Cumulative energy, J.
    Energy,
    /// Power, W.
    Power,
}

impl EnergyChannel {
    /// The energy the channel says the battery delivered over the samples, J.
    pub fn energy_j(&self, time_s: &[f64]) -> f64 {
        match self.kind {
            ChannelKind::Energy => {
                self.values.last().copied().unwrap_or(0.0) - self.values.first().copied().unwrap_or(0.0)
            }
            ChannelKind::Power => trapezoid(time_s, &self.values),
        }
    }
}

impl D3Test {
    /// A made-up test for unit tests: the traces given, constant voltage and current, no
    /// optional channels (one constructor instead of one struct literal per test module).
    #[cfg(test)]
    pub(crate) fn made_up(time_s: Vec<f64>, speed_mps: Vec<f64>, voltage_v: f64, current_a: f64) -> D3Test {
        let n = time_s.len();
        D3Test {
            id: "1".into(),
            cycle: "X".into(),
            source: "made-up".into(),
            columns: D3Columns {
                time: "t".into(),
                speed: "v".into(),
                voltage: "u".into(),
                current: "i".into(),
                soc: None,
                phase: None,
                tractive: None,
            },
            time_s,
            speed_mps,
            voltage_v: vec![voltage_v; n],
            current_a: vec![current_a; n],
            initial_soc_pct: None,
            soc_pct: Vec::new(),
            phase: Vec::new(),
            tractive_n: Vec::new(),
            energy_channel: None,
            warnings: Vec::new(),
        }
    }

    /// Battery power V·I at each sample, W (positive = discharge).
    pub fn battery_power_w(&self) -> Vec<f64> {
        self.voltage_v.iter().zip(&self.current_a).map(|(v, i)| v * i).collect()
    }

    /// Measured DC energy taken from the battery over the test, J: trapezoid integral of V·I.
    pub fn dc_energy_j(&self) -> f64 {
        trapezoid(&self.time_s, &self.battery_power_w())
    }

    /// Distance driven on the dyno, m (trapezoid integral of the speed).
    pub fn distance_m(&self) -> f64 {
        trapezoid(&self.time_s, &self.speed_mps)
    }

    /// The phase numbers present, in the order they occur (empty without a phase column).
    pub fn phases(&self) -> Vec<u32> {
        let mut out: Vec<u32> = Vec::new();
        for &p in &self.phase {
            if out.last() != Some(&p) && !out.contains(&p) {
                out.push(p);
            }
        }
        out
    }

    /// The test cut to the samples of `phases` (which must follow each other in the file, so the
    /// cut is one stretch of time). The time base is kept, so the cut's samples are the file's.
    pub fn select_phases(&self, phases: &[u32], id: &str, cycle: &str) -> Result<D3Test> {
        if self.phase.is_empty() {
            return Err(Error::input(
                &self.source,
                "line 1",
                format!(
                    "a phase column (Phase_#) to select phases {phases:?} from, found: {}",
                    self.columns.describe()
                ),
            ));
        }
        let present = self.phases();
        for p in phases {
            if !present.contains(p) {
                return Err(Error::input(
                    &self.source,
                    "Phase_#",
                    format!("phase {p}: expected one of the phases in the file ({present:?})"),
                ));
            }
        }
        let keep: Vec<usize> = (0..self.phase.len()).filter(|&k| phases.contains(&self.phase[k])).collect();
        let (first, last) = (keep[0], keep[keep.len() - 1]);
        if keep.len() != last - first + 1 {
            return Err(Error::input(
                &self.source,
                "Phase_#",
                format!("phases {phases:?}: expected phases that follow each other in the file (one stretch of time)"),
            ));
        }
        if keep.len() < 2 {
            return Err(Error::input(&self.source, "Phase_#", format!("phases {phases:?}: at least two samples")));
        }
        let range = first..=last;
        let mut cut = self.clone();
        cut.id = id.to_string();
        cut.cycle = cycle.to_string();
        cut.time_s = self.time_s[range.clone()].to_vec();
        cut.speed_mps = self.speed_mps[range.clone()].to_vec();
        cut.voltage_v = self.voltage_v[range.clone()].to_vec();
        cut.current_a = self.current_a[range.clone()].to_vec();
        cut.phase = self.phase[range.clone()].to_vec();
        if !self.tractive_n.is_empty() {
            cut.tractive_n = self.tractive_n[range.clone()].to_vec();
        }
        if let Some(channel) = &mut cut.energy_channel {
            channel.values = channel.values[range.clone()].to_vec();
        }
        if !self.soc_pct.is_empty() {
            cut.soc_pct = self.soc_pct[range].to_vec();
            cut.initial_soc_pct = cut.soc_pct.iter().copied().find(|s| *s > 0.0 && *s <= 100.0);
        }
        Ok(cut)
    }
}

impl D3Columns {
    /// The columns used, for messages.
    pub fn describe(&self) -> String {
        let mut names = vec![self.time.clone(), self.speed.clone(), self.voltage.clone(), self.current.clone()];
        names.extend(self.soc.iter().cloned());
        names.extend(self.phase.iter().cloned());
        names.extend(self.tractive.iter().cloned());
        crate::text::list(&names, ", ")
    }
}

/// Phase number per sample from the raw `Phase_#` values. D3 files are resampled, so a sample
/// at a phase change can hold an in-between value (0.723 between phase 0 and 1, 0.555 between 2
/// and 0); such a sample joins whichever neighbouring whole phase its value is closer to.
pub fn assign_phases(raw: &[f64]) -> Vec<u32> {
    let whole = |v: f64| (v - v.round()).abs() < 1e-6 && v >= 0.0;
    let mut out = vec![0u32; raw.len()];
    let mut previous: Option<f64> = None;
    for k in 0..raw.len() {
        let v = raw[k];
        if whole(v) {
            out[k] = v.round() as u32;
            previous = Some(v.round());
            continue;
        }
        let next = raw[k + 1..].iter().copied().find(|&x| whole(x)).map(f64::round);
        let candidates = [previous, next];
        let best = candidates
            .iter()
            .flatten()
            .copied()
            .min_by(|a, b| (v - a).abs().total_cmp(&(v - b).abs()))
            .unwrap_or(v.round().max(0.0));
        out[k] = best as u32;
    }
    out
}

/// Trapezoid integral of `y` over `x` (both the same length), in units of y·x.
pub fn trapezoid(x: &[f64], y: &[f64]) -> f64 {
    x.windows(2).zip(y.windows(2)).map(|(xs, ys)| 0.5 * (ys[0] + ys[1]) * (xs[1] - xs[0])).sum()
}

/// Splits a D3 file name `<id>_<cycle>_test_data.txt` into id and a cycle label. Names that do
/// not follow the pattern give the whole stem as id and `unknown` as cycle.
pub fn id_and_cycle_from_file_name(file_name: &str) -> (String, String) {
    let stem = file_name.rsplit_once('.').map(|(stem, _)| stem).unwrap_or(file_name);
    let lower = stem.to_ascii_lowercase();
    // As downloaded from D3: `<id> Test Data.txt` (or `<id>_Data.txt`): an id, no cycle.
    for suffix in [" test data", " test_data", "_data", " data"] {
        if let Some(body) = lower.strip_suffix(suffix)
            && !body.is_empty()
            && !body.contains(['_', ' '])
            && suffix != "_test_data"
        {
            return (stem[..body.len()].to_string(), "unknown".to_string());
        }
    }
    let Some(body) = lower.strip_suffix("_test_data") else {
        return (stem.to_string(), "unknown".to_string());
    };
    match body.split_once('_') {
        Some((id, cycle)) if !id.is_empty() && !cycle.is_empty() => (stem[..id.len()].to_string(), cycle_label(cycle)),
        _ => (stem.to_string(), "unknown".to_string()),
    }
}

/// Normalised label of a cycle token from a file name (`hwy` and `hwfet` are both HWFET).
pub fn cycle_label(token: &str) -> String {
    match token.to_ascii_lowercase().replace(['-', '_', ' '], "").as_str() {
        "udds" | "ftp72" | "la4" => "UDDS".to_string(),
        "hwy" | "hwfet" | "hfet" | "highway" => "HWFET".to_string(),
        "jc08" | "jc08mode" => "JC08".to_string(),
        "nedc" | "nefz" => "NEDC".to_string(),
        "us06" => "US06".to_string(),
        "wltc" | "wltp" | "wltc3" | "wltc3b" => "WLTC".to_string(),
        other => other.to_ascii_uppercase(),
    }
}

/// Reads a D3 test file; the cycle and id come from the file name. The header line is bounded
/// before it is split, and every speed is checked against its plausibility bound
/// ([`check_plausible`]).
pub fn read_d3_file(path: &Path) -> Result<D3Test> {
    let text = read_input_text(path)?;
    let source = path.display().to_string();
    let header_length = text.find('\n').unwrap_or(text.len());
    crate::limits::check_header_line(header_length, &source)?;
    let file_name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let (id, cycle) = id_and_cycle_from_file_name(&file_name);
    let test = parse_d3(&text, &source, &id, &cycle)?;
    check_plausible(&test, &source)?;
    Ok(test)
}

/// Refuses a test whose speed leaves [`crate::limits::SPEED_KMH`] (a dyno speed of 1e308 would
/// be fitted and give NaN or inf in `validation.csv`), naming the sample.
pub fn check_plausible(test: &D3Test, source: &str) -> Result<()> {
    match test.speed_mps.iter().position(|&v| v > crate::limits::MAX_SPEED_MPS) {
        Some(k) => crate::limits::SPEED_KMH.check(
            test.speed_mps[k] * 3.6,
            source,
            format!("sample {} (t = {} s) speed", k + 1, crate::error::number_text(test.time_s[k])),
        ),
        None => Ok(()),
    }
}

/// A header entry split into its lower-case name (non-alphanumerics as `_`) and unit.
struct HeaderName {
    name: String,
    unit: String,
}

fn split_header(raw: &str) -> HeaderName {
    let raw = raw.trim();
    let (name, unit) = match raw.split_once('[') {
        Some((name, rest)) => (name, rest.trim_end_matches(']')),
        None => match raw.split_once('(') {
            Some((name, rest)) => (name, rest.trim_end_matches(')')),
            None => (raw, ""),
        },
    };
    let name =
        name.trim().chars().map(|c| if c.is_ascii_alphanumeric() { c.to_ascii_lowercase() } else { '_' }).collect();
    HeaderName { name, unit: unit.trim().to_ascii_lowercase() }
}

/// Finds the column whose name satisfies `matches`; among several, the first one that also
/// satisfies `preferred`, else the first.
fn find_column(
    headers: &[HeaderName],
    matches: impl Fn(&str) -> bool,
    preferred: impl Fn(&str) -> bool,
) -> Option<usize> {
    let candidates: Vec<usize> = (0..headers.len()).filter(|&k| matches(&headers[k].name)).collect();
    candidates.iter().copied().find(|&k| preferred(&headers[k].name)).or_else(|| candidates.first().copied())
}

/// Factor from the speed column's unit to m/s.
fn speed_factor(unit: &str) -> Option<f64> {
    match unit.replace(' ', "").as_str() {
        "mph" | "mi/h" => Some(MPS_PER_MPH),
        "km/h" | "kmh" | "kph" | "km/hr" => Some(MPS_PER_KMH),
        "m/s" | "mps" => Some(1.0),
        _ => None,
    }
}

/// Factor from an energy channel's unit to J.
fn energy_factor(unit: &str) -> Option<f64> {
    match unit {
        "wh" => Some(3600.0),
        "kwh" => Some(3.6e6),
        "j" => Some(1.0),
        "kj" => Some(1e3),
        _ => None,
    }
}

/// Factor from a power channel's unit to W.
fn power_factor(unit: &str) -> Option<f64> {
    match unit {
        "w" => Some(1.0),
        "kw" => Some(1e3),
        _ => None,
    }
}

/// Largest battery voltage and current magnitude a D3 test may show (traction batteries run
/// at up to about 900 V and some hundred amperes; beyond this a channel is broken).
pub const MAX_ABS_VOLTAGE_V: f64 = crate::limits::BATTERY_VOLTAGE_V.max;
pub const MAX_ABS_CURRENT_A: f64 = crate::limits::BATTERY_CURRENT_A.max;

/// Where a D3 file's channels are, read from its header line.
struct D3Layout {
    raw_headers: Vec<String>,
    time_col: usize,
    speed_col: usize,
    speed_to_mps: f64,
    voltage_col: usize,
    current_col: usize,
    soc_col: Option<usize>,
    phase_col: Option<usize>,
    tractive_col: Option<usize>,
    /// An energy channel (cumulative) or, failing that, a power channel, with its factor to SI.
    energy_col: Option<(usize, ChannelKind, f64)>,
    /// Fields a row needs at least.
    needed: usize,
}

impl D3Layout {
    /// The channels by name (`Dyno_Speed[mph]`, `HV_Battery_Voltage[V]`, ...) with their units
    /// checked; errors name the header.
    fn from_header(header: &[&str], source: &str) -> Result<D3Layout> {
        let headers: Vec<HeaderName> = header.iter().map(|h| split_header(h)).collect();
        let missing = |what: &str| {
            Error::input(
                source,
                "line 1",
                format!("a tab-separated header with a {what} column, found: {}", crate::text::list(header, ", ")),
            )
        };
        let time_col = find_column(&headers, |n| n.starts_with("time"), |_| true).ok_or_else(|| missing("time"))?;
        let speed_col = find_column(&headers, |n| n.contains("speed") || n.contains("spd"), |n| n.contains("dyno"))
            .ok_or_else(|| missing("speed (e.g. Dyno_Speed[mph])"))?;
        let is_battery = |n: &str| n.contains("batt") || n.starts_with("ess_") || n.contains("_ess_");
        let battery = |what: &str| find_column(&headers, |n| is_battery(n) && n.contains(what), |n| n.contains("hv"));
        let voltage_col = battery("volt").ok_or_else(|| missing("battery voltage (e.g. HV_Battery_Voltage[V])"))?;
        let current_col = battery("curr").ok_or_else(|| missing("battery current (e.g. HV_Battery_Current[A])"))?;
        let tractive_col =
            find_column(&headers, |n| n.contains("tractive") || n.contains("effort"), |n| n.contains("dyno"))
                .filter(|&c| headers[c].unit == "n");
        let energy_col = battery("energy")
            .and_then(|c| energy_factor(&headers[c].unit).map(|f| (c, ChannelKind::Energy, f)))
            .or_else(|| {
                battery("power").and_then(|c| power_factor(&headers[c].unit).map(|f| (c, ChannelKind::Power, f)))
            });
        let speed_unit = &headers[speed_col].unit;
        let Some(speed_to_mps) = speed_factor(speed_unit) else {
            return Err(Error::input(
                source,
                "line 1",
                format!("speed column {} in [mph], [km/h] or [m/s], found [{speed_unit}]", header[speed_col]),
            ));
        };
        for (col, wanted) in
            [(time_col, &["s", "sec", "secs", "seconds"][..]), (voltage_col, &["v"][..]), (current_col, &["a"][..])]
        {
            if !wanted.contains(&headers[col].unit.as_str()) {
                return Err(Error::input(
                    source,
                    "line 1",
                    format!("column {} in [{}], found [{}]", header[col], wanted[0].to_uppercase(), headers[col].unit),
                ));
            }
        }
        let mut layout = D3Layout {
            raw_headers: header.iter().map(|h| h.to_string()).collect(),
            time_col,
            speed_col,
            speed_to_mps,
            voltage_col,
            current_col,
            soc_col: battery("soc"),
            phase_col: find_column(&headers, |n| n.starts_with("phase"), |_| true),
            tractive_col,
            energy_col,
            needed: 0,
        };
        layout.needed = [time_col, speed_col, voltage_col, current_col]
            .into_iter()
            .chain(layout.soc_col)
            .chain(layout.phase_col)
            .chain(tractive_col)
            .chain(energy_col.map(|(c, _, _)| c))
            .max()
            .unwrap_or(0)
            + 1;
        Ok(layout)
    }

    /// A test with no samples yet, naming the columns it reads.
    fn empty_test(&self, id: &str, cycle: &str, source: &str) -> D3Test {
        let name = |c: usize| self.raw_headers[c].clone();
        D3Test {
            id: id.to_string(),
            cycle: cycle.to_string(),
            source: source.to_string(),
            columns: D3Columns {
                time: name(self.time_col),
                speed: name(self.speed_col),
                voltage: name(self.voltage_col),
                current: name(self.current_col),
                soc: self.soc_col.map(name),
                phase: self.phase_col.map(name),
                tractive: self.tractive_col.map(name),
            },
            time_s: Vec::new(),
            speed_mps: Vec::new(),
            voltage_v: Vec::new(),
            current_a: Vec::new(),
            initial_soc_pct: None,
            soc_pct: Vec::new(),
            phase: Vec::new(),
            tractive_n: Vec::new(),
            energy_channel: self.energy_col.map(|(c, kind, _)| EnergyChannel {
                name: name(c),
                kind,
                values: Vec::new(),
            }),
            warnings: Vec::new(),
        }
    }
}

/// What the row loop counts beside the samples.
#[derive(Default)]
struct RowCounts {
    raw_phase: Vec<f64>,
    clamped: usize,
    most_negative_mps: f64,
}

/// Parses D3 text (tab-separated, one header line); `source` names it in errors, `id` and
/// `cycle` label the test. Rows are read by the `csv` crate (tab delimiter, no quoting, cells
/// trimmed) with their line numbers.
pub fn parse_d3(text: &str, source: &str, id: &str, cycle: &str) -> Result<D3Test> {
    let mut reader = csv::ReaderBuilder::new()
        .delimiter(b'\t')
        .has_headers(false)
        .flexible(true)
        .quoting(false)
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let mut records = reader.records();
    let record_error = |err: csv::Error| {
        let line = err.position().map(|p| p.line()).unwrap_or(0);
        Error::input(source, format!("line {line}"), format!("cannot read the row ({err})"))
    };
    let header = match records.next() {
        Some(record) => record.map_err(record_error)?,
        None => {
            return Err(Error::input(
                source,
                "line 1",
                "a tab-separated header line (Time[sec], Dyno_Speed[mph], ...)",
            ));
        }
    };
    let layout = D3Layout::from_header(&header.iter().collect::<Vec<_>>(), source)?;
    let mut test = layout.empty_test(id, cycle, source);
    let mut counts = RowCounts::default();
    for record in records {
        let record = record.map_err(record_error)?;
        if record.iter().all(str::is_empty) {
            continue;
        }
        let line_no = record.position().map(|p| p.line() as usize).unwrap_or(0);
        read_row(&layout, &record, line_no, source, &mut test, &mut counts)?;
    }
    finish_test(test, &layout, counts, source)
}

/// One row into the test's columns: time (negative times skipped, then strictly increasing),
/// speed (small negative noise clamped), voltage and current within their bounds, the optional
/// channels.
fn read_row(
    layout: &D3Layout,
    fields: &csv::StringRecord,
    line_no: usize,
    source: &str,
    test: &mut D3Test,
    counts: &mut RowCounts,
) -> Result<()> {
    let headers = &layout.raw_headers;
    if fields.len() < layout.needed {
        return Err(Error::input(
            source,
            format!("line {line_no}"),
            format!("{} tab-separated fields or more, found {}", layout.needed, fields.len()),
        ));
    }
    let number = |col: usize| -> Result<f64> {
        let text = &fields[col];
        match text.parse::<f64>() {
            Ok(value) if value.is_finite() => Ok(value),
            _ => Err(Error::input(
                source,
                format!("line {line_no}"),
                format!("{} = {}: expected a finite number", bounded(&headers[col], 80), quote(text)),
            )),
        }
    };
    let t = number(layout.time_col)?;
    if t < 0.0 {
        return Ok(());
    }
    if let Some(&previous) = test.time_s.last()
        && t <= previous
    {
        return Err(Error::input(
            source,
            format!("line {line_no}"),
            format!("{} = {t} after {previous}: expected strictly increasing time", headers[layout.time_col]),
        ));
    }
    let mut speed = number(layout.speed_col)? * layout.speed_to_mps;
    if speed < 0.0 {
        if speed < NEGATIVE_NOISE_KMH * MPS_PER_KMH {
            return Err(Error::input(
                source,
                format!("line {line_no}"),
                format!(
                    "{} = {}: expected a speed >= 0 (noise down to {NEGATIVE_NOISE_KMH} km/h is clamped)",
                    headers[layout.speed_col],
                    quote(&fields[layout.speed_col])
                ),
            ));
        }
        counts.clamped += 1;
        counts.most_negative_mps = counts.most_negative_mps.min(speed);
        speed = 0.0;
    }
    test.time_s.push(t);
    test.speed_mps.push(speed);
    let voltage = number(layout.voltage_col)?;
    let current = number(layout.current_col)?;
    // Within what a traction battery can show, so that V x I and its integral stay finite.
    for (value, col, limit, unit) in
        [(voltage, layout.voltage_col, MAX_ABS_VOLTAGE_V, "V"), (current, layout.current_col, MAX_ABS_CURRENT_A, "A")]
    {
        if value.abs() > limit {
            return Err(Error::input(
                source,
                format!("line {line_no}"),
                format!("{} = {}: expected at most {limit} {unit} in magnitude", headers[col], quote(&fields[col])),
            ));
        }
    }
    test.voltage_v.push(voltage);
    test.current_a.push(current);
    if let Some(col) = layout.soc_col {
        let soc = number(col)?;
        if test.initial_soc_pct.is_none() && soc > 0.0 && soc <= 100.0 {
            test.initial_soc_pct = Some(soc);
        }
        test.soc_pct.push(soc);
    }
    if let Some(col) = layout.phase_col {
        counts.raw_phase.push(number(col)?);
    }
    if let Some(col) = layout.tractive_col {
        test.tractive_n.push(number(col)?);
    }
    if let (Some((col, _, factor)), Some(channel)) = (layout.energy_col, test.energy_channel.as_mut()) {
        channel.values.push(number(col)? * factor);
    }
    Ok(())
}

/// Phases assigned, the whole test checked (two samples, a battery that delivers energy), and
/// the warnings of the row loop and of the current's sign added.
fn finish_test(mut test: D3Test, layout: &D3Layout, counts: RowCounts, source: &str) -> Result<D3Test> {
    test.phase = assign_phases(&counts.raw_phase);
    if test.time_s.len() < 2 {
        return Err(Error::input(source, "", "at least two samples with time >= 0"));
    }
    // A test whose battery never delivers energy has no measured value to compare with (the
    // error in % would be infinite): refused, not reported as inf.
    if test.current_a.iter().all(|&i| i == 0.0) || !test.dc_energy_j().is_finite() {
        return Err(Error::input(
            source,
            &layout.raw_headers[layout.current_col],
            "a battery current that is not zero throughout (the measured DC energy is 0: nothing to validate)",
        ));
    }
    if counts.clamped > 0 {
        test.warnings.push(format!(
            "{source}: {} negative speed samples (down to {:.3} km/h) clamped to 0",
            counts.clamped,
            counts.most_negative_mps / MPS_PER_KMH
        ));
    }
    if let Some(warning) = sign_warning(&test) {
        test.warnings.push(warning);
    }
    Ok(test)
}

/// Checks the current sign on the data: while the car accelerates hard, the battery must be
/// discharged (V·I > 0 with the D3 convention). Returns a warning when the data says otherwise.
fn sign_warning(test: &D3Test) -> Option<String> {
    let mut accelerating_j = 0.0;
    let mut samples = 0usize;
    for k in 1..test.time_s.len() {
        let dt = test.time_s[k] - test.time_s[k - 1];
        let accel = (test.speed_mps[k] - test.speed_mps[k - 1]) / dt;
        if accel > 0.5 && test.speed_mps[k] > 2.0 {
            accelerating_j += test.voltage_v[k] * test.current_a[k] * dt;
            samples += 1;
        }
    }
    (samples > 10 && accelerating_j < 0.0).then(|| {
        format!(
            "{}: battery power V*I is negative while accelerating: the current column {} seems to count charging as positive (D3 counts discharge as positive)",
            test.source, test.columns.current
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str =
        "Time[sec]\tDyno_Speed[mph]\tPhase_#\tHV_Battery_Current[A]\tHV_Battery_Voltage[V]\tHV_Battery_SOC[%]";

    fn parse(rows: &[&str]) -> Result<D3Test> {
        let mut text = String::from(HEADER);
        for row in rows {
            text.push('\n');
            text.push_str(row);
        }
        parse_d3(&text, "t.txt", "1", "UDDS")
    }

    #[test]
    fn file_names_give_id_and_cycle() {
        assert_eq!(id_and_cycle_from_file_name("61403018_hwy_test_data.txt"), ("61403018".into(), "HWFET".into()));
        assert_eq!(id_and_cycle_from_file_name("61403100_jc08_test_data.txt"), ("61403100".into(), "JC08".into()));
        assert_eq!(id_and_cycle_from_file_name("7_us06_Test_Data.TXT"), ("7".into(), "US06".into()));
        assert_eq!(id_and_cycle_from_file_name("99_fancy_test_data.txt"), ("99".into(), "FANCY".into()));
        assert_eq!(id_and_cycle_from_file_name("data.txt"), ("data".into(), "unknown".into()));
        assert_eq!(id_and_cycle_from_file_name("61403102 Test Data.txt"), ("61403102".into(), "unknown".into()));
        assert_eq!(id_and_cycle_from_file_name("61203012_Data.txt"), ("61203012".into(), "unknown".into()));
    }

    #[test]
    fn keeps_t_ge_0_and_converts_units() {
        let test = parse(&[
            "-0.100\t0.000\t0\t1.0\t380.0\t0.000",
            "-0.000\t10.000\t0\t2.0\t380.0\t79.9",
            "0.100\t-0.050\t0\t-2.0\t390.0\t79.8",
        ])
        .unwrap();
        assert_eq!(test.time_s.len(), 2);
        assert!((test.speed_mps[0] - 4.4704).abs() < 1e-12);
        assert_eq!(test.speed_mps[1], 0.0);
        assert_eq!(test.warnings.len(), 1, "{:?}", test.warnings);
        assert_eq!(test.initial_soc_pct, Some(79.9));
        // 0.1 s x (760 W + -780 W) / 2 = -1 J.
        assert!((test.dc_energy_j() - -1.0).abs() < 1e-9, "{}", test.dc_energy_j());
    }

    #[test]
    fn bad_input_names_line_and_column() {
        let err = parse(&["0.0\t1.0\t0\t1.0\t380.0\t80", "0.1\tabc\t0\t1.0\t380.0\t80"]).unwrap_err().to_string();
        assert!(err.contains("t.txt") && err.contains("line 3") && err.contains("Dyno_Speed[mph]"), "{err}");
        let err = parse(&["0.0\t1.0\t0\t1.0"]).unwrap_err().to_string();
        assert!(err.contains("line 2") && err.contains("fields"), "{err}");
        let err = parse(&["0.1\t1.0\t0\t1.0\t380.0\t80", "0.1\t1.0\t0\t1.0\t380.0\t80"]).unwrap_err().to_string();
        assert!(err.contains("line 3") && err.contains("increasing"), "{err}");
        let err = parse_d3("Time[sec]\tSpeed[mph]\tVolts[V]\n0\t0\t0\n", "h.txt", "1", "X").unwrap_err().to_string();
        assert!(err.contains("h.txt") && err.contains("line 1") && err.contains("battery voltage"), "{err}");
        let err = parse_d3("Time[sec]\tDyno_Speed[furlong]\tBatt_Volt[V]\tBatt_Curr[A]\n", "u.txt", "1", "X")
            .unwrap_err()
            .to_string();
        assert!(err.contains("[furlong]"), "{err}");
    }

    #[test]
    fn trapezoid_matches_hand_calculation() {
        // Triangle 0..2 s peaking at 10: area 10.
        assert!((trapezoid(&[0.0, 1.0, 2.0], &[0.0, 10.0, 0.0]) - 10.0).abs() < 1e-12);
    }

    #[test]
    fn zero_current_and_huge_voltage_are_refused() {
        let header = "Time[s]\tDyno_Speed[mph]\tBattery_Voltage[V]\tBattery_Current[A]\n";
        let zero: String = (0..20).map(|k| format!("{k}\t{}\t360\t0\n", k % 5)).collect();
        let err = parse_d3(&format!("{header}{zero}"), "z.txt", "1", "UDDS").unwrap_err().to_string();
        assert!(err.contains("measured DC energy is 0"), "{err}");
        let huge: String = (0..20).map(|k| format!("{k}\t{}\t1e300\t10\n", k % 5)).collect();
        let err = parse_d3(&format!("{header}{huge}"), "h.txt", "1", "UDDS").unwrap_err().to_string();
        assert!(err.contains("at most 2000 V"), "{err}");
    }
}
