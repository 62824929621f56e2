//! [`cdf`]: an empirical distribution as a line for [`TimeSeries`](crate::TimeSeries).

/// The empirical cumulative distribution of `values` as the corners of its staircase, ready for
/// a [`Series`](crate::Series): `x` sorted (each distinct value twice), `y` the fraction of the
/// values ≤ `x` at the top of each riser and the fraction < `x` at its foot. The line starts at
/// (smallest, 0), rises at every value by the fraction equal to it, runs flat between values
/// and ends at (largest, 1).
///
/// NaN and infinite values are left out (the fractions are of the finite values); without a
/// finite value both vectors are empty.
///
/// ```
/// let (x, y) = proprio_plot::cdf(&[3.0, 1.0, 2.0, 2.0]);
/// assert_eq!(x, [1.0, 1.0, 2.0, 2.0, 3.0, 3.0]);
/// assert_eq!(y, [0.0, 0.25, 0.25, 0.75, 0.75, 1.0]);
/// ```
pub fn cdf(values: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let mut sorted: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len() as f64;
    let (mut x, mut y) = (Vec::new(), Vec::new());
    let mut below = 0usize;
    for (i, &v) in sorted.iter().enumerate() {
        // The last of a run of equal values closes its step.
        if sorted.get(i + 1) == Some(&v) {
            continue;
        }
        let upto = i + 1;
        x.extend([v, v]);
        y.extend([below as f64 / n, upto as f64 / n]);
        below = upto;
    }
    (x, y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_rise_at_each_distinct_value_to_the_fraction_at_or_below_it() {
        let (x, y) = cdf(&[3.0, 1.0, 2.0, 2.0]);
        assert_eq!(x, [1.0, 1.0, 2.0, 2.0, 3.0, 3.0]);
        assert_eq!(y, [0.0, 0.25, 0.25, 0.75, 0.75, 1.0]);
        // At every riser's top, y is the fraction of the values ≤ x.
        let values = [0.5, -1.0, 4.0, 0.5, 0.5, 2.0, -1.0];
        let (x, y) = cdf(&values);
        assert!(x.windows(2).all(|w| w[0] <= w[1]), "{x:?}");
        assert!(y.windows(2).all(|w| w[0] <= w[1]), "{y:?}");
        for (x, y) in x.iter().zip(&y).skip(1).step_by(2) {
            let at_or_below = values.iter().filter(|v| *v <= x).count() as f64;
            assert_eq!(*y, at_or_below / values.len() as f64, "at {x}");
        }
        assert_eq!((x[0], y[0]), (-1.0, 0.0));
        assert_eq!((x[x.len() - 1], y[y.len() - 1]), (4.0, 1.0));
    }

    #[test]
    fn single_empty_and_non_finite_inputs() {
        assert_eq!(cdf(&[7.0]), (vec![7.0, 7.0], vec![0.0, 1.0]));
        assert_eq!(cdf(&[2.0, 2.0]), (vec![2.0, 2.0], vec![0.0, 1.0]));
        assert_eq!(cdf(&[]), (vec![], vec![]));
        assert_eq!(cdf(&[f64::NAN, f64::INFINITY]), (vec![], vec![]));
        let (x, y) = cdf(&[f64::NAN, 1.0, f64::NEG_INFINITY, 3.0]);
        assert_eq!(x, [1.0, 1.0, 3.0, 3.0]);
        assert_eq!(y, [0.0, 0.5, 0.5, 1.0]);
        // -0.0 and 0.0 are one value.
        assert_eq!(cdf(&[0.0, -0.0]).0.len(), 2);
    }
}
