//! Five-bar kinematics (docs/model.md §Kinematics): knees, toe, leg length `r`, leg angle
//! `φ`, half spread `ψ`, the Jacobian `J = ∂P/∂θ`, inverse kinematics, and the first and second
//! derivatives of the link positions and angles that the dynamics needs.
//!
//! Closed form: with `u(a) = (sin a, −cos a)` and `w(a) = u'(a) = (cos a, sin a)`,
//! `P = r(ψ)·u(φ)`, so `∂P/∂θj = ½(r·w + s_j·r'·u)` and
//! `∂²P/∂θj∂θk = ¼(−r·u + (s_j + s_k)·r'·w + s_j·s_k·r''·u)` with `s = (+1, −1)`.
//! The lower link angle `β_i = atan2(D_z, D_x)` of `D_i = P − K_i` (|D_i| = l2) has
//! `∂β_i/∂θj = (D_i × ∂_j D_i)/l2²` and
//! `∂²β_i/∂θj∂θk = (∂_k D_i × ∂_j D_i + D_i × ∂_jk D_i)/l2²`.

use crate::{LegParams, Mat2, Vec2};

/// `u(a) = (sin a, −cos a)`: unit vector at angle `a` from the downward vertical.
pub fn u(a: f64) -> Vec2 {
    let (s, c) = a.sin_cos();
    Vec2::new(s, -c)
}

/// `w(a) = du/da = (cos a, sin a)`.
pub fn w(a: f64) -> Vec2 {
    let (s, c) = a.sin_cos();
    Vec2::new(c, s)
}

/// Planar cross product `a × b = a_x·b_z − a_z·b_x`.
#[inline]
pub fn cross(a: Vec2, b: Vec2) -> f64 {
    a.x * b.y - a.y * b.x
}

/// Sign of motor j in `ψ = (θ0 − θ1)/2`.
const S: [f64; 2] = [1.0, -1.0];

/// Everything about the leg's geometry at one `θ`, computed once and shared by the kinematics
/// and the dynamics so that no trigonometry is done twice in a model step.
#[derive(Debug, Clone, Copy)]
pub struct LegKinematics {
    /// Motor angles this was computed at.
    pub theta: Vec2,
    /// Leg angle `φ = (θ0 + θ1)/2`.
    pub phi: f64,
    /// Half spread `ψ = (θ0 − θ1)/2`.
    pub psi: f64,
    /// Leg length `r = l1·cos ψ + sqrt(l2² − l1²·sin² ψ)`.
    pub r: f64,
    /// `dr/dψ`.
    pub dr: f64,
    /// `d²r/dψ²`.
    pub ddr: f64,
    /// Knees `K_i = l1·u(θ_i)`.
    pub knee: [Vec2; 2],
    /// Toe `P = r·u(φ)`.
    pub toe: Vec2,
    /// `u(θ_i)` and `w(θ_i)` of the upper links.
    pub u_theta: [Vec2; 2],
    pub w_theta: [Vec2; 2],
    /// Columns `∂P/∂θj`.
    pub dp: [Vec2; 2],
    /// Lower link vectors `D_i = P − K_i`.
    pub lower: [Vec2; 2],
    /// Columns `∂D_i/∂θj`.
    pub dlower: [[Vec2; 2]; 2],
    /// `u(φ)` and `w(φ)` of the leg angle (the toe's direction and its derivative), kept for
    /// [`LegCurvature`] so that it does not take `φ`'s sine and cosine again.
    pub u_phi: Vec2,
    pub w_phi: Vec2,
    /// Gradients `∂β_i/∂θ` (as 2-vectors over j).
    pub dbeta: [Vec2; 2],
    /// `sin ψ` and `cos ψ`, kept for [`LegKinematics::near`].
    pub sin_psi: f64,
    pub cos_psi: f64,
}

