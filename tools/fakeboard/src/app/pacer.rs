//! The shell of host pacing ([`crate::pacing`]): the host's command topic read from the bus
//! once a tick, and the wait for a lagging host on the topic's event.
//!
//! Runs on the tick loop's thread (iceoryx2 ports are not `Send`): [`HostPacer::open`] once
//! at start-up, [`HostPacer::hold`] after every tick's frames are written.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use anyhow::{Context, Result};
use proprio_bus::{Bus, Command, Subscriber, Topic, Wake};

use super::clock;
use crate::{Hold, PaceCounters, PaceRule, Pacing};

/// How long one wait on the command event lasts before the rule and the stop flag are asked
/// again.
const WAIT_SLICE: Duration = Duration::from_micros(500);

/// The board's view of the host's commands, and its pacing state.
pub struct HostPacer {
    // Declared before the bus: ports are dropped before their node.
    commands: Subscriber<Command>,
    _bus: Bus,
    /// `state_seq` of the newest command seen.
    newest: Option<u64>,
    pacing: Pacing,
}

impl HostPacer {
    /// Subscribes to the command topic under `prefix` (the topic need not exist yet).
    pub fn open(prefix: &str, rule: PaceRule) -> Result<Self> {
        let bus = Bus::named(prefix, "board-pacing", Wake::Event)
            .with_context(|| format!("host pacing: cannot join the bus under {prefix}"))?;
        let commands = bus
            .subscriber::<Command>(Topic::Command)
            .context("host pacing: cannot subscribe to the commands")?;
        Ok(HostPacer { commands, _bus: bus, newest: None, pacing: Pacing::new(rule) })
    }

    /// Waits while the host lags beyond the rule (or until `stop`), given the sequence number
    /// of the newest state frame sent. Returns the wall time waited, ns.
    pub fn hold(&mut self, sent: Option<u64>, stop: &AtomicBool) -> Result<u64> {
        if let Some(c) = self.commands.latest().context("host pacing: reading the commands")? {
            self.newest = Some(c.state_seq);
        }
        let start = clock::now_ns();
        let mut held = 0;
        while self.pacing.decide(self.newest, sent, held) == Hold::Wait
            && !stop.load(Ordering::Relaxed)
        {
            if let Some(c) =
                self.commands.wait(WAIT_SLICE).context("host pacing: waiting for a command")?
            {
                self.newest = Some(c.state_seq);
            }
            held = clock::now_ns().saturating_sub(start);
        }
        self.pacing.resumed(held);
        Ok(held)
    }

    /// The pauses so far, for the board's report.
    pub fn counters(&self) -> PaceCounters {
        self.pacing.counters()
    }
}
