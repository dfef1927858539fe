//! The study engine's runner: drives resolved once, distinct runs simulated once in parallel,
//! each study's cells assembled from them.

use super::*;

/// One finished run and what the tables need beside the [`RunResult`].
#[derive(Debug, Clone, PartialEq)]
pub struct RunOut {
    pub result: RunResult,
    pub seed: Option<u64>,
    /// The drive's grid (the table's CO2 figure).
    pub grid: Grid,
    /// Fuel CO2 factor of the vehicle, kg CO2 per kg fuel.
    pub fuel_co2_kg_per_kg: f64,
}

impl RunOut {
    /// CO2 in the thesis's convention: the kg-based fuel factor applied to litres.
    pub fn thesis_co2_kg(&self, grid: Grid) -> f64 {
        self.result.battery_kwh * grid.co2_kg_per_kwh() + self.result.fuel_l * self.fuel_co2_kg_per_kg
    }

    /// Drive efficiency (thesis-tables.md, Figs. 22 and 24): energy that moves the vehicle with
    /// full recuperation (net wheel energy: traction minus braking) over the energy taken from
    /// the sources.
    pub fn drive_efficiency(&self) -> f64 {
        let e = &self.result.energy;
        if self.result.energy_kwh > 0.0 {
            (e.wheel_traction_kwh - e.wheel_braking_kwh) / self.result.energy_kwh
        } else {
            f64::NAN
        }
    }
}

/// The result of one cell: its runs (one per seed), or why there are none.
#[derive(Debug, Clone)]
pub enum Cell {
    Runs(Vec<Arc<RunOut>>),
    Missing(String),
}

impl Cell {
    /// The spread of a metric over the cell's runs.
    pub fn spread(&self, metric: Metric, options: &StudyOptions) -> Option<Spread> {
        match self {
            Cell::Runs(runs) => {
                let values: Vec<f64> = runs.iter().map(|r| metric.value(r, options)).collect();
                Some(Spread::of(&values))
            }
            Cell::Missing(_) => None,
        }
    }

    /// The median of a metric.
    pub fn median(&self, metric: Metric, options: &StudyOptions) -> Option<f64> {
        self.spread(metric, options).map(|s| s.median)
    }

    pub fn runs(&self) -> &[Arc<RunOut>] {
        match self {
            Cell::Runs(runs) => runs,
            Cell::Missing(_) => &[],
        }
    }
}

/// A drive as the page reports it.
#[derive(Debug, Clone)]
pub struct DriveInfo {
    pub id: DriveId,
    /// Where it came from, or why it is missing.
    pub source: String,
    pub available: bool,
    pub kind: Option<DriveKind>,
    pub key: Option<crate::cycle::KeyData>,
    pub has_grade: bool,
    /// Seeds it was run with.
    pub seeds: Vec<Option<u64>>,
    /// Target speed over time (s, km/h) of the first seed's drive, decimated for drawing.
    pub speed_points: Vec<(f64, f64)>,
    /// Height over distance (km, m relative to the start) from the grade, decimated.
    pub height_points: Vec<(f64, f64)>,
}

/// A polyline of (x, y) points.
pub type Points = Vec<(f64, f64)>;

/// A study cell's address: (table, row, column).
pub type CellRef = (usize, usize, usize);

/// Points kept per drawn drive profile.
const PROFILE_POINTS: usize = 450;

/// Speed over time and height over distance of a drive, for the page's drive charts.
fn profile_points(cycle: &Cycle) -> (Points, Points) {
    use crate::report::charts::lttb;
    let speed: Vec<(f64, f64)> = cycle.time_s.iter().zip(&cycle.speed_mps).map(|(&t, &v)| (t, v * 3.6)).collect();
    let height = match &cycle.grade {
        Some(g) => {
            // h(d) = ∫ sin α dd (trapezoid over the grade nodes).
            let mut h = 0.0;
            let mut points = Vec::with_capacity(g.distance_m.len());
            for k in 0..g.distance_m.len() {
                if k > 0 {
                    h += 0.5 * (g.grade[k] + g.grade[k - 1]) * (g.distance_m[k] - g.distance_m[k - 1]);
                }
                points.push((g.distance_m[k] / 1000.0, h));
            }
            lttb(&points, PROFILE_POINTS)
        }
        None => Vec::new(),
    };
    (lttb(&speed, PROFILE_POINTS), height)
}

