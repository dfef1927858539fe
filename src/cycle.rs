//! Drive cycles: a target speed over time, optionally with grade over distance.
//!
//! A [`Cycle`] is what every model drives. Standard cycles come from `time_s,speed_kmh` CSV
//! files or are built in (NEDC from its regulatory definition); routes and measured drives are
//! turned into cycles by the `route` and `profile` stages. Models resample the trace to their
//! uniform step (0.1 s, thesis section 3.1) by linear interpolation.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::error::{Error, Result};
use crate::ingest::DriveColumns;
use crate::text::quote;
use crate::units::{kmh_to_mps, mps_to_kmh};

/// Speed below which a sample counts as standing still, km/h (as in the reference data's key
/// figures: an interval is idle when both ends are below it).
pub const IDLE_SPEED_KMH: f64 = 0.1;

/// Simulation time step used by the thesis, s (section 3.1): the step cycles and profiles are
/// resampled to for the models.
pub const DEFAULT_STEP_S: f64 = 0.1;

/// Where a drive came from; decides the default scenario (test cycle or real drive).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum DriveKind {
    /// A standardised test cycle (NEDC, JC08, ...): test-cycle auxiliary loads.
    StandardCycle,
    /// A synthetic drive built from a GPS route and street classes.
    SyntheticRoute,
    /// A measured real-world drive.
    MeasuredDrive,
}

impl DriveKind {
    /// Real drives get real-drive auxiliary loads and the automatic switch to hybrid.
    pub fn is_real_drive(self) -> bool {
        !matches!(self, DriveKind::StandardCycle)
    }
}

/// Road grade sin(α) as a function of travelled distance (input of thesis Eq. 8).
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct GradeProfile {
    /// Distance from the start, m, strictly increasing.
    pub distance_m: Vec<f64>,
    /// sin(α) at each distance, dimensionless (positive uphill).
    pub grade: Vec<f64>,
}

impl GradeProfile {
    /// Linear interpolation at `distance_m`, clamped at both ends (a search; for the model's
    /// hot loop use [`UniformGrade`]).
    pub fn at(&self, distance_m: f64) -> f64 {
        interpolate_clamped(&self.distance_m, &self.grade, distance_m)
    }

    /// The profile on a uniform distance grid, so that a lookup is an index computation. A
    /// profile whose nodes are already evenly spaced from 0 (routes and measured drives: the
    /// 5 m grid of `route::clean_elevation`) is used as it is, exactly and without a finer
    /// copy (a 14,000 km drive would need 14 million nodes at 1 m); its last interval may be
    /// shorter and is then read as a full one (the last few metres of a drive). Any other
    /// profile is resampled every `step_m`.
    pub fn uniform(&self, step_m: f64) -> UniformGrade {
        if let Some(spacing) = self.even_spacing_m() {
            let mut values = self.grade.clone();
            if values.len() < 2 {
                values.push(values.first().copied().unwrap_or(0.0));
            }
            return UniformGrade { inv_step_per_m: 1.0 / spacing, values };
        }
        let Some(&end) = self.distance_m.last() else {
            return UniformGrade::flat();
        };
        let n = (end / step_m).ceil() as usize + 2;
        let mut values = Vec::with_capacity(n);
        let mut cursor = 0;
        for k in 0..n {
            let d = k as f64 * step_m;
            while cursor + 1 < self.distance_m.len() && self.distance_m[cursor + 1] < d {
                cursor += 1;
            }
            values.push(interpolate_from(&self.distance_m, &self.grade, cursor, d));
        }
        UniformGrade { inv_step_per_m: 1.0 / step_m, values }
    }
}

impl GradeProfile {
    /// The node spacing of [`GradeProfile::uniform`]'s grid: the profile's own when it is
    /// evenly spaced, else `fallback_m` (for the size checks of `limits`).
    pub fn lookup_step_m(&self, fallback_m: f64) -> f64 {
        self.even_spacing_m().unwrap_or(fallback_m)
    }

