//! The runtime in one process: the behavior and the observer on every state, in the order the
//! processes run them — the behavior computes the command from the state and the newest
//! residuals (those of the previous state), then the observer takes the state with that
//! command and the behavior's status and publishes the residuals the behavior sees next. The
//! observer's inputs come from the observer's own [`Pairing`], as in the observer process: a
//! board whose motors are off (`proprio_wire::Status::driving`) applies zero PWM and the legs
//! follow no gait. The gateway core's link health goes to the observer's
//! [`LinkLagEstimate`], as in the observer process: the observer delays the commands by the
//! link's measured lag.

use crate::controller::Controller;
use proprio_behavior::{Behavior, BehaviorError, ModeChange, Task};
use proprio_bus::{
    BehaviorStatus, Command, Detection, LinkHealth, Residuals, State, TerrainEstimate,
};
use proprio_config::RobotConfig;
use proprio_gait::GaitConfig;
use proprio_observer::{Observer, ObserverConfig, ObserverError, Pairing};

/// Detections and mode changes [`Runtime`] makes room for at construction.
pub const EVENTS_RESERVED: usize = 4096;

/// Why a [`Runtime`] could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RuntimeError {
    #[error("behavior: {0}")]
    Behavior(#[from] BehaviorError),
    #[error("observer: {0}")]
    Observer(#[from] ObserverError),
}

/// Behavior + observer: a [`Controller`] for the harness.
#[derive(Debug)]
pub struct Runtime {
    behavior: Behavior,
    observer: Observer,
    pairing: Pairing,
    residuals: Residuals,
    status: BehaviorStatus,
    detections: Vec<Detection>,
    changes: Vec<ModeChange>,
    published: u64,
    terrain: TerrainEstimate,
}

impl Runtime {
    pub fn new(
        robot: &RobotConfig,
        observer: &ObserverConfig,
        gait: &GaitConfig,
        task: Task,
    ) -> Result<Self, RuntimeError> {
        Ok(Self {
            behavior: Behavior::new(robot, gait, task)?,
            observer: Observer::new(robot, observer, gait)?,
            pairing: Pairing::new(),
            residuals: Residuals::default(),
            status: BehaviorStatus::default(),
            detections: Vec::with_capacity(EVENTS_RESERVED),
            changes: Vec::with_capacity(EVENTS_RESERVED),
            published: 0,
            terrain: TerrainEstimate::default(),
        })
    }

    pub fn behavior(&self) -> &Behavior {
        &self.behavior
    }

    pub fn observer(&self) -> &Observer {
        &self.observer
    }

    /// Residuals of the last state.
    pub fn residuals(&self) -> &Residuals {
        &self.residuals
    }

    /// The status published with the last command.
    pub fn status(&self) -> &BehaviorStatus {
        &self.status
    }

    /// Every detection so far, in order.
    pub fn detections(&self) -> &[Detection] {
        &self.detections
    }

    /// The newest terrain message the behavior published (`seq` 0: none yet); its `seq`
    /// grows by one with each.
    pub fn terrain(&self) -> &TerrainEstimate {
        &self.terrain
    }

    /// Every mode change so far, in order.
    pub fn changes(&self) -> &[ModeChange] {
        &self.changes
    }
}

impl Controller for Runtime {
    fn step(&mut self, state: &State, now_ns: u64) -> Command {
        let out = self.behavior.step(state, &self.residuals, now_ns);
        if let Some(c) = out.change {
            self.changes.push(c);
        }
        if let Some(t) = out.terrain {
            self.terrain = t;
        }
        let inputs = self.pairing.computed(state, out.command, out.status);
        let r = self.observer.step(state, &inputs.pwm, &inputs.status);
        if r.detections_total > self.published {
            self.published = r.detections_total;
            self.detections.push(r.detection);
        }
        self.residuals = *r;
        self.status = out.status;
        out.command
    }

    fn link_health(&mut self, health: &LinkHealth) {
        // The estimate's lags (1–7 ticks) on robot.toml's delay (≤ 50 ms) fit the observer's
        // delay lines; were one not to, the observer would keep its lag.
        let _ = self.observer.link_health(health);
    }
}
