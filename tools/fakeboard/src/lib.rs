//! The simulated motor board (docs/design.md §Processes: fakeboard): four Minitaur legs in free
//! air behind the board's serial protocol, with the board's own watchdog, realistic sensors
//! and seeded link faults, and a truthful record of everything it did.
//!
//! Functional core, imperative shell: this library is the core — [`Board::tick`] advances
//! 1 ms of board time with no I/O, no clock and no allocation — and the `proprio-fakeboard`
//! binary is the shell (serial port or pseudo-terminal, 1 kHz deadlines, signals, report).
//! The same [`Board`] runs in lockstep inside a test or an in-process simulation.
//!
//! | module        | what                                                   | docs/model.md       |
//! |---------------|--------------------------------------------------------|---------------------|
//! | [`board`]     | the tick: commands, watchdog, frames, physics          | —                   |
//! | [`physics`]   | free-air legs, RK4 substeps, actuation delay           | eqs. 1–4, delay `d` |
//! | [`sensors`]   | encoders (quantised, noisy), rates, supply, IMU        | frames and angles   |
//! | [`faults`]    | corruption, drops, duplicates, garbage, stall          | —                   |
//! | [`wiring`]    | mis-wired motors and encoders (scenario `[wiring]`)    | frames and angles   |
//! | [`watchdog`]  | command timeout latch and arming                       | —                   |
//! | [`pacing`]    | simulation only: the world waits for a stalled host    | —                   |
//! | [`config`]    | board settings, truth scaling, initial pose            | Table I             |
//! | [`report`]    | counters, JSON report, sent-frame log                  | —                   |
//! | [`looptime`]  | `--loop-timing`: state out → its command in            | —                   |
//! | `proprio_sim::rng` | the seeded noise source, shared with the world | — |
//!
//! ```
//! use proprio_fakeboard::{Board, BoardConfig, Inbound};
//! # let robot: proprio_config::RobotConfig =
//! #     proprio_config::load(concat!(env!("CARGO_MANIFEST_DIR"), "/../../config/robot.toml"))?;
//! let mut board = Board::new(&robot, &BoardConfig::default())?;
//! let tick = board.tick(std::iter::empty::<Inbound>());
//! // The start-up Hello and the first state frame.
//! assert_eq!(tick.frames.len(), 2);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod app;
pub mod board;
pub mod config;
pub mod faults;
pub mod looptime;
pub mod pacing;
pub mod physics;
pub mod report;
pub mod sensors;
pub mod watchdog;
pub mod wiring;

pub use board::{Board, Inbound, Tick, TickEvents, MAX_FRAMES_PER_TICK, TICK_US};
pub use config::{parse_truth, BoardConfig, BoardError, InitialPose, TruthScale, TRUTH_KEYS};
pub use faults::{FaultConfig, Stall, MAX_GARBAGE};
pub use looptime::LoopTiming;
pub use pacing::{Hold, PaceCounters, PaceRule, Pacing};
pub use report::{
    BoardCounters, LinkCounters, Report, RxCounters, SentFrame, SentLog, TruthParams, WorldRecord,
};
pub use sensors::SensorConfig;
pub use wiring::Wiring;