    /// The spacing h when the nodes are 0, h, 2h, ... (to 1e-9 h), the last one at most h
    /// after the one before it.
    fn even_spacing_m(&self) -> Option<f64> {
        let d = &self.distance_m;
        let n = d.len();
        if n < 3 || d[0] != 0.0 || self.grade.len() != n {
            return None;
        }
        let h = d[1];
        if !(h.is_finite() && h > 0.0) {
            return None;
        }
        let tolerance = 1e-9 * h;
        let even = (1..n - 1).all(|k| (d[k] - k as f64 * h).abs() <= tolerance);
        let last = d[n - 1] - d[n - 2];
        (even && last > 0.0 && last <= h + tolerance).then_some(h)
    }
}

/// Grade on a uniform distance grid; constant beyond the last node.
#[derive(Debug, Clone, PartialEq)]
pub struct UniformGrade {
    inv_step_per_m: f64,
    values: Vec<f64>,
}

impl UniformGrade {
    /// A flat road.
    pub fn flat() -> Self {
        UniformGrade { inv_step_per_m: 1.0, values: vec![0.0, 0.0] }
    }

    /// sin(α) at `distance_m` (linear between nodes, no division, no search).
    #[inline(always)]
    pub fn at(&self, distance_m: f64) -> f64 {
        let x = distance_m.max(0.0) * self.inv_step_per_m;
        let last = self.values.len() - 2;
        let idx = (x as usize).min(last);
        let frac = (x - idx as f64).min(1.0);
        let a = self.values[idx];
        let b = self.values[idx + 1];
        a + (b - a) * frac
    }
}

/// Linear interpolation in a sorted table, clamped at the ends.
pub fn interpolate_clamped(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    match xs.len() {
        0 => 0.0,
        1 => ys[0],
        _ => {
            let idx = xs.partition_point(|&v| v <= x).saturating_sub(1);
            interpolate_from(xs, ys, idx, x)
        }
    }
}

fn interpolate_from(xs: &[f64], ys: &[f64], idx: usize, x: f64) -> f64 {
    if xs.is_empty() {
        return 0.0;
    }
    if x <= xs[0] {
        return ys[0];
    }
    if idx + 1 >= xs.len() {
        return ys[xs.len() - 1];
    }
    let (x0, x1) = (xs[idx], xs[idx + 1]);
    let span = x1 - x0;
    if span <= 0.0 {
        return ys[idx + 1];
    }
    let frac = ((x - x0) / span).clamp(0.0, 1.0);
    ys[idx] + (ys[idx + 1] - ys[idx]) * frac
}

/// Key data of a speed trace, thesis Tables 7-10 layout.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct KeyData {
    pub duration_s: f64,
    pub distance_m: f64,
    pub max_speed_kmh: f64,
    pub avg_speed_kmh: f64,
    /// Share of time standing still, 0..1.
    pub idle_share: f64,
}

/// A target speed over time, with optional grade over distance.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cycle {
    /// Short name (`nedc`, `jc08`, file stem).
    pub name: String,
    /// Where it came from (`built-in`, a path).
    pub source: String,
    pub kind: DriveKind,
    /// Sample times, s, strictly increasing.
    pub time_s: Vec<f64>,
    /// Target speed at each sample, m/s, >= 0.
    pub speed_mps: Vec<f64>,
    /// Grade over travelled distance; `None` is a flat road.
    pub grade: Option<GradeProfile>,
    /// Things the user should know (clamped noise, skipped rows); printed on stderr.
    pub warnings: Vec<String>,
}

impl Cycle {
    /// Builds a cycle, checking that times increase strictly and speeds are finite and >= 0.
    pub fn new(
        name: impl Into<String>,
        source: impl Into<String>,
        kind: DriveKind,
        time_s: Vec<f64>,
        speed_mps: Vec<f64>,
    ) -> Result<Cycle> {
        let name = name.into();
        let source = source.into();
        if time_s.len() != speed_mps.len() {
            return Err(Error::input(&source, "", "time and speed columns of equal length"));
        }
        if time_s.len() < 2 {
            return Err(Error::input(&source, "", "at least two samples"));
        }
        for k in 0..time_s.len() {
            if !time_s[k].is_finite() || !speed_mps[k].is_finite() || speed_mps[k] < 0.0 {
                return Err(Error::input(&source, format!("sample {}", k + 1), "finite time and speed >= 0"));
            }
            if speed_mps[k] > crate::limits::MAX_SPEED_MPS {
                crate::limits::SPEED_KMH.check(speed_mps[k] * 3.6, &source, format!("sample {} speed", k + 1))?;
            }
            if k > 0 && time_s[k] <= time_s[k - 1] {
                return Err(Error::input(
                    &source,
                    format!("sample {}", k + 1),
                    format!("time {} s after {} s: expected strictly increasing time", time_s[k], time_s[k - 1]),
                ));
            }
        }
        // Stated size limits (limits.rs): a span the models could not allocate is bad input.
        crate::limits::check_points(time_s.len(), &source)?;
        crate::limits::check_drive_duration(time_s[time_s.len() - 1] - time_s[0], &source)?;
        Ok(Cycle { name, source, kind, time_s, speed_mps, grade: None, warnings: Vec::new() })
    }

