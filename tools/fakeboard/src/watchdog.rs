//! The board's command watchdog and arming (docs/design.md §Serial protocol; wire crate
//! `Status`/`CommandFlags`).
//!
//! - No valid command for `timeout` ticks → the timeout latches: PWM is forced to zero and
//!   `Status::WATCHDOG_TIMEOUT` is reported. The watchdog runs from power-up, so a host that
//!   connects late finds it latched and must re-arm, exactly as after a dropout.
//! - Only a command carrying both `CLEAR_TIMEOUT` and `ARM` clears the latch; ordinary commands
//!   keep the watchdog fed but leave it latched.
//! - Armed = the last command had `ARM` and no timeout is latched. Not armed → zero PWM.

use proprio_wire::{CommandFlags, Status};

/// What a tick of the watchdog did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WatchdogEvent {
    /// The timeout latched on this tick.
    pub tripped: bool,
    /// A command cleared the latch on this tick.
    pub cleared: bool,
}

#[derive(Debug, Clone)]
pub struct Watchdog {
    timeout_ticks: u32,
    /// Ticks since the last valid command (saturating).
    quiet_ticks: u32,
    latched: bool,
    last_arm: bool,
    fed_this_tick: bool,
    cleared_this_tick: bool,
}

impl Watchdog {
    pub fn new(timeout_ticks: u32) -> Self {
        Self {
            timeout_ticks,
            quiet_ticks: 0,
            latched: false,
            last_arm: false,
            // Power-up counts as being fed, so the first trip comes `timeout` ticks after
            // board time 0, just as it comes `timeout` ticks after any command.
            fed_this_tick: true,
            cleared_this_tick: false,
        }
    }

    /// A valid command arrived with `flags`.
    pub fn command(&mut self, flags: CommandFlags) {
        self.fed_this_tick = true;
        self.quiet_ticks = 0;
        let arm = flags.contains(CommandFlags::ARM);
        if self.latched && arm && flags.contains(CommandFlags::CLEAR_TIMEOUT) {
            self.latched = false;
            self.cleared_this_tick = true;
        }
        self.last_arm = arm;
    }

    /// Ends the tick's command processing: counts a quiet tick if no command came, and latches
    /// the timeout when the quiet time reaches the limit.
    pub fn tick(&mut self) -> WatchdogEvent {
        let mut event =
            WatchdogEvent { tripped: false, cleared: std::mem::take(&mut self.cleared_this_tick) };
        if !std::mem::take(&mut self.fed_this_tick) {
            self.quiet_ticks = self.quiet_ticks.saturating_add(1);
        }
        if !self.latched && self.quiet_ticks >= self.timeout_ticks {
            self.latched = true;
            event.tripped = true;
        }
        event
    }

    /// Whether the drivers are enabled.
    pub fn armed(&self) -> bool {
        self.last_arm && !self.latched
    }

    /// Whether the timeout is latched.
    pub fn latched(&self) -> bool {
        self.latched
    }

    /// The status bits this watchdog contributes.
    pub fn status(&self) -> Status {
        Status::NONE.with(Status::ARMED, self.armed()).with(Status::WATCHDOG_TIMEOUT, self.latched)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ARM: CommandFlags = CommandFlags::ARM;
    const REARM: CommandFlags = CommandFlags(CommandFlags::ARM.0 | CommandFlags::CLEAR_TIMEOUT.0);

    #[test]
    fn trips_after_the_timeout_and_latches() {
        let mut w = Watchdog::new(3);
        w.command(ARM);
        assert!(!w.tick().tripped);
        assert!(w.armed());
        assert!(!w.tick().tripped);
        assert!(!w.tick().tripped);
        assert!(w.tick().tripped, "third quiet tick after the command");
        assert!(!w.armed());
        assert!(w.status().contains(Status::WATCHDOG_TIMEOUT));
        // Fed but still latched, and it does not trip again.
        w.command(ARM);
        assert!(!w.tick().tripped);
        assert!(!w.armed());
        // CLEAR_TIMEOUT alone disarms and does not clear.
        w.command(CommandFlags::CLEAR_TIMEOUT);
        w.tick();
        assert!(w.latched());
        w.command(REARM);
        let e = w.tick();
        assert!(e.cleared && !e.tripped);
        assert!(w.armed());
        assert_eq!(w.status(), Status::ARMED);
    }

    #[test]
    fn a_command_without_arm_disarms() {
        let mut w = Watchdog::new(10);
        w.command(ARM);
        w.tick();
        assert!(w.armed());
        w.command(CommandFlags::NONE);
        w.tick();
        assert!(!w.armed());
        assert_eq!(w.status(), Status::NONE);
    }
}
