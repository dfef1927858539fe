//! Atomic output: every file is written to a temporary name beside its target and renamed into
//! place, so a failed run never leaves a half-written file.

use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};

/// Writes `bytes` to `path` atomically (temp file in the same folder, then rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = match path.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(dir).map_err(|err| Error::output(dir, err))?;
    let mut file = tempfile::Builder::new()
        .prefix(".routes2report-")
        .suffix(".tmp")
        .tempfile_in(dir)
        .map_err(|err| Error::output(path, err))?;
    file.write_all(bytes).map_err(|err| Error::output(path, err))?;
    // Temp files are created private (0600); a result file is an ordinary file (0644).
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        file.as_file()
            .set_permissions(std::fs::Permissions::from_mode(0o644))
            .map_err(|err| Error::output(path, err))?;
    }
    file.as_file().sync_all().map_err(|err| Error::output(path, err))?;
    file.persist(path).map_err(|err| Error::output(path, err.error))?;
    Ok(())
}

/// Formats a trace as CSV (one column per signal, SI units in the names).
pub fn trace_csv(trace: &crate::model::Trace) -> Vec<u8> {
    let mut columns: Vec<(&str, &Vec<f64>)> = vec![
        ("time_s", &trace.time_s),
        ("target_speed_mps", &trace.target_speed_mps),
        ("speed_mps", &trace.speed_mps),
        ("distance_m", &trace.distance_m),
        ("grade", &trace.grade),
        ("controller_output", &trace.controller_output),
        ("drive_force_n", &trace.drive_force_n),
        ("wheel_power_w", &trace.wheel_power_w),
        ("engine_power_w", &trace.engine_power_w),
        ("motor_power_w", &trace.motor_power_w),
        ("recuperation_power_w", &trace.recuperation_power_w),
        ("charging_power_w", &trace.charging_power_w),
        ("aux_power_w", &trace.aux_power_w),
        ("battery_power_w", &trace.battery_power_w),
        ("fuel_rate_kg_per_s", &trace.fuel_rate_kg_per_s),
        ("soc", &trace.soc),
        ("battery_energy_j", &trace.battery_energy_j),
        ("fuel_energy_j", &trace.fuel_energy_j),
    ];
    // The LTM's operating points; the AVM leaves them empty.
    for column in [("motor_speed_rpm", &trace.motor_speed_rpm), ("motor_torque_nm", &trace.motor_torque_nm)] {
        if column.1.len() == trace.len() && !column.1.is_empty() {
            columns.push(column);
        }
    }
    let mut out = String::with_capacity(trace.len() * 200 + 300);
    let header: Vec<&str> = columns.iter().map(|c| c.0).collect();
    out.push_str(&header.join(","));
    out.push('\n');
    for k in 0..trace.len() {
        for (idx, (_, values)) in columns.iter().enumerate() {
            if idx > 0 {
                out.push(',');
            }
            use std::fmt::Write as _;
            let _ = write!(out, "{}", values[k]);
        }
        out.push('\n');
    }
    out.into_bytes()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_whole_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sub/out.txt");
        write_atomic(&path, b"first").unwrap();
        write_atomic(&path, b"second").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        let leftovers: Vec<_> = std::fs::read_dir(dir.path().join("sub")).unwrap().collect();
        assert_eq!(leftovers.len(), 1);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            assert_eq!(std::fs::metadata(&path).unwrap().permissions().mode() & 0o777, 0o644);
        }
    }
}
