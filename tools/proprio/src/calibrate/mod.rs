//! `proprio calibrate --port P`: motor bring-up. With the robot held in the air, every motor in
//! turn gets a small bounded PWM pulse, and its encoders say whether it turned the way
//! robot.toml's `[[motor_map]]` says, turned at all, and was the motor that moved; the zero
//! offsets are measured at the rest pose. The measured map is written as a robot.toml
//! fragment. docs/deploy.md §Motor bring-up is the user's guide.
//!
//! This is the imperative shell: the serial port, the board handshake and the 1 kHz answers
//! (through the gateway's own [`Link`], so the wire, the handshake and the PWM limits are the
//! gateway's), signals and the output. Every decision — the pulse sequence and the verdicts —
//! is [`decide`], with no I/O.
//!
//! The board is driven in raw channels: the link is given the identity map, so that channel `c`
//! is motor `c` and no robot.toml direction or offset comes between the pulse and the
//! encoders being judged. The drivers are switched off on every way out: when the sequence
//! ends, on an error, and on SIGINT/SIGTERM; the port's guard sends the disarming frame when
//! it is dropped, also during a panic's unwinding. Without any frame from this tool the board's
//! own watchdog zeroes the PWM within its timeout.

pub mod decide;

use anyhow::{anyhow, bail, Context};
use clap::Args;
use decide::{
    Abort, Drive, Expected, Finished, MotorResult, Outcome, PulseResult, Sample, Sequencer,
    Settings, Verdict, CHANNELS, DEFAULT_PULSE_MS, DEFAULT_PWM, MAX_PULSE_PWM, MIN_MOTION_RAD,
    MIN_PULSE_PWM, OFFSET_TOLERANCE_RAD, PULSE_MS,
};
use proprio_bus::Command as BusCommand;
use proprio_config::hardware::{Joint, MotorMap};
use proprio_config::{cli, HardwareMap, RobotConfig};
use proprio_gateway::app::read_some;
use proprio_gateway::link::{Inbound, Limits, Link};
use proprio_gateway::GatewayConfig;
use proprio_rt::monotonic_ns;
use proprio_wire::{Status, MAX_FRAME};
use serde::Serialize;
use serialport::{SerialPort, TTYPort};
use std::f64::consts::PI;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How long to wait for the board's hello, s.
const HELLO_TIMEOUT_S: f64 = 3.0;
/// After the last pulse: how long to keep answering with the drivers off until the board
/// reports them off, ms of host time.
const DISARM_CONFIRM_MS: u64 = 500;

/// `proprio calibrate` arguments.
///
/// HOLD THE ROBOT IN THE AIR, every leg free to swing and hanging at its rest pose (by default
/// straight down, fully extended: model angle zero), before you start: each motor in turn is
/// driven with a small PWM pulse (at most 0.2). Nothing else may be talking to the board (stop
/// the gateway). The drivers are switched off at the end, on any error and on Ctrl-C.
#[derive(Args, Debug, Clone)]
pub struct CalibrateArgs {
    /// Serial device of the motor board (e.g. /dev/ttyACM0 or /dev/proprio-board).
    #[arg(long)]
    pub port: String,
    /// Robot description: the motor map being checked.
    #[arg(long, default_value = "config/robot.toml")]
    pub robot: PathBuf,
    /// Gateway settings: the serial baud rate and read timeout, and the PWM cap.
    #[arg(long, default_value = "config/gateway.toml")]
    pub gateway_config: PathBuf,
    /// Pulse PWM (raw duty cycle), 0.01 to 0.2 (the documented maximum, MAX_PULSE_PWM).
    #[arg(long, default_value_t = DEFAULT_PWM, value_parser = cli::within(MIN_PULSE_PWM, MAX_PULSE_PWM))]
    pub pwm: f64,
    /// Pulse length, ms, 10 to 200 (the same again the other way brings the leg back).
    #[arg(long, default_value_t = DEFAULT_PULSE_MS, value_parser = cli::count(PULSE_MS))]
    pub pulse_ms: u32,
    /// Model angles θ0,θ1 of every leg at the rest pose, rad, each -π to π. The zero
    /// offsets are measured against it; default 0,0: each leg hanging straight down, fully
    /// extended.
    #[arg(long, value_name = "THETA0,THETA1", default_value = "0,0", allow_hyphen_values = true, value_parser = cli::pair(-PI, PI))]
    pub rest_theta: [f64; 2],
    /// Write the robot.toml fragment with the measured map here (default: stdout, after the
    /// table; with --json, in its `fragment` field).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// The `--json` output.
#[derive(Serialize)]
struct Output<'a> {
    port: &'a str,
    robot: String,
    pwm: f64,
    pulse_ms: u32,
    rest_theta: [f64; 2],
    min_motion_rad: f64,
    offset_tolerance_rad: f64,
    /// Every motor pulsed and passed, and every offset is robot.toml's.
    passed: bool,
    /// The channel the sequence stopped at, if a motor failed its pulse.
    stopped_at: Option<usize>,
    /// Why, in words, if it did not pass.
    error: Option<String>,
    motors: &'a [MotorResult],
    fragment: &'a str,
}

