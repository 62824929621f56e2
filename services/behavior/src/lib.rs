//! The behavior: the state machine of paper section III (stand → trot on the floor → stair
//! contact → bound front and rear pairs → recover from obstacles → tread trot → exit), the
//! gaits and the PD law (eq. 5). A pure library: [`Behavior::step`] takes a state sample and
//! the newest residuals and returns the command, the status published for the observer and
//! any mode change; no I/O, no clock, no allocation after [`Behavior::new`].

pub mod app;

use proprio_bus::{BehaviorStatus, Command, Mode, Residuals, State};
use proprio_config::RobotConfig;
use proprio_gait::{GaitConfig, GaitError};

/// What the behavior is asked to do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Task {
    /// Trot to the stairs and climb them (paper III).
    Climb,
    /// Body held in the air, legs tracing the ground trot's triangle while the speed ramps
    /// linearly from `from_strides_per_s` to `to_strides_per_s` over `ramp_s` (paper II.B:
    /// the identification data).
    FreeSwingRamp { from_strides_per_s: f64, to_strides_per_s: f64, ramp_s: f64 },
}

/// Why the mode changed (traced at info level by the shell).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeChange {
    /// Gait time of the change, s since the behavior's first state.
    pub t_s: f64,
    pub from: Mode,
    pub to: Mode,
    pub reason: &'static str,
}

/// What one control cycle produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output {
    pub command: Command,
    /// Numbered like the command (`status.seq == command.seq`), for the observer's pairing.
    pub status: BehaviorStatus,
    pub change: Option<ModeChange>,
}

/// Why a behavior could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BehaviorError {
    #[error("gait: {0}")]
    Gait(#[from] GaitError),
}

/// The behavior's state machine.
#[derive(Debug, Clone)]
pub struct Behavior {
    _task: Task,
}

impl Behavior {
    /// The behavior for `robot` (its nominal leg gives the inverse kinematics) with the gaits of
    /// `gait`.
    pub fn new(
        _robot: &RobotConfig,
        _gait: &GaitConfig,
        task: Task,
    ) -> Result<Self, BehaviorError> {
        Ok(Self { _task: task })
    }

    /// One control cycle: the command computed from `state` at host time `now_ns`, using the
    /// newest `residuals` the observer published (from an earlier state).
    pub fn step(&mut self, state: &State, _residuals: &Residuals, now_ns: u64) -> Output {
        let command = Command { state_seq: state.seq, computed_ns: now_ns, ..Command::default() };
        Output { command, status: BehaviorStatus::default(), change: None }
    }

    /// The current mode.
    pub fn mode(&self) -> Mode {
        Mode::Stand
    }
}
