//! Drives by name: the built-in standard cycles and `<name>.csv` on the cycle search path.
//! These are test cycles (test-cycle conditions by default).

use std::path::Path;

use super::{Drive, DriveOptions, LoadedInput, Trace};
use crate::cycle::Cycle;
use crate::error::{Error, Result};
use crate::ingest::InputKind;
use crate::scenario::Grid;

/// Resolves a cycle name (or reports what exists).
pub fn load(arg: &Path, _options: &DriveOptions) -> Result<LoadedInput> {
    let name = arg.to_string_lossy();
    if InputKind::of(arg).is_some() {
        return Err(Error::input_file(arg, "", "an existing file (no such file)"));
    }
    let cycle = Cycle::resolve(&name).map_err(|err| match err {
        Error::Input { ref source_name, .. } if source_name == "--cycle" => Error::input_file(
            arg,
            "",
            format!(
                "{}an existing file (a .gpx route, a measured drive .csv/.xlsx) or a built-in cycle ({}) or route (nagoya)",
                crate::suggest::did_you_mean(&name, Cycle::built_in_names()),
                Cycle::built_in_names().join(", ")
            ),
        ),
        other => other,
    })?;
    let region_grid = match cycle.name.to_ascii_lowercase().as_str() {
        "nedc" => Some(Grid::Austria),
        "jc08" => Some(Grid::Japan),
        _ => None,
    };
    let provenance = vec![
        ("Drive source".to_string(), cycle.source.clone()),
        ("Speed profile".to_string(), "the cycle's own speed trace (profiles apply to routes only)".to_string()),
    ];
    let column = cycle.name.to_uppercase();
    Ok(LoadedInput {
        title: cycle.name.clone(),
        stem: cycle.name.clone(),
        source: None,
        routes: Vec::new(),
        route: None,
        region_grid,
        notes: Vec::new(),
        provenance,
        documents: Vec::new(),
        warnings: cycle.warnings.clone(),
        drives: vec![Drive { label: column.clone(), column, profile: None, part: 0, trace: Trace::Plain(cycle) }],
    })
}
