//! The behavior: the state machine of paper section III, the gaits and the PD law (eq. 5). A
//! pure library: [`Behavior::step`] takes a state sample and the newest residuals and returns
//! the command, the status published for the observer and any mode change; no I/O, no clock,
//! no allocation after [`Behavior::new`] (`tests/no_alloc.rs`, in every mode).
//!
//! The climb ([`Task::Climb`]), every number from `config/gait.toml`:
//! - **stand** `climb.stand_ms`, then **trot** on the floor (III.A): the ground trot's triangle
//!   with PD, its phases and expected flights published for the observer's offline reference;
//! - a **stair** detection on a front leg (the observer's offline residual in the descending
//!   window) → **bound the front pair** onto the tread, the rear pair pushing for normal force
//!   ([`bound`], III.B) → **bound the rear pair** likewise;
//! - an **obstacle** detection on a swinging leg during a bound → **recover** (III.C): that leg
//!   retracts and steps onto it while the other diagonal extends (both front legs, for an
//!   obstacle across both; none, with the toe at the felt face of the riser being climbed);
//! - after a bound cycle, a level pitch (IMU, `climb.level_pitch_deg`) means the top is reached
//!   → **exit**: trot on `climb.exit_cycles` cycles and stand (**done**, III.E); otherwise
//!   **tread trot** (III.D) with the triangle rotated to the stair slope, at least
//!   `tread_trot_min_ms` and until a front leg's stair contact or `tread_trot_max_ms` → the next
//!   front bound (or a rear leg's → the rear bound), or a level pitch for `climb.level_ms` →
//!   **exit**;
//! - in the tread trot, a stair contact with the toe over `climb.riser_behind_max` behind its
//!   hip, and not within `climb.riser_match` of the felt face of its pair's next riser, met no
//!   riser but something on the tread (a brick's face): no bound, and that leg's
//!   swings go `climb.elevator_lift` higher for `climb.elevator_ms` (the elevator reflex, beyond
//!   the paper) so that it steps over it.
//!
//! On the stairs, a standing leg whose toe carries no load reaches deeper ([`footing`]): a foot
//! on an obstacle holds its side up, and its partner would stand in the air; a landing cuts that
//! extra to the ground the toe found (`climb.footing.landing_margin`). The rear pair
//! stands `climb.rear_deeper` deeper, blended with `climb.rear_deeper_tau_ms`, while the front
//! pair is two treads above it as felt, or one above in a tread trot that met no riser for
//! `climb.rear_deeper_after_ms` (the top), so that the body's back clears the rear's riser.
//!
//! Every cycle also feeds [`proprio_terrain::Terrain`] (leg odometry; each stair detection that
//! counts as a riser; each bound's landing; in the tread trot, the rear pair's walk-up of a low
//! riser), the staircase as felt ([`Behavior::terrain`]).
//!
//! Open-loop PWM is scaled by `climb.nominal_supply_v` over the measured supply, so that a
//! sagging battery pushes as hard (the paper's bounds shrank as its battery ran down).
//!
//! The shell ([`app`]) writes the exit report ([`report`], [`BehaviorReport`]) that the
//! supervisor reads back.
//!
//! [`Task::FreeSwingRamp`] stands, then traces the ground trot's triangle (in the leg frame)
//! with the speed ramping (paper II.B's identification data, `proprio_gait::SpeedRamp`).

pub mod app;
pub mod bound;
pub mod footing;
pub mod legs;
mod machine;
pub mod report;

pub use machine::{Behavior, BehaviorError, ChangeReason, ModeChange, Output, Task};
pub use report::{BehaviorReport, ModeChangeRecord};
