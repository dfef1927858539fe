//! The stated limits on sizes derived from input, in one place, and the checks that enforce them
//! before anything is allocated.
//!
//! Every size that an input file controls (its length, a drive's time span x the simulation
//! rate, a route's length on the grade grid, a spreadsheet's range, a point count) is checked
//! here first, so that a hostile or broken file is refused with exit 2 and one line instead of
//! an allocation failure (SIGABRT) that would take a whole portfolio down. The README's
//! reliability section lists these values; change them here only.

use crate::error::{Error, Result};

/// Longest input file read whole, bytes (256 MiB): GPX, TOML, JSON, spreadsheets. A GPX track
/// of 2 million points is about 130 MB.
pub const MAX_INPUT_FILE_BYTES: u64 = 256 * 1024 * 1024;

/// Longest input file read in one streaming pass, bytes (4 GiB): CSV drives and cycles, and
/// files that are only hashed. The row limit ([`MAX_POINTS`]) bounds what is kept; a 14-day
/// drive logged at 10 Hz with a dozen columns is about 1.5 GB of CSV.
pub const MAX_STREAMED_FILE_BYTES: u64 = 4 * 1024 * 1024 * 1024;

// The longest line of a streamed CSV is `csv_input::MAX_LINE_BYTES` (1 MiB): the reader holds
// one record at a time.

/// Longest drive, s (14 days): the time span of a cycle, measured drive or synthetic profile.
/// A drive is kept as about 16 bytes per sample and simulated with charts decimated while the
/// run goes, so its length costs memory only for the drive itself (issue 14).
pub const MAX_DRIVE_DURATION_S: f64 = 14.0 * 24.0 * 3600.0;

/// Most simulation steps of one run (time span / step): 14 days at the default 0.1 s step is
/// 12,096,000. Untraced and chart runs record nothing per step; a full per-step trace
/// (`simulate --trace`, about 20 signals) is written as the run goes.
pub const MAX_SIMULATION_STEPS: usize = 12_500_000;

/// Longest route, m (25,000 km, 14 days at 74 km/h): the elevation and grade grids are 5 m
/// apart, so a route's grids stay within [`MAX_GRID_NODES`].
pub const MAX_ROUTE_LENGTH_M: f64 = 25_000_000.0;

/// Most points (track or route points, or drive samples) in one input: a 14-day drive at
/// 10 Hz.
pub const MAX_POINTS: usize = 12_500_000;

/// Most rows of a spreadsheet range (the first row is the header).
pub const MAX_SHEET_ROWS: u64 = 2_000_000;

/// Most columns of a spreadsheet range.
pub const MAX_SHEET_COLUMNS: u64 = 256;

/// Most cells of a spreadsheet range (rows x columns, each about 32 bytes in memory).
pub const MAX_SHEET_CELLS: u64 = 20_000_000;

/// Refuses a drive whose time span exceeds [`MAX_DRIVE_DURATION_S`] (or is not finite).
pub fn check_drive_duration(duration_s: f64, source: &str) -> Result<()> {
    if duration_s.is_finite() && duration_s <= MAX_DRIVE_DURATION_S {
        return Ok(());
    }
    Err(Error::input(
        source,
        "time",
        format!(
            "a drive of at most {} h (this one spans {} s)",
            MAX_DRIVE_DURATION_S / 3600.0,
            crate::error::number_text(duration_s)
        ),
    ))
}

/// The number of steps of a run over `duration_s` at `dt_s`, refused above
/// [`MAX_SIMULATION_STEPS`] (checked in floating point, before any integer cast or allocation).
pub fn simulation_steps(duration_s: f64, dt_s: f64, source: &str) -> Result<usize> {
    let steps = duration_s / dt_s + 1.0;
    if dt_s > 0.0 && steps.is_finite() && steps <= MAX_SIMULATION_STEPS as f64 {
        return Ok(steps as usize);
    }
    Err(Error::input(
        source,
        "time",
        format!(
            "at most {MAX_SIMULATION_STEPS} simulation steps (a span of {} s at a {} s step is {})",
            crate::error::number_text(duration_s),
            crate::error::number_text(dt_s),
            crate::error::number_text(steps.floor())
        ),
    ))
}