/// Second derivatives of the geometry, needed only for `∂M/∂θ` (the Coriolis matrix): kept
/// apart so that the reduced model does not pay for them.
#[derive(Debug, Clone, Copy)]
pub struct LegCurvature {
    /// `∂²P/∂θj∂θk`, symmetric in (j, k).
    pub ddp: [[Vec2; 2]; 2],
    /// Hessians `∂²β_i/∂θj∂θk`.
    pub ddbeta: [Mat2; 2],
}

impl LegCurvature {
    pub fn new(p: &LegParams, k: &LegKinematics) -> Self {
        let l1 = p.l1;
        let (uf, wf) = (k.u_phi, k.w_phi);
        let (r, dr, ddr) = (k.r, k.dr, k.ddr);
        // Plain loops rather than nested `array::map`, which the compiler did not inline in
        // this hot path (the model step's profile, docs/results.md §Where the time goes).
        let mut ddp = [[Vec2::zeros(); 2]; 2];
        for j in 0..2 {
            for m in 0..2 {
                ddp[j][m] = 0.25 * (-r * uf + (S[j] + S[m]) * dr * wf + S[j] * S[m] * ddr * uf);
            }
        }
        let l2sq = p.l2 * p.l2;
        let mut ddbeta = [Mat2::zeros(); 2];
        for i in 0..2 {
            let (d, dd) = (k.lower[i], k.dlower[i]);
            for j in 0..2 {
                for m in 0..2 {
                    // ∂²D_i/∂θj∂θm = ∂²P/∂θj∂θm + δ_ij·δ_im·l1·u(θ_i).
                    let mut ddd = ddp[j][m];
                    if i == j && i == m {
                        ddd += l1 * k.u_theta[i];
                    }
                    ddbeta[i][(j, m)] = (cross(dd[m], dd[j]) + cross(d, ddd)) / l2sq;
                }
            }
        }
        Self { ddp, ddbeta }
    }

    /// `∂²c_i/∂θj∂θk` of the lower link `i`'s centre.
    pub fn lower_com_hessian(
        &self,
        p: &LegParams,
        k: &LegKinematics,
        i: usize,
        j: usize,
        m: usize,
    ) -> Vec2 {
        let ddk = if i == j && i == m { -p.l1 * k.u_theta[i] } else { Vec2::zeros() };
        0.5 * (ddk + self.ddp[j][m])
    }
}

impl LegKinematics {
    /// Computes the geometry of the leg at `theta`. Defined for every `θ`: `l2 > l1` keeps the
    /// square root real.
    // Always inlined: a caller then computes only the fields it uses, and keeps them in
    // registers (it is most of a model evaluation, which the simulation makes 240 of per ms).
    #[inline(always)]
    pub fn new(p: &LegParams, theta: Vec2) -> Self {
        let phi = 0.5 * (theta[0] + theta[1]);
        let psi = 0.5 * (theta[0] - theta[1]);
        Self::with_trig(p, theta, phi, psi, psi.sin_cos(), phi.sin_cos())
    }

    /// [`new`](Self::new) at `theta` close to `base.theta` (an RK4 stage beside its step's
    /// start): the sines and cosines of `φ` and `ψ` by turning `base`'s through the small
    /// differences, `sin(a + d) = sin a + (sin a·(cos d − 1) + cos a·sin d)`, with `sin d` and
    /// `cos d − 1` from their Taylor series to `d⁷` and `d⁸`. That is within 1e-17 of the
    /// series' value for `|d| < 0.05` rad, and a chain of about a dozen products and sums
    /// instead of the C library's `sincos`, which was most of the latency of an evaluation
    /// (docs/results.md §The fourth round). Farther from `base`, the library's.
    #[inline(always)]
    pub fn near(p: &LegParams, theta: Vec2, base: &LegKinematics) -> Self {
        let phi = 0.5 * (theta[0] + theta[1]);
        let psi = 0.5 * (theta[0] - theta[1]);
        let (dphi, dpsi) = (phi - base.phi, psi - base.psi);
        let (sc_psi, sc_phi) = if dphi.abs() < NEAR && dpsi.abs() < NEAR {
            (turn(base.sin_psi, base.cos_psi, dpsi), turn(base.u_phi.x, base.w_phi.x, dphi))
        } else {
            (psi.sin_cos(), phi.sin_cos())
        };
        Self::with_trig(p, theta, phi, psi, sc_psi, sc_phi)
    }

