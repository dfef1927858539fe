//! The thesis's parameter studies as data (layouts and conditions: spec thesis-tables.md).
//!
//! Every function returns a [`StudyDef`]; none runs anything. Choices where the thesis is
//! silent are named in the doc comments and on the pages (the `conditions` lines).

use super::{Axis, Change, DriveId, FigureDef, Metric, Part, RunSpec, StudyDef, TableDef, TraceSignal, VehicleId};
use crate::model::Mode;
use crate::scenario::Grid;

/// Names accepted by `routes2report study NAME` (besides `all`), in page order.
pub const NAMES: [&str; 10] =
    ["vehicles", "modes", "efficiency", "mass", "aux", "traffic", "height", "driver", "recuperation", "speed"];

/// The study called `name`, or `None`.
pub fn by_name(name: &str) -> Option<StudyDef> {
    Some(match name {
        "vehicles" => vehicles(),
        "modes" => modes(),
        "efficiency" => efficiency(),
        "mass" => mass(),
        "aux" => aux(),
        "traffic" => traffic(),
        "height" => height(),
        "driver" => driver(),
        "recuperation" => recuperation(),
        "speed" => speed(),
        _ => return None,
    })
}

/// All studies in page order.
pub fn all() -> Vec<StudyDef> {
    NAMES.iter().filter_map(|name| by_name(name)).collect()
}

/// The drives of Tables 12-14.
const CYCLE_COLUMNS: [DriveId; 4] = [DriveId::Jc08, DriveId::Nedc, DriveId::RealWorldDrive, DriveId::Sdp(1)];

/// Recuperation limit standing for "unlimited" (Table 21), kW: far above any braking power.
pub const UNLIMITED_RECUPERATION_KW: f64 = 1.0e6;

/// Grid of the electric-path efficiency and specific fuel consumption maps (Figs. 18-19): the
/// range of Table 15 (80-90 %, 188-212 g/kWh) in 25 steps each; the centre is the base run.
pub const MAP_STEPS: usize = 25;
pub const MAP_ETA_RANGE: (f64, f64) = (0.80, 0.90);
pub const MAP_SFC_RANGE_G_PER_KWH: (f64, f64) = (188.0, 212.0);

/// Auxiliary power levels of Table 17: (label, small consumers W, air conditioning W, other big
/// consumers W). Our reading of "750 + 2500 W" and "750 + 4500 W": the air conditioning has
/// stages of 1000 W up to 3000 W and the other big consumers 1500 W at most (Table 2), so
/// 2500 W = 1000 W AC + 1500 W big consumers and 4500 W = 3000 W AC + 1500 W. The split matters
/// in hybrid mode, where small consumers run from the engine and big ones from the battery.
pub const AUX_LEVELS: [(&str, f64, f64, f64); 5] = [
    ("350 W", 350.0, 0.0, 0.0),
    ("750 W", 750.0, 0.0, 0.0),
    ("750 + 1000 W", 750.0, 1000.0, 0.0),
    ("750 + 2500 W", 750.0, 1000.0, 1500.0),
    ("750 + 4500 W", 750.0, 3000.0, 1500.0),
];

/// Full auxiliary power of the speed study (Table 2 maxima, `scenario::FULL_AUX_LOADS_W`).
pub const FULL_AUX: (f64, f64, f64) = crate::scenario::FULL_AUX_LOADS_W;

fn drive_axes(drives: &[DriveId]) -> Vec<Axis> {
    drives.iter().enumerate().map(|(k, d)| Axis::new(d.label(), k as f64)).collect()
}

fn mode_axes(modes: &[Mode]) -> Vec<Axis> {
    modes.iter().enumerate().map(|(k, m)| Axis::new(m.thesis_label(), k as f64)).collect()
}

fn linspace(range: (f64, f64), steps: usize) -> Vec<f64> {
    (0..steps).map(|k| range.0 + (range.1 - range.0) * k as f64 / (steps - 1) as f64).collect()
}

/// "EC rate / CO2 (CO2 in the thesis's convention)".
fn ec_co2() -> Vec<Part> {
    vec![Part::Value(Metric::EcRate, 2), Part::Value(Metric::Co2, 3), Part::Paren(Metric::Co2Thesis, 3)]
}