    /// The same cycle with a grade profile.
    pub fn with_grade(mut self, grade: GradeProfile) -> Cycle {
        self.grade = Some(grade);
        self
    }

    /// Duration, s.
    pub fn duration_s(&self) -> f64 {
        self.time_s[self.time_s.len() - 1] - self.time_s[0]
    }

    /// Key data (Tables 7-10): distance by the trapezoid rule, idle share as the time share of
    /// intervals whose both end samples are below 0.1 km/h.
    pub fn key_data(&self) -> KeyData {
        key_data_of(&self.time_s, &self.speed_mps)
    }

    /// Target speed at a uniform step `dt_s` from the first sample to the last, m/s
    /// (linear interpolation, thesis section 3.2.1).
    pub fn resample(&self, dt_s: f64) -> Vec<f64> {
        let t0 = self.time_s[0];
        let n = (self.duration_s() / dt_s + 1e-9).floor() as usize + 1;
        let mut out = Vec::with_capacity(n);
        let (xs, ys) = (&self.time_s, &self.speed_mps);
        // Segment by segment: the slope is computed once per input interval, each step is
        // one multiply-add (times increase strictly, see `Cycle::new`).
        let mut k = 0usize;
        for seg in 0..xs.len() - 1 {
            let (x0, x1, y0) = (xs[seg], xs[seg + 1], ys[seg]);
            let slope = (ys[seg + 1] - y0) / (x1 - x0);
            while k < n {
                let t = t0 + k as f64 * dt_s;
                if t > x1 {
                    break;
                }
                // Same value as the linear interpolation within [x0, x1] (clamped at x0).
                out.push(if t <= x0 { y0 } else { y0 + slope * (t - x0) });
                k += 1;
            }
        }
        // Steps past the last sample (round-off) hold its value.
        out.resize(n, ys[ys.len() - 1]);
        out
    }

    /// Reads a cycle or trace from CSV through the one time/speed reader of the project
    /// ([`crate::ingest::drive`], issue 20): the same columns, units, separators, sorting,
    /// duplicate and gap rules as every measured drive, whatever the other columns. The only
    /// difference is the kind's: a standard cycle's rows are the schedule's breakpoints, so a
    /// gap while moving is the schedule's straight line ([`DriveColumns::for_kind`]).
    /// Errors name the line.
    pub fn from_csv_path(path: &Path, kind: DriveKind) -> Result<Cycle> {
        let drive = crate::ingest::drive::load_csv(path, &DriveColumns::for_kind(kind == DriveKind::StandardCycle))?;
        Cycle::from_trace(drive, kind)
    }

    /// Parses CSV text as [`Cycle::from_csv_path`] does; `source` names it in errors.
    pub fn from_csv_bytes(bytes: &[u8], name: &str, source: &str, kind: DriveKind) -> Result<Cycle> {
        let columns = DriveColumns::for_kind(kind == DriveKind::StandardCycle);
        let drive = crate::ingest::drive::from_csv_reader(bytes, bytes.len() as u64, name, source, &columns)?;
        Cycle::from_trace(drive, kind)
    }

    /// The time and speed of a read trace as a cycle (position and elevation columns are the
    /// drive layer's business: a cycle by file is flat).
    fn from_trace(drive: crate::ingest::MeasuredDrive, kind: DriveKind) -> Result<Cycle> {
        let crate::ingest::MeasuredDrive { name, source, time_s, speed_mps, warnings, .. } = drive;
        let mut cycle = Cycle::new(name, source, kind, time_s, speed_mps)?;
        crate::limits::check_moves(&cycle.time_s, &cycle.speed_mps, &cycle.source)?;
        cycle.warnings = warnings;
        Ok(cycle)
    }

