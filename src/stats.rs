//! Order statistics shared by the report, the portfolio and the studies: the median and the
//! 5th / 95th percentile of a set of runs (seeds of random stops, Monte Carlo samples).

/// Median and 5th / 95th percentile of a set of runs (a study cell, a route's seeds).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spread {
    pub median: f64,
    pub p5: f64,
    pub p95: f64,
    pub n: usize,
}

/// Percentile `q` (0..1) of sorted values, linear between order statistics (Hyndman-Fan type 7).
pub fn percentile(sorted: &[f64], q: f64) -> f64 {
    match sorted.len() {
        0 => f64::NAN,
        1 => sorted[0],
        n => {
            let h = q.clamp(0.0, 1.0) * (n - 1) as f64;
            let lo = h.floor() as usize;
            let hi = (lo + 1).min(n - 1);
            sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
        }
    }
}

impl Spread {
    pub fn of(values: &[f64]) -> Spread {
        let mut sorted: Vec<f64> = values.to_vec();
        sorted.sort_by(f64::total_cmp);
        Spread {
            median: percentile(&sorted, 0.5),
            p5: percentile(&sorted, 0.05),
            p95: percentile(&sorted, 0.95),
            n: sorted.len(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_interpolate_between_order_statistics() {
        let values: Vec<f64> = (1..=11).map(f64::from).collect();
        let s = Spread::of(&values);
        assert_eq!(s.median, 6.0);
        assert!((s.p5 - 1.5).abs() < 1e-12, "{}", s.p5);
        assert!((s.p95 - 10.5).abs() < 1e-12, "{}", s.p95);
        let one = Spread::of(&[3.0]);
        assert_eq!((one.median, one.p5, one.p95, one.n), (3.0, 3.0, 3.0, 1));
        let unordered = Spread::of(&[4.0, 1.0, 3.0, 2.0]);
        assert_eq!(unordered.median, 2.5);
        assert!(Spread::of(&[]).median.is_nan());
    }
}