const LEG_NAMES: [&str; 4] = ["front-left", "front-right", "rear-left", "rear-right"];

pub fn run(args: &CalibrateArgs) -> anyhow::Result<()> {
    let robot: RobotConfig = proprio_config::load(&args.robot)?;
    let gateway: GatewayConfig = proprio_config::load(&args.gateway_config)?;
    let robot_file =
        proprio_config::dir::chosen()?.source(&args.robot)?.shown().display().to_string();
    if let Some(out) = &args.out {
        // Refused before anything moves, not after the pulses.
        let dir = out.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
        if !dir.is_dir() || out.is_dir() {
            bail!(
                "--out {}: not a file in an existing directory (the measured map is written there)",
                out.display()
            );
        }
    }
    let expected = expected(&robot, args.rest_theta);
    let settings = Settings::new(args.pwm, args.pulse_ms);
    // No prompt (it would stop a script or a test), but said before anything moves.
    let mut err = std::io::stderr().lock();
    writeln!(
        err,
        "proprio calibrate: the robot must be HELD IN THE AIR, legs free, at rest at θ = ({}, {}) \
         rad. Each of the 8 motors gets a pulse of PWM {} for {} ms, then the same back; about \
         {:.1} s in all. Ctrl-C switches the drivers off.\nchecking the motor map of {robot_file} \
         on {}",
        args.rest_theta[0],
        args.rest_theta[1],
        args.pwm,
        args.pulse_ms,
        f64::from(settings.total_ms()) * 1e-3,
        args.port
    )
    .ok();
    drop(err);

    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop))?;
    }
    let port = serialport::new(&args.port, gateway.serial.baud)
        .timeout(Duration::from_secs_f64(gateway.serial.read_timeout_ms * 1e-3))
        .open_native()
        .with_context(|| {
            format!(
                "cannot open the board's serial port {} given by --port (is it the board's \
                 port, and is no gateway or `proprio run` using it?)",
                args.port
            )
        })?;
    // Raw channels: the identity map (module docs).
    let identity = HardwareMap::new(&identity_map())
        .map_err(|(key, value, allowed)| anyhow!("identity map: {key} = {value} ({allowed})"))?;
    let mut board = Board {
        port,
        link: Link::new(identity, Limits::from_config(&gateway, &robot)),
        out: [0; MAX_FRAME],
    };
    if let Err(e) = board.port.clear(serialport::ClearBuffer::Input) {
        tracing::warn!(error = %e, "cannot clear the port's input buffer");
    }
    let silence = Duration::from_secs_f64(gateway.serial.silence_timeout_ms * 1e-3);
    let finished = board.drive(Sequencer::new(settings, expected), &expected, &stop, silence)?;
    board.disarm_and_confirm(&stop)?;
    drop(board);
    let outcome = match finished {
        Finished::Judged(o) => o,
        Finished::Aborted(a) => bail!("{}", abort_message(&a, &expected)),
    };
    report(args, &robot_file, &outcome)
}

/// robot.toml's map as the core's expectations, with the rest pose.
fn expected(robot: &RobotConfig, rest_theta: [f64; 2]) -> [Expected; CHANNELS] {
    let mut e = identity_expected();
    // `load` validated the map: every channel exactly once.
    for m in &robot.motor_map {
        if let Some(slot) = e.get_mut(m.channel) {
            let j = usize::from(m.joint == Joint::Theta1);
            *slot = Expected {
                channel: m.channel,
                leg: m.leg,
                joint: if j == 0 { "theta0" } else { "theta1" },
                direction: m.direction,
                offset: m.offset,
                rest_theta: rest_theta[j],
            };
        }
    }
    e
}

fn identity_expected() -> [Expected; CHANNELS] {
    std::array::from_fn(|c| Expected {
        channel: c,
        leg: c / 2,
        joint: if c % 2 == 0 { "theta0" } else { "theta1" },
        direction: 1,
        offset: 0.0,
        rest_theta: 0.0,
    })
}