/// A study's results: `cells[table][row][col]`.
#[derive(Debug, Clone)]
pub struct StudyOutcome {
    pub def: StudyDef,
    pub cells: Vec<Vec<Vec<Cell>>>,
    pub drives: Vec<DriveInfo>,
    pub options: StudyOptions,
    /// Distinct runs behind this study.
    pub run_count: usize,
    /// Traced runs for [`FigureDef::Traces`], by `(table, row, col)`.
    pub traces: HashMap<(usize, usize, usize), Arc<Trace>>,
}

/// Drives by `(drive, seed)`, resolved once for all studies of a batch.
type Drives = HashMap<(DriveId, Option<u64>), Availability>;

/// Runs several studies in one parallel batch; shared runs are simulated once.
pub fn run_studies(defs: Vec<StudyDef>, source: &dyn DriveSource, options: &StudyOptions) -> Result<Vec<StudyOutcome>> {
    if options.samples == 0 {
        return Err(Error::input("--samples", "0", "a number of samples >= 1"));
    }
    let drives = resolve_drives(&defs, source, options)?;
    let (runs, run_index) = distinct_runs(&defs, options);
    let prepared = prepare_drives(&runs, &drives);
    let x5 = Vehicle::resolve(VehicleId::X5.built_in_name())?;
    let leaf = Vehicle::resolve(VehicleId::Leaf.built_in_name())?;
    let outs: Vec<Option<Arc<RunOut>>> = runs
        .par_iter()
        .map(|(spec, seed)| run_one(spec, *seed, &drives, &prepared, &x5, &leaf))
        .collect::<Result<Vec<_>>>()?;
    let mut outcomes = Vec::with_capacity(defs.len());
    for def in defs {
        let mut used: Vec<(DriveId, Option<u64>)> = Vec::new();
        let mut distinct = std::collections::HashSet::new();
        let cells = def
            .tables
            .iter()
            .map(|table| {
                let row_cells = |row: &Vec<RunSpec>| -> Vec<Cell> {
                    row.iter()
                        .map(|spec| cell_of(spec, options, &drives, &run_index, &outs, &mut used, &mut distinct))
                        .collect()
                };
                table.cells.iter().map(row_cells).collect()
            })
            .collect();
        let traces = traced_runs(&def, &drives, options, &x5, &leaf)?;
        outcomes.push(StudyOutcome {
            def,
            cells,
            drives: drive_infos(&used, &drives),
            options: *options,
            run_count: distinct.len(),
            traces,
        });
    }
    Ok(outcomes)
}

