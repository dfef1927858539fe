//! Grid-mix CO2 factors by country: kg CO2-eq per kWh of electricity, with source and year,
//! and the rough country boxes that pick one from a route's coordinates (issue 12).
//!
//! Japan and Austria keep the thesis's Table 1 values (well-to-wheel, the thesis's basis), so
//! the thesis's results are unchanged. The other rows are life-cycle carbon intensities of
//! electricity generation for 2023 from Ember's "Yearly electricity data" (the series Our World
//! in Data republishes as "Carbon intensity of electricity generation"), rounded to 0.001
//! kg/kWh. They were entered by hand without network access to the dataset: check them against
//! the current Ember release before relying on them, and pass `--grid-kg-per-kwh` for a
//! figure of your own.
//!
//! Countries are found by bounding boxes, smallest first (a few countries have two boxes to
//! follow their shape). Near borders a box can claim a neighbour's town; the page always
//! says which factor was used and why, and `--grid CODE` or `--grid-kg-per-kwh` overrides.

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

/// (code, lat min, lat max, lon min, lon max), degrees; first match wins, smallest first.
const BOXES: &[(&str, f64, f64, f64, f64)] = &[
    ("lu", 49.44, 50.19, 5.73, 6.53),
    ("nl", 50.75, 51.37, 5.60, 6.20),
    ("nl", 51.37, 53.56, 3.36, 7.23),
    ("be", 49.49, 51.37, 2.54, 6.41),
    ("ch", 45.82, 47.81, 5.96, 10.49),
    ("si", 45.42, 46.88, 13.38, 15.70),
    ("at", 46.37, 47.60, 9.53, 13.00),
    ("at", 46.37, 49.02, 13.00, 17.16),
    ("sk", 47.73, 49.61, 17.16, 22.57),
    ("cz", 48.55, 51.06, 12.09, 18.86),
    ("dk", 54.56, 57.75, 8.07, 15.20),
    ("hu", 45.74, 48.59, 16.11, 22.90),
    ("hr", 42.39, 46.55, 13.49, 19.45),
    ("pt", 36.96, 42.15, -9.53, -6.19),
    ("ie", 51.42, 55.39, -10.48, -5.99),
    ("de", 47.27, 55.06, 5.87, 15.04),
    ("pl", 49.00, 54.84, 14.12, 24.15),
    ("gb", 49.90, 58.70, -8.20, 1.80),
    ("fr", 41.33, 51.09, -5.14, 9.56),
    ("it", 36.60, 47.10, 6.60, 18.50),
    ("es", 36.00, 43.80, -9.30, 3.30),
    ("gr", 34.80, 41.75, 19.40, 28.30),
    ("se", 55.30, 69.10, 11.10, 24.20),
    ("no", 57.90, 71.20, 4.60, 31.10),
    ("fi", 59.80, 70.10, 20.50, 31.60),
    ("jp", 24.00, 46.00, 122.00, 146.00),
    ("kr", 33.10, 38.60, 125.10, 129.60),
    ("us", 24.50, 49.40, -124.80, -66.90),
    ("mx", 14.50, 32.70, -118.40, -86.70),
    ("ca", 41.70, 83.10, -141.00, -52.60),
    ("us", 51.00, 71.50, -180.00, -129.90),
    ("cn", 18.20, 53.60, 73.50, 134.80),
    ("in", 6.70, 35.50, 68.10, 97.40),
    ("au", -43.70, -10.70, 113.30, 153.60),
    ("br", -33.80, 5.30, -74.00, -34.80),
];

/// The table row of a country code (case-insensitive) or English name.
pub fn by_code(code: &str) -> Option<&'static GridFactor> {
    let lower = code.trim().to_ascii_lowercase();
    FACTORS.iter().find(|f| f.code == lower || f.country.eq_ignore_ascii_case(&lower))
}

/// The country whose box contains the point, if any.
pub fn country_at(lat_deg: f64, lon_deg: f64) -> Option<&'static GridFactor> {
    BOXES
        .iter()
        .find(|(_, la0, la1, lo0, lo1)| (*la0..=*la1).contains(&lat_deg) && (*lo0..=*lo1).contains(&lon_deg))
        .and_then(|(code, ..)| by_code(code))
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
        ] {
            assert_eq!(country_at(lat, lon).map(|f| f.code), Some(code), "{lat} {lon}");
        }
        assert!(country_at(0.0, -30.0).is_none());
    }

    #[test]
    fn every_box_names_a_table_row_and_factors_are_plausible() {
        for (code, ..) in BOXES {
            assert!(by_code(code).is_some(), "{code}");
        }
        for f in FACTORS {
            assert!(f.kg_per_kwh > 0.0 && f.kg_per_kwh < 1.2, "{f:?}");
        }
        assert_eq!(by_code("Germany").unwrap().code, "de");
    }
}
