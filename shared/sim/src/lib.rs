//! The simulated world of docs/model.md §Simulated world: a Minitaur-class quadruped's body in
//! the sagittal plane on four legs with the full leg dynamics, on a floor with stairs and box
//! obstacles, with an IMU and a record of the truth. The simulated motor board (fakeboard) and
//! the in-process lockstep runs put it behind the board's tick.
//!
//! A pure library: [`World::new`] from a [`Scenario`] and the robot config, then
//! [`World::tick`] once per 1 ms board tick with the commanded PWM. No I/O, no clock, no
//! allocation after construction, deterministic for a given scenario and seed.
//!
//! | module | what | docs/ |
//! |---|---|---|
//! | [`scenario`] | scenario files, defaults, range checks | scenarios.md |
//! | [`terrain`] | floor, stairs, obstacles per side; contact kinds | model.md §Simulated world |
//! | [`contact`] | spring-damper normal force, regularised Coulomb | model.md §Simulated world |
//! | [`body`] | rigid body, outline, frames | model.md §Frames and angles |
//! | [`world`] | legs, body, delay, supply: the tick | model.md §Full dynamics, §Actuation delay |
//! | [`imu`] | pitch, rate, specific force, noise | model.md §Simulated world |
//! | [`truth`] | contact kinds, first contacts, stairs climbed, falls | outputs.md §summary.json |
//! | [`rng`] | seeded xoshiro256++ and Gaussian noise | |

// The equations index legs and motors by number, as docs/model.md writes them.
#![allow(clippy::needless_range_loop)]

pub mod body;
pub mod contact;
pub mod imu;
pub mod rng;
pub mod scenario;
pub mod terrain;
pub mod truth;
pub mod world;

pub use body::{BodyModel, BodyState};
pub use contact::ContactParams;
pub use imu::ImuReading;
pub use scenario::{
    LinkSpec, ObstacleSpec, PowerSpec, RunSpec, Scenario, SensorSpec, Side, StairsSpec, StartSpec,
    TaskKind, TaskSpec, TruthSpec, WiringSpec, WorldSpec,
};
pub use terrain::{ContactKind, ParseContactError, Terrain};
pub use truth::{Event, Fall, FallReason, TickEvents, TruthEvent};
pub use world::{SimError, TickOutput, ToeContact, World, TICK_S};
