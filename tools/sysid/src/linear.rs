//! Beyond the paper: a first stage that fits the parameters entering the dynamics linearly,
//! by linear least squares over all samples (faer's column-pivoted QR), to seed Nelder–Mead.
//!
//! Eq. 1 with the motor model (eqs. 2–4) is linear in four combinations:
//! `M(θ)·θ̈ + C(θ, θ̇)·θ̇ + N(θ, θ̇) = (Kt/R)·0.95·V·PWM − (Kt²/R)·θ̇`, where `M` and `C` are
//! linear in the hip-axis inertia `I1 + Jr` and in `I2` (the masses and lengths are known).
//! Per sample k and motor i the regression is over the tick from state k to k+1, with the
//! acceleration from the finite difference of the measured rates, `θ̈ ≈ (θ̇_{k+1} − θ̇_k)/dt`
//! (the board's rates, far less noisy than a second difference of 14-bit angles), the state
//! at the tick's midpoint and the PWM acting during it through the delay:
//!
//! ```text
//! (I1+Jr)·[E_u·θ̈]_i + I2·[E_2·θ̈ + C_2·θ̇]_i − (Kt/R)·0.95·V·PWM_i + (Kt²/R)·θ̇_i
//!     = −[M_0·θ̈ + C_0·θ̇ + G + B_j·θ̇ + b_m·θ̇ + τ_k·sign θ̇]_i
//! ```
//!
//! The basis matrices come from the model crate itself (`mass_matrix`, `coriolis_matrix` at
//! unit and zero inertias: exact, since they are linear), so no physics is rewritten here.
//! Samples where a motor is near rest or reverses within the tick are left out (stiction and
//! the Coulomb switch are not linear). The delay is not linear: the stage solves on a grid of
//! delays within the bounds and keeps the one with the smallest residual. Then
//! `Kt = (Kt²/R)/(Kt/R)` and `R = Kt/(Kt/R)`. The finite-difference noise sits in the
//! regressors, so the estimate is slightly biased towards zero inertia (errors-in-variables);
//! Nelder–Mead on the paper's cost removes that.

use crate::cost::DT;
use crate::data::Dataset;
use crate::SysidError;
use faer::linalg::solvers::SolveLstsq;
use faer::Mat;
use proprio_model::dynamics::{coriolis_matrix, gravity, joint_damping, mass_matrix};
use proprio_model::friction::motor_viscous;
use proprio_model::kinematics::LegKinematics;
use proprio_model::motor::DRIVE_EFFICIENCY;
use proprio_model::{LegParams, Vec2};
use serde::Serialize;

/// Motors slower than this (rad/s) at either end of a tick are left out of the regression.
pub const MIN_RATE: f64 = 0.05;

/// The linear stage's estimate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LinearEstimate {
    /// `I1 + Jr`, kg·m².
    pub i1_plus_jr: f64,
    /// `I2`, kg·m².
    pub i2: f64,
    /// `Kt/R`, N·m per volt of armature voltage.
    pub kt_over_r: f64,
    /// `Kt²/R`, N·m·s/rad (back-EMF damping).
    pub kt2_over_r: f64,
    pub kt: f64,
    pub r: f64,
    /// The grid delay with the smallest residual, ms.
    pub delay_ms: f64,
    /// RMS residual of the torque balance there, N·m.
    pub residual_rms: f64,
    /// Equations (samples × motors) used.
    pub rows: usize,
}

/// One regression row without its PWM column, which depends on the delay.
struct Row {
    a: [f64; 3],
    rhs: f64,
    /// 0.95·V, and where the PWM comes from.
    gain: f64,
    segment: usize,
    leg: usize,
    k: usize,
    motor: usize,
}