fn aux_changes(spec: RunSpec, small_w: f64, ac_w: f64, big_w: f64) -> RunSpec {
    spec.with(Change::SmallConsumersW(small_w)).with(Change::AirConditioningW(ac_w)).with(Change::BigConsumersW(big_w))
}

const PHEV_CONDITIONS: &str = "BMW X5 40e (Table 5), initial SoC 100 %.";

/// The PHEV line, the study's own lines, then the common conditions.
fn phev_conditions(extra: Vec<String>) -> Vec<String> {
    let mut lines = vec![PHEV_CONDITIONS.to_string()];
    lines.extend(extra);
    lines.extend(common_conditions());
    lines
}

fn common_conditions() -> Vec<String> {
    vec![
        "Standardised cycles (JC08, NEDC): small consumers 350 W, big consumers off, no automatic switch to hybrid.".into(),
        "Real and synthetic drives (RWD, SDP): 750 W small consumers + 1000 W air conditioning, automatic switch to hybrid below 10 % SoC.".into(),
        "Grid: Japanese mix (0.506 kg/kWh) for JC08 and the Nagoya drive, Austrian (0.219 kg/kWh) for NEDC and RWD.".into(),
        "EC rate = (battery + fuel energy) / distance; CO2 = battery kWh x grid factor + fuel kg x 3.908. In parentheses: the thesis's convention, fuel litres x 3.908 (a kg factor applied to litres, about 35 % higher for fuel).".into(),
    ]
}

/// Table 12: Nissan Leaf vs BMW X5 40e, both all electric (η 85 %).
pub fn vehicles() -> StudyDef {
    let vehicles = [VehicleId::Leaf, VehicleId::X5];
    let table = TableDef::grid(
        "table12",
        "Table 12: Nissan Leaf vs BMW X5 40e, all electric",
        "Vehicle",
        vehicles.iter().enumerate().map(|(k, v)| Axis::new(v.label(), k as f64)).collect(),
        drive_axes(&CYCLE_COLUMNS),
        ec_co2(),
        |r, c| RunSpec::new(vehicles[r], Mode::Electric, CYCLE_COLUMNS[c]),
    )
    .with_pct_row("Percentage increase", 0, 1)
    .with_average();
    let models = ["AVM", "LTM (no auxiliary loads)", "LTM with auxiliary loads"];
    let ltm_table = TableDef::grid(
        "leaf-avm-ltm",
        "Nissan Leaf: averaged value model vs look-up-table model (thesis section 6)",
        "Model",
        models.iter().enumerate().map(|(k, m)| Axis::new(*m, k as f64)).collect(),
        drive_axes(&CYCLE_COLUMNS),
        ec_co2(),
        |r, c| {
            let spec = RunSpec::new(VehicleId::Leaf, Mode::Electric, CYCLE_COLUMNS[c]);
            match r {
                0 => spec,
                1 => spec.ltm(),
                _ => spec.ltm().with(Change::LtmAuxLoads(true)),
            }
        },
    )
    .with_pct_row("LTM against AVM", 0, 1)
    .with_average()
    .with_note("The LTM (model::ltm) has no auxiliary loads unless asked, like the thesis's Nagoya model; the third row adds the drive's auxiliary loads and the battery base load.");
    let mut conditions = vec!["Both vehicles all electric, electric-path efficiency 85 %, initial SoC 100 %.".into()];
    conditions.extend(common_conditions());
    StudyDef {
        name: "vehicles",
        title: "Compact EV vs full-size PHEV".into(),
        thesis: "Table 12".into(),
        conditions,
        tables: vec![table, ltm_table],
        figures: vec![FigureDef::SavingBars {
            table: 0,
            metrics: vec![Metric::EcRate, Metric::Co2],
            reference_row: 1,
            title: "Energy and CO2 saving of the Leaf against the X5, %".into(),
        }],
    }
}

