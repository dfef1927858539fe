//! Measured drives from CSV and spreadsheets: one drive with its own speed trace.
//!
//! Every file is a drive whatever its column names (issue 12), and every one is read by the one
//! time/speed reader ([`crate::ingest::drive`], issue 20): a bare `time_s,speed_kmh` trace
//! and the same rows with position or elevation columns, `;` or tabs give the same drive or
//! the same error (sorting, duplicates, gaps, units).

use std::path::Path;

use super::{Drive, DriveOptions, LoadedInput, Trace, file_stem};
use crate::cycle::Cycle;
use crate::error::{Error, Result};
use crate::ingest::{self, Input, MeasuredDrive};
use crate::ingest::source::SourceFile;
use crate::route::view::{self, RouteView};
use crate::route::{RouteOptions, measured_cycle_owned, region_of};

/// Reads a measured drive (CSV/XLSX/XLS/ODS).
pub fn load(path: &Path, options: &DriveOptions) -> Result<LoadedInput> {
    let source = SourceFile::read(path)?;
    let stem = file_stem(path);
    let Input::Drive(measured) = ingest::load_input_with(path, &options.columns)? else {
        return Err(Error::input_file(path, "", "a measured drive"));
    };
    let region_grid = measured.track.as_ref().and_then(|t| region_of(*t.lat_deg.first()?, *t.lon_deg.first()?));
    let drive_source = measured.source.clone();
    let drive_name = measured.name.clone();
    // The map view first (thinned), then the drive's columns move into the cycle.
    let positions = measured_positions(&measured);
    let cycle = measured_cycle_owned(measured, &RouteOptions::default())?;
    let view = positions.map(|p| measured_view(p, &cycle).thinned(view::VIEW_POINTS));
    let provenance = vec![
        ("Drive source".to_string(), format!("measured drive {drive_source}")),
        ("Speed profile".to_string(), "the drive's own speed trace, resampled to the step".to_string()),
        (
            "Grade".to_string(),
            if cycle.grade.is_some() {
                "from the drive's elevation over travelled distance".into()
            } else {
                "flat (no elevation)".to_string()
            },
        ),
    ];
    Ok(LoadedInput {
        title: if drive_name.trim().is_empty() { stem.clone() } else { drive_name },
        stem,
        source: Some(source),
        routes: Vec::new(),
        route: view,
        region_grid,
        notes: Vec::new(),
        provenance,
        documents: Vec::new(),
        warnings: cycle.warnings.clone(),
        drives: vec![drive(cycle)],
    })
}

fn drive(cycle: Cycle) -> Drive {
    Drive {
        label: "Measured drive".to_string(),
        column: "RWD".to_string(),
        profile: None,
        part: 0,
        trace: Trace::Plain(cycle),
    }
}

/// The drive's positions for the map (thinned while it was read, `MapTrack`) and its first
/// elevation.
fn measured_positions(drive: &MeasuredDrive) -> Option<(Vec<f64>, Vec<f64>, f64)> {
    let track = drive.track.as_ref()?;
    if track.lat_deg.len() < 2 {
        return None;
    }
    let h0 = drive.elevation_m.as_ref().and_then(|e| e.iter().copied().find(|h| h.is_finite())).unwrap_or(0.0);
    Some((track.lat_deg.clone(), track.lon_deg.clone(), f64::from(h0)))
}

/// A measured drive with coordinates drawn like a route: its positions (one class, "measured
/// drive") and the height recovered from the cleaned grade, h(s) = h0 + ∫ sin α ds, starting
/// at the first recorded elevation.
pub fn measured_view((lat_deg, lon_deg, h0): (Vec<f64>, Vec<f64>, f64), cycle: &Cycle) -> RouteView {
    let distance = cycle.key_data().distance_m;
    let (profile_distance_m, grade) = match &cycle.grade {
        Some(g) => (g.distance_m.clone(), g.grade.clone()),
        None => (vec![0.0, distance], vec![0.0, 0.0]),
    };
    let mut elevation_m = Vec::with_capacity(grade.len());
    let mut h = h0;
    for k in 0..grade.len() {
        if k > 0 {
            h += 0.5 * (grade[k] + grade[k - 1]) * (profile_distance_m[k] - profile_distance_m[k - 1]);
        }
        elevation_m.push(h);
    }
    let n = lat_deg.len();
    RouteView {
        lat_deg,
        lon_deg,
        street_class: vec![0; n],
        class_names: vec!["measured drive".to_string()],
        profile_distance_m,
        elevation_m,
        grade,
        length_m: distance,
        profile_facts: None,
    }
}
