//! The simulated motor board as a pure state machine: [`Board::tick`] takes the frames that
//! arrived since the last tick and advances 1 ms of board time — applies commands, runs the
//! watchdog, measures, builds and fault-injects the frames to send, and integrates the legs
//! (see [`crate::physics`], docs/model.md eqs. 1–4 and the delay). No I/O, no clock, and no
//! allocation after [`Board::new`]: the bytes to send live in a buffer inside the board.
//!
//! Order within a tick at board time `t = k ms`: commands received since the last tick are
//! applied (the last one's PWM wins) → watchdog → the state frame reports the state at `t`
//! with the status after those commands → the legs integrate from `t` to `t + 1 ms` under the
//! applied PWM, which the delay line makes act from `t + d`.

use proprio_config::{HardwareMap, RobotConfig};
use proprio_model::motor::clamp_pwm;
use proprio_model::{inverse_kinematics, LegParams, LegState, Vec2};
use proprio_wire::{
    encode, DecoderStats, Frame, Hello, HelloMismatch, Kind, Role, State, Status, MAX_FRAME,
};

use crate::config::{out_of_range, BoardConfig, BoardError, InitialPose};
use crate::faults::{Faults, MAX_GARBAGE};
use crate::physics::{Legs, Physics};
use crate::report::{BoardCounters, LinkCounters, Report, SentFrame, TruthParams, WorldRecord};
use crate::sensors::Sensors;
use crate::watchdog::Watchdog;
use crate::wiring::Wiring;
use proprio_sim::rng::Rng;

/// One tick of board time, µs.
pub const TICK_US: u64 = 1000;
/// Hello replies sent per tick at most; more wait for the next tick.
pub const MAX_HELLOS_PER_TICK: usize = 4;
/// Hello replies owed at most; a host flooding Hellos gets this many.
const MAX_PENDING_HELLOS: u32 = 16;
/// Frame copies per tick at most: the Hellos and the state frame, each maybe duplicated.
pub const MAX_FRAMES_PER_TICK: usize = 2 * (MAX_HELLOS_PER_TICK + 1);
const OUT_CAPACITY: usize = MAX_GARBAGE + MAX_FRAMES_PER_TICK * MAX_FRAME;

/// Random streams of one seed.
const SENSOR_STREAM: u64 = 1;
const FAULT_STREAM: u64 = 2;

/// Something the receive side hands to the board between ticks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Inbound {
    /// A valid frame from the host with its sequence number.
    Frame { frame: Frame, seq: u32 },
    /// The latest counters of the receiver's decoder (command decode errors etc.).
    RxStats(DecoderStats),
}

/// What happened in a tick that the shell may want to log.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TickEvents {
    /// The watchdog timeout latched.
    pub watchdog_tripped: bool,
    /// A CLEAR_TIMEOUT|ARM command cleared a latched timeout.
    pub watchdog_cleared: bool,
    /// Drivers enabled after this tick's commands.
    pub armed: bool,
    /// Host Hellos received.
    pub hellos_received: u32,
    /// The last refused host Hello of the tick.
    pub hello_mismatch: Option<HelloMismatch>,
    /// The stall sent nothing this tick.
    pub stalled: bool,
}

/// The output of one tick; borrows the board's buffers until the next tick.
#[derive(Debug, Clone, Copy)]
pub struct Tick<'a> {
    /// Board time of the tick, µs.
    pub board_time_us: u64,
    /// Bytes to write to the link, in order: a garbage burst (if any), then the frames.
    pub bytes: &'a [u8],
    /// Every frame copy tried, in order, with its place in `bytes`.
    pub frames: &'a [SentFrame],
    pub events: TickEvents,
}

/// The simulated board; see the [module docs](self).
#[derive(Debug, Clone)]
pub struct Board {
    map: HardwareMap,
    /// How the channels are actually wired (the map's way unless a scenario says otherwise).
    wiring: Wiring,
    physics: Physics,
    sensors: Sensors,
    faults: Faults,
    watchdog: Watchdog,
    hello: Hello,
    seed: u64,
    supply_v0: f64,
    sag_v_per_s: f64,
    delay_ms: f64,
    /// PWM of the last command, model order, clamped to ±1.
    command_pwm: [f64; 8],
    /// PWM applied in the last tick (zero unless armed).
    applied_pwm: [f64; 8],
    last_command_seq: u32,
    pending_hellos: u32,
    seq: u32,
    counters: BoardCounters,
    state: State,
    out: [u8; OUT_CAPACITY],
    out_len: usize,
    sent: [SentFrame; MAX_FRAMES_PER_TICK],
    sent_len: usize,
    events: TickEvents,
}