/// Tables 13-14 and Fig. 17: the X5 in the four drive modes.
pub fn modes() -> StudyDef {
    let modes = Mode::ALL;
    let cell = |r: usize, c: usize| RunSpec::new(VehicleId::X5, modes[r], CYCLE_COLUMNS[c]);
    let t13 = TableDef::grid(
        "table13",
        "Table 13: energy consumption rate per drive mode",
        "Mode",
        mode_axes(&modes),
        drive_axes(&CYCLE_COLUMNS),
        vec![Part::Value(Metric::EcRate, 2)],
        cell,
    )
    .with_average();
    let t14 = TableDef::grid(
        "table14",
        "Table 14: CO2 with the Austrian mix / with the Japanese mix",
        "Mode",
        mode_axes(&modes),
        drive_axes(&CYCLE_COLUMNS),
        vec![
            Part::Value(Metric::Co2At(Grid::Austria), 3),
            Part::Value(Metric::Co2At(Grid::Japan), 3),
            Part::Paren(Metric::Co2ThesisAt(Grid::Austria), 3),
            Part::Paren(Metric::Co2ThesisAt(Grid::Japan), 3),
        ],
        cell,
    )
    .with_average();
    let conditions = phev_conditions(vec!["Table 14 gives both grid mixes for every drive.".into()]);
    StudyDef {
        name: "modes",
        title: "Drive modes of the PHEV".into(),
        thesis: "Tables 13-14, Fig. 17".into(),
        conditions,
        tables: vec![t13, t14],
        figures: vec![
            FigureDef::SavingBars {
                table: 0,
                metrics: vec![Metric::EcRate],
                reference_row: 3,
                title: "Fig. 17: energy saving per electrification stage against ICE, %".into(),
            },
            FigureDef::SavingBars {
                table: 0,
                metrics: vec![Metric::Co2],
                reference_row: 3,
                title: "Fig. 17: CO2 saving per electrification stage against ICE (drive's grid), %".into(),
            },
        ],
    }
}

/// Table 15 and Figs. 18-19: electric-path efficiency x specific fuel consumption on RWD.
/// The maps are drawn for hybrid and plug-in mode, the two modes that use both paths (our
/// reading of which modes Figs. 18 and 19 show).
pub fn efficiency() -> StudyDef {
    let etas = [0.80, 0.85, 0.90];
    let sfcs = [188.0, 200.0, 212.0];
    let mut tables: Vec<TableDef> = Mode::ALL
        .iter()
        .map(|&mode| {
            TableDef::grid(
                format!("table15-{}", mode.as_str()),
                format!("Table 15 ({}): EC rate / change against 85 % and 200 g/kWh", mode.thesis_label()),
                "η_ep \\ b_e",
                etas.iter().map(|&e| Axis::new(format!("{:.0} %", e * 100.0), e * 100.0)).collect(),
                sfcs.iter().map(|&b| Axis::new(format!("{b:.0} g/kWh"), b)).collect(),
                vec![Part::Value(Metric::EcRate, 2), Part::ChangeVs { metric: Metric::EcRate, row: 1, col: 1 }],
                |r, c| {
                    RunSpec::new(VehicleId::X5, mode, DriveId::RealWorldDrive)
                        .with(Change::ElectricPathEfficiency(etas[r]))
                        .with(Change::SfcGPerKwh(sfcs[c]))
                },
            )
        })
        .collect();
    let map_etas = linspace(MAP_ETA_RANGE, MAP_STEPS);
    let map_sfcs = linspace(MAP_SFC_RANGE_G_PER_KWH, MAP_STEPS);
    let centre = MAP_STEPS / 2;
    let mut figures = Vec::new();
    for (fig, mode) in [(18, Mode::Hybrid), (19, Mode::Plugin)] {
        let etas = map_etas.clone();
        let sfcs = map_sfcs.clone();
        tables.push(
            TableDef::grid(
                format!("map-{}", mode.as_str()),
                format!("{MAP_STEPS} x {MAP_STEPS} grid ({})", mode.thesis_label()),
                "η_ep \\ b_e",
                etas.iter().map(|&e| Axis::new(format!("{:.2} %", e * 100.0), e * 100.0)).collect(),
                sfcs.iter().map(|&b| Axis::new(format!("{b:.1} g/kWh"), b)).collect(),
                vec![Part::Value(Metric::EcRate, 3)],
                move |r, c| {
                    RunSpec::new(VehicleId::X5, mode, DriveId::RealWorldDrive)
                        .with(Change::ElectricPathEfficiency(etas[r]))
                        .with(Change::SfcGPerKwh(sfcs[c]))
                },
            )
            .hidden(),
        );
        figures.push(FigureDef::ColourMap {
            table: tables.len() - 1,
            metric: Metric::EcRate,
            reference: (centre, centre),
            title: format!(
                "Fig. {fig}: change of the EC rate against 85 % / 200 g/kWh, {} mode, %",
                mode.thesis_label()
            ),
            x_label: "specific fuel consumption b_e, g/kWh".into(),
            y_label: "electric-path efficiency η_ep, %".into(),
        });
    }
    let conditions = phev_conditions(vec![
        "Real-world drive (RWD) with 750 W + 1000 W air conditioning.".into(),
        format!(
            "Colour maps: {MAP_STEPS} x {MAP_STEPS} runs per mode over η_ep {:.0}-{:.0} % and b_e {:.0}-{:.0} g/kWh (the range of Table 15).",
            MAP_ETA_RANGE.0 * 100.0,
            MAP_ETA_RANGE.1 * 100.0,
            MAP_SFC_RANGE_G_PER_KWH.0,
            MAP_SFC_RANGE_G_PER_KWH.1
        ),
    ]);
    StudyDef {
        name: "efficiency",
        title: "Efficiency variation".into(),
        thesis: "Table 15, Figs. 18-19".into(),
        conditions,
        tables,
        figures,
    }
}

