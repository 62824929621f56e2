//! The lockstep harness: the simulated board (with a scenario's world behind it), the
//! gateway's core and a controller, run in one thread on a simulated clock with no sleeping —
//! faster than real time, and bit-identical for the same scenario and seed.
//!
//! Every millisecond, in order (the same order as the processes, without their jitter):
//! 1. the board ticks: it applies the command frames that arrived, advances the world 1 ms and
//!    emits its bytes (state frame, hellos, injected faults) exactly as it would on the wire;
//! 2. the gateway's [`Link`](proprio_gateway::Link) decodes them at board time +
//!    [`FRAME_IN_NS`], maps raw → model angles and yields the bus `State`;
//! 3. the [`Controller`] (the services' step functions; until the behavior exists, a
//!    [`StandingPd`]) computes a bus `Command` at + [`COMPUTE_NS`];
//! 4. the state frame is answered with that command (clamped and mapped back), and those bytes
//!    reach the board before its next tick;
//! 5. every [`HEALTH_PERIOD_TICKS`] the gateway core's link health goes to the controller
//!    ([`Controller::link_health`]), as the gateway publishes it on the bus.
//!
//! So the controller's command acts at the board's next tick, one tick after the state it was
//! computed from (lag 1), as with the processes, where the gateway waits up to
//! `bus.answer_wait_us` for the command computed from each state. [`Answering::Newest`] answers
//! with the command of the state before instead (lag 2), the gateway without the wait. The
//! byte path is the real one (encode, COBS, CRC, decode), so link faults of the scenario behave
//! as over the pseudo-terminal. [`Stalling`] adds the host's scheduling
//! stalls, deterministically, for what the processes see on a busy machine.

mod controller;
mod harness;
mod runtime;
mod scheduled;
mod stalls;

pub use controller::{Controller, StandingPd};
pub use harness::{
    Answering, Harness, HarnessError, Step, COMPUTE_NS, FRAME_IN_NS, HEALTH_PERIOD_TICKS,
};
/// The gateway's command limits a [`Harness`] clamps with, re-exported so that a user of the
/// harness does not depend on the gateway crate for them.
pub use proprio_gateway::Limits;
pub use runtime::{Runtime, RuntimeError, EVENTS_RESERVED};
pub use scheduled::{
    hold_body_for_free_swing, ScheduledError, ScheduledTrot, TrotSchedule, DETECTIONS_RESERVED,
    FREE_SWING_HEIGHT_M, MAX_COMMAND_LAG,
};
pub use stalls::{HostStalls, Stalling};
