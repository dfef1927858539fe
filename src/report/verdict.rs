//! The first thing on the page (issue 25): which option is best on this drive, per criterion
//! (energy, fuel, CO2 on the selected grid, cost when prices are given), by how much, under
//! which conditions, and how sure the figures are.
//!
//! Options are the vehicle x mode runs. A report with several drives ranks the trip total
//! (every distinct drive summed per option); one drive ranks that drive. Alternative speed
//! profiles of one drive are alternatives, never summed (issue 32): the verdict is on the first
//! profile asked for, the others get a line each. Only runs that covered the whole distance
//! are ranked, on per-km figures; a run that stopped early (battery empty, fell behind) is
//! listed apart with where and why, and for a battery car what charging finishes the trip
//! (issue 29). Differences smaller than the model's stated uncertainty are called a tie.

use serde::Serialize;

use super::tables::{Row, Table, run_label};
use super::{DriveRuns, ReportInput};
use crate::scenario::Grid;
use crate::vehicle::Vehicle;

/// Prices for the cost ranking (any one currency): per kWh drawn from the grid, per litre of
/// fuel. Either may be missing; cost is ranked only when every option's energy has a price.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Prices {
    pub per_kwh: Option<f64>,
    pub per_l: Option<f64>,
}

/// Relative uncertainty of the AVM's energy with the thesis defaults: `validate` on the 2013
/// Leaf's D3 tests finds +6.9 % to +14.8 % against the measured battery energy (README,
/// "Validation against measured energy"); taken as ±10 % for a difference to count.
pub const THESIS_DEFAULT_UNCERTAINTY: f64 = 0.10;
/// The same after a `validate` calibration: hold-out cycles within about ±2 %.
pub const CALIBRATED_UNCERTAINTY: f64 = 0.02;

/// One option summed over the drives it ran on.
#[derive(Debug, Clone)]
pub struct OptionTotal {
    pub label: String,
    pub vehicle: String,
    pub distance_km: f64,
    pub energy_kwh: f64,
    pub battery_kwh: f64,
    pub grid_kwh: f64,
    pub fuel_l: f64,
    pub co2_kg: f64,
    pub completed: bool,
    /// Why the option is not complete (the first run's reason), `None` when it is.
    pub shortfall: Option<String>,
    /// Whether it stopped because the battery ran empty (an electric run cut short).
    pub battery_empty: bool,
    /// The distance its drives asked for, km.
    pub target_km: f64,
    /// The ids of the runs summed (`results.csv`'s `run_id`).
    pub run_ids: Vec<String>,
}

impl OptionTotal {
    fn per_100km(&self, value: f64) -> f64 {
        if self.distance_km > 0.0 { value / self.distance_km * 100.0 } else { f64::NAN }
    }
    /// Cost with the prices, when every energy it uses has one.
    pub fn cost(&self, prices: Prices, charging_efficiency: f64) -> Option<f64> {
        let electricity = self.battery_kwh / charging_efficiency;
        let power = if self.battery_kwh.abs() > 1e-9 { Some(electricity * prices.per_kwh?) } else { Some(0.0) };
        let fuel = if self.fuel_l > 1e-9 { Some(self.fuel_l * prices.per_l?) } else { Some(0.0) };
        Some(power? + fuel?)
    }
}

/// The verdict block of the page.
#[derive(Debug, Serialize)]
pub struct Verdict {
    /// "On the trip" / "On Profile 1 (SDP1)".
    pub scope: String,
    /// One sentence per criterion, the CO2 one first.
    pub lines: Vec<VerdictLine>,
    pub ranking: Table,
    /// The conditions the verdict holds under.
    pub conditions: String,
    /// How sure the figures are.
    pub uncertainty: String,
    /// The same, machine-readable (`run.json`'s `verdict`).
    #[serde(skip)]
    pub record: VerdictRecord,
}