/// Table 16 and Fig. 20: X5 mass variation in plug-in mode.
pub fn mass() -> StudyDef {
    let masses = [2377.0, 2615.0, 2853.0];
    let drives = [DriveId::RealWorldDrive, DriveId::Sdp(2)];
    let table = TableDef::grid(
        "table16",
        "Table 16: mass variation, plug-in hybrid mode",
        "Mass",
        masses.iter().map(|&m| Axis::new(format!("{m:.0} kg"), m)).collect(),
        drive_axes(&drives),
        ec_co2(),
        |r, c| RunSpec::new(VehicleId::X5, Mode::Plugin, drives[c]).with(Change::MassKg(masses[r])),
    );
    let conditions =
        phev_conditions(vec!["Plug-in hybrid mode; 2377 kg is the driving mass of Table 5, +10 % and +20 %.".into()]);
    StudyDef {
        name: "mass",
        title: "Vehicle mass".into(),
        thesis: "Table 16, Fig. 20".into(),
        conditions,
        tables: vec![table],
        figures: vec![FigureDef::LinesOverRows {
            table: 0,
            metric: Metric::EcRate,
            title: "Fig. 20: EC rate over vehicle mass".into(),
            x_label: "mass, kg".into(),
        }],
    }
}

/// Table 17 and Figs. 21-22: auxiliary power variation.
pub fn aux() -> StudyDef {
    let rows = [
        (Mode::Electric, DriveId::RealWorldDrive),
        (Mode::Electric, DriveId::Sdp(3)),
        (Mode::Hybrid, DriveId::RealWorldDrive),
        (Mode::Hybrid, DriveId::Sdp(3)),
    ];
    let table = TableDef::grid(
        "table17",
        "Table 17: auxiliary power variation",
        "Mode, drive",
        rows.iter()
            .enumerate()
            .map(|(k, (m, d))| Axis::new(format!("{}, {}", m.thesis_label(), d.label()), k as f64))
            .collect(),
        AUX_LEVELS.iter().map(|l| Axis::new(l.0, l.1 + l.2 + l.3)).collect(),
        ec_co2(),
        |r, c| {
            let (_, small, ac, big) = AUX_LEVELS[c];
            aux_changes(RunSpec::new(VehicleId::X5, rows[r].0, rows[r].1), small, ac, big)
        },
    );
    let conditions = phev_conditions(vec!["Auxiliary power replaces the drive's default; 750 + 2500 W = 750 W small consumers + 1000 W air conditioning + 1500 W other big consumers, 750 + 4500 W = 750 + 3000 W AC + 1500 W (our reading of Table 2's stages).".into()]);
    StudyDef {
        name: "aux",
        title: "Auxiliary power".into(),
        thesis: "Table 17, Figs. 21-22".into(),
        conditions,
        tables: vec![table],
        figures: vec![
            FigureDef::Lines {
                table: 0,
                metric: Metric::EcRate,
                title: "Fig. 21: EC rate over auxiliary power".into(),
                x_label: "auxiliary power, W".into(),
                saving: false,
            },
            FigureDef::Lines {
                table: 0,
                metric: Metric::DriveEfficiencyPct,
                title: "Fig. 22: drive efficiency over auxiliary power".into(),
                x_label: "auxiliary power, W".into(),
                saving: false,
            },
        ],
    }
}

