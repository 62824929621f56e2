//! `proprio stop`: the emergency stop from any terminal.
//!
//! Finds every running gateway by its bus node (`gateway@<prefix>`, with the process id
//! iceoryx2 records), or the one under `--prefix`, and sends it SIGUSR1: the gateway latches
//! the e-stop and answers every state frame from then on with zero PWM and the drivers off,
//! whatever the command source publishes (`proprio_gateway::app`). Then it waits for the
//! board's own word: a state frame, received after the signal, whose status has
//! `ARMED` clear. Exit status 0 only when every board confirmed.
//!
//! The rest of the safety chain (docs/deploy.md §E-stop): a behavior that stops commanding is
//! answered with zero PWM after the gateway's `command_timeout_ms`; a gateway that dies or
//! hangs stops writing, and the board's watchdog zeroes the PWM and latches after its timeout.

use anyhow::{bail, Context};
use clap::Args;
use proprio_bus::{Bus, State, Subscriber, Topic, Wake};
use proprio_config::cli;
use proprio_rt::monotonic_ns;
use proprio_rt::send_signal;
use proprio_wire::Status;
use std::io::Write;
use std::time::{Duration, Instant};

#[derive(Args, Debug, Clone)]
pub struct StopArgs {
    /// Only the gateway under this iceoryx2 prefix (default: every running gateway).
    #[arg(long)]
    pub prefix: Option<String>,
    /// Seconds to wait for each board to report itself disarmed, 0.1 to 60.
    #[arg(long, default_value_t = 2.0, value_parser = cli::within(0.1, 60.0))]
    pub timeout: f64,
}

struct Target {
    prefix: String,
    pid: i32,
    states: Option<Subscriber<State>>,
    /// Keeps the subscriber's node alive.
    _bus: Option<Bus>,
}

pub fn run(args: &StopArgs) -> anyhow::Result<()> {
    let mut gateways = proprio_bus::live_nodes_named("gateway")?;
    if let Some(prefix) = &args.prefix {
        gateways.retain(|g| &g.prefix == prefix);
    }
    if gateways.is_empty() {
        let under = args.prefix.as_ref().map(|p| format!(" under prefix {p}")).unwrap_or_default();
        bail!(
            "no running gateway found{under} (no live `gateway` bus node): nothing to stop here. \
             A board without a gateway gets no commands, and its watchdog zeroes the PWM"
        );
    }
    // Subscribe before signalling, so that no state sent after the signal is missed.
    let mut targets: Vec<Target> = gateways
        .into_iter()
        .map(|g| {
            let bus = Bus::named(&g.prefix, "stop", Wake::Spin).ok();
            let states = bus.as_ref().and_then(|b| b.subscriber::<State>(Topic::State).ok());
            Target { prefix: g.prefix, pid: g.pid, states, _bus: bus }
        })
        .collect();
    let signalled_ns = monotonic_ns();
    let mut out = std::io::stdout().lock();
    let mut failed = Vec::new();
    for t in &targets {
        // The pid is the live gateway iceoryx2 recorded for its node; the gateway installs its
        // SIGUSR1 handler before it creates that node.
        // SIGUSR1 to a negative pid would reach a process group: `u32::MAX` is refused.
        let pid = u32::try_from(t.pid).unwrap_or(u32::MAX);
        if let Err(e) = send_signal(pid, libc::SIGUSR1) {
            failed.push(format!(
                "gateway pid {} (prefix {}): cannot signal it: {e}",
                t.pid, t.prefix
            ));
        } else {
            writeln!(out, "e-stop sent to gateway pid {} (prefix {})", t.pid, t.prefix)?;
        }
    }
    let timeout = Duration::from_secs_f64(args.timeout);
    for t in &mut targets {
        match confirm(t, signalled_ns, timeout)? {
            Some(state) => writeln!(
                out,
                "board of prefix {} disarmed: status 0x{:x} at board time {:.3} s",
                t.prefix,
                state.board_status,
                state.board_time_us as f64 * 1e-6
            )?,
            None => failed.push(format!(
                "gateway pid {} (prefix {}): no disarmed state from the board within {} s (is it \
                 linked to a board? check `journalctl -u proprio-gateway` or its output)",
                t.pid, t.prefix, args.timeout
            )),
        }
    }
    if !failed.is_empty() {
        bail!("e-stop not confirmed: {}", failed.join("; "));
    }
    Ok(())
}

/// The first state received after `after_ns` whose status says the drivers are off.
fn confirm(t: &Target, after_ns: u64, timeout: Duration) -> anyhow::Result<Option<State>> {
    let Some(states) = &t.states else { return Ok(None) };
    let end = Instant::now() + timeout;
    while Instant::now() < end {
        let mut found = None;
        states
            .drain(|s| {
                let off = !Status(s.board_status).contains(Status::ARMED);
                if found.is_none() && s.received_ns > after_ns && off {
                    found = Some(s);
                }
            })
            .with_context(|| format!("cannot read the states of prefix {}", t.prefix))?;
        if found.is_some() {
            return Ok(found);
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    Ok(None)
}
