//! The gateway's imperative shell: serial port, bus, signals, tracing and the exit report.
//!
//! Lifecycle, all on the calling thread (iceoryx2 ports are not `Send`):
//! 1. load `robot.toml` and `gateway.toml`, open the bus under the prefix;
//! 2. open the port — a missing or lost port is logged with its path and retried with a
//!    doubling backoff, forever, while link health reports `port_open = 0`;
//! 3. send the host hello (again every `hello_timeout_ms` until the board answers); a board
//!    speaking another protocol version ends the gateway with an error saying so;
//! 4. serve: every state frame is published on `<prefix>/state` and answered with one command
//!    frame, once the command computed from it came or the wait ran out (`bus.answer_wait_us`,
//!    700 µs as shipped, or `--answer-wait-us`; at 0 at once, with the newest command that came
//!    before the state was published); link health, with the lag of the answers in board ticks
//!    (`command_lag`), goes out every `health_period_ms`. A board silent for
//!    `silence_timeout_ms` is named in a warning and asked for its hello again (step 3);
//! 5. on SIGINT/SIGTERM (or `--seconds`), send a disarming zero command (counted as sent, not
//!    as a timeout), write the report. A refused board is sent nothing more.
//!
//! **E-stop.** SIGUSR1 (`proprio stop`, or `kill -USR1`) latches an emergency stop: from the
//! next state frame on, every reply is the disarming zero command, whatever the command source
//! publishes, until the gateway exits; the report's `estop_at_board_s` says from when. The
//! handler is installed before the bus node exists, so a gateway `proprio stop` can find can
//! never be killed by the signal.

use crate::config::GatewayConfig;
use crate::link::{Inbound, Limits, Link, Reply};
use crate::report::GatewayReport;
use anyhow::{anyhow, Context};
use proprio_bus::status::ChildStatus;
use proprio_bus::{Bus, Command, LinkHealth, Publisher, State, Subscriber, Topic, Wake};
use proprio_config::RobotConfig;
use proprio_rt::monotonic_ns;
use proprio_wire::MAX_FRAME;
use serialport::TTYPort;
use std::io::{ErrorKind, Read, Write};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tracing::{debug, error, info, info_span, warn};

/// `proprio-gateway` / `proprio gateway` arguments.
#[derive(clap::Args, Debug, Clone)]
pub struct GatewayArgs {
    /// Gateway settings.
    #[arg(long, default_value = "config/gateway.toml")]
    pub config: PathBuf,
    /// Robot description (motor mapping, current limit).
    #[arg(long, default_value = "config/robot.toml")]
    pub robot: PathBuf,
    /// Serial device of the board (overrides serial.port).
    #[arg(long)]
    pub port: Option<String>,
    /// iceoryx2 service prefix (overrides bus.prefix).
    #[arg(long)]
    pub prefix: Option<String>,
    /// Command timeout in ms (overrides safety.command_timeout_ms, and has its range).
    #[arg(long)]
    pub command_timeout_ms: Option<f64>,
    /// Stop after this many seconds (default: run until SIGINT/SIGTERM).
    #[arg(long, value_parser = proprio_config::cli::seconds)]
    pub seconds: Option<f64>,
    /// Write the final link counters and latencies as JSON to this file.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// How its bus subscriber waits: `event` or `spin` (overrides bus.wake). It matters only
    /// with --answer-wait-us, when the gateway waits on the bus.
    #[arg(long, value_parser = ["event", "spin"])]
    pub wake: Option<String>,
    /// Wait up to this long, µs, after publishing a state for the command computed from it,
    /// and answer the state with that command (else, after the wait, with the newest one).
    /// 0: answer at once with the newest command, which then acts one state later
    /// (docs/design.md §Processes) and the gateway never waits on a command source. Overrides
    /// bus.answer_wait_us (700 in the shipped gateway.toml), and has its range, 0 to 900.
    #[arg(long)]
    pub answer_wait_us: Option<f64>,
    /// Real-time setup of this process: --cpu N, --lock-memory.
    #[command(flatten)]
    pub rt: proprio_rt::RtArgs,
}

/// Why serving a port ended.
enum Ended {
    Stop,
    PortLost(std::io::Error),
}

struct Ports {
    states: Publisher<State>,
    commands: Subscriber<Command>,
    health: Publisher<LinkHealth>,
    latest: Option<Command>,
    /// Set by SIGUSR1: answer every state with the disarming command from now on.
    estop: Arc<AtomicBool>,
    /// Board time of the first state answered under the e-stop, µs.
    estop_at_us: Option<u64>,
    /// `bus.answer_wait_us` (or `--answer-wait-us`), ns (0: answer at once).
    answer_wait_ns: u64,
}

