//! Sample quantiles by the definitions of Hyndman, R. J. & Fan, Y. (1996), *Sample
//! quantiles in statistical packages*, The American Statistician 50(4), 361–365, named by
//! their number there (R's `quantile(type = …)`, numpy's `method=`):
//!
//! - definition 7 ([`type7_quantile`]): `h = (n − 1) p + 1`, linear between order
//!   statistics — R's default, numpy `"linear"`;
//! - definition 8 ([`type8_quantiles`]): `h = (n + 1/3) p + 1/3`, median-unbiased —
//!   Hyndman & Fan's recommendation, numpy `"median_unbiased"`, statrs `Data::quantile`;
//!
//! and the weighted median ([`weighted_median`]), the smallest value whose cumulative
//! weight reaches half the total (the lower weighted median; Edgeworth 1888).

/// Sample quantile of definition 7 of `sorted` (ascending) at probability `p` in [0, 1]:
/// with 0-based `h = (n − 1) p`, `x[⌊h⌋] + (h − ⌊h⌋)(x[⌊h⌋ + 1] − x[⌊h⌋])`. NaN for an empty
/// slice.
///
/// ```
/// use luxcheck::numeric::type7_quantile;
/// let x: Vec<f64> = (1..=10).map(f64::from).collect();
/// assert_eq!(type7_quantile(&x, 0.25), 3.25); // R: quantile(1:10, 0.25) = 3.25
/// ```
pub fn type7_quantile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = (sorted.len() - 1) as f64 * p;
    let (i, f) = (h.floor() as usize, h - h.floor());
    let j = (i + 1).min(sorted.len() - 1);
    sorted[i] + f * (sorted[j] - sorted[i])
}

/// Sample quantiles of definition 8 (median-unbiased) of `data` at each of `taus`:
/// `h = (n + 1/3) τ + 1/3`, `Q(τ) = x₍⌊h⌋₎ + (h − ⌊h⌋)(x₍⌊h⌋+1₎ − x₍⌊h⌋₎)`, the minimum below
/// the first order statistic and the maximum above the last — statrs `Data::quantile`'s
/// definition and arithmetic, value for value, found by `select_nth_unstable` (one selection
/// and one minimum per τ) instead of statrs' two quickselects. `data` is reordered; NaN for an
/// empty slice or τ outside [0, 1].
///
/// ```
/// use luxcheck::numeric::type8_quantiles;
/// let mut v: Vec<f64> = (1..=10).map(f64::from).collect();
/// let [q25, p05, p95] = type8_quantiles(&mut v, [0.25, 0.05, 0.95]);
/// assert!((q25 - 2.9166666666666665).abs() < 1e-12);
/// assert_eq!((p05, p95), (1.0, 10.0));
/// ```
pub fn type8_quantiles<const K: usize>(data: &mut [f64], taus: [f64; K]) -> [f64; K] {
    let n = data.len();
    let min = |d: &[f64]| d.iter().copied().fold(f64::INFINITY, f64::min);
    let max = |d: &[f64]| d.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    taus.map(|tau| {
        if !(0.0..=1.0).contains(&tau) || n == 0 {
            return f64::NAN;
        }
        let h = (n as f64 + 1.0 / 3.0) * tau + 1.0 / 3.0;
        let hf = h as i64;
        if hf <= 0 || tau == 0.0 {
            return min(data);
        }
        // statrs: `ulps_eq!(tau, 1.0)` (within f64::EPSILON or 4 ulps; below 1 that is 2 ε).
        if hf >= n as i64 || 1.0 - tau <= 2.0 * f64::EPSILON {
            return max(data);
        }
        let rank = hf as usize - 1;
        let (_, &mut a, upper) = data.select_nth_unstable_by(rank, |x, y| x.total_cmp(y));
        let b = min(upper);
        a + (h - hf as f64) * (b - a)
    })
}