    /// NEDC (4 x ECE-15 + EUDC, 1180 s) built from its regulatory definition (UNECE R83
    /// Annex 4a, elementary urban cycle and extra-urban cycle operation tables), 1 Hz.
    pub fn nedc() -> Cycle {
        // (duration s, speed at the end of the operation km/h); each operation ramps linearly
        // from the previous end speed. Gear-change operations keep or lose speed as in R83.
        const ECE15: &[(f64, f64)] = &[
            (11.0, 0.0),
            (4.0, 15.0),
            (8.0, 15.0),
            (2.0, 10.0),
            (3.0, 0.0),
            (21.0, 0.0),
            (5.0, 15.0),
            (2.0, 15.0),
            (5.0, 32.0),
            (24.0, 32.0),
            (8.0, 10.0),
            (3.0, 0.0),
            (21.0, 0.0),
            (5.0, 15.0),
            (2.0, 15.0),
            (9.0, 35.0),
            (2.0, 35.0),
            (8.0, 50.0),
            (12.0, 50.0),
            (8.0, 35.0),
            (13.0, 35.0),
            (2.0, 32.0),
            (7.0, 10.0),
            (3.0, 0.0),
            (7.0, 0.0),
        ];
        const EUDC: &[(f64, f64)] = &[
            (20.0, 0.0),
            (5.0, 15.0),
            (2.0, 15.0),
            (9.0, 35.0),
            (2.0, 35.0),
            (8.0, 50.0),
            (2.0, 50.0),
            (13.0, 70.0),
            (50.0, 70.0),
            (8.0, 50.0),
            (69.0, 50.0),
            (13.0, 70.0),
            (50.0, 70.0),
            (35.0, 100.0),
            (30.0, 100.0),
            (20.0, 120.0),
            (10.0, 120.0),
            (16.0, 80.0),
            (8.0, 50.0),
            (10.0, 0.0),
            (20.0, 0.0),
        ];
        let mut breakpoints = vec![(0.0, 0.0)];
        let mut t = 0.0;
        for op in ECE15.iter().cycle().take(4 * ECE15.len()).chain(EUDC.iter()) {
            t += op.0;
            breakpoints.push((t, op.1));
        }
        let n = t as usize + 1;
        let bp_t: Vec<f64> = breakpoints.iter().map(|b| b.0).collect();
        let bp_v: Vec<f64> = breakpoints.iter().map(|b| b.1).collect();
        let time_s: Vec<f64> = (0..n).map(|k| k as f64).collect();
        let speed_mps = time_s.iter().map(|&t| kmh_to_mps(interpolate_clamped(&bp_t, &bp_v, t))).collect();
        // The breakpoints are constants checked by unit tests.
        Cycle::new("nedc", "built-in (UNECE R83)", DriveKind::StandardCycle, time_s, speed_mps)
            .expect("built-in NEDC is valid")
    }

    /// The built-in cycles by name (aliases: `wltc`, `wltc3b`, `wltc-3b`, `wltc_class3b`;
    /// `ftp72`, `la4` for UDDS; `hwy`, `hfet` for HWFET).
    pub fn built_in(name: &str) -> Option<Cycle> {
        let lower = name.to_ascii_lowercase();
        if lower == "nedc" {
            return Some(Cycle::nedc());
        }
        if matches!(lower.as_str(), "ftp" | "ftp75" | "ftp-75") {
            return Some(Cycle::ftp());
        }
        let key = match lower.as_str() {
            "wltc" | "wltc3b" | "wltc-3b" | "wltc_3b" | "wltc_class3b" | "wltc-class3b" => "wltc3b",
            "udds" | "ftp72" | "ftp-72" | "la4" | "la-4" => "udds",
            "hwfet" | "hwy" | "hfet" => "hwfet",
            "us06" => "us06",
            _ => return None,
        };
        let (_, text) = BUILT_IN_SCHEDULES.iter().find(|(k, _)| *k == key)?;
        // The embedded schedules are checked by unit tests.
        Some(schedule_cycle(key, text).expect("built-in schedule is valid"))
    }

