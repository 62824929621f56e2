//! The truth the board simulates: four legs in free air (hips fixed to a level, still body,
//! pitch 0), each integrated with the full model of paper eq. 1 (docs/model.md §Full dynamics:
//! Coriolis, gravity, motor viscous/Coulomb/static friction, joint viscous friction), driven
//! through the motor model of eqs. 2–4 (`τ = Kt·(0.95·V·PWM − Kt·θ̇)/R`) after the actuation
//! delay `d` (docs/model.md §Actuation delay). RK4 at a substep of the 1 ms tick.
//! Or, with a scenario, the whole robot in its world ([`Physics::World`]).

use proprio_bus::leg_pair;
use proprio_model::{
    step, DelayError, DelayLine, Drive, Integrator, LegParams, LegState, ModelKind, Vec2,
};

use crate::config::{out_of_range, BoardError};
use proprio_sim::World;

/// Delay-line capacity in substeps: 51 ms at the default 0.1 ms substep, above robot.toml's
/// largest allowed delay.
pub const DELAY_CAPACITY: usize = 512;

/// Four free-air legs with their actuation delay lines.
#[derive(Debug, Clone)]
pub struct Legs {
    params: LegParams,
    delay: [DelayLine<DELAY_CAPACITY>; 4],
    state: [LegState; 4],
    /// PWM acting on each leg's motors during the last substep (after the delay).
    acting: [Vec2; 4],
    substeps: u32,
    dt: f64,
}

impl Legs {
    /// Legs with truth parameters `params`, at rest at `theta`, integrating `substeps` RK4
    /// steps per tick of `tick_s`, delaying PWM by `delay_s`.
    pub fn new(
        params: LegParams,
        theta: [Vec2; 4],
        delay_s: f64,
        tick_s: f64,
        substeps: u32,
    ) -> Result<Self, BoardError> {
        let dt = tick_s / f64::from(substeps);
        let line = DelayLine::new(delay_s, dt).map_err(|e| match e {
            DelayError::TooLong { max_s, .. } => out_of_range(
                "truth.delay_ms",
                delay_s * 1e3,
                format!("0 to {:.1} ms at {substeps} substeps per tick", max_s * 1e3),
            ),
            DelayError::Invalid { .. } => out_of_range("truth.delay_ms", delay_s * 1e3, ">= 0"),
        })?;
        Ok(Self {
            params,
            delay: [line; 4],
            state: theta.map(|t| LegState::new(t, Vec2::zeros())),
            acting: [Vec2::zeros(); 4],
            substeps,
            dt,
        })
    }

    /// Advances one tick with `pwm` (model order `2·leg + j`, already clamped) commanded
    /// throughout it, at supply voltage `voltage`.
    pub fn advance(&mut self, pwm: &[f64; 8], voltage: f64) {
        for _ in 0..self.substeps {
            for leg in 0..4 {
                let commanded = Vec2::from(leg_pair(pwm, leg));
                // The line holds the command of every substep, so a delay that is not a whole
                // number of ticks still lands at the right substep.
                let acting = self.delay[leg].push(commanded);
                self.acting[leg] = acting;
                self.state[leg] = step(
                    &self.params,
                    ModelKind::Full,
                    Integrator::Rk4,
                    &self.state[leg],
                    &Drive::pwm(acting, voltage),
                    self.dt,
                );
            }
        }
    }

    /// True state of `leg` (model angles).
    pub fn state(&self, leg: usize) -> LegState {
        self.state[leg]
    }

    /// True states of all legs.
    pub fn states(&self) -> &[LegState; 4] {
        &self.state
    }

    /// PWM that acted on `leg` during the last substep.
    pub fn acting_pwm(&self, leg: usize) -> Vec2 {
        self.acting[leg]
    }

    /// The truth parameters.
    pub fn params(&self) -> &LegParams {
        &self.params
    }

    /// The delay in substeps.
    pub fn delay_substeps(&self) -> f64 {
        self.delay[0].delay_steps()
    }

    /// Substep length, s.
    pub fn substep_s(&self) -> f64 {
        self.dt
    }
}

/// What the board simulates behind its encoders.
#[derive(Debug, Clone)]
pub enum Physics {
    /// Four legs in free air, hips fixed: the link self-test.
    FreeAir(Box<Legs>),
    /// The whole robot in a scenario's world (`proprio-sim`: body, terrain, contacts, IMU),
    /// which applies the actuation delay and the supply sag itself.
    World(Box<World>),
}

impl Physics {
    /// Advances one 1 ms tick with `pwm` (model order, clamped) commanded throughout it.
    pub fn advance(&mut self, pwm: &[f64; 8], voltage: f64) {
        match self {
            Physics::FreeAir(legs) => legs.advance(pwm, voltage),
            Physics::World(world) => {
                world.tick(pwm);
            }
        }
    }

    /// True states of all legs (model angles).
    pub fn states(&self) -> [LegState; 4] {
        match self {
            Physics::FreeAir(legs) => *legs.states(),
            Physics::World(world) => world.output().legs,
        }
    }

    /// The truth parameters.
    pub fn params(&self) -> &LegParams {
        match self {
            Physics::FreeAir(legs) => legs.params(),
            Physics::World(world) => world.params(),
        }
    }

    /// PWM that acted on `leg` in the last (sub)step, after the delay.
    pub fn acting_pwm(&self, leg: usize) -> Vec2 {
        match self {
            Physics::FreeAir(legs) => legs.acting_pwm(leg),
            Physics::World(world) => {
                let pwm = world.output().pwm;
                Vec2::from(leg_pair(&pwm, leg))
            }
        }
    }

    /// The world, when the board simulates one.
    pub fn world(&self) -> Option<&World> {
        match self {
            Physics::FreeAir(_) => None,
            Physics::World(world) => Some(world),
        }
    }
}