impl Board {
    /// A board simulating `robot` (truth = its parameters scaled by `config.truth`), legs at
    /// rest at `config.initial_pose`, no command yet, owing the host its start-up Hello.
    pub fn new(robot: &RobotConfig, config: &BoardConfig) -> Result<Self, BoardError> {
        config.validate()?;
        let map = HardwareMap::new(&robot.motor_map).map_err(|(key, value, allowed)| {
            BoardError::HardwareMap(format!("{key} = {value} (allowed: {allowed})"))
        })?;
        let (physics, truth, delay_ms) = match &config.world {
            None => {
                let truth = config.truth.apply(&robot.leg_params());
                let theta = initial_theta(&truth, &config.initial_pose)?;
                let delay_ms = config.truth.delay_ms.unwrap_or(robot.actuation.delay_ms);
                let legs = Legs::new(
                    truth,
                    theta,
                    delay_ms * 1e-3,
                    TICK_US as f64 * 1e-6,
                    config.substeps,
                )?;
                (Physics::FreeAir(Box::new(legs)), truth, delay_ms)
            }
            Some(scenario) => {
                let world = proprio_sim::World::new(scenario, robot)
                    .map_err(|e| BoardError::World(e.to_string()))?;
                let truth = *world.params();
                (Physics::World(Box::new(world)), truth, scenario.truth_delay_s(robot) * 1e3)
            }
        };
        let wiring = Wiring::from_spec(&config.wiring)?;
        let hello =
            Hello { version: config.protocol_version, ..Hello::new(Role::Board, config.board_id) };
        Ok(Self {
            map,
            wiring,
            physics,
            sensors: Sensors::new(
                config.sensors,
                map,
                wiring,
                truth.g,
                Rng::new(config.seed, SENSOR_STREAM),
            ),
            faults: Faults::new(config.faults, Rng::new(config.seed, FAULT_STREAM)),
            watchdog: Watchdog::new(config.board_timeout_ms),
            hello,
            seed: config.seed,
            supply_v0: config.supply_v.unwrap_or(robot.supply.nominal_voltage),
            sag_v_per_s: config.sag_v_per_s,
            delay_ms,
            command_pwm: [0.0; 8],
            applied_pwm: [0.0; 8],
            last_command_seq: 0,
            pending_hellos: 1,
            seq: 0,
            counters: BoardCounters::default(),
            state: State::default(),
            out: [0; OUT_CAPACITY],
            out_len: 0,
            sent: [EMPTY_SENT; MAX_FRAMES_PER_TICK],
            sent_len: 0,
            events: TickEvents::default(),
        })
    }

    /// Advances 1 ms: applies `inbound` (everything received since the last tick, in order),
    /// then runs the tick described in the [module docs](self).
    pub fn tick(&mut self, inbound: impl IntoIterator<Item = Inbound>) -> Tick<'_> {
        self.events = TickEvents::default();
        self.out_len = 0;
        self.sent_len = 0;
        for msg in inbound {
            self.receive(msg);
        }
        let wd = self.watchdog.tick();
        if wd.tripped {
            self.counters.watchdog_trips += 1;
            self.counters.watchdog_trips_armed += u64::from(self.counters.armed_ticks > 0);
        }
        if wd.cleared {
            self.counters.watchdog_clears += 1;
        }
        self.events.watchdog_tripped = wd.tripped;
        self.events.watchdog_cleared = wd.cleared;
        self.events.armed = self.watchdog.armed();
        self.counters.armed_ticks += u64::from(self.events.armed);

        let time_us = self.board_time_us();
        let supply_v = self.supply_v_at(time_us);
        self.applied_pwm = if self.watchdog.armed() { self.command_pwm } else { [0.0; 8] };

        if self.faults.stalled(time_us / 1000) {
            self.counters.stall_ticks += 1;
            self.events.stalled = true;
        } else {
            self.send(time_us, supply_v);
        }