/// Channel `c` ↔ model motor `c`, direction +1, offset 0.
fn identity_map() -> Vec<MotorMap> {
    (0..CHANNELS)
        .map(|c| MotorMap {
            channel: c,
            leg: c / 2,
            joint: if c % 2 == 0 { Joint::Theta0 } else { Joint::Theta1 },
            direction: 1,
            offset: 0.0,
        })
        .collect()
}

/// The port and the link; disarms the board when dropped.
struct Board {
    port: TTYPort,
    link: Link,
    out: [u8; MAX_FRAME],
}

impl Drop for Board {
    fn drop(&mut self) {
        // Every way out, errors and unwinding included: zero PWM, drivers off.
        if let Ok(n) = self.link.disarm_frame(monotonic_ns(), &mut self.out) {
            let _ = self.port.write_all(&self.out[..n]);
            let _ = self.port.flush();
        }
    }
}

impl Board {
    /// Handshakes, then answers every state with the sequencer's drive until it finishes.
    fn drive(
        &mut self,
        mut seq: Sequencer,
        expected: &[Expected; CHANNELS],
        stop: &AtomicBool,
        silence: Duration,
    ) -> anyhow::Result<Finished> {
        let hello_deadline = Instant::now() + Duration::from_secs_f64(HELLO_TIMEOUT_S);
        let mut hello_sent: Option<Instant> = None;
        let mut last_frame = Instant::now();
        let mut buf = [0u8; 512];
        let mut command_seq = 0u64;
        // The last channel whose pulse was announced on stderr.
        let mut announced: Option<usize> = None;
        loop {
            if stop.load(Ordering::Relaxed) {
                bail!(
                    "interrupted during the pulse of channel {}: drivers switched off",
                    seq.channel()
                );
            }
            if !self.link.hello_ok() {
                if Instant::now() > hello_deadline {
                    bail!(
                        "no hello from a motor board on {} within {HELLO_TIMEOUT_S} s (is the \
                         board powered and is this its port?)",
                        self.port.name().unwrap_or_default()
                    );
                }
                if hello_sent.is_none_or(|t| t.elapsed() > Duration::from_millis(200)) {
                    let n = self.link.hello_frame(&mut self.out)?;
                    self.port.write_all(&self.out[..n]).context("cannot write to the board")?;
                    hello_sent = Some(Instant::now());
                }
            } else if last_frame.elapsed() > silence {
                bail!(
                    "the board went silent for {} ms during the pulse of channel {} (rebooted or \
                     lost power?)",
                    silence.as_millis(),
                    seq.channel()
                );
            }
            let n =
                read_some(&mut self.port, &mut buf).context("the board's serial port failed")?;
            if n == 0 {
                continue;
            }
            last_frame = Instant::now();
            let mut result: Option<anyhow::Result<Finished>> = None;
            let port = &mut self.port;
            let out = &mut self.out;
            self.link.feed(&buf[..n], monotonic_ns(), |link, inbound| {
                if result.is_some() {
                    return;
                }
                match inbound {
                    Inbound::State(s) => {
                        let status = Status(s.board_status);
                        let sample = Sample {
                            board_time_us: s.board_time_us,
                            raw: s.theta,
                            armed: status.contains(Status::ARMED),
                            latched: status.contains(Status::WATCHDOG_TIMEOUT),
                        };
                        let drive = match seq.step(&sample) {
                            Ok(d) => d,
                            Err(f) => {
                                result = Some(Ok(f));
                                Drive::OFF
                            }
                        };
                        // Announced once its first armed command is written.
                        let announce = seq.pulsing().filter(|&c| announced != Some(c));
                        command_seq += 1;
                        let cmd = BusCommand {
                            seq: command_seq,
                            pwm: drive.pwm,
                            arm: u8::from(drive.arm),
                            rearm: u8::from(drive.rearm),
                            state_seq: s.seq,
                            computed_ns: monotonic_ns(),
                        };
                        match link.answer(&s, Some(&cmd), monotonic_ns(), out) {
                            Ok((len, _)) => match port.write_all(&out[..len]) {
                                Err(e) => {
                                    result = Some(Err(anyhow!("cannot write to the board: {e}")));
                                }
                                Ok(()) => {
                                    if let Some(e) = announce.and_then(|c| expected.get(c)) {
                                        announced = Some(e.channel);
                                        eprintln!("pulsing {}", motor_name(e));
                                    }
                                }
                            },
                            Err(e) => result = Some(Err(anyhow!("cannot encode a command: {e}"))),
                        }
                    }
                    Inbound::Hello { verdict: Err(mismatch), .. } => {
                        result = Some(Err(anyhow!("refusing the board: {mismatch}")));
                    }
                    Inbound::Hello { .. }
                    | Inbound::Duplicate { .. }
                    | Inbound::BeforeHello
                    | Inbound::Unexpected => {}
                }
            });
            if let Some(r) = result {
                return r;
            }
        }
    }