/// Refuses a route longer than [`MAX_ROUTE_LENGTH_M`] (or of no finite length).
pub fn check_route_length(length_m: f64, source: &str) -> Result<()> {
    if length_m.is_finite() && length_m <= MAX_ROUTE_LENGTH_M {
        return Ok(());
    }
    Err(Error::input(
        source,
        "route length",
        format!(
            "a route of at most {} km (this one is {} km)",
            MAX_ROUTE_LENGTH_M / 1000.0,
            crate::error::number_text(length_m / 1000.0)
        ),
    ))
}

/// Most nodes of a distance grid (elevation and grade at 5 m; a grade given on an uneven grid is looked up on a 1 m one): 5,000,000.
pub const MAX_GRID_NODES: f64 = 5_000_000.0;

/// Shortest drive accepted as one that moves, m: below it no consumption per distance is
/// defined (it would be NaN or inf).
pub const MIN_DRIVE_DISTANCE_M: f64 = 0.01;

/// Refuses a distance grid of `length_m` at `step_m` beyond [`MAX_ROUTE_LENGTH_M`] or
/// [`MAX_GRID_NODES`].
pub fn check_grid(length_m: f64, step_m: f64, source: &str) -> Result<()> {
    check_route_length(length_m, source)?;
    let nodes = length_m / step_m;
    if step_m > 0.0 && nodes.is_finite() && nodes <= MAX_GRID_NODES {
        return Ok(());
    }
    Err(Error::input(
        source,
        "grid_step_m",
        format!(
            "a grid of at most {MAX_GRID_NODES} nodes ({} m at {} m steps is {})",
            crate::error::number_text(length_m),
            crate::error::number_text(step_m),
            crate::error::number_text(nodes.floor())
        ),
    ))
}

/// Refuses a drive that never moves (it covers less than [`MIN_DRIVE_DISTANCE_M`], trapezoid
/// rule): consumption per distance would be undefined (NaN) in every output.
pub fn check_moves(time_s: &[f64], speed_mps: &[f64], source: &str) -> Result<()> {
    let distance: f64 =
        time_s.windows(2).zip(speed_mps.windows(2)).map(|(t, v)| 0.5 * (v[0] + v[1]) * (t[1] - t[0])).sum();
    if distance >= MIN_DRIVE_DISTANCE_M {
        return Ok(());
    }
    Err(Error::input(
        source,
        "speed",
        format!(
            "a drive that moves (it covers {} m; consumption per distance is not defined below {MIN_DRIVE_DISTANCE_M} m)",
            crate::error::number_text((distance * 1000.0).round() / 1000.0)
        ),
    ))
}

/// Refuses more than [`MAX_POINTS`] points.
pub fn check_points(count: usize, source: &str) -> Result<()> {
    if count <= MAX_POINTS {
        return Ok(());
    }
    Err(Error::input(source, "points", format!("at most {MAX_POINTS} points (found {count})")))
}

/// Refuses a spreadsheet range of `rows` x `columns` beyond the sheet limits; `range` names it
/// (for example `A1:XFD1048576`).
pub fn check_sheet_range(rows: u64, columns: u64, range: &str, source: &str) -> Result<()> {
    let cells = rows.saturating_mul(columns);
    if rows <= MAX_SHEET_ROWS && columns <= MAX_SHEET_COLUMNS && cells <= MAX_SHEET_CELLS {
        return Ok(());
    }
    Err(Error::input(
        source,
        format!("sheet 1 range {range}"),
        format!(
            "a sheet of at most {MAX_SHEET_ROWS} rows, {MAX_SHEET_COLUMNS} columns and {MAX_SHEET_CELLS} cells (this range is {rows} x {columns})"
        ),
    ))
}

/// Refuses a file longer than [`MAX_INPUT_FILE_BYTES`] (files read whole).
pub fn check_file_length(length: u64, source: &str) -> Result<()> {
    check_file_length_up_to(length, MAX_INPUT_FILE_BYTES, source)
}

