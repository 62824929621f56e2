//! System identification of the leg model, paper II.B ("Model Parameters"): the limb
//! inertias, torque constant, armature resistance, rotor inertia and actuation delay,
//! estimated from legs swinging in free air along the trot's triangle while the speed ramps
//! from 1 to 2.5 strides/s.
//!
//! | module        | what it implements                                                       |
//! |---------------|--------------------------------------------------------------------------|
//! | [`data`]      | the samples: applied PWM (through the link lag), supply, measured θ, θ̇  |
//! | [`cost`]      | the paper's cost, total position error per update (eq. 6), by prediction |
//! | [`nm`]        | bounded Nelder–Mead: Lagarias et al. 1998 + `fminsearchbnd`'s transform  |
//! | [`linear`]    | beyond the paper: linear least squares (faer) of eq. 1–4 to seed NM      |
//! | [`fit`]       | the whole run: linear stage, N starts, their spread                      |
//! | [`params`]    | which parameters, and why I1 and Jr can only be fitted as a sum          |
//! | [`config`]    | `config/sysid.toml`: bounds and settings                                 |
//! | [`generate`]  | identification data from the simulated robot (lockstep harness)          |
//! | [`fragment`]  | the estimate as a robot.toml fragment                                    |
//!
//! The physics is the model crate's throughout.

pub mod config;
pub mod cost;
pub mod data;
pub mod fit;
pub mod fragment;
pub mod generate;
pub mod linear;
pub mod nm;
pub mod params;

pub use config::{Bounds, FitSettings, SysidConfig};
pub use data::{recording_gaps, DataOptions, Dataset, GatewayClamp};
pub use fit::{identify, FitRequest, Progress, Report, StartResult};
pub use fragment::robot_toml_fragment;
pub use generate::{run_in_harness, runtime_limits, RampPd, Run};
pub use linear::{fit_linear, LinearEstimate};
pub use params::{Coord, Layout, Param, Values};

/// Why an identification could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SysidError {
    /// The data hold nothing a fit can use.
    #[error("not enough data: {0}")]
    NoData(String),
    /// A recording whose recorder dropped messages, not allowed.
    #[error("{0}")]
    Incomplete(String),
    /// Settings, bounds or a scenario that cannot be used.
    #[error("{0}")]
    Settings(String),
}

impl DataOptions {
    /// The runtime's link lag (`fit.link_lag_ticks`) and the gateway's clamp for `robot`.
    pub fn runtime(robot: &proprio_config::RobotConfig, link_lag_ticks: usize) -> Self {
        let l = runtime_limits(robot);
        Self { link_lag_ticks, clamp: GatewayClamp { max_pwm: l.max_pwm, i_max: l.i_max, r: l.r } }
    }
}
