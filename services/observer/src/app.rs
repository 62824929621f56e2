//! The observer's imperative shell: bus, signals, tracing and the exit report, around
//! [`Observer::step`](crate::Observer::step).
//!
//! Lifecycle, all on the calling thread (iceoryx2 ports are not `Send`):
//! 1. load `robot.toml`, `observer.toml` and `gait.toml` and build the observer (this
//!    simulates the offline references: tens of ms); open the bus under the prefix; trace
//!    `observer ready` and tell a supervisor [`ChildStatus::Ready`] (`proprio_bus::status`);
//! 2. every state sample (the gateway's `state` topic wakes the loop, 1 kHz): take the command
//!    computed from that sample — the one whose `state_seq` matches, waiting for it up to
//!    `--command-wait-us`, else the newest there is (counted) — and the behavior status that
//!    went with it, run the observer, publish its [`Residuals`] on `residuals`;
//! 3. every detection is traced at debug level, stair and obstacle detections at info;
//! 4. every link-health reading of the gateway (`link` topic, 10 Hz) goes to the
//!    observer ([`Observer::link_health`]); when the lag most answers had is another one, it
//!    takes it and this says so at info;
//! 5. on SIGINT/SIGTERM (or `--seconds`), write the report (`--report`).
//!
//! Which command and status go with a state, and the zero PWM of a board whose motors are off,
//! are decided by the pure [`Pairing`] (see [`crate::pairing`]), which the in-process runtime
//! uses too; this shell only reads the topics into it, waits for a state's command, and counts
//! the outcomes (`commands_matched`/`_newest`/`_none`, `status_none`, `status_unpaired`,
//! `board_off` in the report).
//!
//! The loop never blocks on a slower process: a missing command or status is replaced as
//! above (or, before the first one, zero PWM and standing), and states queued while it was
//! busy are processed in order (up to a subscriber's queue of 16; older ones are lost and the
//! observer restarts its history at the gap). Nothing on the loop allocates: the detections
//! kept for the report live in a list reserved at start ([`REPORT_DETECTIONS`]; later ones are
//! counted only).

use crate::pairing::{CommandMatch, Lookup, Pairing, StatusMatch};
use crate::report::{DetectionEntry, ObserverReport};
use crate::{Observer, ObserverConfig, SAMPLE_PERIOD_S};
use anyhow::Context;
use proprio_bus::status::{self, ChildStatus};
use proprio_bus::{
    qos, BehaviorStatus, Bus, Command, Detection, DetectionKind, LinkHealth, Publisher, Queue,
    Residuals, State, Subscriber, Topic, Wake,
};
use proprio_config::RobotConfig;
use proprio_gait::GaitConfig;
use proprio_rt::monotonic_ns;
use proprio_rt::Histogram;
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};
use tracing::{debug, info, info_span, warn};

/// Detections the report lists at most (all are counted).
pub const REPORT_DETECTIONS: usize = 4096;

/// `proprio-observer` / `proprio observer` arguments.
#[derive(clap::Args, Debug, Clone)]
pub struct ObserverArgs {
    /// iceoryx2 service prefix of the gateway and the behavior (or `proprio trot`).
    #[arg(long, default_value = "proprio")]
    pub prefix: String,
    /// Robot description (Table I, delay, current limit).
    #[arg(long, default_value = "config/robot.toml")]
    pub robot: PathBuf,
    /// Observer settings.
    #[arg(long, default_value = "config/observer.toml")]
    pub config: PathBuf,
    /// Gaits (the offline references and the stair window).
    #[arg(long, default_value = "config/gait.toml")]
    pub gait: PathBuf,
    /// Stop after this many seconds (default: run until SIGINT/SIGTERM).
    #[arg(long, value_parser = proprio_config::cli::seconds)]
    pub seconds: Option<f64>,
    /// Write cycles, detections and compute times as JSON to this file at exit.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// How long to wait for the command computed from a state before using the newest one, µs
    /// (0 to 1000000: at most the gateway's longest command timeout, 1 s).
    #[arg(long, default_value_t = 500, value_parser = proprio_config::cli::count(0u64..=1_000_000))]
    pub command_wait_us: u64,
    /// Real-time setup of this process: --cpu N, --lock-memory.
    #[command(flatten)]
    pub rt: proprio_rt::RtArgs,
}

/// Counters of the loop.
#[derive(Debug, Default, Clone, Copy)]
struct Counters {
    cycles: u64,
    /// Missing state sequence numbers (sum of gaps).
    seq_gaps: u64,
    /// Cycles whose command matched the state's sequence.
    commands_matched: u64,
    /// Cycles that used an older command (none matched in time).
    commands_newest: u64,
    /// Cycles with no command at all yet (zero PWM assumed).
    commands_none: u64,
    /// Cycles with no behavior status yet (standing assumed).
    status_none: u64,
    /// Cycles whose status is not the one published with their command (see the module docs).
    status_unpaired: u64,
    /// Cycles in which the board reported its motors off (disarmed or watchdog latched).
    board_off: u64,
    offline_valid: u64,
    online_valid: u64,
    detections_total: u64,
    /// Times the measured link lag was taken.
    link_lag_changes: u64,
}