/// Refuses a file longer than `limit` bytes.
pub fn check_file_length_up_to(length: u64, limit: u64, source: &str) -> Result<()> {
    if length <= limit {
        return Ok(());
    }
    Err(Error::input(
        source,
        "",
        format!("a file of at most {} MiB (this one is {length} bytes)", limit / (1024 * 1024)),
    ))
}

/// Most drives one input file may split into (GPX parts further apart than the join distance):
/// each drive is a row group of the page with its own charts (about 0.3-0.4 MB of HTML and
/// its runs' memory), so a file of 10,000 short drives would need gigabytes. Beyond this the
/// file is refused (exit 2): split it, or raise `--join-distance-m`.
pub const MAX_DRIVES_PER_FILE: usize = 100;

/// Longest header line of a tab- or comma-separated input, bytes (64 KiB: a few thousand
/// column names); a file of NUL bytes is one "line" and is refused before it is split.
pub const MAX_HEADER_LINE_BYTES: usize = 64 * 1024;

/// Refuses an input that splits into more than [`MAX_DRIVES_PER_FILE`] drives.
pub fn check_drives(count: usize, source: &str) -> Result<()> {
    if count <= MAX_DRIVES_PER_FILE {
        return Ok(());
    }
    Err(Error::input(
        source,
        "drives",
        format!(
            "at most {MAX_DRIVES_PER_FILE} drives in one file (MAX_DRIVES_PER_FILE; this one splits into {count}: split the file or raise --join-distance-m)"
        ),
    ))
}

/// Refuses a header line longer than [`MAX_HEADER_LINE_BYTES`].
pub fn check_header_line(length: usize, source: &str) -> Result<()> {
    if length <= MAX_HEADER_LINE_BYTES {
        return Ok(());
    }
    Err(Error::input(
        source,
        "line 1",
        format!("a header line of at most {MAX_HEADER_LINE_BYTES} bytes (MAX_HEADER_LINE_BYTES; this one is {length})"),
    ))
}

/// A plausibility bound on a physical input: a value outside `[min, max]` is a broken file,
/// a broken channel or a unit mistake, refused with exit 2 naming the bound, before it can turn
/// into NaN or inf in a result. The README lists them; change them here only.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bound {
    /// The constant's name, as messages and the README say it.
    pub name: &'static str,
    pub min: f64,
    pub max: f64,
    /// The unit of `min` and `max` (and of the value checked).
    pub unit: &'static str,
}

impl Bound {
    /// `value` (in [`Bound::unit`]) inside the bound, else an input error at `location`.
    pub fn check(&self, value: f64, source: &str, location: impl Into<String>) -> Result<()> {
        if value.is_finite() && value >= self.min && value <= self.max {
            return Ok(());
        }
        Err(Error::input(
            source,
            location,
            format!(
                "{} {}: expected a value in [{}, {}] {} (plausibility bound {}, src/limits.rs)",
                crate::error::number_text(value),
                self.unit,
                crate::error::number_text(self.min),
                crate::error::number_text(self.max),
                self.unit,
                self.name
            ),
        ))
    }
}

/// Speed of any drive (cycle, measured or recorded drive, D3 test), km/h: the fastest road
/// cars reach about 490 km/h.
pub const SPEED_KMH: Bound = Bound { name: "SPEED_KMH", min: 0.0, max: 500.0, unit: "km/h" };

/// The same bound in m/s, for checks on SI columns.
pub const MAX_SPEED_MPS: f64 = 500.0 / 3.6;

/// Vehicle (test) mass, kg: from a light quadricycle to a 60 t truck.
pub const VEHICLE_MASS_KG: Bound = Bound { name: "VEHICLE_MASS_KG", min: 100.0, max: 60_000.0, unit: "kg" };