/// Tables 18-20 and Fig. 24: speed profiles 1-4 of the Nagoya drive.
pub fn traffic() -> StudyDef {
    let modes = Mode::ALL;
    let what = [(18, 2, "traffic"), (19, 3, "speed"), (20, 4, "speed")];
    let mut tables: Vec<TableDef> = what
        .iter()
        .map(|&(number, profile, kind)| {
            let profiles = [1u8, profile];
            TableDef::grid(
                format!("table{number}"),
                format!("Table {number}: {kind}, Profile 1 vs Profile {profile}"),
                "Profile",
                profiles.iter().map(|&p| Axis::new(format!("Profile {p}"), p as f64)).collect(),
                mode_axes(&modes),
                vec![Part::Value(Metric::EcRate, 2)],
                |r, c| RunSpec::new(VehicleId::X5, modes[c], DriveId::Sdp(profiles[r])),
            )
            .with_pct_row("Percentage", 0, 1)
        })
        .collect();
    tables.push(
        TableDef::grid(
            "profiles",
            "All four profiles",
            "Profile",
            (1..=4).map(|p| Axis::new(format!("Profile {p}"), p as f64)).collect(),
            mode_axes(&modes),
            vec![
                Part::Value(Metric::EcRate, 2),
                Part::Value(Metric::DriveEfficiencyPct, 1),
                Part::Value(Metric::AvgSpeedKmh, 1),
            ],
            |r, c| RunSpec::new(VehicleId::X5, modes[c], DriveId::Sdp(r as u8 + 1)),
        )
        .hidden(),
    );
    let conditions = phev_conditions(vec![
        "Synthetic Nagoya drive with the speed and stop settings of Profiles 1-4 (thesis Table 9).".into(),
    ]);
    StudyDef {
        name: "traffic",
        title: "Traffic and speed profiles".into(),
        thesis: "Tables 18-20, Fig. 24".into(),
        conditions,
        tables,
        figures: vec![FigureDef::Scatter {
            table: 3,
            x: Metric::AvgSpeedKmh,
            y: Metric::DriveEfficiencyPct,
            title: "Fig. 24: drive efficiency over average speed (Profiles 1-4)".into(),
        }],
    }
}

/// Table 21: SDP1 with and without its height profile.
pub fn height() -> StudyDef {
    let cols = [
        ("ICE", Mode::Ice, None),
        ("All electric, 20 kW recuperation", Mode::Electric, Some(20.0)),
        ("All electric, unlimited recuperation", Mode::Electric, Some(UNLIMITED_RECUPERATION_KW)),
    ];
    let table = TableDef::grid(
        "table21",
        "Table 21: height profile vs flat road, SDP1",
        "Scenario",
        vec![Axis::new("Flat", 0.0), Axis::new("With height profile", 1.0)],
        cols.iter().enumerate().map(|(k, c)| Axis::new(c.0, k as f64)).collect(),
        vec![Part::Value(Metric::EcRate, 2)],
        |r, c| {
            let mut spec = RunSpec::new(VehicleId::X5, cols[c].1, DriveId::Sdp(1));
            if let Some(kw) = cols[c].2 {
                spec = spec.with(Change::MaxRecuperationKw(kw));
            }
            if r == 0 { spec.flat() } else { spec }
        },
    )
    .with_pct_row("Percentage", 0, 1);
    let conditions = phev_conditions(vec![format!(
        "Flat = the same speed trace without its grade; unlimited recuperation = {UNLIMITED_RECUPERATION_KW:.0} kW."
    )]);
    StudyDef {
        name: "height",
        title: "Height profile".into(),
        thesis: "Table 21".into(),
        conditions,
        tables: vec![table],
        figures: Vec::new(),
    }
}

