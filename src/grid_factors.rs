//! Grid-mix CO2 factors by country: kg CO2-eq per kWh of electricity, with source and year,
//! and the country of a route's coordinates (issues 12 and 21).
//!
//! Japan and Austria keep the thesis's Table 1 values (well-to-wheel, the thesis's basis), so
//! the thesis's results are unchanged. The other rows are life-cycle carbon intensities of
//! electricity generation for 2023 from Ember's "Yearly electricity data" (the series Our World
//! in Data republishes as "Carbon intensity of electricity generation"), rounded to 0.001
//! kg/kWh. They were entered by hand without network access to the dataset: check them against
//! the current Ember release before relying on them, and pass `--grid-kg-per-kwh` for a
//! figure of your own.
//!
//! Countries are found from real boundaries (issue 21): OpenStreetMap's country polygons as
//! shipped by the `country-boundaries` crate (ODbL, © OpenStreetMap contributors; simplified
//! so that settlements and major roads lie on the right side of a border). A point outside
//! every country (at sea) has none, and a country without a row has no factor: the page says
//! so and the scenario's grid is used; `--grid CODE` or `--grid-kg-per-kwh` overrides.

/// One country of the table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridFactor {
    /// ISO 3166-1 alpha-2, lower case (the `--grid` value).
    pub code: &'static str,
    pub country: &'static str,
    pub kg_per_kwh: f64,
    pub year: u16,
    pub source: &'static str,
}

const EMBER: &str = "Ember, Yearly electricity data, carbon intensity of generation (life-cycle)";
const THESIS: &str = "thesis Table 1 (well-to-wheel)";
/// Japanese grid mix, kg CO2-eq per kWh, well-to-wheel (thesis Table 1).
pub const THESIS_JAPAN_KG_PER_KWH: f64 = 0.506;
/// Austrian grid mix, kg CO2-eq per kWh, well-to-wheel (thesis Table 1).
pub const THESIS_AUSTRIA_KG_PER_KWH: f64 = 0.219;

/// The table (one row per country).
pub const FACTORS: &[GridFactor] = &[
    GridFactor { code: "jp", country: "Japan", kg_per_kwh: THESIS_JAPAN_KG_PER_KWH, year: 2022, source: THESIS },
    GridFactor { code: "at", country: "Austria", kg_per_kwh: THESIS_AUSTRIA_KG_PER_KWH, year: 2022, source: THESIS },
    GridFactor { code: "de", country: "Germany", kg_per_kwh: 0.381, year: 2023, source: EMBER },
    GridFactor { code: "nl", country: "Netherlands", kg_per_kwh: 0.268, year: 2023, source: EMBER },
    GridFactor { code: "be", country: "Belgium", kg_per_kwh: 0.138, year: 2023, source: EMBER },
    GridFactor { code: "lu", country: "Luxembourg", kg_per_kwh: 0.105, year: 2023, source: EMBER },
    GridFactor { code: "fr", country: "France", kg_per_kwh: 0.056, year: 2023, source: EMBER },
    GridFactor { code: "ch", country: "Switzerland", kg_per_kwh: 0.046, year: 2023, source: EMBER },
    GridFactor { code: "it", country: "Italy", kg_per_kwh: 0.331, year: 2023, source: EMBER },
    GridFactor { code: "es", country: "Spain", kg_per_kwh: 0.174, year: 2023, source: EMBER },
    GridFactor { code: "pt", country: "Portugal", kg_per_kwh: 0.165, year: 2023, source: EMBER },
    GridFactor { code: "gb", country: "United Kingdom", kg_per_kwh: 0.238, year: 2023, source: EMBER },
    GridFactor { code: "ie", country: "Ireland", kg_per_kwh: 0.282, year: 2023, source: EMBER },
    GridFactor { code: "dk", country: "Denmark", kg_per_kwh: 0.151, year: 2023, source: EMBER },
    GridFactor { code: "se", country: "Sweden", kg_per_kwh: 0.041, year: 2023, source: EMBER },
    GridFactor { code: "no", country: "Norway", kg_per_kwh: 0.030, year: 2023, source: EMBER },
    GridFactor { code: "fi", country: "Finland", kg_per_kwh: 0.079, year: 2023, source: EMBER },
    GridFactor { code: "pl", country: "Poland", kg_per_kwh: 0.662, year: 2023, source: EMBER },
    GridFactor { code: "cz", country: "Czechia", kg_per_kwh: 0.449, year: 2023, source: EMBER },
    GridFactor { code: "sk", country: "Slovakia", kg_per_kwh: 0.116, year: 2023, source: EMBER },
    GridFactor { code: "hu", country: "Hungary", kg_per_kwh: 0.205, year: 2023, source: EMBER },
    GridFactor { code: "si", country: "Slovenia", kg_per_kwh: 0.231, year: 2023, source: EMBER },
    GridFactor { code: "hr", country: "Croatia", kg_per_kwh: 0.204, year: 2023, source: EMBER },
    GridFactor { code: "gr", country: "Greece", kg_per_kwh: 0.336, year: 2023, source: EMBER },
    GridFactor { code: "us", country: "United States", kg_per_kwh: 0.369, year: 2023, source: EMBER },
    GridFactor { code: "ca", country: "Canada", kg_per_kwh: 0.170, year: 2023, source: EMBER },
    GridFactor { code: "mx", country: "Mexico", kg_per_kwh: 0.423, year: 2023, source: EMBER },
    GridFactor { code: "br", country: "Brazil", kg_per_kwh: 0.098, year: 2023, source: EMBER },
    GridFactor { code: "cn", country: "China", kg_per_kwh: 0.582, year: 2023, source: EMBER },
    GridFactor { code: "in", country: "India", kg_per_kwh: 0.713, year: 2023, source: EMBER },
    GridFactor { code: "kr", country: "South Korea", kg_per_kwh: 0.432, year: 2023, source: EMBER },
    GridFactor { code: "au", country: "Australia", kg_per_kwh: 0.548, year: 2023, source: EMBER },
];