/// Road-load coefficients `F = f0 + f1 v + f2 v²` (SI, from a vehicle file or converted from
/// coast-down A, B, C): f0 and f2 not negative (a negative f2 pushes the car ever faster), f1
/// may be slightly negative as published coast-down fits are.
pub const ROAD_LOAD_F0_N: Bound = Bound { name: "ROAD_LOAD_F0_N", min: 0.0, max: 20_000.0, unit: "N" };
pub const ROAD_LOAD_F1_N_PER_MPS: Bound =
    Bound { name: "ROAD_LOAD_F1_N_PER_MPS", min: -500.0, max: 2_000.0, unit: "N/(m/s)" };
pub const ROAD_LOAD_F2_N_PER_MPS2: Bound =
    Bound { name: "ROAD_LOAD_F2_N_PER_MPS2", min: 0.0, max: 100.0, unit: "N/(m/s)^2" };

/// Checks road-load coefficients against their bounds; `fields` name them as the input does
/// (`road_load.f0_n`, or the coast-down flags).
pub fn check_road_load(
    f0_n: f64,
    f1_n_per_mps: f64,
    f2_n_per_mps2: f64,
    fields: [&str; 3],
    source: &str,
) -> Result<()> {
    ROAD_LOAD_F0_N.check(f0_n, source, fields[0])?;
    ROAD_LOAD_F1_N_PER_MPS.check(f1_n_per_mps, source, fields[1])?;
    ROAD_LOAD_F2_N_PER_MPS2.check(f2_n_per_mps2, source, fields[2])
}

/// Battery voltage and current magnitude of a measured test (traction batteries run at up to
/// about 900 V and some hundred amperes; beyond this a channel is broken).
pub const BATTERY_VOLTAGE_V: Bound = Bound { name: "BATTERY_VOLTAGE_V", min: -2000.0, max: 2000.0, unit: "V" };
pub const BATTERY_CURRENT_A: Bound = Bound { name: "BATTERY_CURRENT_A", min: -5000.0, max: 5000.0, unit: "A" };

/// Elevation, m: beyond +-20 km a value is a receiver's no-fix sentinel and counts as missing
/// (`ingest::MAX_ABS_ELEVATION_M`, the same number).
pub const ELEVATION_M: Bound = Bound { name: "ELEVATION_M", min: -20_000.0, max: 20_000.0, unit: "m" };

/// PI driver gain P (thesis Eq. 1), share of the maximum drive force per m/s of speed error.
/// The thesis uses P = 1 and varies it to 1.5 (Table 22). Measured at the default 0.1 s step
/// (`simulate --cycle udds --vehicle leaf-ze0`): P = 1 and 1.5 give 12.46 and 12.47 kWh/100 km,
/// P = 2 gives 13.83 (+11 %: the driver starts to oscillate between drive and brake), P = 3
/// gives 42.2 and P = 10 gives 125 (the X5 on the NEDC: 19.9 at P = 1, 40.5 at P = 3). Beyond 2
/// the controller, not the vehicle, sets the energy, so 2 is the bound (`--p-gain 1000` gave
/// 134 instead of 13.9 kWh/100 km on a route).
pub const DRIVER_P_GAIN: Bound = Bound { name: "DRIVER_P_GAIN", min: 0.0, max: 2.0, unit: "1/(m/s)" };

/// PI driver gain I (thesis Eq. 1), share of the maximum drive force per m of integrated speed
/// error. The thesis uses 0.097334 and varies it from 0 to 1 (Table 22). Measured as for P:
/// I = 1, 2 and 5 give 12.49, 12.49 and 12.52 kWh/100 km, I = 10 gives 18.7 (+50 %, the
/// integrator winds the driver into oscillation); 5 is the bound.
pub const DRIVER_I_GAIN: Bound = Bound { name: "DRIVER_I_GAIN", min: 0.0, max: 5.0, unit: "1/m" };

/// Rated power of a vehicle in the EPA Test Car List, hp: the public 2013 and 2016 lists hold
/// 1 to 1,200 hp (1 hp is the lists' placeholder for a missing rating: such a row is read, and
/// its fit says what it lacks); 3,000 hp is beyond any car certified. A value outside is a broken
/// row (1e308 hp would make the fuel model's P/P_rated zero), refused naming line and column.
pub const EPA_RATED_POWER_HP: Bound = Bound { name: "EPA_RATED_POWER_HP", min: 1.0, max: 3_000.0, unit: "hp" };