    /// FTP-75 as driven for the EPA's fuel economy: the UDDS (bags 1 and 2), then its first
    /// 505 s again (bag 3), 1874 s, 17.8 km. The 10-minute engine-off soak between bag 2 and
    /// bag 3 is left out (the AVM's ice mode would idle through it).
    pub fn ftp() -> Cycle {
        let udds = Cycle::built_in("udds").expect("built-in UDDS");
        let bag_end = udds.time_s.iter().position(|&t| t >= 505.0).unwrap_or(0);
        let end = udds.time_s[udds.time_s.len() - 1];
        let mut time_s = udds.time_s.clone();
        let mut speed_mps = udds.speed_mps.clone();
        for k in 1..=bag_end {
            time_s.push(end + udds.time_s[k]);
            speed_mps.push(udds.speed_mps[k]);
        }
        Cycle::new(
            "ftp",
            "built-in UDDS + bag 3 (US EPA FTP-75, soak left out)",
            DriveKind::StandardCycle,
            time_s,
            speed_mps,
        )
        .expect("built-in FTP is valid")
    }

    /// Names of the built-in cycles.
    pub fn built_in_names() -> &'static [&'static str] {
        &["nedc", "wltc3b", "udds", "hwfet", "us06"]
    }

    /// Folders searched for `<name>.csv` after the built-ins: those in `ROUTES2REPORT_CYCLES`
    /// (separated like `PATH`), then `./cycles/`.
    pub fn search_path() -> Vec<PathBuf> {
        let mut dirs: Vec<PathBuf> = std::env::var_os("ROUTES2REPORT_CYCLES")
            .map(|value| std::env::split_paths(&value).collect())
            .unwrap_or_default();
        dirs.push(PathBuf::from("cycles"));
        dirs
    }

    /// Resolves a cycle name or a CSV path: built-ins, then the search path, then the path itself.
    pub fn resolve(arg: &str) -> Result<Cycle> {
        if let Some(cycle) = Cycle::built_in(arg) {
            return Ok(cycle);
        }
        let path = Path::new(arg);
        if path.extension().is_none() {
            for dir in Cycle::search_path() {
                let candidate = dir.join(format!("{arg}.csv"));
                if candidate.is_file() {
                    let mut cycle = Cycle::from_csv_path(&candidate, DriveKind::StandardCycle)?;
                    cycle.name = arg.to_string();
                    return Ok(cycle);
                }
            }
        }
        if path.is_file() {
            return Cycle::from_csv_path(path, DriveKind::StandardCycle);
        }
        let searched: Vec<String> = Cycle::search_path().iter().map(|d| d.display().to_string()).collect();
        Err(Error::input(
            "--cycle",
            arg,
            format!(
                "{}a built-in cycle ({}), a <name>.csv in {} (set ROUTES2REPORT_CYCLES to add folders), or a file path",
                crate::suggest::did_you_mean(arg, Cycle::built_in_names()),
                Cycle::built_in_names().join(", "),
                searched.join(", ")
            ),
        ))
    }
}

/// Built-in schedules in the project's speed-list format (`src/cycles/*.txt`: comment lines
/// naming the public source, a `unit = 0.1 mph|0.1 km/h` line, then one integer per second).
const BUILT_IN_SCHEDULES: [(&str, &str); 4] = [
    ("wltc3b", include_str!("cycles/wltc3b.txt")),
    ("udds", include_str!("cycles/udds.txt")),
    ("hwfet", include_str!("cycles/hwfet.txt")),
    ("us06", include_str!("cycles/us06.txt")),
];