/// Weighted median of `(value, weight)` pairs: the smallest value whose cumulative weight
/// (values in ascending `total_cmp` order) reaches half the total weight — with unit weights
/// the lower median `x[(n − 1) / 2]`. `None` when `items` is empty or no cumulative weight
/// reaches half (NaN weights). `items` is reordered (sorted when it holds at most
/// [`SORTED_BELOW`] pairs).
///
/// Found by quickselect in expected O(n) rather than by sorting: each step partitions the
/// remaining range around its middle rank (`select_nth_unstable_by`) and keeps the side where
/// the cumulative weight crosses half. The value is the sort-and-walk definition's: which of
/// several equal values lands on which side does not matter, because the crossing happens
/// inside a run of equal values or not at all whatever their order. With integer weights (the
/// pixel counts of [`crate::compare`]'s tile medians) every partial sum is exact, so the result
/// is the very value a sort and a walk return; with fractional weights the partial sums are
/// added in another order and may round differently at an exact tie with half.
///
/// ```
/// use luxcheck::numeric::weighted_median;
/// assert_eq!(weighted_median(&mut [(3.0, 1.0), (1.0, 1.0), (2.0, 5.0)]), Some(2.0));
/// assert_eq!(weighted_median(&mut [(1.0, 1.0), (2.0, 1.0)]), Some(1.0)); // lower median
/// ```
pub fn weighted_median(items: &mut [(f64, f64)]) -> Option<f64> {
    let by_value = |a: &(f64, f64), b: &(f64, f64)| a.0.total_cmp(&b.0);
    let half = 0.5 * items.iter().map(|x| x.1).sum::<f64>();
    // Invariant: the crossing lies in items[lo..hi]; `below` is the weight sorted before lo.
    let (mut lo, mut hi, mut below) = (0usize, items.len(), 0.0f64);
    while hi - lo > SORTED_BELOW {
        let rank = (hi - lo) / 2;
        let (left, pivot, _) = items[lo..hi].select_nth_unstable_by(rank, by_value);
        let left_weight: f64 = left.iter().map(|x| x.1).sum();
        let pivot = *pivot;
        if below + left_weight >= half {
            hi = lo + rank;
        } else if below + left_weight + pivot.1 >= half {
            return Some(pivot.0);
        } else {
            below += left_weight + pivot.1;
            lo += rank + 1;
        }
    }
    items[lo..hi].sort_by(by_value);
    for &(v, w) in &items[lo..hi] {
        below += w;
        if below >= half {
            return Some(v);
        }
    }
    None
}

/// Ranges of at most this many pairs are sorted and walked by [`weighted_median`].
pub const SORTED_BELOW: usize = 32;

#[cfg(test)]
mod tests {
    use super::*;

    /// numpy 2.2.6 `np.quantile(x, p, method=…)` on x = [3.7, 1.2, 9.9, 4.4, 0.5, 7.1, 2.8]
    /// at p = 0, 0.1, 0.25, 0.5, 0.9, 1 (an independent implementation of both definitions).
    const X: [f64; 7] = [3.7, 1.2, 9.9, 4.4, 0.5, 7.1, 2.8];
    const P: [f64; 6] = [0.0, 0.1, 0.25, 0.5, 0.9, 1.0];
    const NUMPY_LINEAR: [f64; 6] = [0.5, 0.92, 2.0, 3.7, 8.22, 9.9];
    const NUMPY_MEDIAN_UNBIASED: [f64; 6] = [0.5, 0.5466666666666666, 1.4666666666666663, 3.7, 9.713333333333335, 9.9];

    #[test]
    fn type7_matches_numpy_linear_and_r_default() {
        // Tolerance 1e-12: numpy interpolates with a differently ordered expression, so the
        // last bits may differ; the order statistics themselves are exact.
        let mut sorted = X.to_vec();
        sorted.sort_by(f64::total_cmp);
        for (p, want) in P.iter().zip(NUMPY_LINEAR) {
            assert!((type7_quantile(&sorted, *p) - want).abs() < 1e-12, "p {p}");
        }
        // R 4.x: quantile(1:10, c(0.05, 0.25, 0.5, 0.95)) = 1.45 3.25 5.50 9.55.
        let one_to_ten: Vec<f64> = (1..=10).map(f64::from).collect();
        for (p, want) in [(0.05, 1.45), (0.25, 3.25), (0.5, 5.5), (0.95, 9.55)] {
            assert!((type7_quantile(&one_to_ten, p) - want).abs() < 1e-12, "p {p}");
        }
        assert!(type7_quantile(&[], 0.5).is_nan());
    }

    #[test]
    fn type8_matches_numpy_median_unbiased_and_hyndman_fan() {
        // Tolerance 1e-12 as above.
        let mut data = X.to_vec();
        let got = type8_quantiles(&mut data, P);
        for ((p, g), want) in P.iter().zip(got).zip(NUMPY_MEDIAN_UNBIASED) {
            assert!((g - want).abs() < 1e-12, "p {p}: {g} vs {want}");
        }
        // Hyndman & Fan (1996) definition 8 on 1..=10: at p = 0.05, h = (n + 1/3) p + 1/3 =
        // 0.85 < 1 → x(1) = 1; at p = 0.95, h = 10.15 > n → x(10) = 10; at p = 0.25,
        // h = 2.9167 → 2 + 0.9167.
        let mut v: Vec<f64> = (1..=10).map(f64::from).collect();
        let [p05, p25, p95] = type8_quantiles(&mut v, [0.05, 0.25, 0.95]);
        assert_eq!((p05, p95), (1.0, 10.0));
        assert!((p25 - (2.0 + (10.0 + 1.0 / 3.0) * 0.25 + 1.0 / 3.0 - 2.0)).abs() < 1e-12);
        assert!(type8_quantiles(&mut [], [0.5])[0].is_nan());
        assert!(type8_quantiles(&mut [1.0], [1.5])[0].is_nan());
    }

