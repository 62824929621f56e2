//! `config/gait.toml`: the numbers of MODEL.md "Gait facts", typed and range-checked.
//!
//! The file is read with [`proprio_config::load`]; unknown keys are refused. Times are in ms at
//! the configured period; [`crate::Trot`] turns them into fractions of the cycle, so a trot run
//! at another period keeps its shape and its windows.

use proprio_config::{Check, Validate};
use serde::{Deserialize, Serialize};

/// The whole of `config/gait.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaitConfig {
    /// Ground trot, towards the first stair.
    pub trot: TrotConfig,
    /// Trot on a stair tread, with the triangle rotated to the stair slope.
    pub tread_trot: TreadTrotConfig,
    /// PD gains of eq. 5 used by both trots.
    pub pd: PdConfig,
    /// Stair contact during the ground trot (paper III.A).
    pub stair_detection: StairDetectionConfig,
}

/// One trot's triangle and timing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrotConfig {
    /// Apex depth below the hip, m.
    pub a: f64,
    /// Distance from the hip to a bottom corner, m.
    pub d: f64,
    /// Half the top angle of the triangle, degrees.
    pub beta_deg: f64,
    /// One stride, ms; a whole number so that the offline reference has one sample per ms.
    pub period_ms: f64,
    /// Bottom middle → back corner (stance), ms.
    pub stance_back_ms: f64,
    /// Back corner → apex (flight), ms.
    pub swing_up_ms: f64,
    /// Apex → front corner (flight, ends at touchdown), ms.
    pub swing_down_ms: f64,
    /// Front corner → bottom middle (stance), ms.
    pub stance_front_ms: f64,
}

/// The tread trot: a [`TrotConfig`] plus the stair slope the triangle is rotated to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TreadTrotConfig {
    pub a: f64,
    pub d: f64,
    pub beta_deg: f64,
    pub period_ms: f64,
    pub stance_back_ms: f64,
    pub swing_up_ms: f64,
    pub swing_down_ms: f64,
    pub stance_front_ms: f64,
    /// Rotation of the triangle about the middle of its bottom edge, degrees, positive raising
    /// the front (a stair rising ahead, seen from a level body).
    pub slope_deg: f64,
}

impl TreadTrotConfig {
    /// The triangle and timing without the slope.
    pub fn shape(&self) -> TrotConfig {
        TrotConfig {
            a: self.a,
            d: self.d,
            beta_deg: self.beta_deg,
            period_ms: self.period_ms,
            stance_back_ms: self.stance_back_ms,
            swing_up_ms: self.swing_up_ms,
            swing_down_ms: self.swing_down_ms,
            stance_front_ms: self.stance_front_ms,
        }
    }
}

/// PD gains, PWM per rad and PWM per rad/s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PdConfig {
    pub kp: f64,
    pub kd: f64,
}

/// Where in the ground trot's cycle a stair contact is looked for, and how large a residual it
/// takes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StairDetectionConfig {
    /// Window start, ms into the ground trot's cycle at `trot.period_ms`.
    pub window_start_ms: f64,
    /// Window end (exclusive), ms.
    pub window_end_ms: f64,
    /// Offline position residual `r_θ` above which a stair is flagged, rad.
    pub threshold_rad: f64,
}

impl TrotConfig {
    fn validate_as(&self, section: &str, c: &mut Check) {
        let key = |name: &str| format!("{section}.{name}");
        c.within(&key("a"), self.a, 0.01, 1.0);
        c.within(&key("d"), self.d, 0.01, 1.0);
        c.within(&key("beta_deg"), self.beta_deg, 0.1, 80.0);
        let bottom = self.d * self.beta_deg.to_radians().cos();
        if self.a.is_finite() && bottom.is_finite() && self.a >= bottom {
            c.fail(
                &key("a"),
                self.a,
                format!("< d·cos(beta_deg) ({bottom:.4}), apex above the bottom edge"),
            );
        }
        c.within(&key("period_ms"), self.period_ms, 20.0, 10_000.0);
        if self.period_ms.is_finite() && self.period_ms.fract() != 0.0 {
            c.fail(&key("period_ms"), self.period_ms, "a whole number of ms");
        }
        let segments = [
            ("stance_back_ms", self.stance_back_ms),
            ("swing_up_ms", self.swing_up_ms),
            ("swing_down_ms", self.swing_down_ms),
            ("stance_front_ms", self.stance_front_ms),
        ];
        for (name, ms) in segments {
            c.positive(&key(name), ms);
        }
        let sum: f64 = segments.iter().map(|(_, ms)| ms).sum();
        if sum.is_finite() && (sum - self.period_ms).abs() > 1e-9 * self.period_ms.abs().max(1.0) {
            c.fail(
                &key("stance_front_ms"),
                self.stance_front_ms,
                format!(
                    "segment times adding up to period_ms ({}), they add up to {sum}",
                    self.period_ms
                ),
            );
        }
    }
}

impl Validate for GaitConfig {
    fn validate(&self, c: &mut Check) {
        self.trot.validate_as("trot", c);
        self.tread_trot.shape().validate_as("tread_trot", c);
        c.within("tread_trot.slope_deg", self.tread_trot.slope_deg, -60.0, 60.0);
        c.within("pd.kp", self.pd.kp, 0.0, 100.0);
        c.within("pd.kd", self.pd.kd, 0.0, 10.0);

        let s = &self.stair_detection;
        let t = &self.trot;
        let (lift_off, touchdown) =
            (t.stance_back_ms, t.stance_back_ms + t.swing_up_ms + t.swing_down_ms);
        c.within("stair_detection.window_start_ms", s.window_start_ms, lift_off, touchdown);
        c.greater_than(
            "stair_detection.window_end_ms",
            s.window_end_ms,
            "stair_detection.window_start_ms",
            s.window_start_ms,
        );
        // The window must end inside the expected flight, or the floor is taken for the stair.
        c.within("stair_detection.window_end_ms", s.window_end_ms, lift_off, touchdown);
        c.within("stair_detection.threshold_rad", s.threshold_rad, 1e-6, 1.0);
    }
}