/// The country boundaries: OpenStreetMap data (© OpenStreetMap contributors, ODbL), as shipped
/// by the `country-boundaries` crate (its 60 x 30 raster: the smallest file, the same
/// precision; one query per drive). Parsed once per process.
fn boundaries() -> Option<&'static country_boundaries::CountryBoundaries> {
    static BOUNDARIES: std::sync::OnceLock<Option<country_boundaries::CountryBoundaries>> = std::sync::OnceLock::new();
    BOUNDARIES
        .get_or_init(|| country_boundaries::CountryBoundaries::from_reader(country_boundaries::BOUNDARIES_ODBL_60X30).ok())
        .as_ref()
}

/// ISO 3166-1 alpha-2 code (lower case) of the country containing the point, from the
/// boundaries; `None` outside every country (at sea) or for an invalid position.
pub fn country_code_at(lat_deg: f64, lon_deg: f64) -> Option<String> {
    let position = country_boundaries::LatLon::new(lat_deg, lon_deg).ok()?;
    let ids = boundaries()?.ids(position);
    // Smallest region first (US-TX before US): the first id without a subdivision part.
    ids.iter().find(|id| id.len() == 2 && !id.contains('-')).map(|id| id.to_ascii_lowercase())
}

/// The table row of a country code (case-insensitive) or English name.
pub fn by_code(code: &str) -> Option<&'static GridFactor> {
    let lower = code.trim().to_ascii_lowercase();
    FACTORS.iter().find(|f| f.code == lower || f.country.eq_ignore_ascii_case(&lower))
}

/// The table row of the country containing the point ([`country_code_at`]), if the table has
/// one.
pub fn country_at(lat_deg: f64, lon_deg: f64) -> Option<&'static GridFactor> {
    country_code_at(lat_deg, lon_deg).and_then(|code| by_code(&code))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cities_find_their_country() {
        for (lat, lon, code) in [
            (51.34, 12.37, "de"),  // Leipzig
            (52.01, 4.36, "nl"),   // Delft
            (48.14, 11.58, "de"),  // Munich (not the Austrian box)
            (48.21, 16.37, "at"),  // Vienna
            (47.26, 11.39, "at"),  // Innsbruck
            (35.16, 136.93, "jp"), // Nagoya
            (50.85, 4.35, "be"),   // Brussels
            (48.86, 2.35, "fr"),   // Paris
            (45.16, 13.86, "hr"),  // Istria (the corpus's Visnjan drive)
            (41.88, -87.63, "us"), // Chicago
            (37.57, 126.98, "kr"), // Seoul (a box gave Japan)
            (43.65, -79.38, "ca"), // Toronto (a box gave the US)
            (48.58, 7.75, "fr"),   // Strasbourg (a box gave Germany)
            (60.17, 24.94, "fi"),  // Helsinki (a box gave Norway)
            (47.70, 8.69, "de"),   // Büsingen, the German exclave in Switzerland
        ] {
            assert_eq!(country_at(lat, lon).map(|f| f.code), Some(code), "{lat} {lon}");
        }
        // Mid North Atlantic (the equator at 30 W is within reach of Brazil's St Peter and Paul rocks).
        assert!(country_at(30.0, -40.0).is_none() && country_code_at(30.0, -40.0).is_none());
        assert_eq!(country_code_at(-1.29, 36.82).as_deref(), Some("ke")); // Nairobi: a country without a row
        assert!(country_at(-1.29, 36.82).is_none());
    }

    #[test]
    fn factors_are_plausible() {
        for f in FACTORS {
            assert!(f.kg_per_kwh > 0.0 && f.kg_per_kwh < 1.2, "{f:?}");
        }
        assert_eq!(by_code("Germany").unwrap().code, "de");
    }
}
