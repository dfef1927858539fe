//! The first thing on the page (issue 25): which option is best on this drive, per criterion
//! (energy, fuel, CO2 on the selected grid, cost when prices are given), by how much, under
//! which conditions, and how sure the figures are.
//!
//! Options are the vehicle x mode runs. A report with several drives ranks the trip total
//! (every drive summed per option); one drive ranks that drive. Differences smaller than the
//! model's stated uncertainty are called a tie, not a win.

use serde::Serialize;

use super::ReportInput;
use super::tables::{Row, Table, run_label};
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

/// The options of the report: each vehicle x mode summed over the drives (in run order).
pub fn option_totals(input: &ReportInput) -> Vec<OptionTotal> {
    let grid = input.scenario.grid;
    let mut out: Vec<OptionTotal> = Vec::new();
    for run in input.drives.iter().flat_map(|d| &d.runs) {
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
                });
                out.len() - 1
            }
        };
        let o = &mut out[idx];
        o.distance_km += r.distance_km;
        o.energy_kwh += r.energy_kwh;
        o.battery_kwh += r.battery_kwh;
        o.grid_kwh += r.co2_kg.electricity_kwh(grid);
        o.fuel_l += r.fuel_l;
        o.co2_kg += r.co2_kg.for_grid(grid);
        o.completed &= r.completed;
    }
    out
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

/// The verdict of the report.
pub fn verdict(input: &ReportInput, prices: Prices) -> Option<Verdict> {
    let options = option_totals(input);
    if options.is_empty() {
        return None;
    }
    let grid = input.scenario.grid;
    let eff = input.scenario.charging_efficiency;
    let vehicle = |name: &str| input.vehicles.iter().find(|v| v.name == name);
    let margin = options.iter().map(|o| uncertainty_of(vehicle(&o.vehicle)).0).fold(0.0, f64::max);
    let mut lines = Vec::new();
    lines.extend(criterion_line(
        &format!("Lowest CO2 ({} grid)", grid.as_str()),
        &options,
        |o| Some(o.co2_kg),
        "kg",
        margin,
    ));
    lines.extend(criterion_line(
        "Lowest energy (battery + fuel's chemical energy)",
        &options,
        |o| Some(o.energy_kwh),
        "kWh",
        margin,
    ));
    let burners: Vec<OptionTotal> = options.iter().filter(|o| o.fuel_l > 1e-9).cloned().collect();
    if !burners.is_empty() && burners.len() < options.len() {
        let none: Vec<&str> = options.iter().filter(|o| o.fuel_l <= 1e-9).map(|o| o.label.as_str()).collect();
        let of_burners = criterion_line("", &burners, |o| Some(o.fuel_l), "l", margin)
            .map(|l| format!(" Of the others, {}", l.text))
            .unwrap_or_default();
        lines.push(VerdictLine {
            criterion: "Lowest fuel".into(),
            best: none[0].to_string(),
            text: format!(
                "{} burn{} no fuel on this drive.{of_burners}",
                none.join(", "),
                if none.len() == 1 { "s" } else { "" }
            ),
        });
    } else {
        lines.extend(criterion_line("Lowest fuel", &burners, |o| Some(o.fuel_l), "l", margin));
    }
    if prices.per_kwh.is_some() || prices.per_l.is_some() {
        let priced: Vec<OptionTotal> = options.iter().filter(|o| o.cost(prices, eff).is_some()).cloned().collect();
        lines.extend(criterion_line("Lowest cost", &priced, |o| o.cost(prices, eff), "(given prices)", margin));
    }
    let scope = if input.drives.len() > 1 {
        format!("On the whole trip ({} drives summed)", input.drives.len())
    } else {
        input.drives.first().map(|d| format!("On {} ({})", d.label, d.column)).unwrap_or_default()
    };
    let distance = options.iter().map(|o| o.distance_km).fold(0.0, f64::max);
    let conditions = format!(
        "{} km, scenario {} ({:.0} W auxiliary loads, initial SoC {:.0} %), grid {}{}; AVM (thesis Eqs. 1-10).{}",
        sig3(distance),
        input.scenario.name,
        input.scenario.aux_total_w(),
        input.scenario.initial_soc_pct,
        grid.describe(),
        if grid.per_grid_kwh() {
            format!(" on the energy drawn from the grid (charging efficiency {})", input.scenario.charging_efficiency)
        } else {
            ", on the battery's energy as in the thesis".to_string()
        },
        if options.iter().any(|o| !o.completed) { " * the battery ran empty: cut short." } else { "" }
    ) + &speed_notes(input);
    let uncertainty = {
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
    };
    Some(Verdict { scope, lines, ranking: ranking(&options, grid, prices, eff), conditions, uncertainty })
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

/// The sentence of one criterion: the best option, its figure, and the gap to the next.
fn criterion_line(
    criterion: &str,
    options: &[OptionTotal],
    value: impl Fn(&OptionTotal) -> Option<f64>,
    unit: &str,
    margin: f64,
) -> Option<VerdictLine> {
    let mut ranked: Vec<(&OptionTotal, f64)> =
        options.iter().filter_map(|o| value(o).filter(|v| v.is_finite()).map(|v| (o, v))).collect();
    ranked.sort_by(|a, b| a.1.total_cmp(&b.1));
    let (best, best_value) = *ranked.first()?;
    let mut text = format!("{}, {} {unit}", best.label, sig3(best_value));
    if let Some(&(next, next_value)) = ranked.get(1) {
        let gap = next_value - best_value;
        let rel = if next_value.abs() > 1e-12 { gap / next_value.abs() } else { f64::NAN };
        text.push_str(&format!(
            " — {} {unit} ({:.0} %) less than the next, {} ({} {unit})",
            sig3(gap),
            rel * 100.0,
            next.label,
            sig3(next_value)
        ));
        if rel.is_finite() && rel < margin {
            text.push_str(&format!(" — within the model's ±{:.0} %: a tie", margin * 100.0));
        }
    }
    text.push('.');
    Some(VerdictLine { criterion: criterion.to_string(), best: best.label.clone(), text })
}

/// Every option with its figures per 100 km, ranked by CO2 on the selected grid.
fn ranking(options: &[OptionTotal], grid: Grid, prices: Prices, eff: f64) -> Table {
    let mut ranked: Vec<&OptionTotal> = options.iter().collect();
    ranked.sort_by(|a, b| a.co2_kg.total_cmp(&b.co2_kg));
    let best_co2 = ranked.first().map(|o| o.co2_kg).unwrap_or(f64::NAN);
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
    let rows = ranked
        .iter()
        .enumerate()
        .map(|(k, o)| {
            let star = if o.completed { "" } else { "*" };
            let mut cells = vec![
                (k + 1).to_string(),
                format!("{}{star}", o.label),
                sig3(o.per_100km(o.energy_kwh)),
                sig3(o.per_100km(o.battery_kwh)),
                if o.fuel_l > 1e-9 { sig3(o.per_100km(o.fuel_l)) } else { "–".into() },
                sig3(o.per_100km(o.co2_kg) * 10.0),
                sig3(o.co2_kg),
                if k == 0 {
                    "best".into()
                } else {
                    format!("+{:.0} %", (o.co2_kg - best_co2) / best_co2.abs() * 100.0)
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
        caption: "Options ranked by CO2 on the selected grid".into(),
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
        };
        assert_eq!(o.cost(Prices { per_kwh: Some(0.3), per_l: None }, 0.86), None);
        let c = o.cost(Prices { per_kwh: Some(0.3), per_l: Some(2.0) }, 0.86).unwrap();
        assert!((c - 2.3).abs() < 1e-12);
    }
}