/// Table 22: PI driver gains in plug-in mode on SDP1.
pub fn driver() -> StudyDef {
    let ps = [1.0, 1.5];
    let is = [0.0, 0.097334, 1.0];
    let table = TableDef::grid(
        "table22",
        "Table 22: driver gains, plug-in hybrid mode, SDP1",
        "P \\ I",
        ps.iter().map(|&p| Axis::new(format!("P = {p}"), p)).collect(),
        is.iter().map(|&i| Axis::new(format!("I = {i}"), i)).collect(),
        vec![Part::Value(Metric::EcRate, 2), Part::Value(Metric::ControlErrorPct, 3)],
        |r, c| {
            RunSpec::new(VehicleId::X5, Mode::Plugin, DriveId::Sdp(1))
                .with(Change::DriverP(ps[r]))
                .with(Change::DriverI(is[c]))
        },
    );
    let conditions = phev_conditions(vec!["PI driver of Eq. 1 with anti-windup.".into()]);
    StudyDef {
        name: "driver",
        title: "Driver (PI gains)".into(),
        thesis: "Table 22".into(),
        conditions,
        tables: vec![table],
        figures: vec![
            FigureDef::Lines {
                table: 0,
                metric: Metric::ControlErrorPct,
                title: "Relative control error over the integral gain".into(),
                x_label: "I".into(),
                saving: false,
            },
            driver_traces(
                vec![(0, 0, 1)],
                vec![TraceSignal::TargetSpeedKmh, TraceSignal::SpeedKmh],
                "Fig. 27: target and actual speed, P = 1, I = 0.097334",
                "speed, km/h",
            ),
            driver_traces(
                THREE_GAINS.to_vec(),
                vec![TraceSignal::SpeedErrorKmh],
                "Fig. 26: speed error for three gain settings",
                "target - actual speed, km/h",
            ),
            driver_traces(
                THREE_GAINS.to_vec(),
                vec![TraceSignal::ControllerOutput],
                "Fig. 25: controller output for three gain settings",
                "controller output u (Eq. 1)",
            ),
        ],
    }
}

/// Time window of the driver figures, s (the start of SDP1: stops, ramps, steady stretches).
pub const DRIVER_WINDOW_S: (f64, f64) = (0.0, 240.0);

/// Cells of Table 22 drawn in Figs. 25-26: (P 1, I 0), (P 1, I 0.097334), (P 1.5, I 1).
const THREE_GAINS: [(usize, usize, usize); 3] = [(0, 0, 0), (0, 0, 1), (0, 1, 2)];

fn driver_traces(
    cells: Vec<(usize, usize, usize)>,
    signals: Vec<TraceSignal>,
    title: &str,
    y_label: &str,
) -> FigureDef {
    FigureDef::Traces { cells, signals, window_s: DRIVER_WINDOW_S, title: title.into(), y_label: y_label.into() }
}

