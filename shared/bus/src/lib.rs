//! The shared-memory bus of proprio: the iceoryx2 payload types every process exchanges, the
//! service names they live under, and thin publisher/subscriber helpers for a 1 kHz loop.
//!
//! ```no_run
//! use std::time::Duration;
//! use proprio_bus::{Bus, State, Topic, Wake};
//!
//! # fn main() -> Result<(), proprio_bus::BusError> {
//! let bus = Bus::named("proprio", "observer", Wake::Event)?;
//! let states = bus.subscriber::<State>(Topic::State)?;
//! if let Some(state) = states.wait(Duration::from_millis(10))? {
//!     println!("seq {} θ {:?}", state.seq, state.theta);
//! }
//! # Ok(())
//! # }
//! ```
//!
//! Modules: [`payload`] (message types), [`names`] (topics and service names), [`bus`] (the
//! per-process handle and its settings), [`pubsub`] (the ports), [`queue`] (a topic read in order, every sample),
//! [`error`]; beside the bus, [`status`] (what a child process tells its supervisor: ready, its
//! pseudo-terminal, a fall) and [`finite`] (JSON numbers for the serde derives).

pub mod bus;
pub mod error;
pub mod finite;
pub mod names;
pub mod observer;
pub mod payload;
pub mod pubsub;
pub mod queue;
pub mod status;
pub mod terrain;

pub use bus::{
    cleanup_dead_nodes, dead_node_pids, live_nodes_named, nodes_under, qos, Bus, CleanupReport,
    LiveNode, PrefixedNode, Wake,
};
pub use error::{BusError, IceoryxError};
pub use names::{service_name, validate_prefix, ServiceNames, Topic, MAX_PREFIX_LEN};
pub use observer::{BehaviorStatus, Detection, DetectionKind, GaitId, Mode, Residuals};
pub use payload::{
    leg_pair, motor_index, set_leg_pair, Command, CommandLag, LatencyStats, LegMotors, LinkHealth,
    State, LAG_TICKS, LEG_FL, LEG_FR, LEG_RL, LEG_RR, NUM_LEGS, NUM_MOTORS,
};
pub use pubsub::{Payload, Publisher, Subscriber};
pub use queue::Queue;
pub use status::ChildStatus;
pub use terrain::{TerrainEstimate, TERRAIN_STEPS};

/// The iceoryx2 version the bus is built on, for what it does not wrap (e.g. `WaitSet`), so that
/// other crates need no dependency of their own that could drift.
pub use iceoryx2;