/// Fuel economy of a test in the EPA Test Car List (the FE and bag columns, in the list's unit,
/// mpg): the public lists hold 7.3 to 9,999.9999 mpg (the 2016 list's largest, for tests that
/// burned next to no fuel); 0.5 to 10,000 keeps every published row. 1e-300 mpg would be
/// 2e301 l/100 km. Zero stays the list's "no value" and is not checked.
pub const EPA_FUEL_ECONOMY: Bound = Bound { name: "EPA_FUEL_ECONOMY", min: 0.5, max: 10_000.0, unit: "mpg" };

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_refuse_before_allocating() {
        assert!(check_drive_duration(3600.0, "a.csv").is_ok());
        let err = check_drive_duration(1e12, "a.csv").unwrap_err();
        assert_eq!(err.exit_code(), 2);
        assert!(err.to_string().contains("at most 336 h"), "{err}");
        assert!(check_drive_duration(f64::NAN, "a.csv").is_err());
        assert_eq!(simulation_steps(10.0, 0.1, "a").unwrap(), 101);
        assert!(simulation_steps(1e12, 0.1, "a").is_err());
        assert!(simulation_steps(3600.0, 1e-9, "a").is_err());
        assert!(simulation_steps(10.0, 0.0, "a").is_err());
        assert!(check_route_length(10_000.0, "r.gpx").is_ok());
        assert!(check_route_length(2e10, "r.gpx").is_err());
        assert!(check_points(MAX_POINTS + 1, "r.gpx").is_err());
        assert!(check_sheet_range(1000, 5, "A1:E1000", "d.xlsx").is_ok());
        let err = check_sheet_range(1_048_576, 16_384, "A1:XFD1048576", "d.xlsx").unwrap_err().to_string();
        assert!(err.contains("A1:XFD1048576") && err.contains("1048576 x 16384"), "{err}");
        assert!(check_file_length(MAX_INPUT_FILE_BYTES + 1, "f").is_err());
        assert!(check_drives(MAX_DRIVES_PER_FILE, "r.gpx").is_ok());
        let err = check_drives(10_000, "r.gpx").unwrap_err().to_string();
        assert!(err.contains("MAX_DRIVES_PER_FILE") && err.contains("10000"), "{err}");
        assert!(check_header_line(MAX_HEADER_LINE_BYTES + 1, "t.txt").is_err());
    }

    #[test]
    fn plausibility_bounds_name_themselves() {
        assert!(SPEED_KMH.check(120.0, "d.csv", "line 3").is_ok());
        let err = SPEED_KMH.check(1e308, "d.csv", "line 3").unwrap_err();
        assert_eq!(err.exit_code(), 2);
        let text = err.to_string();
        assert!(text.contains("SPEED_KMH") && text.contains("[0, 500] km/h") && text.contains("line 3"), "{text}");
        assert!(VEHICLE_MASS_KG.check(f64::NAN, "v", "mass_kg").is_err());
        assert!(ROAD_LOAD_F2_N_PER_MPS2.check(-0.1, "v", "f2").is_err());
        assert!((MAX_SPEED_MPS * 3.6 - SPEED_KMH.max).abs() < 1e-9);
        assert_eq!(ELEVATION_M.max, crate::ingest::MAX_ABS_ELEVATION_M);
        assert!(DRIVER_P_GAIN.check(1.5, "command line", "driver.p").is_ok());
        assert!(DRIVER_P_GAIN.check(1000.0, "command line", "driver.p").is_err());
        assert!(DRIVER_I_GAIN.check(1.0, "command line", "driver.i").is_ok());
        assert!(DRIVER_P_GAIN.check(3.0, "command line", "driver.p").is_err());
        assert!(EPA_RATED_POWER_HP.check(1e308, "list.csv", "hp").is_err());
        assert!(EPA_FUEL_ECONOMY.check(1e-300, "list.csv", "fe").is_err());
    }
}