    /// The geometry at `theta` from `φ`, `ψ` and their sines and cosines.
    #[inline(always)]
    fn with_trig(
        p: &LegParams,
        theta: Vec2,
        phi: f64,
        psi: f64,
        (sp, cp): (f64, f64),
        (sf, cf): (f64, f64),
    ) -> Self {
        let (l1, l2) = (p.l1, p.l2);
        let s = (l2 * l2 - l1 * l1 * sp * sp).sqrt();
        let inv_s = 1.0 / s;
        let r = l1 * cp + s;
        let dr = -l1 * sp - l1 * l1 * sp * cp * inv_s;
        let cos2 = cp * cp - sp * sp;
        let ddr = -l1 * cp - l1 * l1 * inv_s * (cos2 + l1 * l1 * sp * sp * cp * cp * inv_s * inv_s);

        let (uf, wf) = (Vec2::new(sf, -cf), Vec2::new(cf, sf));
        let toe = r * uf;
        // θ0 = φ + ψ and θ1 = φ − ψ: their sines and cosines by the angle sums, not two more
        // `sin_cos` (the trigonometry was the largest single cost of a model evaluation).
        let (s0, c0) = (sf * cp + cf * sp, cf * cp - sf * sp);
        let (s1, c1) = (sf * cp - cf * sp, cf * cp + sf * sp);
        let u_theta = [Vec2::new(s0, -c0), Vec2::new(s1, -c1)];
        let w_theta = [Vec2::new(c0, s0), Vec2::new(c1, s1)];
        let knee = [l1 * u_theta[0], l1 * u_theta[1]];

        let dp = [0.5 * (r * wf + S[0] * dr * uf), 0.5 * (r * wf + S[1] * dr * uf)];

        let inv_l2sq = 1.0 / (l2 * l2);
        let mut lower = [Vec2::zeros(); 2];
        let mut dlower = [[Vec2::zeros(); 2]; 2];
        let mut dbeta = [Vec2::zeros(); 2];
        for i in 0..2 {
            let d = toe - knee[i];
            // ∂D_i/∂θj = ∂P/∂θj − δ_ij·l1·w(θ_i).
            let mut dd = [Vec2::zeros(); 2];
            for j in 0..2 {
                dd[j] = dp[j] - if i == j { l1 * w_theta[i] } else { Vec2::zeros() };
            }
            lower[i] = d;
            dlower[i] = dd;
            dbeta[i] = Vec2::new(cross(d, dd[0]), cross(d, dd[1])) * inv_l2sq;
        }

        Self {
            theta,
            phi,
            psi,
            r,
            dr,
            ddr,
            knee,
            toe,
            u_theta,
            w_theta,
            dp,
            lower,
            dlower,
            u_phi: uf,
            w_phi: wf,
            dbeta,
            sin_psi: sp,
            cos_psi: cp,
        }
    }

    /// Lower link angle `β_i = atan2(D_z, D_x)`, rad. Computed on demand: the dynamics needs
    /// only its derivatives ([`dbeta`](Self::dbeta)), and two `atan2` per evaluation were a
    /// tenth of the simulation's time.
    pub fn beta(&self, i: usize) -> f64 {
        let d = self.lower[i];
        d.y.atan2(d.x)
    }

    /// The Jacobian `J = ∂P/∂θ`; toe force F maps to motor torques as `τ = Jᵀ·F`.
    #[inline]
    pub fn jacobian(&self) -> Mat2 {
        Mat2::from_columns(&self.dp)
    }

