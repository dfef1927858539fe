//! Monte Carlo pages: every seed's results as their spread, and the representative seed.

use crate::model::{Mode, RunResult};
use crate::scenario::Grid;

use super::tables::{self, Table};

/// The results of every seed of a page, and which seed's traces are drawn per drive.
#[derive(Debug, Clone, Default)]
pub struct SeedSpread {
    /// (drive column, representative seed) per drive, in drive order.
    pub representatives: Vec<(String, u64)>,
    /// Every run: (drive column, seed, result).
    pub runs: Vec<(String, u64, RunResult)>,
}

impl SeedSpread {
    /// The seed whose results lie closest to the median over seeds: the smallest sum, over
    /// vehicle x mode, of |energy per 100 km - median| / median (ties: the first seed).
    /// `runs` are (seed, result) of one drive.
    pub fn representative(runs: &[(u64, &RunResult)]) -> Option<u64> {
        let mut seeds: Vec<u64> = runs.iter().map(|r| r.0).collect();
        seeds.sort_unstable();
        seeds.dedup();
        let mut groups: Vec<((&str, Mode), Vec<f64>)> = Vec::new();
        for (_, r) in runs {
            let key = (r.vehicle.as_str(), r.mode);
            match groups.iter_mut().find(|g| g.0 == key) {
                Some(g) => g.1.push(r.kwh_per_100km),
                None => groups.push((key, vec![r.kwh_per_100km])),
            }
        }
        let medians: Vec<((&str, Mode), f64)> =
            groups.iter().map(|(k, v)| (*k, crate::stats::Spread::of(v).median)).collect();
        let score = |seed: u64| -> f64 {
            runs.iter()
                .filter(|r| r.0 == seed)
                .filter_map(|(_, r)| {
                    let m = medians.iter().find(|g| g.0 == (r.vehicle.as_str(), r.mode))?.1;
                    let d = (r.kwh_per_100km - m).abs() / m.abs().max(1e-9);
                    d.is_finite().then_some(d)
                })
                .sum()
        };
        seeds.into_iter().map(|s| (s, score(s))).min_by(|a, b| a.1.total_cmp(&b.1)).map(|(s, _)| s)
    }

    /// Per drive x vehicle x mode: seeds, and median [5th-95th percentile] of consumption,
    /// fuel, CO2 (selected grid) and end SoC over the seeds.
    pub fn table(&self, grid: Grid) -> Table {
        let mut keys: Vec<(&str, &str, Mode)> = Vec::new();
        for (drive, _, r) in &self.runs {
            let key = (drive.as_str(), r.vehicle.as_str(), r.mode);
            if !keys.contains(&key) {
                keys.push(key);
            }
        }
        let cell = |values: Vec<f64>, digits: usize| -> String {
            let spread = crate::stats::Spread::of(&values);
            format!(
                "{} [{} – {}]",
                tables::num(spread.median, digits),
                tables::num(spread.p5, digits),
                tables::num(spread.p95, digits)
            )
        };
        let rows = keys
            .iter()
            .map(|&(drive, vehicle, mode)| {
                let members: Vec<&RunResult> = self
                    .runs
                    .iter()
                    .filter(|(d, _, r)| d == drive && r.vehicle == vehicle && r.mode == mode)
                    .map(|(_, _, r)| r)
                    .collect();
                let of = |f: &dyn Fn(&RunResult) -> f64| members.iter().map(|r| f(r)).collect::<Vec<f64>>();
                let representative = self.representatives.iter().find(|r| r.0 == drive).map(|r| r.1.to_string());
                tables::Row {
                    cells: vec![
                        drive.to_string(),
                        vehicle.to_string(),
                        mode.thesis_label().to_string(),
                        members.len().to_string(),
                        cell(of(&|r| r.kwh_per_100km), 2),
                        if members.iter().any(|r| r.fuel_l > 0.0) {
                            cell(of(&|r| r.l_per_100km), 2)
                        } else {
                            "–".into()
                        },
                        cell(of(&|r| r.co2_kg.for_grid(grid)), 3),
                        cell(of(&|r| r.soc_end_pct), 1),
                        representative.unwrap_or_default(),
                    ],
                    derived: false,
                }
            })
            .collect();
        Table {
            id: "seed-spread".into(),
            caption: "Spread over seeds: median [5th – 95th percentile] of every seed's run (random stops); the \
                      time series show the representative seed"
                .into(),
            header: [
                "Drive",
                "Vehicle",
                "Mode",
                "Seeds",
                "EC in kWh/100 km",
                "Fuel in l/100 km",
                &format!("CO2 in kg ({})", grid.as_str()),
                "SoC end in %",
                "Seed drawn",
            ]
            .iter()
            .map(|s| s.to_string())
            .collect(),
            rows,
            label_columns: 3,
            notes: vec![
                "Percentiles interpolate linearly between order statistics (type 7); the representative seed is the one \
                 whose consumption is closest to the median over all vehicles and modes of the drive."
                    .into(),
            ],
        }
    }
}