/// Every cell's spec with every seed its drive takes, in table order.
fn specs_with_seeds<'a>(
    defs: &'a [StudyDef],
    options: &'a StudyOptions,
) -> impl Iterator<Item = (&'a RunSpec, Option<u64>)> + 'a {
    defs.iter()
        .flat_map(|def| def.tables.iter())
        .flat_map(|table| table.cells.iter().flatten())
        .flat_map(move |spec| options.seeds_for(spec.drive).into_iter().map(move |seed| (spec, seed)))
}

/// Every drive x seed the studies need, resolved once (in parallel: routes may be slow).
fn resolve_drives(defs: &[StudyDef], source: &dyn DriveSource, options: &StudyOptions) -> Result<Drives> {
    let mut drive_keys: Vec<(DriveId, Option<u64>)> = Vec::new();
    for (spec, seed) in specs_with_seeds(defs, options) {
        if !drive_keys.contains(&(spec.drive, seed)) {
            drive_keys.push((spec.drive, seed));
        }
    }
    let resolved: Vec<Availability> =
        drive_keys.par_iter().map(|&(id, seed)| source.resolve(id, seed)).collect::<Result<Vec<_>>>()?;
    Ok(drive_keys.into_iter().zip(resolved).collect())
}

/// The key of a distinct run (spec x seed).
fn run_key(spec: &RunSpec, seed: Option<u64>) -> String {
    format!("{spec:?}|{seed:?}")
}

/// The distinct runs (spec x seed) over all studies, and each one's index by [`run_key`].
fn distinct_runs(defs: &[StudyDef], options: &StudyOptions) -> (Vec<(RunSpec, Option<u64>)>, HashMap<String, usize>) {
    let mut run_index: HashMap<String, usize> = HashMap::new();
    let mut runs: Vec<(RunSpec, Option<u64>)> = Vec::new();
    for (spec, seed) in specs_with_seeds(defs, options) {
        run_index.entry(run_key(spec, seed)).or_insert_with(|| {
            runs.push((spec.clone(), seed));
            runs.len() - 1
        });
    }
    (runs, run_index)
}

/// Prepared drives (resampled to the step, grade gridded; flat or not), shared by all runs on them.
fn prepare_drives(
    runs: &[(RunSpec, Option<u64>)],
    drives: &Drives,
) -> HashMap<(DriveId, Option<u64>, bool), Arc<PreparedDrive>> {
    let mut prepared = HashMap::new();
    let sim = SimOptions::default();
    for (spec, seed) in runs {
        let key = (spec.drive, *seed, spec.flat);
        if prepared.contains_key(&key) {
            continue;
        }
        if let Some(Availability::Available(cycle)) = drives.get(&(spec.drive, *seed)) {
            let drive = if spec.flat {
                let mut flat = cycle.clone();
                flat.grade = None;
                PreparedDrive::new(&flat, sim.dt_s)
            } else {
                PreparedDrive::new(cycle, sim.dt_s)
            };
            prepared.insert(key, Arc::new(drive));
        }
    }
    prepared
}

/// One distinct run without a trace (`None` when its drive is missing).
fn run_one(
    spec: &RunSpec,
    seed: Option<u64>,
    drives: &Drives,
    prepared: &HashMap<(DriveId, Option<u64>, bool), Arc<PreparedDrive>>,
    x5: &Vehicle,
    leaf: &Vehicle,
) -> Result<Option<Arc<RunOut>>> {
    let Some(Availability::Available(cycle)) = drives.get(&(spec.drive, seed)) else {
        return Ok(None);
    };
    let Some(drive) = prepared.get(&(spec.drive, seed, spec.flat)) else {
        return Ok(None);
    };
    let base = match spec.vehicle {
        VehicleId::X5 => x5,
        VehicleId::Leaf => leaf,
    };
    let (vehicle, scenario) = spec.build(base, cycle.kind)?;
    let result = match spec.model {
        ModelKind::Avm => {
            avm::check_mode(&vehicle, spec.mode)?;
            let p = Prepared::new(&vehicle, &scenario);
            let totals = avm::run(&p, &scenario, spec.mode, drive, &mut NoRecord);
            avm::result_from_totals(&vehicle, &scenario, spec.mode, &cycle.name, &totals)
        }
        ModelKind::Ltm => {
            let Some(drivetrain) = &vehicle.ltm else {
                return Err(Error::Model(format!("vehicle {} has no [ltm] section", vehicle.name)));
            };
            let p = ltm::PreparedLtm::new(&vehicle, &scenario, drivetrain)?;
            let totals = ltm::run(&p, &scenario, drive, &mut NoRecord);
            ltm::result_from_totals(&vehicle, &scenario, &p, &cycle.name, &totals)
        }
    };
    Ok(Some(Arc::new(RunOut { result, seed, grid: spec.drive.grid(), fuel_co2_kg_per_kg: vehicle.fuel_co2_kg_per_kg })))
}

/// One table cell: its runs over the seeds (noting the drives and runs it used), or why its
/// drive is missing.
fn cell_of(
    spec: &RunSpec,
    options: &StudyOptions,
    drives: &Drives,
    run_index: &HashMap<String, usize>,
    outs: &[Option<Arc<RunOut>>],
    used: &mut Vec<(DriveId, Option<u64>)>,
    distinct: &mut std::collections::HashSet<usize>,
) -> Cell {
    let seeds = options.seeds_for(spec.drive);
    let mut cell_runs = Vec::with_capacity(seeds.len());
    for seed in seeds {
        if !used.contains(&(spec.drive, seed)) {
            used.push((spec.drive, seed));
        }
        if let Availability::Missing(reason) = &drives[&(spec.drive, seed)] {
            return Cell::Missing(reason.clone());
        }
        let idx = run_index[&run_key(spec, seed)];
        distinct.insert(idx);
        if let Some(out) = &outs[idx] {
            cell_runs.push(out.clone());
        }
    }
    Cell::Runs(cell_runs)
}

/// What a study's page says about each drive it used (sorted by drive).
fn drive_infos(used: &[(DriveId, Option<u64>)], drives: &Drives) -> Vec<DriveInfo> {
    let mut ids: Vec<DriveId> = used.iter().map(|u| u.0).collect();
    ids.sort();
    ids.dedup();
    ids.into_iter()
        .map(|id| {
            let seeds: Vec<Option<u64>> = used.iter().filter(|u| u.0 == id).map(|u| u.1).collect();
            match &drives[&(id, seeds[0])] {
                Availability::Available(cycle) => {
                    let (speed_points, height_points) =
                        if matches!(id, DriveId::ConstantKmh(_)) { Default::default() } else { profile_points(cycle) };
                    DriveInfo {
                        id,
                        source: cycle.source.clone(),
                        available: true,
                        kind: Some(cycle.kind),
                        key: Some(cycle.key_data()),
                        has_grade: cycle.grade.is_some(),
                        seeds,
                        speed_points,
                        height_points,
                    }
                }
                Availability::Missing(reason) => DriveInfo {
                    id,
                    source: reason.clone(),
                    available: false,
                    kind: None,
                    key: None,
                    has_grade: false,
                    seeds,
                    speed_points: Vec::new(),
                    height_points: Vec::new(),
                },
            }
        })
        .collect()
}

/// The traced runs a study's [`FigureDef::Traces`] figures need (AVM cells on available
/// drives, first seed), run in parallel.
fn traced_runs(
    def: &StudyDef,
    drives: &Drives,
    options: &StudyOptions,
    x5: &Vehicle,
    leaf: &Vehicle,
) -> Result<HashMap<(usize, usize, usize), Arc<Trace>>> {
    let mut wanted: Vec<(usize, usize, usize)> = Vec::new();
    for figure in &def.figures {
        if let FigureDef::Traces { cells, .. } = figure {
            for &cell in cells {
                if !wanted.contains(&cell) {
                    wanted.push(cell);
                }
            }
        }
    }
    let sim = SimOptions { keep_trace: true, ..SimOptions::default() };
    let traced: Vec<Option<(CellRef, Arc<Trace>)>> = wanted
        .par_iter()
        .map(|&(t, r, c)| -> Result<_> {
            let spec = &def.tables[t].cells[r][c];
            let seed = options.seeds_for(spec.drive)[0];
            let (Some(Availability::Available(cycle)), ModelKind::Avm) = (drives.get(&(spec.drive, seed)), spec.model)
            else {
                return Ok(None);
            };
            let mut cycle = cycle.clone();
            if spec.flat {
                cycle.grade = None;
            }
            let base = if spec.vehicle == VehicleId::X5 { x5 } else { leaf };
            let (vehicle, scenario) = spec.build(base, cycle.kind)?;
            let (_, trace) = avm::simulate(&vehicle, &scenario, spec.mode, &cycle, &sim)?;
            Ok(trace.map(|trace| ((t, r, c), Arc::new(trace))))
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(traced.into_iter().flatten().collect())
}
