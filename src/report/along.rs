//! Energy along the route (issue 25): per drive, each run's energy per distance over the
//! drive in equal pieces (a step line in kWh/km, battery and fuel energy together, which the
//! caption says), and per run the stretch that costs most named with its share of the energy
//! and of the distance ("the climb at km 6.1-7.0: 18 % of the energy on 9 % of the distance").
//!
//! The pieces come from the chart trace (cumulative battery and fuel energy against the
//! distance, recorded per bucket of steps): exact to one bucket (a 1,000th of the drive).

use serde::Serialize;

use super::charts::{self, Chart, LineChart, Series, palette};
use super::tables::run_label;
use super::{DriveRuns, Run};

/// One drive's energy along the way.
#[derive(Debug, Serialize)]
pub struct AlongSection {
    pub id: String,
    pub label: String,
    pub chart: Chart,
    /// One sentence per run: its costliest stretch.
    pub stretches: Vec<String>,
}

/// Energy per piece of a run: (start m, end m, kWh, mean sin α).
pub fn pieces(run: &Run, piece_m: f64) -> Vec<(f64, f64, f64, f64)> {
    let t = &run.trace;
    let n = t.distance_m.len().min(t.battery_energy_j.len()).min(t.fuel_energy_j.len());
    if n < 2 || piece_m <= 0.0 {
        return Vec::new();
    }
    let total_m = t.distance_m[..n].iter().copied().fold(0.0, f64::max);
    let mut out = Vec::new();
    let (mut k, mut start, mut e_start) = (0usize, 0.0, 0.0);
    let (mut grade_sum, mut grade_n) = (0.0, 0usize);
    while start < total_m - 1e-6 {
        // A last piece shorter than half a piece joins the one before (its energy per km is noise).
        let end = if total_m - (start + piece_m) < piece_m / 2.0 { total_m } else { start + piece_m };
        while k + 1 < n && t.distance_m[k] < end {
            if let Some(g) = t.grade.get(k) {
                grade_sum += g;
                grade_n += 1;
            }
            k += 1;
        }
        let e_end = crate::units::j_to_kwh(t.battery_energy_j[k] + t.fuel_energy_j[k]);
        out.push((start, end, e_end - e_start, if grade_n > 0 { grade_sum / grade_n as f64 } else { 0.0 }));
        (start, e_start, grade_sum, grade_n) = (end, e_end, 0.0, 0);
    }
    out
}

/// The piece length of a drive: about a 40th of it, at least 100 m, in whole 100 m.
pub fn piece_length_m(distance_m: f64) -> f64 {
    ((distance_m / 40.0 / 100.0).round() * 100.0).max(100.0)
}

/// The window of consecutive pieces (about a tenth of the drive) with the most energy, named.
pub fn costliest_stretch(label: &str, pieces: &[(f64, f64, f64, f64)]) -> Option<String> {
    let total_kwh: f64 = pieces.iter().map(|p| p.2).sum();
    let total_m = pieces.last()?.1;
    if pieces.len() < 4 || total_kwh <= 0.0 {
        return None;
    }
    let w = (pieces.len() / 10).max(1);
    let (best, kwh) = (0..=pieces.len() - w)
        .map(|i| (i, pieces[i..i + w].iter().map(|p| p.2).sum::<f64>()))
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    let (from, to) = (pieces[best].0, pieces[best + w - 1].1);
    let grade = pieces[best..best + w].iter().map(|p| p.3).sum::<f64>() / w as f64;
    let what = if grade > 0.01 {
        "the climb"
    } else if grade < -0.01 {
        "the descent"
    } else {
        "the stretch"
    };
    let energy_share = kwh / total_kwh * 100.0;
    let distance_share = (to - from) / total_m * 100.0;
    Some(format!(
        "{label}: {what} at km {:.1}-{:.1} costs most: {energy_share:.0} % of the energy on {distance_share:.0} % of the distance{}",
        from / 1000.0,
        to / 1000.0,
        if energy_share < 1.2 * distance_share { " (the energy is spread evenly along the drive)" } else { "" }
    ))
}

/// The energy along each drive.
pub fn along_sections(drives: &[DriveRuns]) -> anyhow::Result<Vec<AlongSection>> {
    let mut out = Vec::new();
    for (idx, drive) in drives.iter().enumerate() {
        let Some(first) = drive.runs.first() else { continue };
        let piece_m = piece_length_m(first.result.distance_km * 1000.0);
        let mut chart = LineChart::new("distance in km", "kWh/km");
        chart.size_px = (900, 260);
        let mut stretches = Vec::new();
        for (k, run) in drive.runs.iter().enumerate() {
            let p = pieces(run, piece_m);
            let mut points = Vec::with_capacity(2 * p.len());
            for &(a, b, kwh, _) in &p {
                let per_km = kwh / ((b - a) / 1000.0).max(1e-9);
                points.push((a / 1000.0, per_km));
                points.push((b / 1000.0, per_km));
            }
            chart.series.push(Series::new(run_label(&run.result), palette(k), points));
            stretches.extend(costliest_stretch(&run_label(&run.result), &p));
        }
        chart.zero_line = true;
        out.push(AlongSection {
            id: format!("along-{}", idx + 1),
            label: drive.label.clone(),
            chart: charts::line_chart(&chart)?,
            stretches,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_climb_is_named_with_its_shares() {
        let mut pieces: Vec<(f64, f64, f64, f64)> =
            (0..20).map(|k| (k as f64 * 500.0, (k + 1) as f64 * 500.0, 0.1, 0.0)).collect();
        pieces[12].2 = 0.5;
        pieces[13].2 = 0.5;
        pieces[12].3 = 0.05;
        pieces[13].3 = 0.05;
        let text = costliest_stretch("leaf-ze0 all electric", &pieces).unwrap();
        assert!(text.contains("the climb at km 6.0-7.0"), "{text}");
        assert!(text.contains("36 % of the energy on 10 % of the distance"), "{text}");
        assert_eq!(piece_length_m(10_223.0), 300.0);
    }
}
