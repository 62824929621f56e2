//! A trot as a function of time: the phase of each leg, its toe and motor-angle targets, its
//! expected flight and touchdown (paper II.C and III.A, III.D; docs/model.md §Gaits).
//!
//! Time `t` is the gait time, seconds since the trot started; leg `l` is at phase
//! `frac(t/T + offset(l))` with the diagonal pairs half a period apart ([`Leg::trot_offset`]).

use crate::config::{GaitConfig, TrotConfig};
use crate::triangle::{wrap_phase, PhaseWindow, TrianglePath};
use crate::{GaitError, Leg};
use proprio_model::motor::PdGains;
use proprio_model::{inverse_kinematics, IkError, LegParams, Vec2};

/// Which of the two trots.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TrotKind {
    /// On the floor, towards the stairs (paper III.A).
    Ground,
    /// On a stair tread, triangle rotated to the slope (paper III.D).
    Tread,
}

impl TrotKind {
    pub fn name(self) -> &'static str {
        match self {
            TrotKind::Ground => "trot",
            TrotKind::Tread => "tread_trot",
        }
    }
}

/// One trot: path, period and PD gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trot {
    kind: TrotKind,
    path: TrianglePath,
    period_s: f64,
    gains: PdGains,
}

impl Trot {
    /// The trot of `shape` rotated by `slope` rad, checked to lie in the workspace of `params`.
    pub fn new(
        kind: TrotKind,
        shape: &TrotConfig,
        slope: f64,
        gains: PdGains,
        params: &LegParams,
    ) -> Result<Self, GaitError> {
        check_shape(kind, shape)?;
        let trot = Self {
            kind,
            path: TrianglePath::new(shape, slope),
            period_s: shape.period_ms * 1e-3,
            gains,
        };
        check_period(trot.period_s)?;
        check_reach(kind, &trot.path, params)?;
        Ok(trot)
    }

    /// The ground trot of `config` (`[trot]`).
    pub fn ground(config: &GaitConfig, params: &LegParams) -> Result<Self, GaitError> {
        Self::new(TrotKind::Ground, &config.trot, 0.0, gains(config), params)
    }

    /// The tread trot of `config` (`[tread_trot]`).
    pub fn tread(config: &GaitConfig, params: &LegParams) -> Result<Self, GaitError> {
        let t = &config.tread_trot;
        Self::new(TrotKind::Tread, &t.shape(), t.slope_deg.to_radians(), gains(config), params)
    }

    /// The same trot at another period: the path, the segment fractions and every window keep
    /// their place in the cycle.
    pub fn with_period(mut self, period_s: f64) -> Result<Self, GaitError> {
        check_period(period_s)?;
        self.period_s = period_s;
        Ok(self)
    }

    pub fn kind(&self) -> TrotKind {
        self.kind
    }

    pub fn path(&self) -> &TrianglePath {
        &self.path
    }

    /// Period `T`, s.
    pub fn period_s(&self) -> f64 {
        self.period_s
    }

    /// Speed in strides per second, `1/T` (the paper's unit: 1.25 at T = 800 ms).
    pub fn strides_per_s(&self) -> f64 {
        1.0 / self.period_s
    }

    /// PD gains of eq. 5.
    pub fn gains(&self) -> PdGains {
        self.gains
    }

    /// Whole steps of `dt` s in one period, if the period is a whole multiple of `dt`.
    pub fn steps_per_period(&self, dt: f64) -> Option<usize> {
        let n = self.period_s / dt;
        let rounded = n.round();
        ((n - rounded).abs() < 1e-6 && rounded >= 1.0).then_some(rounded as usize)
    }

    /// Phase of `leg` at gait time `t`, in `[0, 1)`.
    pub fn phase(&self, leg: Leg, t: f64) -> f64 {
        wrap_phase(t / self.period_s + leg.trot_offset())
    }

    /// Toe target in the leg frame at `phase`, m.
    pub fn toe_at_phase(&self, phase: f64) -> Vec2 {
        self.path.toe(phase)
    }

    /// Toe target of `leg` at gait time `t`, m.
    pub fn target_toe(&self, leg: Leg, t: f64) -> Vec2 {
        self.path.toe(self.phase(leg, t))
    }

    /// Motor-angle target `θd` at `phase`, by the model's inverse kinematics.
    pub fn theta_at_phase(&self, params: &LegParams, phase: f64) -> Result<Vec2, IkError> {
        inverse_kinematics(params, self.path.toe(phase))
    }

    /// Motor-angle target `θd` of `leg` at gait time `t`. Cannot fail for the `params` the trot
    /// was built with (the whole path was checked to be reachable).
    pub fn target_theta(&self, params: &LegParams, leg: Leg, t: f64) -> Result<Vec2, IkError> {
        self.theta_at_phase(params, self.phase(leg, t))
    }

    /// The expected flight, lift-off to touchdown.
    pub fn flight_window(&self) -> PhaseWindow {
        self.path.flight()
    }

    /// True while a leg at `phase` is expected in the air.
    pub fn in_expected_flight(&self, phase: f64) -> bool {
        self.path.flight().contains(phase)
    }

