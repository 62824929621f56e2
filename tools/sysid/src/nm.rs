//! Bounded Nelder–Mead (paper II.B: "the constrained Nelder-Mead method \[16\], which uses
//! variable transformation to set the upper and lower bounds").
//!
//! The simplex method is that of Lagarias, Reeds, Wright & Wright, *Convergence properties of
//! the Nelder–Mead simplex method in low dimensions*, SIAM J. Optim. 9(1), 1998 — MATLAB's
//! `fminsearch`: reflection ρ = 1, expansion χ = 2, contraction γ = ½ (outside and inside),
//! shrink σ = ½, the expanded point accepted only if better than the reflected one.
//! Bounds come by J. D'Errico's `fminsearchbnd` transform: the search runs over unbounded `z`
//! and the cost sees `x = LB + (UB − LB)·(sin z + 1)/2`, which stays inside `[LB, UB]` for
//! every `z`; a start is mapped back by `z = asin(2(x − LB)/(UB − LB) − 1)`.
//!
//! Differences from `fminsearchbnd`: only two-sided bounds (LB < UB) are supported (a fixed
//! parameter is simply not fitted), and the first simplex steps each coordinate by
//! `initial_step` rad in `z` (so a start on a bound, where `dx/dz = 0`, still moves) rather
//! than 5 % of `z`.

/// When the search stops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NmOptions {
    /// Most cost evaluations.
    pub max_evaluations: usize,
    /// Converged when every vertex is within this of the best, in `z` (max norm) …
    pub tol_z: f64,
    /// … and every cost within this fraction of the best one's magnitude (plus 1e-300).
    pub tol_f: f64,
    /// Step of the first simplex in each transformed coordinate, rad.
    pub initial_step: f64,
}

impl Default for NmOptions {
    fn default() -> Self {
        Self { max_evaluations: 1000, tol_z: 1e-6, tol_f: 1e-9, initial_step: 0.25 }
    }
}

/// The outcome of one search.
#[derive(Debug, Clone, PartialEq)]
pub struct NmResult {
    /// Best point found, in the problem's coordinates (inside the bounds).
    pub x: Vec<f64>,
    /// Its cost.
    pub f: f64,
    pub evaluations: usize,
    pub iterations: usize,
    /// True if the tolerances were met before `max_evaluations`.
    pub converged: bool,
}

/// `fminsearchbnd`'s transform, `x = lb + (ub − lb)·(sin z + 1)/2`.
pub fn to_x(z: f64, lb: f64, ub: f64) -> f64 {
    (lb + (ub - lb) * (z.sin() + 1.0) / 2.0).clamp(lb, ub)
}

/// The inverse on `[−π/2, π/2]`: `z = asin(2(x − lb)/(ub − lb) − 1)` (`x` clamped into the
/// bounds first).
pub fn to_z(x: f64, lb: f64, ub: f64) -> f64 {
    (2.0 * (x.clamp(lb, ub) - lb) / (ub - lb) - 1.0).clamp(-1.0, 1.0).asin()
}

/// Minimises `f` over the box `[lb, ub]` from `x0`; `progress` is called after each
/// evaluation with the count and the best cost so far.
pub fn minimize_bounded(
    mut f: impl FnMut(&[f64]) -> f64,
    x0: &[f64],
    lb: &[f64],
    ub: &[f64],
    opts: &NmOptions,
    mut progress: impl FnMut(usize, f64),
) -> Result<NmResult, String> {
    let n = x0.len();
    if n == 0 || lb.len() != n || ub.len() != n {
        return Err(format!(
            "bounded Nelder-Mead: {n} start values, {} lower and {} upper bounds",
            lb.len(),
            ub.len()
        ));
    }
    for i in 0..n {
        if !(lb[i].is_finite() && ub[i].is_finite() && lb[i] < ub[i]) {
            return Err(format!(
                "bounded Nelder-Mead: coordinate {i}: need lb < ub, got [{}, {}]",
                lb[i], ub[i]
            ));
        }
    }
    let x_of = |z: &[f64]| -> Vec<f64> { (0..n).map(|i| to_x(z[i], lb[i], ub[i])).collect() };
    let z0: Vec<f64> = (0..n).map(|i| to_z(x0[i], lb[i], ub[i])).collect();
    let mut best = f64::INFINITY;
    let mut evals = 0usize;
    let mut eval = |z: &[f64]| {
        let v = f(&x_of(z));
        let v = if v.is_nan() { f64::INFINITY } else { v };
        evals += 1;
        best = best.min(v);
        progress(evals, best);
        v
    };
    let r = nelder_mead(&mut eval, &z0, opts);
    Ok(NmResult { x: x_of(&r.x), ..r })
}

