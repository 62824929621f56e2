//! The gaits of proprio, defined once for the behavior that drives them and the observer that
//! simulates them offline (paper II.C "pre-defined reference trajectory", III.A ground trot and
//! stair detection window, III.D tread trot; docs/model.md §Gaits).
//!
//! - [`config`] — `config/gait.toml`, typed and validated.
//! - [`triangle`] — the toe path: an isosceles triangle traversed at constant speed per edge,
//!   optionally rotated to a stair slope; [`PhaseWindow`].
//! - [`trot`] — [`Trot`]: phases of the four legs, toe and motor-angle targets (through the
//!   model's inverse kinematics), expected flight and touchdown, speed; [`Gaits`] with the
//!   stair detection window.
//! - [`leg`] — [`Leg`], the trot's diagonal pairing and the bound's front/rear pairs.
//!
//! Everything here is pure arithmetic on `Copy` values: nothing allocates after
//! [`Gaits::new`].

pub mod config;
pub mod leg;
pub mod triangle;
pub mod trot;

pub use config::{
    BoundConfig, ClimbConfig, FootingConfig, GaitConfig, PdConfig, RecoverConfig,
    StairDetectionConfig, TreadTrotConfig, TrotConfig,
};
pub use leg::Leg;
pub mod ramp;
pub use ramp::{RampError, SpeedRamp};
pub use triangle::{wrap_phase, PhaseWindow, TrianglePath};
pub use trot::{Gaits, StairDetection, Trot, TrotKind};

/// A gait that cannot be run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GaitError {
    /// Part of the toe path lies outside the leg's workspace.
    #[error(
        "{gait}: toe path point ({x:.4}, {z:.4}) m is {r:.4} m from the hip, outside the leg's \
         workspace [{r_min:.3}, {r_max:.3}] m"
    )]
    OutOfReach { gait: &'static str, x: f64, z: f64, r: f64, r_min: f64, r_max: f64 },
    /// A triangle or timing that the config's validation would have refused.
    #[error(
        "{gait}: segment times must be positive and add up to the period, and the apex must lie \
         above the bottom edge (0 < a < d·cos β)"
    )]
    Shape { gait: &'static str },
    /// A period that is not a positive finite number of seconds.
    #[error("gait period {period_s} s is not a positive finite number")]
    Period { period_s: f64 },
}