/// Parses a speed list (see [`BUILT_IN_SCHEDULES`]) into a standard cycle named `name`.
pub fn schedule_cycle(name: &str, text: &str) -> Result<Cycle> {
    let source_name = format!("built-in {name}");
    let mut unit_mps = None;
    let mut source = String::new();
    let mut speeds = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let line = line.trim();
        if let Some(comment) = line.strip_prefix('#') {
            let comment = comment.trim();
            if let Some(s) = comment.strip_prefix("Source:") {
                source = s.trim().trim_end_matches('.').to_string();
            }
            continue;
        }
        if let Some(unit) = line.strip_prefix("unit =") {
            unit_mps = Some(match unit.trim() {
                "0.1 mph" => 0.1 * crate::units::MPS_PER_MPH,
                "0.1 km/h" => 0.1 * crate::units::MPS_PER_KMH,
                other => {
                    return Err(Error::input(
                        &source_name,
                        format!("line {}", k + 1),
                        format!("unit {}: expected 0.1 mph or 0.1 km/h", quote(other)),
                    ));
                }
            });
            continue;
        }
        let unit = unit_mps
            .ok_or_else(|| Error::input(&source_name, format!("line {}", k + 1), "a unit line before the speeds"))?;
        for value in line.split_whitespace() {
            let v: u32 = value.parse().map_err(|_| {
                Error::input(
                    &source_name,
                    format!("line {}", k + 1),
                    format!("{}: expected an integer speed", quote(value)),
                )
            })?;
            speeds.push(v as f64 * unit);
        }
    }
    let time_s = (0..speeds.len()).map(|k| k as f64).collect();
    let label = if source.is_empty() { "built-in".to_string() } else { format!("built-in ({source})") };
    Cycle::new(name, label, DriveKind::StandardCycle, time_s, speeds)
}