    /// Answers states with the drivers off until the board reports them off (or
    /// [`DISARM_CONFIRM_MS`] passes: the drop's frame and the board's watchdog remain).
    fn disarm_and_confirm(&mut self, stop: &AtomicBool) -> anyhow::Result<()> {
        let end = Instant::now() + Duration::from_millis(DISARM_CONFIRM_MS);
        let mut buf = [0u8; 512];
        let mut off_seen = false;
        while Instant::now() < end && !off_seen && !stop.load(Ordering::Relaxed) {
            let n =
                read_some(&mut self.port, &mut buf).context("the board's serial port failed")?;
            let mut states = 0;
            self.link.feed(&buf[..n], monotonic_ns(), |_, inbound| {
                if let Inbound::State(s) = inbound {
                    states += 1;
                    off_seen |= !Status(s.board_status).contains(Status::ARMED);
                }
            });
            for _ in 0..states {
                let len = self.link.disarm_frame(monotonic_ns(), &mut self.out)?;
                self.port.write_all(&self.out[..len]).context("cannot write to the board")?;
            }
        }
        Ok(())
    }
}

fn motor_name(e: &Expected) -> String {
    format!(
        "channel {} (leg {} {}, {})",
        e.channel,
        e.leg,
        LEG_NAMES.get(e.leg).copied().unwrap_or("?"),
        e.joint
    )
}

fn abort_message(a: &Abort, expected: &[Expected; CHANNELS]) -> String {
    let name = |c: usize| expected.get(c).map(motor_name).unwrap_or_else(|| format!("channel {c}"));
    match a {
        Abort::WatchdogTripped { channel } => format!(
            "the board's watchdog latched during the pulse of {}: it got no command for longer \
             than its timeout (a stalled host?), so the pulse was cut short and nothing was \
             judged. Drivers off; run calibrate again",
            name(*channel)
        ),
        Abort::NeverArmed { channel } => format!(
            "the board never reported its drivers on during the pulse of {} (status bit ARMED): \
             is its motor power or enable switch on?",
            name(*channel)
        ),
        Abort::BadReading { channel } => {
            format!("the board sent an encoder reading that is not a number on {}", name(*channel))
        }
    }
}

/// Why the pulse of `m` failed, and what to do.
fn pulse_message(m: &MotorResult, p: &PulseResult, expected: &[Expected]) -> String {
    let e = &m.expected;
    let name = motor_name(e);
    match p.verdict {
        Verdict::Ok => format!("{name}: ok"),
        Verdict::NotMoving { moved_rad } => format!(
            "{name} did not turn: raw PWM {:+} for the pulse moved no encoder {MIN_MOTION_RAD} \
             rad or more (its own {moved_rad:+.4} rad). Check its motor leads, its driver and \
             that the leg swings freely, or give a larger --pwm",
            p.pwm
        ),
        Verdict::WrongDirection { moved_rad } => format!(
            "{name} turned the wrong way: raw PWM {:+} moved its encoder {moved_rad:+.4} rad, \
             robot.toml's map expects it to move the same way as the PWM (raw PWM = \
             direction·PWM and raw angle = direction·θ + offset, direction {}). Its motor leads \
             (or its encoder) are reversed: swap the motor's two leads and run calibrate again \
             (changing `direction` cannot fix it: it turns PWM and encoder together)",
            p.pwm, e.direction
        ),
        Verdict::WrongMotor { moved_channel, moved_rad, own_rad } => {
            let other = expected
                .get(moved_channel)
                .map(motor_name)
                .unwrap_or_else(|| format!("channel {moved_channel}"));
            format!(
                "{name} drives another motor: its pulse moved the encoder of {other} by \
                 {moved_rad:+.4} rad and its own by {own_rad:+.4} rad. The motor leads of \
                 channels {} and {moved_channel} are swapped (or their encoders are): put each \
                 motor on its own channel and run calibrate again",
                e.channel
            )
        }
    }
}

