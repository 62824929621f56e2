//! Identification data from the simulated robot: a [`RampPd`] controller tracing
//! [`SpeedRamp`] with PD (paper eq. 5, the paper's data-collection run of II.B), run in the
//! lockstep harness (board + gateway core + controller, deterministic), with every state and
//! command kept — the same payloads a recording of `proprio sim` holds.

use proprio_bus::{set_leg_pair, Command, State};
use proprio_config::RobotConfig;
use proprio_gait::{GaitConfig, Leg, SpeedRamp, Trot};
use proprio_gateway::Limits;
use proprio_lockstep::{Controller, Harness};
use proprio_model::motor::pd;
use proprio_model::{LegParams, Vec2};
use proprio_sim::scenario::TaskKind;
use proprio_sim::Scenario;
use proprio_wire::Status;

use crate::SysidError;

/// Tracks a [`SpeedRamp`] with PD on every state: a [`Controller`] for the harness. The gait
/// time is the board time since the first state; it re-arms the board until the board reports
/// itself armed (as `proprio hold` does).
#[derive(Debug, Clone)]
pub struct RampPd {
    ramp: SpeedRamp,
    params: LegParams,
    start_us: Option<u64>,
    seq: u64,
    armed_seen: bool,
}

impl RampPd {
    /// `params` give the inverse kinematics of the targets (the nominal leg).
    pub fn new(ramp: SpeedRamp, params: LegParams) -> Self {
        Self { ramp, params, start_us: None, seq: 0, armed_seen: false }
    }

    /// The ramp of a scenario's `[task]` over the ground trot of `gait`.
    pub fn for_scenario(
        robot: &RobotConfig,
        gait: &GaitConfig,
        scenario: &Scenario,
    ) -> Result<Self, SysidError> {
        let t = &scenario.task;
        if t.kind != TaskKind::FreeSwingRamp {
            return Err(SysidError::Settings(format!(
                "scenario task is {:?}, not free_swing_ramp",
                t.kind
            )));
        }
        let params = robot.leg_params();
        let trot = Trot::ground(gait, &params).map_err(|e| SysidError::Settings(e.to_string()))?;
        let ramp = SpeedRamp::new(
            &trot,
            t.from_strides_per_s,
            t.to_strides_per_s,
            t.ramp_s(scenario.run.duration_s),
        )
        .map_err(|e| SysidError::Settings(e.to_string()))?;
        Ok(Self::new(ramp, params))
    }

    pub fn ramp(&self) -> &SpeedRamp {
        &self.ramp
    }
}

impl Controller for RampPd {
    fn step(&mut self, s: &State, now_ns: u64) -> Command {
        let status = Status(s.board_status);
        if status.driving() {
            self.armed_seen = true;
        }
        let t0 = *self.start_us.get_or_insert(s.board_time_us);
        let t = s.board_time_us.saturating_sub(t0) as f64 * 1e-6;
        let gains = self.ramp.gains();
        let mut pwm = [0.0; 8];
        for leg in Leg::ALL {
            let l = leg.index();
            let theta = Vec2::from(s.leg(l).theta);
            let dtheta = Vec2::from(s.leg(l).dtheta);
            // Checked reachable when the ramp's trot was built; were it not, hold the angles.
            let target = self.ramp.target_theta(&self.params, leg, t).unwrap_or(theta);
            let u = pd(gains, target, theta, dtheta);
            set_leg_pair(&mut pwm, l, u.into());
        }
        self.seq += 1;
        Command {
            seq: self.seq,
            pwm,
            arm: 1,
            rearm: u8::from(!self.armed_seen),
            state_seq: s.seq,
            computed_ns: now_ns,
        }
    }
}

/// The gateway's limits the harness runs with: its default 10 ms command timeout, no cap
/// beyond the drivers' `I_max·R/V` (robot.toml's nominal R).
pub fn runtime_limits(robot: &RobotConfig) -> Limits {
    Limits::for_robot(robot, 10.0, 30.0)
}

/// Every state and command of a run.
#[derive(Debug, Clone, Default)]
pub struct Run {
    pub states: Vec<State>,
    pub commands: Vec<Command>,
}

/// Runs `scenario` (its `[run] duration_s`) in the lockstep harness with `controller`,
/// keeping every state the gateway published and every command computed from it.
pub fn run_in_harness<C: Controller>(
    robot: &RobotConfig,
    scenario: &Scenario,
    controller: C,
) -> Result<Run, SysidError> {
    let mut h = Harness::new(robot, scenario, None, runtime_limits(robot), controller)
        .map_err(|e| SysidError::Settings(format!("lockstep harness: {e}")))?;
    let ticks = (scenario.run.duration_s * 1e3).round() as usize;
    let mut run = Run { states: Vec::with_capacity(ticks), commands: Vec::with_capacity(ticks) };
    for _ in 0..ticks {
        let step = h.step();
        run.states.extend(step.state);
        run.commands.extend(step.command);
    }
    Ok(run)
}