struct Ports {
    states: Queue<State>,
    commands: Queue<Command>,
    behavior: Subscriber<BehaviorStatus>,
    link: Subscriber<LinkHealth>,
    residuals: Publisher<Residuals>,
}

/// Runs the observer until a signal or `--seconds`.
pub fn run(args: &ObserverArgs) -> anyhow::Result<()> {
    // First: a Ctrl-C while the observer builds (tens of ms) is a clean stop too, not death by
    // SIGINT.
    let stop = proprio_rt::stop_on_signals().context("cannot install signal handler")?;
    for why in args.rt.apply() {
        warn!("{why}");
    }
    let robot: RobotConfig = proprio_config::load(&args.robot)?;
    let config: ObserverConfig = proprio_config::load(&args.config)?;
    let gait: GaitConfig = proprio_config::load(&args.gait)?;
    let mut observer =
        Observer::new(&robot, &config, &gait).context("cannot build the observer")?;
    let bus = Bus::named(&args.prefix, "observer", Wake::Event)?;
    let buffer = qos::MAX_SUBSCRIBER_BUFFER;
    let ports = Ports {
        states: bus.queue(Topic::State)?,
        commands: bus.queue(Topic::Command)?,
        behavior: bus.polled_subscriber::<BehaviorStatus>(Topic::Behavior, buffer)?,
        link: bus.polled_subscriber::<LinkHealth>(Topic::Link, buffer)?,
        residuals: bus.publisher::<Residuals>(Topic::Residuals)?,
    };
    let until = args.seconds.map(|s| Instant::now() + Duration::from_secs_f64(s));
    let stopping = || stop.load(Ordering::Relaxed) || until.is_some_and(|t| Instant::now() >= t);

    let span = info_span!("observer", prefix = %args.prefix);
    let _enter = span.enter();
    info!(
        model = ?config.online.model,
        horizon_ms = config.online.horizon_ms,
        update_every_ms = config.online.update_every_ms,
        link_lag_ticks = config.online.link_lag_ticks,
        "observer ready"
    );
    // The supervisor starts the next process on this, not on the line above.
    if let Err(e) = status::send(&ChildStatus::Ready) {
        warn!("{e}");
    }

    let mut lp = Loop {
        observer: &mut observer,
        ports: &ports,
        wait: Duration::from_micros(args.command_wait_us),
        pairing: Pairing::new(),
        last_seq: None,
        n: Counters::default(),
        compute: Histogram::new(),
        state_to_residuals: Histogram::new(),
        detections: Vec::with_capacity(REPORT_DETECTIONS),
    };
    let mut queued = [State::default(); qos::MAX_SUBSCRIBER_BUFFER];
    while !stopping() {
        // Everything that queued up while busy, in order; else sleep until the next sample.
        let count = ports.states.drain_into(&mut queued)?;
        if count == 0 {
            ports.states.wait(Duration::from_millis(20))?;
            continue;
        }
        for s in &queued[..count] {
            lp.cycle(s)?;
        }
    }

    let n = lp.n;
    info!(
        cycles = n.cycles,
        detections = n.detections_total,
        commands_newest = n.commands_newest,
        compute_p99_us = lp.compute.quantile_us(0.99),
        "observer stopped"
    );
    if let Some(path) = &args.report {
        let report = report(&lp, &*lp.observer);
        std::fs::write(path, serde_json::to_string_pretty(&report)?)
            .with_context(|| format!("cannot write the report {}", path.display()))?;
    }
    Ok(())
}

struct Loop<'a> {
    observer: &'a mut Observer,
    ports: &'a Ports,
    wait: Duration,
    pairing: Pairing,
    last_seq: Option<u64>,
    n: Counters,
    compute: Histogram,
    state_to_residuals: Histogram,
    detections: Vec<Detection>,
}