    /// Jacobian of the lower link `i`'s centre `(K_i + P)/2`, columns over θj.
    #[inline]
    pub fn lower_com_jacobian(&self, p: &LegParams, i: usize) -> Mat2 {
        let l1 = p.l1;
        let col = |j: usize| {
            let dk = if i == j { l1 * self.w_theta[i] } else { Vec2::zeros() };
            0.5 * (dk + self.dp[j])
        };
        Mat2::from_columns(&[col(0), col(1)])
    }

    /// Centre of the upper link `i`, `(l1/2)·u(θ_i)`.
    pub fn upper_com(&self, p: &LegParams, i: usize) -> Vec2 {
        0.5 * p.l1 * self.u_theta[i]
    }

    /// Centre of the lower link `i`, `(K_i + P)/2`.
    pub fn lower_com(&self, i: usize) -> Vec2 {
        0.5 * (self.knee[i] + self.toe)
    }
}

/// Largest angle [`LegKinematics::near`] turns through, rad: an RK4 stage moves `φ` and `ψ` by
/// half a step or a step at their rates (0.1 ms in the world, 1 ms in the online observer).
const NEAR: f64 = 0.05;

/// `(sin(a + d), cos(a + d))` from `s = sin a`, `c = cos a` and a small `d` (`|d| < NEAR`).
#[inline(always)]
fn turn(s: f64, c: f64, d: f64) -> (f64, f64) {
    let z = d * d;
    let z2 = z * z;
    // Estrin's grouping, not Horner's: the same terms in fewer dependent steps. The first
    // terms left out, d⁹/9! and d¹⁰/10!, are below 6e-18 for |d| < 0.05.
    let sin_d = d + d * z * ((-1.0 / 6.0 + z * (1.0 / 120.0)) + z2 * (-1.0 / 5040.0));
    let cos_d_1 = z * ((-0.5 + z * (1.0 / 24.0)) + z2 * (-1.0 / 720.0 + z * (1.0 / 40320.0)));
    (s + (s * cos_d_1 + c * sin_d), c + (c * cos_d_1 - s * sin_d))
}

/// A toe point outside the leg's reach.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum IkError {
    /// `|P|` outside `[l2 − l1, l1 + l2]`.
    OutOfReach { r: f64, r_min: f64, r_max: f64 },
    /// The target was not a finite number.
    NotFinite,
}

impl core::fmt::Display for IkError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            IkError::OutOfReach { r, r_min, r_max } => write!(
                f,
                "toe point at distance {r:.4} m from the hip is outside the leg's workspace \
                 [{r_min:.3}, {r_max:.3}] m"
            ),
            IkError::NotFinite => write!(f, "toe point is not a finite number"),
        }
    }
}

impl std::error::Error for IkError {}

/// Inverse kinematics from a toe point `(x, z)` in the leg frame (docs/model.md §Kinematics):
/// `r = |P|`, `φ = atan2(x, −z)`, `cos ψ = (r² + l1² − l2²)/(2·r·l1)`, `θ0 = φ + ψ`, `θ1 = φ − ψ`.
/// Returns ψ in `[0, π]`, the branch of normal use.
pub fn inverse_kinematics(p: &LegParams, toe: Vec2) -> Result<Vec2, IkError> {
    if !(toe.x.is_finite() && toe.y.is_finite()) {
        return Err(IkError::NotFinite);
    }
    let r = toe.norm();
    let (r_min, r_max) = (p.r_min(), p.r_max());
    // A relative slack of 1e-12 keeps the exact end points (which FK produces) reachable.
    let slack = 1e-12 * r_max;
    if r < r_min - slack || r > r_max + slack {
        return Err(IkError::OutOfReach { r, r_min, r_max });
    }
    let phi = toe.x.atan2(-toe.y);
    let c = ((r * r + p.l1 * p.l1 - p.l2 * p.l2) / (2.0 * r * p.l1)).clamp(-1.0, 1.0);
    let psi = c.acos();
    Ok(Vec2::new(phi + psi, phi - psi))
}
