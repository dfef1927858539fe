//! Stage 1, ingest: GPX routes and measured drives in, plain point and sample lists out.
//!
//! [`load_input`] decides by extension: `.gpx` (and `.xml`) is read as GPX ([`gpx`]), `.csv`
//! and `.xlsx`/`.xls`/`.ods` as a measured drive ([`drive`]). Units are explicit at this
//! boundary (degrees, metres, seconds, m/s inside); everything the reader had to skip, repair
//! or guess is listed in the result's `warnings`, and every refusal is an
//! [`Error::Input`](crate::error::Error) naming the file, the line or field, and what was
//! expected (exit code 2).
//!
//! ```no_run
//! use routes2report::ingest::{self, Input};
//! match ingest::load_input(std::path::Path::new("routes/nagoya.gpx")).unwrap() {
//!     Input::Route(gpx) => println!("{} points, read by {}", gpx.points.len(), gpx.reader),
//!     Input::Drive(drive) => println!("{} samples", drive.time_s.len()),
//! }
//! ```

/// Elevations at or beyond this magnitude are no-fix sentinels and count as missing, m (GPX
/// and measured drives alike).
pub const MAX_ABS_ELEVATION_M: f64 = 20_000.0;

/// Measured traces carry small negative noise (about -0.16 km/h in the ANL JC08 dyno run);
/// speeds down to this are clamped to zero with a warning, lower ones are refused, km/h.
pub const NEGATIVE_NOISE_KMH: f64 = -1.0;

pub mod drive;
pub mod gpx;
pub mod osm;
pub mod router;
pub mod sheet;
pub mod source;
pub mod timestamp;

use std::path::Path;

pub use drive::{ColumnsNamedBy, DriveColumns, MeasuredDrive, SpeedUnit, TimeUnit};
pub use gpx::{GpxPoint, GpxRoute, PointsFrom};

use crate::error::{Error, Result};

/// What a user file turned out to be.
#[derive(Debug, Clone)]
pub enum Input {
    /// A GPS route or track (GPX): geometry, to be turned into a synthetic profile.
    Route(GpxRoute),
    /// A measured drive (CSV, XLSX): its own speed trace over time.
    Drive(MeasuredDrive),
}

impl Input {
    /// Things the user should know about how the file was read.
    pub fn warnings(&self) -> &[String] {
        match self {
            Input::Route(route) => &route.warnings,
            Input::Drive(drive) => &drive.warnings,
        }
    }
}

/// The kind of input a path names, by extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputKind {
    Gpx,
    Csv,
    Spreadsheet,
    /// A router's JSON response (GraphHopper, OSRM, Valhalla).
    RouterJson,
}

impl InputKind {
    /// Classifies `path` by its extension (case-insensitive); `None` for anything else.
    pub fn of(path: &Path) -> Option<InputKind> {
        let ext = path.extension()?.to_string_lossy().to_ascii_lowercase();
        match ext.as_str() {
            "gpx" | "xml" => Some(InputKind::Gpx),
            // Tab- or `;`-separated text tables (Argonne D3 `.txt` files) are read as CSV: the
            // separator is found from the header line.
            "csv" | "txt" | "tsv" => Some(InputKind::Csv),
            "xlsx" | "xlsm" | "xls" | "ods" => Some(InputKind::Spreadsheet),
            "json" | "geojson" => Some(InputKind::RouterJson),
            _ => None,
        }
    }
}

/// The refusal of a JSON file that is none of the router layouts.
pub fn router_json_expected(path: &Path) -> Error {
    Error::input_file(
        path,
        "",
        "a router's route response: GraphHopper (paths[].points), OSRM (routes[].geometry) or Valhalla (trip.legs[].shape, or shape with edges)",
    )
}

/// Loads a GPX route or a measured drive, choosing the reader by extension; measured-drive
/// columns are found by the header convention of [`DriveColumns::default`].
pub fn load_input(path: &Path) -> Result<Input> {
    load_input_with(path, &DriveColumns::default())
}

/// [`load_input`] with explicit measured-drive column names and units (flags).
pub fn load_input_with(path: &Path, columns: &DriveColumns) -> Result<Input> {
    match InputKind::of(path) {
        Some(InputKind::Gpx) => Ok(Input::Route(gpx::load_gpx(path)?)),
        Some(InputKind::Csv) => Ok(Input::Drive(drive::load_csv(path, columns)?)),
        Some(InputKind::Spreadsheet) => Ok(Input::Drive(drive::load_spreadsheet(path, columns)?)),
        Some(InputKind::RouterJson) => match router::load_router_file(path)? {
            Some(r) => Ok(Input::Route(r.gpx)),
            None => Err(router_json_expected(path)),
        },
        None => Err(Error::input_file(path, "", "a .gpx route or a measured drive (.csv, .xlsx, .xls, .ods)")),
    }
}