fn print_table(outcome: &Outcome) -> std::io::Result<()> {
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "{:<3} {:<16} {:>4} {:>10} {:>10} {:>10} {:>11}  verdict",
        "ch", "leg/joint", "dir", "moved rad", "offset", "robot.toml", "offset err"
    )?;
    for m in &outcome.motors {
        let e = &m.expected;
        let (moved, verdict) = match &m.pulse {
            None => ("-".to_string(), "not pulsed".to_string()),
            Some(p) => (
                format!("{:+.4}", p.excursion[e.channel]),
                match p.verdict {
                    Verdict::Ok => "ok".into(),
                    Verdict::NotMoving { .. } => "NOT MOVING".into(),
                    Verdict::WrongDirection { .. } => "WRONG DIRECTION".into(),
                    Verdict::WrongMotor { moved_channel, .. } => {
                        format!("WRONG MOTOR (moved channel {moved_channel})")
                    }
                },
            ),
        };
        let off = if m.offset.ok { "" } else { "  OFFSET OFF" };
        writeln!(
            out,
            "{:<3} {:<16} {:>+4} {:>10} {:>+10.4} {:>+10.4} {:>+11.4}  {verdict}{off}",
            e.channel,
            format!("{} {}", e.leg, e.joint),
            e.direction,
            moved,
            m.offset.measured,
            m.offset.map,
            m.offset.error,
        )?;
    }
    Ok(())
}

/// Prints the table (or JSON), writes the fragment, and turns a failure into the error.
fn report(args: &CalibrateArgs, robot_file: &str, outcome: &Outcome) -> anyhow::Result<()> {
    let expected: Vec<Expected> = outcome.motors.iter().map(|m| m.expected).collect();
    let failure = outcome.first_failure();
    let error = if let Some(m) = failure {
        let p = m.pulse.as_ref().context("a failed motor has its pulse")?;
        Some(format!(
            "refusing to go on: {}. No further motor was driven; drivers off",
            pulse_message(m, p, &expected)
        ))
    } else {
        let off: Vec<String> = outcome
            .offset_failures()
            .map(|m| {
                format!(
                    "{}: measured {:+.4} rad, {robot_file} says {:+.4} (off by {:+.4}, tolerance \
                     {OFFSET_TOLERANCE_RAD})",
                    motor_name(&m.expected),
                    m.offset.measured,
                    m.offset.map,
                    m.offset.error
                )
            })
            .collect();
        (!off.is_empty()).then(|| {
            let whereto = args
                .out
                .as_ref()
                .map(|p| format!("in {}", p.display()))
                .unwrap_or_else(|| "printed above".into());
            format!(
                "every motor turned the right way, but the zero offset is not robot.toml's for {}. \
                 If the legs were at rest at θ = ({}, {}), put the measured entries (the fragment \
                 {whereto}) into robot.toml and run calibrate again",
                off.join("; "),
                args.rest_theta[0],
                args.rest_theta[1]
            )
        })
    };
    // A fragment only when every motor was verified: a failed pulse means the wiring, not the
    // map, must change first.
    let fragment = if failure.is_none() { decide::fragment(outcome) } else { String::new() };
    if let (Some(path), false) = (&args.out, fragment.is_empty()) {
        std::fs::write(path, &fragment)
            .with_context(|| format!("cannot write the fragment to {}", path.display()))?;
    }
    if args.json {
        let out = Output {
            port: &args.port,
            robot: robot_file.to_owned(),
            pwm: args.pwm,
            pulse_ms: args.pulse_ms,
            rest_theta: args.rest_theta,
            min_motion_rad: MIN_MOTION_RAD,
            offset_tolerance_rad: OFFSET_TOLERANCE_RAD,
            passed: outcome.passed(),
            stopped_at: failure.map(|m| m.expected.channel),
            error: error.clone(),
            motors: &outcome.motors,
            fragment: &fragment,
        };
        writeln!(std::io::stdout().lock(), "{}", serde_json::to_string(&out)?)
            .map_err(|e| anyhow!("cannot write the output: {e}"))?;
    } else {
        print_table(outcome).map_err(|e| anyhow!("cannot write the table: {e}"))?;
        if args.out.is_none() && !fragment.is_empty() {
            writeln!(std::io::stdout().lock(), "\n{fragment}")
                .map_err(|e| anyhow!("cannot write the fragment: {e}"))?;
        }
    }
    if let Some(e) = error {
        bail!("{e}");
    }
    if let Some(path) = &args.out {
        tracing::info!("measured map written to {}", path.display());
    }
    Ok(())
}