impl Loop<'_> {
    /// One state sample.
    fn cycle(&mut self, s: &State) -> anyhow::Result<()> {
        if let Some(last) = self.last_seq {
            if s.seq > last.wrapping_add(1) {
                self.n.seq_gaps += s.seq - last - 1;
            }
        }
        self.last_seq = Some(s.seq);
        self.follow_link_lag()?;

        let command = self.command_for(s)?;
        // The command source publishes its status before the command: read it after.
        let pairing = &mut self.pairing;
        self.ports.behavior.drain(|b| pairing.push_status(b))?;
        let inputs = self.pairing.inputs(s, command);
        match inputs.command {
            CommandMatch::Matched => self.n.commands_matched += 1,
            CommandMatch::Newest => self.n.commands_newest += 1,
            CommandMatch::None => self.n.commands_none += 1,
        }
        match inputs.status_match {
            StatusMatch::Paired => {}
            StatusMatch::Unpaired => self.n.status_unpaired += 1,
            StatusMatch::None => self.n.status_none += 1,
        }
        self.n.board_off += u64::from(inputs.board_off);

        let t0 = monotonic_ns();
        let r = *self.observer.step(s, &inputs.pwm, &inputs.status);
        let t1 = monotonic_ns();
        self.ports.residuals.send(r)?;
        self.compute.record_ns(t1.saturating_sub(t0));
        if s.received_ns > 0 {
            self.state_to_residuals.record_ns(monotonic_ns().saturating_sub(s.received_ns));
        }
        self.n.cycles += 1;
        self.n.offline_valid += u64::from(r.offline_valid);
        self.n.online_valid += u64::from(r.online_valid);
        if r.detections_total > self.n.detections_total {
            self.n.detections_total = r.detections_total;
            self.detected(&r.detection);
        }
        Ok(())
    }

    /// The command computed from `s`, waiting for it a little; `None` if it did not come.
    fn command_for(&mut self, s: &State) -> anyhow::Result<Option<Command>> {
        self.read_commands()?;
        let deadline = Instant::now() + self.wait;
        loop {
            match self.pairing.lookup(s) {
                Lookup::Found(c) => return Ok(Some(c)),
                Lookup::Passed => return Ok(None),
                Lookup::Pending => {}
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            self.ports.commands.wait(deadline - now)?;
            self.read_commands()?;
        }
    }

    /// The gateway's link-health readings since the last call, into the lag estimate; a lag
    /// measured anew is taken (see the module docs).
    fn follow_link_lag(&mut self) -> anyhow::Result<()> {
        let (observer, n) = (&mut *self.observer, &mut self.n);
        self.ports.link.drain(|h| {
            let before = observer.link_lag_ticks();
            match observer.link_health(&h) {
                Ok(Some(ticks)) => {
                    n.link_lag_changes += 1;
                    info!(
                        link_lag_ticks = ticks,
                        before, "link lag measured: the observer follows it"
                    );
                }
                Ok(None) => {}
                Err(e) => warn!("cannot take the measured link lag: {e}"),
            }
        })?;
        Ok(())
    }

    /// Every command queued since the last call, into the pairing.
    fn read_commands(&mut self) -> anyhow::Result<()> {
        let pairing = &mut self.pairing;
        self.ports.commands.drain(|c| pairing.push_command(c))?;
        Ok(())
    }

    fn detected(&mut self, d: &Detection) {
        let kind = d.kind();
        debug!(
            t_s = d.t_s,
            leg = d.leg,
            kind = kind_name(kind),
            r_pos = d.r_pos,
            r_vel = d.r_vel,
            "detection"
        );
        if matches!(kind, Some(DetectionKind::Stair | DetectionKind::Obstacle)) {
            info!(
                t_s = d.t_s,
                leg = d.leg,
                r_pos = d.r_pos,
                r_vel = d.r_vel,
                "{} detected",
                kind_name(kind)
            );
        }
        if self.detections.len() < self.detections.capacity() {
            self.detections.push(*d);
        } else if self.detections.len() == REPORT_DETECTIONS {
            warn!("more than {REPORT_DETECTIONS} detections: the report lists the first only");
        }
    }
}

/// The name of a detection kind, for tracing (`unknown` for a code that is none).
fn kind_name(kind: Option<DetectionKind>) -> &'static str {
    kind.map_or("unknown", DetectionKind::name)
}

fn report(lp: &Loop<'_>, observer: &Observer) -> ObserverReport {
    let n = &lp.n;
    ObserverReport {
        cycles: n.cycles,
        sample_period_s: SAMPLE_PERIOD_S,
        seq_gaps: n.seq_gaps,
        commands_matched: n.commands_matched,
        commands_newest: n.commands_newest,
        commands_none: n.commands_none,
        status_none: n.status_none,
        status_unpaired: n.status_unpaired,
        board_off: n.board_off,
        offline_valid_cycles: n.offline_valid,
        online_valid_cycles: n.online_valid,
        offline_rebuilds: observer.rebuilds(),
        link_lag_ticks: observer.link_lag_ticks(),
        link_lag_changes: n.link_lag_changes,
        detections_total: n.detections_total,
        detections_dropped: observer.dropped_detections(),
        detections: lp.detections.iter().map(DetectionEntry::from).collect(),
        compute_us: lp.compute.stats(),
        state_to_residuals_us: lp.state_to_residuals.stats(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kind_names() {
        assert_eq!(kind_name(Some(DetectionKind::Stair)), "stair");
        assert_eq!(kind_name(None), "unknown");
    }
}