/// Key data of any speed trace (times s, speeds m/s).
pub fn key_data_of(time_s: &[f64], speed_mps: &[f64]) -> KeyData {
    let mut distance_m = 0.0;
    let mut idle_s = 0.0;
    let mut max_mps = 0.0f64;
    let idle_mps = kmh_to_mps(IDLE_SPEED_KMH);
    for k in 0..speed_mps.len() {
        max_mps = max_mps.max(speed_mps[k]);
        if k > 0 {
            let dt = time_s[k] - time_s[k - 1];
            distance_m += 0.5 * (speed_mps[k] + speed_mps[k - 1]) * dt;
            if speed_mps[k] < idle_mps && speed_mps[k - 1] < idle_mps {
                idle_s += dt;
            }
        }
    }
    let duration_s = time_s.last().copied().unwrap_or(0.0) - time_s.first().copied().unwrap_or(0.0);
    KeyData {
        duration_s,
        distance_m,
        max_speed_kmh: mps_to_kmh(max_mps),
        avg_speed_kmh: if duration_s > 0.0 { mps_to_kmh(distance_m / duration_s) } else { 0.0 },
        idle_share: if duration_s > 0.0 { idle_s / duration_s } else { 0.0 },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn built_in_schedules_match_their_published_key_figures() {
        // (name, duration s, distance km, max km/h): EPA and UNECE GTR 15 figures.
        for (name, duration, km, max_kmh) in [
            ("udds", 1369.0, 11.99, 91.2),
            ("hwfet", 765.0, 16.51, 96.4),
            ("us06", 600.0, 12.89, 129.2),
            ("wltc", 1800.0, 23.27, 131.3),
        ] {
            let cycle = Cycle::built_in(name).unwrap();
            let key = cycle.key_data();
            assert_eq!(cycle.kind, DriveKind::StandardCycle);
            assert!((key.duration_s - duration).abs() < 1e-9, "{name} {}", key.duration_s);
            assert!((key.distance_m / 1000.0 - km).abs() < 0.01, "{name} {}", key.distance_m);
            assert!((key.max_speed_kmh - max_kmh).abs() < 0.1, "{name} {}", key.max_speed_kmh);
        }
        assert_eq!(Cycle::built_in_names().len(), 5);
        // FTP-75 without the soak: UDDS then its first 505 s.
        let ftp = Cycle::built_in("ftp").unwrap().key_data();
        assert!((ftp.duration_s - 1874.0).abs() < 1e-9, "{}", ftp.duration_s);
        assert!((ftp.distance_m / 1000.0 - 17.77).abs() < 0.05, "{}", ftp.distance_m);
        assert!(Cycle::built_in("wltc3b").unwrap().source.contains("Technical Regulation No. 15"));
    }

    #[test]
    fn nedc_matches_its_definition() {
        let nedc = Cycle::nedc();
        let key = nedc.key_data();
        assert_eq!(key.duration_s, 1180.0);
        assert!((key.max_speed_kmh - 120.0).abs() < 1e-9);
        // R83 theoretical distance 11.007 km; 1 Hz renderings give 11.02 km.
        assert!((key.distance_m - 11_010.0).abs() < 30.0, "{}", key.distance_m);
        // Thesis Table 8: 23.7 % idle, 33.6 km/h average.
        assert!((key.idle_share - 0.237).abs() < 0.01, "{}", key.idle_share);
        assert!((key.avg_speed_kmh - 33.6).abs() < 0.2, "{}", key.avg_speed_kmh);
    }

    #[test]
    fn resample_is_linear_and_keeps_ends() {
        let cycle = Cycle::new("t", "t", DriveKind::StandardCycle, vec![0.0, 1.0, 3.0], vec![0.0, 2.0, 0.0]).unwrap();
        let v = cycle.resample(0.5);
        assert_eq!(v.len(), 7);
        assert_eq!(v, vec![0.0, 1.0, 2.0, 1.5, 1.0, 0.5, 0.0]);
    }

    #[test]
    fn csv_errors_name_the_line() {
        let err = Cycle::from_csv_bytes(b"time_s,speed_kmh\n0,0\n1,abc\n", "x", "x.csv", DriveKind::StandardCycle)
            .unwrap_err()
            .to_string();
        assert!(err.contains("x.csv") && err.contains("line 3"), "{err}");
        let err = Cycle::from_csv_bytes(b"time_s,speed_kmh\n0,0\n1,NaN\n", "x", "x.csv", DriveKind::StandardCycle)
            .unwrap_err()
            .to_string();
        assert!(err.contains("line 3"), "{err}");
        let err = Cycle::from_csv_bytes(b"time_s,speed_kmh\n0,0\n1,-20\n", "x", "x.csv", DriveKind::StandardCycle)
            .unwrap_err()
            .to_string();
        assert!(err.contains("line 3") && err.contains(">= 0"), "{err}");
        let err = Cycle::from_csv_bytes(b"t,v\n0,0\n", "x", "x.csv", DriveKind::StandardCycle).unwrap_err().to_string();
        assert!(err.contains("line 1"), "{err}");
    }

    #[test]
    fn small_negative_noise_is_clamped_with_a_warning() {
        let cycle =
            Cycle::from_csv_bytes(b"time_s,speed_kmh\n0,-0.16\n1,5\n", "x", "x.csv", DriveKind::StandardCycle).unwrap();
        assert_eq!(cycle.speed_mps[0], 0.0);
        assert_eq!(cycle.warnings.len(), 1);
    }

    #[test]
    fn uniform_grade_interpolates() {
        let profile = GradeProfile { distance_m: vec![0.0, 100.0, 200.0], grade: vec![0.0, 0.02, 0.0] };
        let uniform = profile.uniform(1.0);
        assert!((uniform.at(50.0) - 0.01).abs() < 1e-12);
        assert!((uniform.at(150.0) - 0.01).abs() < 1e-12);
        assert!((uniform.at(1e6) - 0.0).abs() < 1e-12);
        assert!((profile.at(100.0) - 0.02).abs() < 1e-12);
        // Evenly spaced: the profile itself is the lookup grid (no 1 m copy), same values.
        assert_eq!(profile.lookup_step_m(1.0), 100.0);
        for x in [0.0, 12.5, 50.0, 100.0, 137.0, 199.0, 200.0, 500.0] {
            assert!((uniform.at(x) - profile.at(x)).abs() < 1e-12, "{x}");
        }
        let uneven = GradeProfile { distance_m: vec![0.0, 3.0, 10.0], grade: vec![0.0, 0.03, 0.0] };
        assert_eq!(uneven.lookup_step_m(1.0), 1.0);
        assert!((uneven.uniform(1.0).at(6.5) - 0.015).abs() < 1e-12);
        // A shorter last interval (a route's end) is still the profile's own grid.
        let route = GradeProfile { distance_m: vec![0.0, 5.0, 10.0, 12.0], grade: vec![0.0, 0.01, 0.02, 0.02] };
        assert_eq!(route.lookup_step_m(1.0), 5.0);
        assert!((route.uniform(1.0).at(7.5) - 0.015).abs() < 1e-12);
    }
}