/// The verdict for `run.json`: per criterion the winner, the runs compared and the runs left
/// out with their reason.
#[derive(Debug, Clone, Serialize)]
pub struct VerdictRecord {
    pub scope: String,
    /// The speed profile the verdict is on, when the drive was driven with alternatives.
    pub profile: Option<String>,
    /// Distinct drives summed (the trip total; alternatives of one drive are never summed).
    pub drives_summed: usize,
    pub criteria: Vec<CriterionRecord>,
    /// Runs not ranked (stopped early or short of the distance), with where and why.
    pub left_out: Vec<LeftOut>,
    /// The verdict on each other speed profile of the same drive(s).
    pub alternatives: Vec<VerdictRecord>,
}

#[derive(Debug, Clone, Serialize)]
pub struct CriterionRecord {
    pub criterion: String,
    /// The unit of the compared values (per km: the runs covered the same distance).
    pub unit: String,
    /// The winning option and its run id(s) (one per drive summed).
    pub winner: Option<String>,
    pub winner_run_ids: Vec<String>,
    pub compared: Vec<Compared>,
    pub left_out: Vec<LeftOutOf>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Compared {
    pub option: String,
    pub run_ids: Vec<String>,
    pub value: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct LeftOutOf {
    pub option: String,
    pub run_ids: Vec<String>,
    pub reason: String,
}

#[derive(Debug, Serialize)]
pub struct VerdictLine {
    pub criterion: String,
    /// The best option's label.
    pub best: String,
    pub text: String,
}

/// A number with three significant digits (the model's uncertainty is a few to 15 %).
pub fn sig3(value: f64) -> String {
    if !value.is_finite() {
        return "n/a".into();
    }
    if value == 0.0 {
        return "0".into();
    }
    let digits = (2 - value.abs().log10().floor() as i32).clamp(0, 6) as usize;
    format!("{value:.digits$}")
}

/// The options of the given drives: each vehicle x mode summed over them (in run order).
pub fn option_totals(input: &ReportInput, drives: &[&DriveRuns]) -> Vec<OptionTotal> {
    let grid = input.scenario.grid;
    let mut out: Vec<OptionTotal> = Vec::new();
    for drive in drives {
        let target_km = drive.cycle.key_data().distance_m / 1000.0;
        for run in &drive.runs {
            let r = &run.result;
            let label = run_label(r);
            let idx = match out.iter().position(|o| o.label == label) {
                Some(idx) => idx,
                None => {
                    out.push(OptionTotal {
                        label,
                        vehicle: r.vehicle.clone(),
                        distance_km: 0.0,
                        energy_kwh: 0.0,
                        battery_kwh: 0.0,
                        grid_kwh: 0.0,
                        fuel_l: 0.0,
                        co2_kg: 0.0,
                        completed: true,
                        shortfall: None,
                        battery_empty: false,
                        target_km: 0.0,
                        run_ids: Vec::new(),
                    });
                    out.len() - 1
                }
            };
            let o = &mut out[idx];
            o.distance_km += r.distance_km;
            o.target_km += target_km;
            o.energy_kwh += r.energy_kwh;
            o.battery_kwh += r.battery_kwh;
            o.grid_kwh += r.co2_kg.electricity_kwh(grid);
            o.fuel_l += r.fuel_l;
            o.co2_kg += r.co2_kg.for_grid(grid);
            if !r.completed && o.completed {
                let text = r.shortfall_text();
                o.battery_empty = text.starts_with("battery empty") && r.fuel_l <= 1e-9;
                o.shortfall = Some(if drives.len() > 1 { format!("{}: {text}", drive.label) } else { text });
            }
            o.completed &= r.completed;
            o.run_ids.push(super::tables::run_id(input, drive, r, ""));
        }
    }
    out
}

/// Shares of the asked distance two runs may differ by and still count as the same distance
/// (a recorded drive's runs cover it exactly; a synthetic one's within the controller's error).
pub const SAME_DISTANCE_SHARE: f64 = 0.02;

/// A run left out of the ranking, with where and why.
#[derive(Debug, Clone, Serialize)]
pub struct LeftOut {
    pub option: String,
    pub run_ids: Vec<String>,
    pub reason: String,
    /// Where it stopped, km (of `target_km`).
    pub stopped_at_km: f64,
    pub target_km: f64,
    /// A battery car that ran empty: the battery energy the rest of the trip needs at its own
    /// consumption per km, the grid energy for it, and how many full charges of its usable
    /// battery that is.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub charge_to_finish_kwh: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub grid_to_finish_kwh: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub charges_to_finish: Option<u32>,
    /// The usable battery the charges are counted in, kWh (the vehicle's `battery_capacity_kwh`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub usable_battery_kwh: Option<f64>,
}

/// The options that covered the whole distance, and those left out with their reason.
fn comparable(options: &[OptionTotal], input: &ReportInput) -> (Vec<OptionTotal>, Vec<LeftOut>) {
    let full_km = options.iter().filter(|o| o.completed).map(|o| o.distance_km).fold(0.0, f64::max);
    let mut kept = Vec::new();
    let mut left = Vec::new();
    for o in options {
        let short_of_the_rest = full_km > 0.0 && o.distance_km < (1.0 - SAME_DISTANCE_SHARE) * full_km;
        if o.completed && !short_of_the_rest {
            kept.push(o.clone());
            continue;
        }
        let reason = o.shortfall.clone().unwrap_or_else(|| {
            format!("covered {} km of the {} km the others drove", sig3(o.distance_km), sig3(full_km))
        });
        let mut out = LeftOut {
            option: o.label.clone(),
            run_ids: o.run_ids.clone(),
            reason,
            stopped_at_km: o.distance_km,
            target_km: o.target_km,
            charge_to_finish_kwh: None,
            grid_to_finish_kwh: None,
            charges_to_finish: None,
            usable_battery_kwh: None,
        };
        let usable_kwh = input.vehicles.iter().find(|v| v.name == o.vehicle).map(|v| v.battery_capacity_kwh);
        if o.battery_empty
            && o.distance_km > 0.0
            && let Some(usable_kwh) = usable_kwh.filter(|c| *c > 0.0)
        {
            let rest_km = (o.target_km - o.distance_km).max(0.0);
            let kwh = o.battery_kwh.max(0.0) / o.distance_km * rest_km;
            out.charge_to_finish_kwh = Some(kwh);
            out.grid_to_finish_kwh = Some(kwh / input.scenario.charging_efficiency);
            out.charges_to_finish = Some((kwh / usable_kwh).ceil() as u32);
            out.usable_battery_kwh = Some(usable_kwh);
        }
        left.push(out);
    }
    (kept, left)
}

/// The page's sentence for a run left out.
fn left_out_text(l: &LeftOut, input: &ReportInput) -> String {
    let mut text = if l.stopped_at_km < (1.0 - SAME_DISTANCE_SHARE) * l.target_km {
        format!("{} stopped at km {} of {}: {}", l.option, sig3(l.stopped_at_km), sig3(l.target_km), l.reason)
    } else {
        format!("{} did not run as asked: {}", l.option, l.reason)
    };
    if let (Some(kwh), Some(grid), Some(n)) = (l.charge_to_finish_kwh, l.grid_to_finish_kwh, l.charges_to_finish) {
        let usable = l.usable_battery_kwh;
        text.push_str(&format!(
            ". To finish the trip at its own consumption it needs {} kWh more in the battery ({} kWh from the grid at \
             charging efficiency {}): {n} charge{} of its {} kWh usable battery",
            sig3(kwh),
            sig3(grid),
            input.scenario.charging_efficiency,
            if n == 1 { "" } else { "s" },
            usable.map(sig3).unwrap_or_else(|| "n/a".into())
        ));
    }
    text.push('.');
    text
}

/// The uncertainty of a vehicle's energy figures: calibrated by `validate` or the thesis's
/// defaults.
pub fn uncertainty_of(vehicle: Option<&Vehicle>) -> (f64, &'static str) {
    match vehicle {
        Some(v) if v.recuperation_efficiency.is_some() || v.quadratic_loss_w_per_kw2 > 0.0 => (
            CALIBRATED_UNCERTAINTY,
            "calibrated with `validate` (hold-out cycles within about ±2 % of the measured battery energy)",
        ),
        _ => (
            THESIS_DEFAULT_UNCERTAINTY,
            "thesis default parameters, not calibrated: `validate` finds them 7-15 % high against measured \
             battery energy (2013 Leaf, ANL D3 dyno tests); fuel figures are not validated against measurements",
        ),
    }
}

/// The drives the verdict is on, and the alternatives: when some drive of the file was driven
/// with more than one speed profile, the verdict is on the first profile asked for (its
/// drives summed when the file has several) and each other profile is an alternative.
fn scopes(input: &ReportInput) -> (Vec<&DriveRuns>, Vec<(String, Vec<&DriveRuns>)>) {
    let key = |d: &DriveRuns| d.profile.clone().unwrap_or_else(|| d.column.clone());
    let alternatives = input.drives.iter().any(|d| input.drives.iter().filter(|e| e.part == d.part).count() > 1);
    if !alternatives {
        return (input.drives.iter().collect(), Vec::new());
    }
    let mut groups: Vec<(String, Vec<&DriveRuns>)> = Vec::new();
    for d in &input.drives {
        match groups.iter_mut().find(|g| g.0 == key(d)) {
            Some(g) => g.1.push(d),
            None => groups.push((key(d), vec![d])),
        }
    }
    let first = groups.remove(0);
    (first.1, groups)
}

/// The verdict of the report.
pub fn verdict(input: &ReportInput, prices: Prices) -> Option<Verdict> {
    let (drives, alternatives) = scopes(input);
    let options = option_totals(input, &drives);
    if options.is_empty() {
        return None;
    }
    let (mut lines, mut record, compared, left) = scoped(input, &drives, prices)?;
    let profile = drives.first().and_then(|d| d.profile.clone());
    let parts = drives.len();
    let scope = match (parts, alternatives.is_empty()) {
        (1, true) => format!("On {} ({})", drives[0].label, drives[0].column),
        (_, true) => format!("On the whole trip ({parts} drives summed)"),
        (1, false) => format!(
            "On {} ({}), one of {} alternative speed profiles of the same drive (compared as alternatives, never summed)",
            drives[0].label,
            drives[0].column,
            alternatives.len() + 1
        ),
        (_, false) => format!(
            "On the whole trip ({parts} drives summed) with {}, one of {} alternative speed profiles (never summed)",
            crate::drive::profile_labels(profile.as_deref().unwrap_or("")).0,
            alternatives.len() + 1
        ),
    };
    record.scope = scope.clone();
    record.profile = profile;
    for (name, alt) in &alternatives {
        let Some((alt_lines, mut alt_record, _, _)) = scoped(input, alt, prices) else { continue };
        let (label, column) = crate::drive::profile_labels(name);
        alt_record.scope = format!("On {label} ({column}), an alternative of the same drive");
        alt_record.profile = Some(name.clone());
        if let Some(first) = alt_lines.first() {
            lines.push(VerdictLine {
                criterion: format!("Alternative {label} ({column})"),
                best: first.best.clone(),
                text: format!("{}: {}", first.criterion, first.text),
            });
        }
        record.alternatives.push(alt_record);
    }
    let eff = input.scenario.charging_efficiency;
    let grid = input.scenario.grid;
    let distance = options.iter().map(|o| o.target_km.max(o.distance_km)).fold(0.0, f64::max);
    let conditions = format!(
        "{} km, scenario {} ({:.0} W auxiliary loads, initial SoC {:.0} %), grid {}{}; AVM (thesis Eqs. 1-10); \
         compared per km on runs that covered the whole distance.{}",
        sig3(distance),
        input.scenario.name,
        input.scenario.aux_total_w(),
        input.scenario.initial_soc_pct,
        grid.describe(),
        if grid.per_grid_kwh() {
            format!(" on the energy drawn from the grid (charging efficiency {eff})")
        } else {
            ", on the battery's energy as in the thesis".to_string()
        },
        if left.is_empty() { "" } else { " * stopped early: not ranked (see \"Not ranked\")." }
    ) + &speed_notes(input);
    let margin = margin_of(input, &compared);
    Some(Verdict {
        scope,
        lines: std::mem::take(&mut lines),
        ranking: ranking(
            &compared,
            &options.iter().filter(|o| left.iter().any(|l| l.option == o.label)).cloned().collect::<Vec<_>>(),
            grid,
            prices,
            eff,
        ),
        conditions,
        uncertainty: uncertainty_text(input, margin),
        record,
    })
}

/// The largest stated uncertainty of the options compared.
fn margin_of(input: &ReportInput, options: &[OptionTotal]) -> f64 {
    let vehicle = |name: &str| input.vehicles.iter().find(|v| v.name == name);
    options.iter().map(|o| uncertainty_of(vehicle(&o.vehicle)).0).fold(0.0, f64::max)
}

/// "How sure": each vehicle's uncertainty and the tie margin.
fn uncertainty_text(input: &ReportInput, margin: f64) -> String {
    let mut groups: Vec<(&str, Vec<&str>)> = Vec::new();
    for v in &input.vehicles {
        let (_, text) = uncertainty_of(Some(v));
        match groups.iter_mut().find(|g| g.0 == text) {
            Some(g) => g.1.push(&v.name),
            None => groups.push((text, vec![&v.name])),
        }
    }
    let texts: Vec<String> = groups.iter().map(|(text, names)| format!("{}: {text}", names.join(", "))).collect();
    format!(
        "{}. Differences below {:.0} % are within that and called a tie; figures are shown with three \
         significant digits.",
        texts.join("; "),
        margin * 100.0
    )
}

type Scoped = (Vec<VerdictLine>, VerdictRecord, Vec<OptionTotal>, Vec<LeftOut>);

/// The criterion lines and records on one set of drives (summed per option): only the runs
/// that covered the whole distance, per km; the others in a "Not ranked" line.
fn scoped(input: &ReportInput, drives: &[&DriveRuns], prices: Prices) -> Option<Scoped> {
    let options = option_totals(input, drives);
    if options.is_empty() {
        return None;
    }
    let (options, left) = comparable(&options, input);
    let grid = input.scenario.grid;
    let eff = input.scenario.charging_efficiency;
    let margin = margin_of(input, &options);
    let mut lines = Vec::new();
    let mut criteria = Vec::new();
    let mut add = |found: Option<(VerdictLine, CriterionRecord)>| {
        if let Some((line, record)) = found {
            lines.push(line);
            criteria.push(record);
        }
    };
    let per_100 = |o: &OptionTotal, v: f64| o.per_100km(v);
    add(criterion(
        &format!("Lowest CO2 ({} grid)", grid.as_str()),
        &options,
        |o| Some(per_100(o, o.co2_kg) * 10.0),
        "g/km",
        margin,
        &left,
    ));
    add(criterion(
        "Lowest energy (battery + fuel's chemical energy)",
        &options,
        |o| Some(per_100(o, o.energy_kwh)),
        "kWh/100 km",
        margin,
        &left,
    ));
    add(fuel_criterion(&options, margin, &left));
    if prices.per_kwh.is_some() || prices.per_l.is_some() {
        add(criterion(
            "Lowest cost",
            &options,
            |o| o.cost(prices, eff).map(|c| per_100(o, c)),
            "per 100 km (given prices)",
            margin,
            &left,
        ));
    }
    if !left.is_empty() {
        lines.push(VerdictLine {
            criterion: "Not ranked".into(),
            best: String::new(),
            text: left.iter().map(|l| left_out_text(l, input)).collect::<Vec<_>>().join(" "),
        });
    }
    let record = VerdictRecord {
        scope: String::new(),
        profile: None,
        drives_summed: drives.iter().map(|d| d.part).collect::<std::collections::BTreeSet<_>>().len(),
        criteria,
        left_out: left.clone(),
        alternatives: Vec::new(),
    };
    Some((lines, record, options, left))
}

/// The fuel criterion: options that burn none win it outright; the others are ranked.
fn fuel_criterion(options: &[OptionTotal], margin: f64, left: &[LeftOut]) -> Option<(VerdictLine, CriterionRecord)> {
    let burners: Vec<OptionTotal> = options.iter().filter(|o| o.fuel_l > 1e-9).cloned().collect();
    let fuel = |o: &OptionTotal| Some(o.per_100km(o.fuel_l));
    if burners.is_empty() || burners.len() == options.len() {
        return criterion("Lowest fuel", &burners, fuel, "l/100 km", margin, left);
    }
    let none: Vec<&OptionTotal> = options.iter().filter(|o| o.fuel_l <= 1e-9).collect();
    let names: Vec<&str> = none.iter().map(|o| o.label.as_str()).collect();
    let of_burners = criterion("", &burners, fuel, "l/100 km", margin, &[])
        .map(|l| format!(" Of the others, {}", l.0.text))
        .unwrap_or_default();
    let line = VerdictLine {
        criterion: "Lowest fuel".into(),
        best: names[0].to_string(),
        text: format!(
            "{} burn{} no fuel on this drive.{of_burners}",
            names.join(", "),
            if names.len() == 1 { "s" } else { "" }
        ),
    };
    let record = CriterionRecord {
        criterion: "Lowest fuel".into(),
        unit: "l/100 km".into(),
        winner: Some(none[0].label.clone()),
        winner_run_ids: none[0].run_ids.clone(),
        compared: options
            .iter()
            .map(|o| Compared { option: o.label.clone(), run_ids: o.run_ids.clone(), value: o.per_100km(o.fuel_l) })
            .collect(),
        left_out: left_out_of(left),
    };
    Some((line, record))
}

fn left_out_of(left: &[LeftOut]) -> Vec<LeftOutOf> {
    left.iter()
        .map(|l| LeftOutOf { option: l.option.clone(), run_ids: l.run_ids.clone(), reason: l.reason.clone() })
        .collect()
}

/// " Speeds: ..." for each distinct source of the drives' speeds (one sentence per note).
fn speed_notes(input: &ReportInput) -> String {
    let mut notes: Vec<&str> = Vec::new();
    for d in &input.drives {
        if !d.speed_note.is_empty() && !notes.contains(&d.speed_note.as_str()) {
            notes.push(&d.speed_note);
        }
    }
    notes.iter().map(|n| format!(" {}{}.", n[..1].to_uppercase(), &n[1..])).collect()
}

/// The sentence and record of one criterion: the best option, its figure, and the gap to the
/// next; options without a figure (no price) are left out with that reason.
fn criterion(
    criterion: &str,
    options: &[OptionTotal],
    value: impl Fn(&OptionTotal) -> Option<f64>,
    unit: &str,
    margin: f64,
    left: &[LeftOut],
) -> Option<(VerdictLine, CriterionRecord)> {
    let mut ranked: Vec<(&OptionTotal, f64)> =
        options.iter().filter_map(|o| value(o).filter(|v| v.is_finite()).map(|v| (o, v))).collect();
    ranked.sort_by(|a, b| a.1.total_cmp(&b.1));
    let (best, best_value) = *ranked.first()?;
    let mut text = format!("{}, {} {unit}", best.label, sig3(best_value));
    if let Some(&(next, next_value)) = ranked.get(1) {
        let gap = next_value - best_value;
        let rel = if next_value.abs() > 1e-12 { gap / next_value.abs() } else { f64::NAN };
        if rel.is_finite() {
            text.push_str(&format!(
                " — {} {unit} ({:.0} %) less than the next, {} ({} {unit})",
                sig3(gap),
                rel * 100.0,
                next.label,
                sig3(next_value)
            ));
        } else {
            // Both at zero (a zero grid factor: every electric option emits nothing): a tie, and
            // the other criteria decide.
            text.push_str(&format!(" — tied with {} at {} {unit}: the other criteria decide", next.label, sig3(next_value)));
        }
        if rel.is_finite() && rel < margin {
            text.push_str(&format!(" — within the model's ±{:.0} %: a tie", margin * 100.0));
        }
    }
    text.push('.');
    let mut left_out = left_out_of(left);
    for o in options.iter().filter(|o| !ranked.iter().any(|(r, _)| r.label == o.label)) {
        left_out.push(LeftOutOf {
            option: o.label.clone(),
            run_ids: o.run_ids.clone(),
            reason: "no figure for this criterion (e.g. no price for an energy it uses)".into(),
        });
    }
    let record = CriterionRecord {
        criterion: criterion.to_string(),
        unit: unit.to_string(),
        winner: Some(best.label.clone()),
        winner_run_ids: best.run_ids.clone(),
        compared: ranked
            .iter()
            .map(|(o, v)| Compared { option: o.label.clone(), run_ids: o.run_ids.clone(), value: *v })
            .collect(),
        left_out,
    };
    Some((VerdictLine { criterion: criterion.to_string(), best: best.label.clone(), text }, record))
}

/// Every option with its figures per 100 km, ranked by CO2 on the selected grid.
fn ranking(options: &[OptionTotal], left: &[OptionTotal], grid: Grid, prices: Prices, eff: f64) -> Table {
    let co2_per_km = |o: &OptionTotal| o.per_100km(o.co2_kg);
    let mut ranked: Vec<&OptionTotal> = options.iter().collect();
    ranked.sort_by(|a, b| co2_per_km(a).total_cmp(&co2_per_km(b)));
    let best_co2 = ranked.first().map(|o| co2_per_km(o)).unwrap_or(f64::NAN);
    let with_cost = prices.per_kwh.is_some() || prices.per_l.is_some();
    let mut header: Vec<String> = [
        "Rank",
        "Option",
        "Energy kWh/100 km (battery + fuel)",
        "Battery kWh/100 km",
        "Fuel l/100 km",
        &format!("CO2 g/km ({})", grid.as_str()),
        "CO2 kg",
        "CO2 vs best",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    if with_cost {
        header.push("Cost per 100 km".into());
    }
    let n = ranked.len();
    let rows = ranked
        .iter()
        .chain(left.iter().collect::<Vec<_>>().iter())
        .enumerate()
        .map(|(k, o)| {
            let star = if o.completed { "" } else { "*" };
            let mut cells = vec![
                if k < n { (k + 1).to_string() } else { "–".into() },
                format!("{}{star}", o.label),
                sig3(o.per_100km(o.energy_kwh)),
                sig3(o.per_100km(o.battery_kwh)),
                if o.fuel_l > 1e-9 { sig3(o.per_100km(o.fuel_l)) } else { "–".into() },
                sig3(co2_per_km(o) * 10.0),
                sig3(o.co2_kg),
                if k >= n && o.distance_km < (1.0 - SAME_DISTANCE_SHARE) * o.target_km {
                    format!("not ranked: {} of {} km", sig3(o.distance_km), sig3(o.target_km))
                } else if k >= n {
                    "not ranked: not as asked".into()
                } else if k == 0 {
                    "best".into()
                } else if best_co2.abs() > 1e-12 {
                    format!("+{:.0} %", (co2_per_km(o) - best_co2) / best_co2.abs() * 100.0)
                } else {
                    format!("+{} g/km", sig3((co2_per_km(o) - best_co2) * 10.0))
                },
            ];
            if with_cost {
                cells.push(o.cost(prices, eff).map(|c| sig3(o.per_100km(c))).unwrap_or_else(|| "no price".into()));
            }
            Row { cells, derived: false }
        })
        .collect();
    Table {
        id: "ranking".into(),
        caption: if left.is_empty() {
            "Options ranked by CO2 per km on the selected grid".into()
        } else {
            "Options ranked by CO2 per km on the selected grid (* stopped early: listed last, not ranked)".into()
        },
        header,
        rows,
        label_columns: 2,
        notes: vec![
            "Energy adds the fuel's chemical energy (9.2 kWh/l) to the battery's: an engine's figure is not comparable \
             with a battery's; battery and fuel columns show each on its own."
                .into(),
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_significant_digits() {
        assert_eq!(sig3(15.274), "15.3");
        assert_eq!(sig3(0.04321), "0.0432");
        assert_eq!(sig3(1520.4), "1520");
        assert_eq!(sig3(2.0), "2.00");
    }

    #[test]
    fn cost_needs_a_price_for_each_energy_used() {
        let o = OptionTotal {
            label: "a".into(),
            vehicle: "v".into(),
            distance_km: 10.0,
            energy_kwh: 2.0,
            battery_kwh: 0.86,
            grid_kwh: 1.0,
            fuel_l: 1.0,
            co2_kg: 1.0,
            completed: true,
            shortfall: None,
            battery_empty: false,
            target_km: 10.0,
            run_ids: Vec::new(),
        };
        assert_eq!(o.cost(Prices { per_kwh: Some(0.3), per_l: None }, 0.86), None);
        let c = o.cost(Prices { per_kwh: Some(0.3), per_l: Some(2.0) }, 0.86).unwrap();
        assert!((c - 2.3).abs() < 1e-12);
    }
}