    /// The definition written out: sort by value, walk the cumulative weight.
    fn sort_and_walk(items: &[(f64, f64)]) -> Option<f64> {
        let mut sorted = items.to_vec();
        sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
        let half = 0.5 * sorted.iter().map(|x| x.1).sum::<f64>();
        let mut acc = 0.0;
        sorted.into_iter().find(|&(_, w)| {
            acc += w;
            acc >= half
        }).map(|(v, _)| v)
    }

    /// Quickselect returns the sort-and-walk value bit for bit on integer weights, at sizes
    /// around the sorted cut-off and far above it, with many ties, zero weights and one
    /// dominant weight.
    #[test]
    fn weighted_median_by_selection_equals_sort_and_walk_on_integer_weights() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
        for n in [1usize, 2, 3, 31, 32, 33, 34, 100, 1000, 41_667] {
            for case in 0..6 {
                let items: Vec<(f64, f64)> = (0..n)
                    .map(|_| {
                        let v = match case {
                            0 => rng.gen::<f64>().ln(),
                            1 => rng.gen_range(0..5) as f64, // many ties
                            _ => rng.gen_range(-1.0..1.0),
                        };
                        let w = match case {
                            2 => rng.gen_range(0..3) as f64, // zero weights
                            3 => if rng.gen_bool(0.01) { 10_000.0 } else { 1.0 },
                            _ => rng.gen_range(1..145) as f64,
                        };
                        (v, w)
                    })
                    .collect();
                let expected = sort_and_walk(&items);
                let got = weighted_median(&mut items.clone());
                assert_eq!(got.map(f64::to_bits), expected.map(f64::to_bits), "n {n} case {case}");
            }
        }
        assert_eq!(weighted_median(&mut []), None);
        assert_eq!(weighted_median(&mut vec![(1.0, f64::NAN); 100]), None);
    }

    #[test]
    fn weighted_median_is_the_lower_weighted_median() {
        // Unit weights: the lower median x[(n-1)/2] of the sorted values.
        assert_eq!(weighted_median(&mut [(4.0, 1.0), (1.0, 1.0), (3.0, 1.0), (2.0, 1.0)]), Some(2.0));
        assert_eq!(weighted_median(&mut [(5.0, 1.0), (1.0, 1.0), (3.0, 1.0)]), Some(3.0));
        // A heavy value wins: weights 1, 1, 10 → cumulative 1, 2, 12 ≥ 6 at the third.
        assert_eq!(weighted_median(&mut [(1.0, 1.0), (2.0, 1.0), (9.0, 10.0)]), Some(9.0));
        assert_eq!(weighted_median(&mut []), None);
        assert_eq!(weighted_median(&mut [(1.0, f64::NAN)]), None);
    }

    #[test]
    fn type8_quantiles_equal_statrs_value_for_value() {
        // Exact equality with statrs 0.18 `Data::quantile` (the same definition and
        // arithmetic), including ties and τ = 0, 1; the bootstrap CI relied on statrs before.
        use rand::Rng;
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for n in [1usize, 2, 3, 4, 5, 7, 10, 19, 20, 100, 1001, 50_000] {
            for ties in [false, true] {
                let v: Vec<f64> = (0..n)
                    .map(|_| if ties { rng.gen_range(-3i32..4) as f64 * 0.25 } else { rng.gen::<f64>().ln() })
                    .collect();
                let taus = [0.5, 0.05, 0.95, 0.025, 0.975, 0.0, 1.0, 0.25, 0.999];
                let mut mine = v.clone();
                let got = type8_quantiles(&mut mine, taus);
                let mut d = statrs::statistics::Data::new(v.clone());
                for (tau, g) in taus.iter().zip(got) {
                    let expected = statrs::statistics::OrderStatistics::quantile(&mut d, *tau);
                    assert_eq!(g, expected, "n {n} ties {ties} tau {tau}");
                }
            }
        }
        assert!(type8_quantiles(&mut [], [0.5])[0].is_nan());
        assert!(type8_quantiles(&mut [1.0], [1.5])[0].is_nan());
    }
}