/// Runs the linear stage on `data` for legs `base` (masses, lengths, friction known), trying
/// delays from `delay_lo` to `delay_hi` ms in steps of `step_ms`, skipping `skip` samples at
/// the start of each segment.
pub fn fit_linear(
    data: &Dataset,
    base: &LegParams,
    delay_lo: f64,
    delay_hi: f64,
    step_ms: f64,
    skip: usize,
) -> Result<LinearEstimate, SysidError> {
    let zero = LegParams { i1: 0.0, jr: 0.0, i2: 0.0, ..*base };
    let unit_u = LegParams { i1: 1.0, ..zero };
    let unit_2 = LegParams { i2: 1.0, ..zero };
    let history = (delay_hi / 1e3 / DT).floor() as usize + 2;
    let mut rows = Vec::new();
    for (si, seg) in data.segments.iter().enumerate() {
        let known = &seg.legs[0].pwm_in;
        for (leg, s) in seg.legs.iter().enumerate() {
            for k in skip.max(history)..seg.len().saturating_sub(1) {
                if known[k - history..=k].iter().any(Option::is_none) {
                    continue;
                }
                let (w0, w1) = (s.dtheta[k], s.dtheta[k + 1]);
                let moving = (0..2).all(|i| {
                    w0[i].abs() > MIN_RATE
                        && w1[i].abs() > MIN_RATE
                        && w0[i].signum() == w1[i].signum()
                });
                if !moving {
                    continue;
                }
                let theta = 0.5 * (s.theta[k] + s.theta[k + 1]);
                let rate = 0.5 * (w0 + w1);
                let acc = (w1 - w0) / DT;
                let kin = LegKinematics::new(base, theta);
                let m0 = mass_matrix(&zero, &kin);
                let c0 = coriolis_matrix(&zero, &kin, rate);
                let e_u = mass_matrix(&unit_u, &kin) - m0;
                let e_2 = mass_matrix(&unit_2, &kin) - m0;
                let c_2 = coriolis_matrix(&unit_2, &kin, rate) - c0;
                let coulomb = rate.map(|x| base.tau_k * x.signum());
                let known_side = m0 * acc
                    + c0 * rate
                    + gravity(base, &kin, seg.pitch[k])
                    + joint_damping(base, &kin) * rate
                    + motor_viscous(base, rate)
                    + coulomb;
                let col_u: Vec2 = e_u * acc;
                let col_2: Vec2 = e_2 * acc + c_2 * rate;
                for motor in 0..2 {
                    rows.push(Row {
                        a: [col_u[motor], col_2[motor], rate[motor]],
                        rhs: -known_side[motor],
                        gain: DRIVE_EFFICIENCY * seg.voltage[k],
                        segment: si,
                        leg,
                        k,
                        motor,
                    });
                }
            }
        }
    }
    if rows.len() < 8 {
        return Err(SysidError::NoData(format!(
            "linear stage: only {} usable equations (motors moving, PWM known)",
            rows.len()
        )));
    }
    let mut best: Option<(f64, [f64; 4], f64)> = None;
    let steps = ((delay_hi - delay_lo) / step_ms).floor() as usize;
    for g in 0..=steps {
        let d = delay_lo + g as f64 * step_ms;
        let (n, f) = ((d / 1e3 / DT).floor() as usize, (d / 1e3 / DT).fract());
        let pwm = |r: &Row| {
            let u = &data.segments[r.segment].legs[r.leg].pwm_in;
            let a = u[r.k - n].unwrap_or_default()[r.motor];
            let b = u[r.k - n - 1].unwrap_or_default()[r.motor];
            (1.0 - f) * a + f * b
        };
        let cols = |r: &Row, j: usize| match j {
            0 => r.a[0],
            1 => r.a[1],
            2 => -r.gain * pwm(r),
            _ => r.a[2],
        };
        let mut scale = [0.0f64; 4];
        for r in &rows {
            for (j, s) in scale.iter_mut().enumerate() {
                *s += cols(r, j).powi(2);
            }
        }
        let scale = scale.map(|s| if s > 0.0 { s.sqrt() } else { 1.0 });
        let a = Mat::<f64>::from_fn(rows.len(), 4, |i, j| cols(&rows[i], j) / scale[j]);
        let b = Mat::<f64>::from_fn(rows.len(), 1, |i, _| rows[i].rhs);
        let x = a.col_piv_qr().solve_lstsq(&b);
        let beta = [0, 1, 2, 3].map(|j| x[(j, 0)] / scale[j]);
        let res: f64 = rows
            .iter()
            .map(|r| {
                let fit: f64 = (0..4).map(|j| cols(r, j) * beta[j]).sum();
                (fit - r.rhs).powi(2)
            })
            .sum();
        let rms = (res / rows.len() as f64).sqrt();
        if rms.is_finite() && best.is_none_or(|(b, _, _)| rms < b) {
            best = Some((rms, beta, d));
        }
    }
    let (rms, beta, delay_ms) =
        best.ok_or_else(|| SysidError::NoData("linear stage: no finite solution".into()))?;
    let [i1_plus_jr, i2, kt_over_r, kt2_over_r] = beta;
    let kt = kt2_over_r / kt_over_r;
    Ok(LinearEstimate {
        i1_plus_jr,
        i2,
        kt_over_r,
        kt2_over_r,
        kt,
        r: kt / kt_over_r,
        delay_ms,
        residual_rms: rms,
        rows: rows.len(),
    })
}