/// Runs the gateway until a signal or `--seconds`.
pub fn run(args: &GatewayArgs) -> anyhow::Result<()> {
    // First: a signal during start-up is a clean stop too, not death by SIGINT.
    let stop = proprio_rt::stop_on_signals().context("cannot install signal handler")?;
    let estop =
        proprio_rt::estop_on_sigusr1().context("cannot install the e-stop (SIGUSR1) handler")?;
    for why in args.rt.apply() {
        warn!("{why}");
    }
    let robot: RobotConfig = proprio_config::load(&args.robot)?;
    let mut cfg: GatewayConfig = proprio_config::load(&args.config)?;
    if let Some(port) = &args.port {
        cfg.serial.port = port.clone();
    }
    if let Some(prefix) = &args.prefix {
        cfg.bus.prefix = prefix.clone();
    }
    if let Some(ms) = args.command_timeout_ms {
        cfg.safety.command_timeout_ms = ms;
    }
    if let Some(wake) = &args.wake {
        cfg.bus.wake = wake.clone();
    }
    if let Some(us) = args.answer_wait_us {
        cfg.bus.answer_wait_us = us;
    }
    proprio_config::check_overrides(
        &cfg,
        &args.config,
        &[
            ("serial.port", "--port", args.port.is_some()),
            ("bus.prefix", "--prefix", args.prefix.is_some()),
            (
                "safety.command_timeout_ms",
                "--command-timeout-ms",
                args.command_timeout_ms.is_some(),
            ),
            ("bus.wake", "--wake", args.wake.is_some()),
            ("bus.answer_wait_us", "--answer-wait-us", args.answer_wait_us.is_some()),
        ],
    )?;
    let map = robot.hardware_map().ok_or_else(|| anyhow!("robot.toml: inconsistent motor_map"))?;
    let limits = Limits::from_config(&cfg, &robot);
    let wake = if cfg.bus.wake == "spin" { Wake::Spin } else { Wake::Event };
    let bus = Bus::named(&cfg.bus.prefix, "gateway", wake)?;
    let mut ports = Ports {
        states: bus.publisher::<State>(Topic::State)?,
        commands: bus.subscriber::<Command>(Topic::Command)?,
        health: bus.publisher::<LinkHealth>(Topic::Link)?,
        latest: None,
        estop,
        estop_at_us: None,
        // Validated: finite, 0 to 900 µs.
        answer_wait_ns: (cfg.bus.answer_wait_us * 1e3) as u64,
    };
    let until = args.seconds.map(|s| Instant::now() + Duration::from_secs_f64(s));
    let stopping = || stop.load(Ordering::Relaxed) || until.is_some_and(|t| Instant::now() >= t);

    let span = info_span!("gateway", port = %cfg.serial.port, prefix = %cfg.bus.prefix);
    let _enter = span.enter();
    info!(
        command_timeout_ms = cfg.safety.command_timeout_ms,
        answer_wait_us = cfg.bus.answer_wait_us,
        "gateway starting"
    );
    let mut link = Link::new(map, limits);
    let min_backoff = Duration::from_secs_f64(cfg.serial.reopen_min_ms * 1e-3);
    let max_backoff = Duration::from_secs_f64(cfg.serial.reopen_max_ms * 1e-3);
    let mut backoff = min_backoff;
    let mut result = Ok(());
    while !stopping() {
        let opened = serialport::new(&cfg.serial.port, cfg.serial.baud)
            .timeout(Duration::from_secs_f64(cfg.serial.read_timeout_ms * 1e-3))
            .open_native();
        let mut port = match opened {
            Ok(port) => port,
            Err(e) => {
                warn!(error = %e, retry_in_ms = backoff.as_millis() as u64, "cannot open serial port {}", cfg.serial.port);
                ports.health.send(link.health(false))?;
                sleep_unless(backoff, &stopping);
                backoff = (backoff * 2).min(max_backoff);
                continue;
            }
        };
        backoff = min_backoff;
        // Whatever the board sent before we opened is stale: start from its newest frames.
        if let Err(e) = serialport::SerialPort::clear(&port, serialport::ClearBuffer::Input) {
            warn!(error = %e, "cannot clear the port's input buffer");
        }
        info!("serial port open");
        link.restart();
        match serve(&mut port, &mut link, &mut ports, &cfg, &stopping) {
            Ok(Ended::Stop) => {
                disarm(&mut port, &mut link);
                break;
            }
            Ok(Ended::PortLost(e)) => {
                error!(error = %e, "serial port lost: no commands reach the board; reopening");
                ports.health.send(link.health(false))?;
                sleep_unless(backoff, &stopping);
            }
            Err(e) => {
                // A refused board (another protocol version) gets nothing it would misread.
                if link.hello_ok() {
                    disarm(&mut port, &mut link);
                }
                result = Err(e);
                break;
            }
        }
    }
    let health = link.health(false);
    let (before_hello, unexpected) = link.dropped();
    info!(
        frames_ok = health.frames_ok,
        crc_errors = health.crc_errors,
        seq_gaps = health.seq_gaps,
        commands_sent = health.commands_sent,
        "gateway stopped"
    );
    if let Some(path) = &args.report {
        let mut report =
            GatewayReport::new(&health, before_hello, unexpected, link.bytes_discarded());
        report.estop_at_board_s = ports.estop_at_us.map(|us| us as f64 * 1e-6);
        std::fs::write(path, serde_json::to_string_pretty(&report)?)
            .with_context(|| format!("cannot write the report {}", path.display()))?;
    }
    result
}