        let pwm = self.applied_pwm;
        self.physics.advance(&pwm, supply_v);
        self.counters.ticks += 1;
        Tick {
            board_time_us: time_us,
            bytes: &self.out[..self.out_len],
            frames: &self.sent[..self.sent_len],
            events: self.events,
        }
    }

    fn receive(&mut self, msg: Inbound) {
        match msg {
            Inbound::Frame { frame: Frame::Command(cmd), seq } => {
                self.counters.commands_ok += 1;
                self.watchdog.command(cmd.flags);
                // The board speaks raw channels; the legs are simulated in model order. The
                // wiring sits between: what reaches a channel's motor may be another
                // channel's duty cycle, inverted or nothing.
                let model = self.map.pwm_to_model(&self.wiring.pwm(&cmd.duty()));
                self.command_pwm = model.map(|x| clamp_pwm(x, 1.0));
                self.last_command_seq = seq;
            }
            Inbound::Frame { frame: Frame::Hello(hello), .. } if hello.role == Role::Host => {
                self.counters.hellos_received += 1;
                self.events.hellos_received += 1;
                if let Err(mismatch) = hello.check_peer(Role::Host) {
                    // Answered all the same: the host needs the board's version to explain
                    // its refusal.
                    self.counters.hello_mismatches += 1;
                    self.events.hello_mismatch = Some(mismatch);
                }
                self.pending_hellos = (self.pending_hellos + 1).min(MAX_PENDING_HELLOS);
            }
            Inbound::Frame { .. } => self.counters.unexpected_frames += 1,
            Inbound::RxStats(stats) => self.counters.rx = stats.into(),
        }
    }

    /// Builds this tick's bytes: maybe garbage, the owed Hellos, the state frame.
    fn send(&mut self, time_us: u64, supply_v: f64) {
        let garbage = self.faults.garbage(&mut self.out[self.out_len..]);
        if garbage > 0 {
            self.counters.garbage_bursts += 1;
            self.counters.garbage_bytes += garbage as u64;
            self.counters.bytes_out += garbage as u64;
            self.out_len += garbage;
        }
        for _ in 0..MAX_HELLOS_PER_TICK {
            if self.pending_hellos == 0 {
                break;
            }
            self.pending_hellos -= 1;
            self.counters.hello_frames += 1;
            self.emit(&Frame::Hello(self.hello), time_us, [0; 8]);
        }
        let mut state = State {
            board_time_us: time_us,
            last_command_seq: self.last_command_seq,
            ..State::default()
        };
        self.sensors.measure(&self.physics.states(), supply_v, &mut state);
        if let Some(world) = self.physics.world() {
            // The body moves: the world's IMU replaces the level, still one of free air.
            let imu = world.output().imu;
            state.set_imu_orientation_rad(&[0.0, imu.pitch, 0.0]);
            state.set_imu_rate_rad_s(&[0.0, imu.pitch_rate, 0.0]);
            state.set_imu_accel_m_s2(&[imu.accel_x, 0.0, imu.accel_z]);
        }
        state.status = self.watchdog.status();
        self.state = state;
        self.counters.state_frames += 1;
        self.emit(&Frame::State(state), time_us, state.position_urad);
    }

    /// Gives `frame` the next sequence number and puts it through drop, duplicate and
    /// corruption into the output.
    fn emit(&mut self, frame: &Frame, time_us: u64, position_urad: [i32; 8]) {
        let seq = self.seq;
        self.seq = self.seq.wrapping_add(1);
        let mut clean = [0u8; MAX_FRAME];
        let n = encode(frame, seq, &mut clean).expect("MAX_FRAME holds every frame");
        let mut record = SentFrame {
            seq,
            board_time_us: time_us,
            kind: frame.kind(),
            corrupted: false,
            dropped: false,
            position_urad,
            offset: self.out_len,
            len: 0,
        };
        if self.faults.drop_frame() {
            self.counters.frames_dropped += 1;
            record.dropped = true;
            self.record(record);
            return;
        }
        self.counters.frames_sent += 1;
        let copies = if self.faults.duplicate_frame() {
            self.counters.frames_duplicated += 1;
            2
        } else {
            1
        };
        for _ in 0..copies {
            let start = self.out_len;
            let copy = &mut self.out[start..start + n];
            copy.copy_from_slice(&clean[..n]);
            let flipped = self.faults.corrupt(copy);
            self.counters.bytes_corrupted += flipped as u64;
            if flipped > 0 {
                self.counters.frames_corrupted += 1;
            }
            self.out_len += n;
            self.counters.bytes_out += n as u64;
            self.record(SentFrame { corrupted: flipped > 0, offset: start, len: n, ..record });
        }
    }

    fn record(&mut self, frame: SentFrame) {
        // Capacity is MAX_FRAMES_PER_TICK by construction of `send`.
        self.sent[self.sent_len] = frame;
        self.sent_len += 1;
    }

    fn supply_v_at(&self, time_us: u64) -> f64 {
        (self.supply_v0 - self.sag_v_per_s * time_us as f64 * 1e-6).max(0.0)
    }

    /// Board time of the next tick, µs.
    pub fn board_time_us(&self) -> u64 {
        self.counters.ticks * TICK_US
    }

    /// The counters so far.
    pub fn counters(&self) -> &BoardCounters {
        &self.counters
    }

    /// Counts ticks the shell ran late (more than a tick behind the deadline).
    pub fn note_late_ticks(&mut self, n: u64) {
        self.counters.late_ticks += n;
    }

    /// The shell's host-pacing counters so far, for the report.
    pub fn note_pacing(&mut self, counters: crate::PaceCounters) {
        self.counters.host_pacing = counters;
    }

    /// True state of `leg`, model angles, at the current board time.
    pub fn truth_state(&self, leg: usize) -> LegState {
        self.physics.states()[leg]
    }

    /// The truth parameters simulated.
    pub fn truth_params(&self) -> &LegParams {
        self.physics.params()
    }

    /// The truth actuation delay, ms.
    pub fn truth_delay_ms(&self) -> f64 {
        self.delay_ms
    }

    /// PWM acting on `leg`'s motors now (after the delay), model order.
    pub fn acting_pwm(&self, leg: usize) -> Vec2 {
        self.physics.acting_pwm(leg)
    }

    /// PWM the last tick applied (before the delay; zero unless armed), model order.
    pub fn applied_pwm(&self) -> [f64; 8] {
        self.applied_pwm
    }

    /// The last state frame built, as the sensors produced it (before any corruption).
    pub fn last_state(&self) -> &State {
        &self.state
    }

    /// Current status bits.
    pub fn status(&self) -> Status {
        self.watchdog.status()
    }

    /// The simulated world, when the board runs a scenario.
    pub fn world(&self) -> Option<&proprio_sim::World> {
        self.physics.world()
    }

    /// The Hello this board sends.
    pub fn hello(&self) -> Hello {
        self.hello
    }

    /// The robot's motor mapping the board uses.
    pub fn hardware_map(&self) -> &HardwareMap {
        &self.map
    }

    /// Supply voltage now, V.
    pub fn supply_v(&self) -> f64 {
        self.supply_v_at(self.board_time_us())
    }

    /// The exit report, with the shell's link counters.
    pub fn report(&self, link: LinkCounters) -> Report {
        Report {
            seed: self.seed,
            board_id: self.hello.board_id,
            board_time_s: self.board_time_us() as f64 * 1e-6,
            truth: TruthParams::new(
                self.physics.params(),
                self.delay_ms,
                self.supply_v0,
                self.sag_v_per_s,
            ),
            board: self.counters,
            link,
            world: self.physics.world().map(|w| WorldRecord {
                stairs_climbed: w.stairs_climbed(),
                fell: w.fell(),
                events: w.events().to_vec(),
            }),
            loop_timing: None,
        }
    }
}

const EMPTY_SENT: SentFrame = SentFrame {
    seq: 0,
    board_time_us: 0,
    kind: Kind::State,
    corrupted: false,
    dropped: false,
    position_urad: [0; 8],
    offset: 0,
    len: 0,
};

fn initial_theta(p: &LegParams, pose: &InitialPose) -> Result<[Vec2; 4], BoardError> {
    match pose {
        InitialPose::Theta(theta) => {
            for (leg, t) in theta.iter().enumerate() {
                if !(t.x.is_finite() && t.y.is_finite()) {
                    return Err(out_of_range(
                        &format!("initial_pose.theta[{leg}]"),
                        format!("({}, {})", t.x, t.y),
                        "finite angles",
                    ));
                }
            }
            Ok(*theta)
        }
        InitialPose::Toe(toes) => {
            let mut theta = [Vec2::zeros(); 4];
            for (leg, toe) in toes.iter().enumerate() {
                theta[leg] = inverse_kinematics(p, *toe).map_err(|e| {
                    out_of_range(
                        &format!("initial_pose.toe[{leg}]"),
                        format!("({}, {})", toe.x, toe.y),
                        e.to_string(),
                    )
                })?;
            }
            Ok(theta)
        }
    }
}
