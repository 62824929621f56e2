//! `config/gateway.toml`: the serial port, the link's timeouts and the command limits.
//!
//! Tests: `tests/config.rs` (the shipped file loads; out-of-range keys are named).

use proprio_config::{Check, Validate};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GatewayConfig {
    pub serial: Serial,
    pub safety: Safety,
    pub bus: BusSettings,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Serial {
    /// The board's serial device (`--port` overrides).
    pub port: String,
    /// Baud rate; a 1 kHz state stream needs over 1.3 Mbaud (USB CDC ignores it).
    pub baud: u32,
    /// How long one read waits for bytes, ms.
    pub read_timeout_ms: f64,
    /// First wait before reopening a lost or missing port, ms; doubles up to `reopen_max_ms`.
    pub reopen_min_ms: f64,
    pub reopen_max_ms: f64,
    /// How long to wait for the board's hello before asking again, ms.
    pub hello_timeout_ms: f64,
    /// A board that sent no frame for this long is taken to have gone away (rebooted, lost
    /// power): the gateway says so and asks for its hello again, ms.
    pub silence_timeout_ms: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Safety {
    /// No fresh command for this long → zero PWM, ms.
    pub command_timeout_ms: f64,
    /// Hard cap on a command's life in host time, ms: the board's clock may excuse a whole-host
    /// stall up to here, never longer. At least `command_timeout_ms`; keep it below the board's
    /// watchdog, which a gateway that keeps writing never lets trip.
    pub command_hold_max_ms: f64,
    /// Hard cap on |PWM|, on top of the drivers' current limit `I_max·R/V`.
    pub max_pwm: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BusSettings {
    /// Service-name prefix (`--prefix` overrides).
    pub prefix: String,
    /// `"event"` (sleep until woken) or `"spin"` (busy-poll).
    pub wake: String,
    /// How often link health is published, ms.
    pub health_period_ms: f64,
    /// How long the gateway may wait, after publishing a state, for the command computed from
    /// it before it answers the state with the newest command there is, µs (`--answer-wait-us`
    /// overrides). 0: answer at once, with the command computed from the state before, which
    /// acts two ticks after its state; waiting lets it act one tick after (the lag per cycle is
    /// in the link health's `command_lag`). At most 900: the board's tick is 1000 µs.
    pub answer_wait_us: f64,
}

impl Validate for GatewayConfig {
    fn validate(&self, c: &mut Check) {
        if self.serial.port.is_empty() {
            c.fail("serial.port", "\"\"", "a device path");
        }
        c.within("serial.baud", self.serial.baud as f64, 9600.0, 100e6);
        c.within("serial.read_timeout_ms", self.serial.read_timeout_ms, 0.1, 100.0);
        c.within("serial.reopen_min_ms", self.serial.reopen_min_ms, 1.0, 10_000.0);
        c.within("serial.reopen_max_ms", self.serial.reopen_max_ms, 1.0, 600_000.0);
        c.greater_than(
            "serial.reopen_max_ms",
            self.serial.reopen_max_ms + 1e-9,
            "serial.reopen_min_ms",
            self.serial.reopen_min_ms,
        );
        c.within("serial.hello_timeout_ms", self.serial.hello_timeout_ms, 1.0, 10_000.0);
        c.within("serial.silence_timeout_ms", self.serial.silence_timeout_ms, 10.0, 60_000.0);
        c.within("safety.command_timeout_ms", self.safety.command_timeout_ms, 1.0, 1000.0);
        c.within("safety.command_hold_max_ms", self.safety.command_hold_max_ms, 1.0, 1000.0);
        if self.safety.command_hold_max_ms < self.safety.command_timeout_ms {
            c.fail(
                "safety.command_hold_max_ms",
                self.safety.command_hold_max_ms,
                format!(">= safety.command_timeout_ms ({})", self.safety.command_timeout_ms),
            );
        }
        c.within("safety.max_pwm", self.safety.max_pwm, 0.0, 1.0);
        if proprio_bus::validate_prefix(&self.bus.prefix).is_err() {
            c.fail("bus.prefix", &self.bus.prefix, "letters, digits, - _ . / (no empty segments)");
        }
        if self.bus.wake != "event" && self.bus.wake != "spin" {
            c.fail("bus.wake", &self.bus.wake, "\"event\" or \"spin\"");
        }
        c.within("bus.health_period_ms", self.bus.health_period_ms, 1.0, 10_000.0);
        c.within("bus.answer_wait_us", self.bus.answer_wait_us, 0.0, 900.0);
    }
}