/// Table 23 and Fig. 28: maximum recuperation power.
pub fn recuperation() -> StudyDef {
    let limits = [0.0, 20.0, 40.0, 60.0, 80.0];
    let rows: Vec<(Mode, DriveId)> = [Mode::Electric, Mode::Plugin]
        .iter()
        .flat_map(|&m| [DriveId::Jc08, DriveId::RealWorldDrive, DriveId::Sdp(3)].map(|d| (m, d)))
        .collect();
    let table = TableDef::grid(
        "table23",
        "Table 23: maximum recuperation power",
        "Mode, drive",
        rows.iter()
            .enumerate()
            .map(|(k, (m, d))| Axis::new(format!("{}, {}", m.thesis_label(), d.label()), k as f64))
            .collect(),
        limits.iter().map(|&kw| Axis::new(format!("{kw:.0} kW"), kw)).collect(),
        vec![Part::Value(Metric::EcRate, 2)],
        |r, c| RunSpec::new(VehicleId::X5, rows[r].0, rows[r].1).with(Change::MaxRecuperationKw(limits[c])),
    )
    .with_note(
        "The limit is the battery's maximum charging power (Tables 5-6): in plug-in mode it also caps the engine's \
         charging at low load (section 3.2.4), so the plug-in rows mix recuperation with engine charging.",
    );
    let conditions = phev_conditions(Vec::new());
    StudyDef {
        name: "recuperation",
        title: "Recuperation limit".into(),
        thesis: "Table 23, Fig. 28".into(),
        conditions,
        tables: vec![table],
        figures: vec![
            FigureDef::Lines {
                table: 0,
                metric: Metric::EcRate,
                title: "Fig. 28: saving against no recuperation, %".into(),
                x_label: "maximum recuperation power, kW".into(),
                saving: true,
            },
            FigureDef::Traces {
                cells: vec![(0, 0, 1)],
                signals: vec![TraceSignal::WheelPowerKw, TraceSignal::RecuperationKw],
                window_s: (0.0, 1300.0),
                title: "Fig. 29: driving power and recuperated power with the 20 kW limit, all electric, JC08".into(),
                y_label: "power, kW".into(),
            },
        ],
    }
}

/// Figs. 3, 4, 23: consumption over constant speed, ICE and EV, 350 W and full auxiliary power.
pub fn speed() -> StudyDef {
    let speeds: Vec<u32> = (2..=26).map(|k| k * 5).collect();
    let (small, ac, big) = FULL_AUX;
    let cols: [(&str, VehicleId, Mode, bool); 6] = [
        ("X5 ICE, 350 W", VehicleId::X5, Mode::Ice, false),
        ("X5 ICE, full aux", VehicleId::X5, Mode::Ice, true),
        ("X5 electric, 350 W", VehicleId::X5, Mode::Electric, false),
        ("X5 electric, full aux", VehicleId::X5, Mode::Electric, true),
        ("Leaf, 350 W", VehicleId::Leaf, Mode::Electric, false),
        ("Leaf, full aux", VehicleId::Leaf, Mode::Electric, true),
    ];
    let table = TableDef::grid(
        "speed",
        "Consumption over constant speed: EC rate / mean source power",
        "Speed",
        speeds.iter().map(|&v| Axis::new(format!("{v} km/h"), v as f64)).collect(),
        cols.iter().enumerate().map(|(k, c)| Axis::new(c.0, k as f64)).collect(),
        vec![Part::Value(Metric::EcRate, 2), Part::Value(Metric::SourcePowerKw, 2)],
        |r, c| {
            let (_, vehicle, mode, full) = cols[c];
            let spec = RunSpec::new(vehicle, mode, DriveId::ConstantKmh(speeds[r]));
            if full { aux_changes(spec, small, ac, big) } else { spec }
        },
    );
    let conditions = vec![
        format!(
            "Constant speed on a flat road for {:.0} s, starting at speed (steady state).",
            super::CONSTANT_SPEED_DURATION_S
        ),
        format!(
            "350 W = test-cycle small consumers; full aux = {small:.0} W + {ac:.0} W air conditioning + {big:.0} W other big consumers (Table 2 maxima)."
        ),
        "Distance-related consumption = EC rate (kWh/100 km); time-related = mean power from the sources (kW).".into(),
    ];
    StudyDef {
        name: "speed",
        title: "Consumption over constant speed".into(),
        thesis: "Figs. 3, 4, 23".into(),
        conditions,
        tables: vec![table],
        figures: vec![
            FigureDef::LinesOverRows {
                table: 0,
                metric: Metric::EcRate,
                title: "Figs. 3, 4, 23: distance-related consumption over speed".into(),
                x_label: "speed, km/h".into(),
            },
            FigureDef::LinesOverRows {
                table: 0,
                metric: Metric::SourcePowerKw,
                title: "Time-related consumption over speed".into(),
                x_label: "speed, km/h".into(),
            },
        ],
    }
}