/// Unbounded Nelder–Mead (Lagarias et al. 1998) from `z0`.
pub fn nelder_mead(f: &mut impl FnMut(&[f64]) -> f64, z0: &[f64], opts: &NmOptions) -> NmResult {
    let n = z0.len();
    let (rho, chi, gamma, sigma) = (1.0, 2.0, 0.5, 0.5);
    let mut simplex: Vec<Vec<f64>> = vec![z0.to_vec()];
    for i in 0..n {
        let mut v = z0.to_vec();
        v[i] += opts.initial_step;
        simplex.push(v);
    }
    let mut fv: Vec<f64> = simplex.iter().map(|v| f(v)).collect();
    let mut evals = n + 1;
    let mut iterations = 0;
    let mut converged = false;
    let point = |c: &[f64], w: &[f64], t: f64| -> Vec<f64> {
        c.iter().zip(w).map(|(ci, wi)| ci + t * (ci - wi)).collect()
    };
    loop {
        // Order the vertices by cost.
        let mut order: Vec<usize> = (0..=n).collect();
        order.sort_by(|&a, &b| fv[a].total_cmp(&fv[b]));
        simplex = order.iter().map(|&i| simplex[i].clone()).collect();
        fv = order.iter().map(|&i| fv[i]).collect();

        let size = simplex[1..]
            .iter()
            .flat_map(|v| v.iter().zip(&simplex[0]).map(|(a, b)| (a - b).abs()))
            .fold(0.0, f64::max);
        let spread = fv[1..].iter().map(|v| (v - fv[0]).abs()).fold(0.0, f64::max);
        if size <= opts.tol_z && spread <= opts.tol_f * fv[0].abs() + 1e-300 {
            converged = true;
            break;
        }
        if evals >= opts.max_evaluations {
            break;
        }
        iterations += 1;

        let centroid: Vec<f64> =
            (0..n).map(|j| simplex[..n].iter().map(|v| v[j]).sum::<f64>() / n as f64).collect();
        let worst = simplex[n].clone();
        let xr = point(&centroid, &worst, rho);
        let fr = f(&xr);
        evals += 1;
        if fr < fv[0] {
            let xe = point(&centroid, &worst, rho * chi);
            let fe = f(&xe);
            evals += 1;
            if fe < fr {
                simplex[n] = xe;
                fv[n] = fe;
            } else {
                simplex[n] = xr;
                fv[n] = fr;
            }
            continue;
        }
        if fr < fv[n - 1] {
            simplex[n] = xr;
            fv[n] = fr;
            continue;
        }
        // Contract: outside if the reflection beat the worst, else inside.
        let (xc, fc) = if fr < fv[n] {
            let xc = point(&centroid, &worst, rho * gamma);
            let fc = f(&xc);
            evals += 1;
            (xc, (fc <= fr).then_some(fc))
        } else {
            let xc = point(&centroid, &worst, -gamma);
            let fc = f(&xc);
            evals += 1;
            (xc, (fc < fv[n]).then_some(fc))
        };
        if let Some(fc) = fc {
            simplex[n] = xc;
            fv[n] = fc;
            continue;
        }
        // Shrink towards the best vertex.
        for i in 1..=n {
            let v: Vec<f64> =
                simplex[0].iter().zip(&simplex[i]).map(|(b, x)| b + sigma * (x - b)).collect();
            fv[i] = f(&v);
            simplex[i] = v;
            evals += 1;
        }
    }
    NmResult { x: simplex[0].clone(), f: fv[0], evaluations: evals, iterations, converged }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transform_round_trips_and_stays_inside() {
        for &(x, lb, ub) in &[(0.3, 0.0, 1.0), (-2.0, -5.0, 5.0), (0.00023, 0.0001, 0.0004)] {
            let z = to_z(x, lb, ub);
            assert!((to_x(z, lb, ub) - x).abs() < 1e-12 * (ub - lb).max(1.0));
        }
        for k in -100..100 {
            let x = to_x(k as f64 * 0.37, 2.0, 3.0);
            assert!((2.0..=3.0).contains(&x));
        }
    }

    #[test]
    fn finds_the_rosenbrock_minimum_unbounded() {
        let mut f = |z: &[f64]| 100.0 * (z[1] - z[0] * z[0]).powi(2) + (1.0 - z[0]).powi(2);
        let o = NmOptions { max_evaluations: 5000, tol_z: 1e-8, tol_f: 1e-10, initial_step: 0.5 };
        let r = nelder_mead(&mut f, &[-1.2, 1.0], &o);
        assert!(r.converged, "{r:?}");
        assert!((r.x[0] - 1.0).abs() < 1e-5 && (r.x[1] - 1.0).abs() < 1e-5, "{r:?}");
    }

    #[test]
    fn bounded_minimum_inside_the_box() {
        // Shifted quadratic with its minimum inside the box, from a start on a corner.
        let target = [0.7, -1.5, 3.0];
        let f = |x: &[f64]| x.iter().zip(&target).map(|(a, b)| (a - b) * (a - b)).sum::<f64>();
        let (lb, ub) = ([0.0, -2.0, 1.0], [1.0, 0.0, 4.0]);
        let o = NmOptions { max_evaluations: 4000, tol_z: 1e-9, tol_f: 1e-12, initial_step: 0.3 };
        let r = minimize_bounded(f, &[0.0, 0.0, 4.0], &lb, &ub, &o, |_, _| {}).unwrap();
        for (x, t) in r.x.iter().zip(target) {
            assert!((x - t).abs() < 1e-5, "{r:?}");
        }
    }

    #[test]
    fn bounded_minimum_on_a_bound_is_respected() {
        // The free minimum (2, −3) lies outside the box; the box's best point is its corner.
        let f = |x: &[f64]| (x[0] - 2.0).powi(2) + (x[1] + 3.0).powi(2);
        let o = NmOptions { max_evaluations: 4000, ..NmOptions::default() };
        let mut calls = 0;
        let r = minimize_bounded(f, &[0.5, 0.5], &[0.0, -1.0], &[1.0, 1.0], &o, |n, _| calls = n)
            .unwrap();
        assert!((r.x[0] - 1.0).abs() < 1e-4 && (r.x[1] + 1.0).abs() < 1e-4, "{r:?}");
        assert!(r.x[0] <= 1.0 && r.x[1] >= -1.0);
        assert_eq!(calls, r.evaluations);
    }

    #[test]
    fn bad_bounds_are_errors() {
        let f = |x: &[f64]| x[0];
        assert!(
            minimize_bounded(f, &[0.5], &[1.0], &[0.0], &NmOptions::default(), |_, _| {}).is_err()
        );
        assert!(minimize_bounded(f, &[0.5], &[0.0, 0.0], &[1.0], &NmOptions::default(), |_, _| {})
            .is_err());
    }
}
