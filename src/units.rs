//! Unit conversions at the boundary and the physical constants the thesis fixes.
//!
//! Everything inside the models is SI (m, s, kg, N, W, J). Users think in km/h, kW, kWh and
//! g/kWh, so files and flags carry those units in their names (`speed_kmh`, `motor_power_kw`)
//! and are converted exactly once, here.

/// Gravitational acceleration in m/s² (standard gravity; the thesis uses g without a value).
pub const GRAVITY_MPS2: f64 = 9.81;
/// Air density in kg/m³ (thesis Table 4: 1.225, valid for Vienna and Nagoya).
pub const AIR_DENSITY_KG_PER_M3: f64 = 1.225;
/// Mean Earth radius R1 = (2a + b) / 3 of the GRS 80 / WGS 84 ellipsoid, m (IUGG; Moritz,
/// "Geodetic Reference System 1980", J. Geodesy 74 (2000); the value `geo` uses for its
/// haversine lengths): the local charts of the route stage and the map.
pub const EARTH_RADIUS_M: f64 = 6_371_008.8;
/// Joules per kilowatt-hour.
pub const J_PER_KWH: f64 = 3.6e6;
/// Metres per second per km/h.
pub const MPS_PER_KMH: f64 = 1.0 / 3.6;
/// Metres per second per mile per hour (exact international mile).
pub const MPS_PER_MPH: f64 = 0.44704;

/// Kilometres per hour per international mile per hour.
pub const KMH_PER_MPH: f64 = 1.609_344;

/// A north-south distance as degrees of latitude (spherical Earth).
#[inline]
pub fn m_to_deg_lat(distance_m: f64) -> f64 {
    (distance_m / EARTH_RADIUS_M).to_degrees()
}

/// An east-west distance at latitude `lat_deg` as degrees of longitude (spherical Earth).
#[inline]
pub fn m_to_deg_lon(distance_m: f64, lat_deg: f64) -> f64 {
    (distance_m / (EARTH_RADIUS_M * lat_deg.to_radians().cos().max(1e-6))).to_degrees()
}

/// mph -> km/h.
#[inline]
pub fn mph_to_kmh(speed_mph: f64) -> f64 {
    speed_mph * KMH_PER_MPH
}

/// km/h -> m/s.
#[inline]
pub fn kmh_to_mps(speed_kmh: f64) -> f64 {
    speed_kmh * MPS_PER_KMH
}

/// m/s -> km/h.
#[inline]
pub fn mps_to_kmh(speed_mps: f64) -> f64 {
    speed_mps * 3.6
}

/// J -> kWh.
#[inline]
pub fn j_to_kwh(energy_j: f64) -> f64 {
    energy_j / J_PER_KWH
}

/// kWh -> J.
#[inline]
pub fn kwh_to_j(energy_kwh: f64) -> f64 {
    energy_kwh * J_PER_KWH
}

/// Specific fuel consumption g/kWh -> kg/J.
#[inline]
pub fn g_per_kwh_to_kg_per_j(sfc_g_per_kwh: f64) -> f64 {
    sfc_g_per_kwh * 1e-3 / J_PER_KWH
}

/// Volume flow l/h -> mass flow kg/s for a fuel of the given density (kg/l).
#[inline]
pub fn l_per_h_to_kg_per_s(flow_l_per_h: f64, density_kg_per_l: f64) -> f64 {
    flow_l_per_h * density_kg_per_l / 3600.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speed_round_trip() {
        assert!((mps_to_kmh(kmh_to_mps(123.4)) - 123.4).abs() < 1e-12);
        assert!((kmh_to_mps(36.0) - 10.0).abs() < 1e-12);
    }

    #[test]
    fn thesis_idle_fuel_flow() {
        // Table 3: 0.5 l/h "equals 1.0278e-4 kg/s" with 0.74 kg/l.
        let kg_per_s = l_per_h_to_kg_per_s(0.5, 0.74);
        assert!((kg_per_s - 1.0278e-4).abs() < 1e-8, "{kg_per_s}");
    }

    #[test]
    fn sfc_conversion() {
        // 200 g/kWh at 1 kW for one hour is 0.2 kg.
        let kg = g_per_kwh_to_kg_per_j(200.0) * 1000.0 * 3600.0;
        assert!((kg - 0.2).abs() < 1e-12);
    }
}