    /// Gait time of the touchdown that ends `leg`'s current flight, or `None` in stance.
    pub fn expected_touchdown(&self, leg: Leg, t: f64) -> Option<f64> {
        let phase = self.phase(leg, t);
        self.in_expected_flight(phase).then(|| t + (self.path.touchdown() - phase) * self.period_s)
    }
}

fn gains(config: &GaitConfig) -> PdGains {
    PdGains { kp: config.pd.kp, kd: config.pd.kd }
}

/// What the config's validation guarantees, checked again for shapes built in code: positive
/// segments adding up to the period and the apex above the bottom edge.
fn check_shape(kind: TrotKind, t: &TrotConfig) -> Result<(), GaitError> {
    let segments = [t.stance_back_ms, t.swing_up_ms, t.swing_down_ms, t.stance_front_ms];
    let sum: f64 = segments.iter().sum();
    let timing_ok = segments.iter().all(|&ms| ms.is_finite() && ms > 0.0)
        && (sum - t.period_ms).abs() <= 1e-9 * t.period_ms.abs().max(1.0);
    let geometry_ok = t.a > 0.0 && t.d > 0.0 && t.a < t.d * t.beta_deg.to_radians().cos();
    if timing_ok && geometry_ok {
        Ok(())
    } else {
        Err(GaitError::Shape { gait: kind.name() })
    }
}

fn check_period(period_s: f64) -> Result<(), GaitError> {
    if period_s.is_finite() && period_s > 0.0 {
        Ok(())
    } else {
        Err(GaitError::Period { period_s })
    }
}

/// Every point of the path must be reachable: the farthest point of a triangle from the hip is
/// a corner, the nearest lies on an edge.
fn check_reach(kind: TrotKind, path: &TrianglePath, p: &LegParams) -> Result<(), GaitError> {
    let corners = path.corners();
    for (i, &c) in corners.iter().enumerate() {
        let far = c.norm();
        let next = corners[(i + 1) % 3];
        let near = nearest_on_segment(c, next).norm();
        for (point, r) in [(c, far), (nearest_on_segment(c, next), near)] {
            if r > p.r_max() || r < p.r_min() {
                return Err(GaitError::OutOfReach {
                    gait: kind.name(),
                    x: point.x,
                    z: point.y,
                    r,
                    r_min: p.r_min(),
                    r_max: p.r_max(),
                });
            }
        }
    }
    Ok(())
}

/// The point of segment `a–b` nearest the origin.
fn nearest_on_segment(a: Vec2, b: Vec2) -> Vec2 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let u = if len2 > 0.0 { (-a.dot(&ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
    a + u * ab
}

/// Where in the ground trot a stair contact is looked for (paper III.A, IV.1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StairDetection {
    /// Phase window, 400–495 ms of the 800 ms cycle as shipped: the descending side, ending
    /// short of touchdown so that the floor is not taken for the stair.
    pub window: PhaseWindow,
    /// The tread trot's window: a toe meeting the next riser ends the tread trot (paper III.D
    /// lines the robot up with the next stair).
    pub tread_window: PhaseWindow,
    /// Offline position residual that flags a stair, rad.
    pub threshold_rad: f64,
    /// The toe force must push back at least this many times more than up...
    pub backward_ratio: f64,
    /// ...and by at least this much, N.
    pub min_force_n: f64,
    /// Pushed back this hard, N, the residual need not reach `threshold_rad`; 0: off.
    pub force_alone_n: f64,
}

impl StairDetection {
    /// Whether an offline position residual `r_pos` (rad) is over the paper's threshold: the
    /// stair rule's residual test, and what tells its event from one felt by force alone.
    pub fn residual_over(&self, r_pos: f64) -> bool {
        r_pos > self.threshold_rad
    }
}

/// Both trots and the stair detection rule, built once from `config/gait.toml`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gaits {
    pub ground: Trot,
    pub tread: Trot,
    pub stair: StairDetection,
}

impl Gaits {
    /// Builds and checks every gait of a validated config against the leg's workspace.
    pub fn new(config: &GaitConfig, params: &LegParams) -> Result<Self, GaitError> {
        let ground = Trot::ground(config, params)?;
        let tread = Trot::tread(config, params)?;
        let s = &config.stair_detection;
        let period = config.trot.period_ms;
        let window =
            PhaseWindow { start: s.window_start_ms / period, end: s.window_end_ms / period };
        let tread_period = config.tread_trot.period_ms;
        let tread_window = PhaseWindow {
            start: s.tread_window_start_ms / tread_period,
            end: s.tread_window_end_ms / tread_period,
        };
        let stair = StairDetection {
            window,
            tread_window,
            threshold_rad: s.threshold_rad,
            backward_ratio: s.backward_ratio,
            min_force_n: s.min_force_n,
            force_alone_n: s.force_alone_n,
        };
        Ok(Self { ground, tread, stair })
    }

    /// The ground trot's stair detection window as a phase window (scales with the period).
    pub fn stair_detection_window(&self) -> PhaseWindow {
        self.stair.window
    }

    /// The trot of `kind`.
    pub fn trot(&self, kind: TrotKind) -> &Trot {
        match kind {
            TrotKind::Ground => &self.ground,
            TrotKind::Tread => &self.tread,
        }
    }
}
