//! The statistics the fleet's reports and figures quote, each defined once:
//! the median (the middle value, or the mean of the middle two), quantiles
//! by nearest rank (the p50, p99 of a latency or a gap: always a value that
//! was measured), and a mean with its 95% confidence interval.
//!
//! Nothing here panics on empty input: there is no median of no values, so
//! the answer is `None` and the caller says what to show instead.

use serde::Serialize;

/// The median of `values`, in any order: the middle one, or the mean of
/// the two in the middle. `None` without values. NaNs sort last
/// ([`f64::total_cmp`]).
pub fn median(values: &[f64]) -> Option<f64> {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let k = v.len() / 2;
    match v.len() {
        0 => None,
        n if n % 2 == 1 => Some(v[k]),
        _ => Some((v[k - 1] + v[k]) / 2.0),
    }
}

/// The `q` quantile (0 to 1) of `sorted` (ascending) by nearest rank: the
/// smallest value with at least a fraction `q` of the values at or below
/// it, so the p50 of an even count is the lower of the middle two. `None`
/// without values.
pub fn quantile(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let rank = (q * sorted.len() as f64).ceil() as usize;
    Some(sorted[rank.clamp(1, sorted.len()) - 1])
}

/// [`quantile`] of values in any order.
pub fn quantile_of(values: &[f64], q: f64) -> Option<f64> {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    quantile(&v, q)
}

/// A mean with its 95% confidence half-width (Student's t), and the
/// median.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MeanCi {
    pub n: usize,
    pub mean: f64,
    /// Half-width of the 95% interval; 0 for a single value.
    pub ci95: f64,
    pub median: f64,
}

/// Two-sided 95% quantiles of Student's t, by degrees of freedom 1..=30;
/// beyond, the normal 1.96 is within 2%.
const T95: [f64; 30] = [
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
    2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
    2.052, 2.048, 2.045, 2.042,
];

impl MeanCi {
    /// `None` without values.
    pub fn of(values: &[f64]) -> Option<Self> {
        let n = values.len();
        let median = median(values)?;
        let mean = values.iter().sum::<f64>() / n as f64;
        let ci95 = if n < 2 {
            0.0
        } else {
            let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
            let t = T95.get(n - 2).copied().unwrap_or(1.96);
            t * (var / n as f64).sqrt()
        };
        Some(Self {
            n,
            mean,
            ci95,
            median,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn the_median_is_the_middle_or_the_mean_of_the_middle_two() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), Some(2.5));
        assert_eq!(median(&[7.0]), Some(7.0));
        assert_eq!(median(&[]), None);
    }

    #[test]
    fn quantiles_are_by_nearest_rank() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(quantile(&v, 0.5), Some(2.0));
        assert_eq!(quantile(&v, 0.75), Some(3.0));
        assert_eq!(quantile(&v, 0.99), Some(4.0));
        assert_eq!(quantile(&v, 0.0), Some(1.0));
        assert_eq!(quantile(&v, 1.0), Some(4.0));
        assert_eq!(quantile(&[], 0.5), None);
        assert_eq!(quantile_of(&[4.0, 3.0, 1.0, 2.0], 0.25), Some(1.0));
    }

    #[test]
    fn means_and_their_intervals() {
        let m = MeanCi::of(&[10.0, 12.0, 14.0]).unwrap();
        assert_eq!((m.n, m.mean, m.median), (3, 12.0, 12.0));
        // s = 2, t(2) = 4.303: 4.303 * 2 / sqrt(3)
        assert!((m.ci95 - 4.303 * 2.0 / 3f64.sqrt()).abs() < 1e-9);
        assert_eq!(MeanCi::of(&[5.0]).unwrap().ci95, 0.0);
        assert_eq!(MeanCi::of(&[]), None);
    }

    proptest! {
        /// A quantile is one of the values, and it never falls as q grows.
        #[test]
        fn quantiles_are_values_and_grow_with_q(
            mut v in prop::collection::vec(-1e6f64..1e6, 1..50),
            a in 0.0f64..=1.0,
            b in 0.0f64..=1.0,
        ) {
            v.sort_by(f64::total_cmp);
            let (lo, hi) = (a.min(b), a.max(b));
            let (ql, qh) = (quantile(&v, lo).unwrap(), quantile(&v, hi).unwrap());
            prop_assert!(v.contains(&ql) && v.contains(&qh));
            prop_assert!(ql <= qh);
            let m = median(&v).unwrap();
            prop_assert!(v[0] <= m && m <= v[v.len() - 1]);
        }
    }
}