fn sleep_unless(total: Duration, stopping: &impl Fn() -> bool) {
    let end = Instant::now() + total;
    while !stopping() && Instant::now() < end {
        std::thread::sleep(
            Duration::from_millis(5).min(end.saturating_duration_since(Instant::now())),
        );
    }
}

/// One last command frame: zero PWM, drivers off.
fn disarm(port: &mut TTYPort, link: &mut Link) {
    let mut out = [0u8; MAX_FRAME];
    if let Ok(n) = link.disarm_frame(monotonic_ns(), &mut out) {
        if let Err(e) = port.write_all(&out[..n]) {
            warn!(error = %e, "cannot send the disarming command");
        }
    }
}

fn serve(
    port: &mut TTYPort,
    link: &mut Link,
    ports: &mut Ports,
    cfg: &GatewayConfig,
    stopping: &impl Fn() -> bool,
) -> anyhow::Result<Ended> {
    let hello_every = (cfg.serial.hello_timeout_ms * 1e6) as u64;
    let health_every = (cfg.bus.health_period_ms * 1e6) as u64;
    let silence_after = (cfg.serial.silence_timeout_ms * 1e6) as u64;
    let mut last_frame = monotonic_ns();
    let mut out = [0u8; MAX_FRAME];
    let mut buf = [0u8; 512];
    let mut hello_sent = 0u64;
    let mut hellos = 0u32;
    let mut next_health = monotonic_ns() + health_every;
    let mut last_reply = Reply::Stale;
    loop {
        if stopping() {
            return Ok(Ended::Stop);
        }
        let now = monotonic_ns();
        if !link.hello_ok() && now.saturating_sub(hello_sent) >= hello_every {
            if hellos == 3 {
                warn!("the board has not answered the hello yet; still asking");
            }
            let n = link.hello_frame(&mut out)?;
            if let Err(e) = port.write_all(&out[..n]) {
                return Ok(Ended::PortLost(e));
            }
            hello_sent = now;
            hellos += 1;
        }
        let n = match read_some(port, &mut buf) {
            Ok(n) => n,
            Err(e) => return Ok(Ended::PortLost(e)),
        };
        let mut failure: Option<anyhow::Result<Ended>> = None;
        if n == 0 {
            // Judged only after a read found nothing: a gateway that was itself descheduled
            // finds the board's frames waiting and is not fooled.
            let quiet = monotonic_ns().saturating_sub(last_frame);
            if link.hello_ok() && quiet >= silence_after {
                warn!(
                    silent_ms = quiet / 1_000_000,
                    "the board went silent (rebooted or lost power?); asking for its hello again"
                );
                link.restart();
                hello_sent = 0;
                hellos = 0;
            }
        } else {
            let received = monotonic_ns();
            link.feed(&buf[..n], received, |link, inbound| {
                if failure.is_some() {
                    return;
                }
                last_frame = received;
                match inbound {
                    Inbound::State(state) => {
                        // The newest command before the state goes out: answering at once then
                        // always answers with one computed from an earlier state (lag 2, or
                        // more when late). Read after, a command source woken by the state
                        // that runs before this thread resumes (a loaded two-core machine)
                        // would make some answers lag 1 and the lag the observer models flap.
                        match ports.commands.latest() {
                            Ok(Some(c)) => ports.latest = Some(c),
                            Ok(None) => {}
                            Err(e) => {
                                failure = Some(Err(e.into()));
                                return;
                            }
                        }
                        if let Err(e) = ports.states.send(state) {
                            failure = Some(Err(e.into()));
                            return;
                        }
                        if ports.estop.load(Ordering::Relaxed) {
                            let len = match link.disarm_frame(monotonic_ns(), &mut out) {
                                Ok(n) => n,
                                Err(e) => {
                                    failure =
                                        Some(Err(anyhow!("cannot encode a command frame: {e}")));
                                    return;
                                }
                            };
                            if let Err(e) = port.write_all(&out[..len]) {
                                failure = Some(Ok(Ended::PortLost(e)));
                                return;
                            }
                            if ports.estop_at_us.is_none() {
                                ports.estop_at_us = Some(state.board_time_us);
                                error!(
                                    board_time_us = state.board_time_us,
                                    "E-STOP (SIGUSR1): drivers disarmed, zero PWM; commands are \
                                     ignored until the gateway restarts"
                                );
                            }
                            return;
                        }
                        // After the e-stop's check: an e-stop never waits for a command.
                        if ports.answer_wait_ns > 0 {
                            match wait_for_answer(&mut *ports, state.seq) {
                                Ok(true) => {}
                                Ok(false) => link.answer_waited_out(),
                                Err(e) => {
                                    failure = Some(Err(e.into()));
                                    return;
                                }
                            }
                        }
                        let answer =
                            link.answer(&state, ports.latest.as_ref(), monotonic_ns(), &mut out);
                        let (len, why) = match answer {
                            Ok(r) => r,
                            Err(e) => {
                                failure = Some(Err(anyhow!("cannot encode a command frame: {e}")));
                                return;
                            }
                        };
                        if let Err(e) = port.write_all(&out[..len]) {
                            failure = Some(Ok(Ended::PortLost(e)));
                            return;
                        }
                        if why != last_reply {
                            match why {
                                Reply::Stale => {
                                    warn!("no fresh command within the timeout: sending zero PWM")
                                }
                                Reply::Disarmed => info!("command source disarmed the drivers"),
                                Reply::Command => info!("fresh commands: driving the motors"),
                            }
                            last_reply = why;
                        }
                    }
                    Inbound::Hello { hello, verdict: Ok(()) } => {
                        info!(
                            version = hello.version,
                            board_id = hello.board_id,
                            "board hello accepted"
                        );
                        // A supervisor waits for this to know a board is there.
                        if let Err(e) = proprio_bus::status::send(&ChildStatus::Linked) {
                            warn!("{e}");
                        }
                    }
                    Inbound::Hello { verdict: Err(mismatch), .. } => {
                        failure = Some(Err(anyhow!("refusing the board: {mismatch}")));
                    }
                    Inbound::Duplicate { seq } => debug!(seq, "duplicate state frame dropped"),
                    Inbound::BeforeHello => debug!("state frame before the hello dropped"),
                    Inbound::Unexpected => debug!("unexpected frame kind from the board dropped"),
                }
            });
        }
        if let Some(f) = failure {
            return f;
        }
        let now = monotonic_ns();
        if now >= next_health {
            ports.health.send(link.health(true))?;
            next_health = now + health_every;
        }
    }
}

/// With an answer wait (`bus.answer_wait_us`): waits until the newest command was computed
/// from state `seq` (or a newer one), for at most the wait. False when the wait ran out (the
/// caller counts it, [`Link::answer_waited_out`], and answers with the newest command there is).
fn wait_for_answer(ports: &mut Ports, seq: u64) -> Result<bool, proprio_bus::BusError> {
    let deadline = monotonic_ns() + ports.answer_wait_ns;
    loop {
        if ports.latest.is_some_and(|c| c.state_seq >= seq) {
            return Ok(true);
        }
        let now = monotonic_ns();
        if now >= deadline {
            return Ok(false);
        }
        if let Some(c) = ports.commands.wait(Duration::from_nanos(deadline - now))? {
            ports.latest = Some(c);
        }
    }
}

/// One read of the serial port: the bytes that came, 0 when none came within its timeout (or
/// the read was interrupted by a signal); an error only when the port itself failed.
pub fn read_some(port: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    match port.read(buf) {
        Ok(n) => Ok(n),
        Err(e)
            if matches!(
                e.kind(),
                ErrorKind::TimedOut | ErrorKind::WouldBlock | ErrorKind::Interrupted
            ) =>
        {
            Ok(0)
        }
        Err(e) => Err(e),
    }
}
