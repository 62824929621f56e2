//! The harness loop itself; see the crate docs for the order of one millisecond.

use crate::controller::Controller;
use proprio_bus::{Command, State};
use proprio_config::RobotConfig;
use proprio_fakeboard::{Board, BoardConfig, BoardError, Inbound as BoardInbound, TICK_US};
use proprio_gateway::{Inbound, Limits, Link};
use proprio_sim::{Scenario, TickOutput, World};
use proprio_wire::{Decoder, MAX_FRAME};

/// Simulated time from the board's tick to the gateway decoding its frame (about the measured
/// pseudo-terminal latency).
pub const FRAME_IN_NS: u64 = 45_000;
/// Simulated time the controller takes.
pub const COMPUTE_NS: u64 = 30_000;
/// Ticks between the link-health readings handed to the controller
/// ([`Controller::link_health`]): the gateway's shipped `bus.health_period_ms`, 100.
pub const HEALTH_PERIOD_TICKS: u64 = 100;

/// How the harness's gateway answers a state: the gateway's answer wait
/// (`bus.answer_wait_us`), which the harness does not sleep through but decides by.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Answering {
    /// With the command computed from the state itself, which the board applies at its next
    /// tick (lag 1): the gateway waited for it. A stalled controller ([`crate::Stalling`])
    /// computes none, and its last command answers, as when the gateway's wait runs out.
    SameCycle,
    /// At once with the newest command, computed from the state before (lag 2): no wait.
    Newest,
}

impl Answering {
    /// What a gateway waiting up to `wait_us` for a state's own command does with a controller
    /// that takes [`COMPUTE_NS`]: same cycle when the wait covers the compute time.
    pub fn for_wait_us(wait_us: f64) -> Self {
        if wait_us * 1e3 >= COMPUTE_NS as f64 {
            Answering::SameCycle
        } else {
            Answering::Newest
        }
    }
}

/// Why a harness could not be built.
#[derive(Debug, thiserror::Error)]
pub enum HarnessError {
    #[error("simulated board: {0}")]
    Board(#[from] BoardError),
    #[error("robot.toml: inconsistent motor_map")]
    HardwareMap,
    #[error("cannot encode a frame: {0}")]
    Encode(proprio_wire::EncodeError),
}

/// What one millisecond produced.
#[derive(Debug, Clone, Copy)]
pub struct Step<'a> {
    /// The state the gateway published this tick, if a valid state frame arrived.
    pub state: Option<State>,
    /// The command the controller computed from it.
    pub command: Option<Command>,
    /// The world's truth for this tick.
    pub truth: &'a TickOutput,
}

/// Board, gateway core and controller in lockstep.
pub struct Harness<C: Controller> {
    board: Board,
    link: Link,
    controller: C,
    /// Frames from the gateway, decoded on the board's side of the "wire".
    to_board: Decoder,
    pending: Vec<BoardInbound>,
    latest: Option<Command>,
    answering: Answering,
    ticks: u64,
    out: [u8; MAX_FRAME],
    wire: Vec<u8>,
}

impl<C: Controller> Harness<C> {
    /// A harness running `scenario` (its `[run] seed` unless `seed` overrides it) for `robot`,
    /// with the gateway's command timeout and PWM cap of `limits`, answering each state with
    /// the command computed from it (the shipped gateway's; [`answering`](Self::answering)
    /// for the other way).
    pub fn new(
        robot: &RobotConfig,
        scenario: &Scenario,
        seed: Option<u64>,
        limits: Limits,
        controller: C,
    ) -> Result<Self, HarnessError> {
        let mut scenario = scenario.clone();
        if let Some(seed) = seed {
            scenario.run.seed = seed;
        }
        let board = Board::new(robot, &BoardConfig::for_scenario(&scenario))?;
        let map = robot.hardware_map().ok_or(HarnessError::HardwareMap)?;
        let mut link = Link::new(map, limits);
        let mut out = [0u8; MAX_FRAME];
        // The gateway's hello reaches the board before its first tick.
        let n = link.hello_frame(&mut out).map_err(HarnessError::Encode)?;
        let mut h = Self {
            board,
            link,
            controller,
            to_board: Decoder::new(),
            pending: Vec::with_capacity(16),
            latest: None,
            answering: Answering::SameCycle,
            ticks: 0,
            out,
            wire: Vec::with_capacity(4 * MAX_FRAME),
        };
        h.deliver(n);
        Ok(h)
    }

    /// The harness answering states as `answering` says.
    pub fn answering(mut self, answering: Answering) -> Self {
        self.answering = answering;
        self
    }

    /// Puts `n` bytes of `self.out` on the wire to the board.
    fn deliver(&mut self, n: usize) {
        let pending = &mut self.pending;
        self.to_board
            .feed(&self.out[..n], |frame, seq| pending.push(BoardInbound::Frame { frame, seq }));
    }

    /// Simulated time now, ns.
    pub fn now_ns(&self) -> u64 {
        self.board.board_time_us() * 1000
    }

    /// Runs one millisecond.
    pub fn step(&mut self) -> Step<'_> {
        let t_ns = self.now_ns();
        let tick = self.board.tick(self.pending.drain(..));
        self.wire.clear();
        self.wire.extend_from_slice(tick.bytes);
        let mut states = [None; 2];
        let mut n_states = 0;
        let wire = std::mem::take(&mut self.wire);
        self.link.feed(&wire, t_ns + FRAME_IN_NS, |_, inbound| {
            if let Inbound::State(s) = inbound {
                // A duplicated frame is dropped by the link; at most a couple per tick.
                if n_states < states.len() {
                    states[n_states] = Some(s);
                    n_states += 1;
                }
            }
        });
        self.wire = wire;
        let mut last_state = None;
        let mut last_command = None;
        for s in states.iter().take(n_states).flatten() {
            let computed_at = t_ns + FRAME_IN_NS + COMPUTE_NS;
            let c = match self.answering {
                // As the gateway with an answer wait: the controller computes from the state,
                // and the state is answered with that command.
                Answering::SameCycle => {
                    let c = self.controller.step(s, computed_at);
                    self.latest = Some(c);
                    self.answer(s, computed_at);
                    c
                }
                // As the gateway without one: answer with the newest command, then the
                // controller computes the next one from the state.
                Answering::Newest => {
                    self.answer(s, t_ns + FRAME_IN_NS);
                    let c = self.controller.step(s, computed_at);
                    self.latest = Some(c);
                    c
                }
            };
            last_state = Some(*s);
            last_command = Some(c);
        }
        self.ticks += 1;
        if self.ticks.is_multiple_of(HEALTH_PERIOD_TICKS) {
            self.controller.link_health(&self.link.health(true));
        }
        let truth = self.world().output();
        Step { state: last_state, command: last_command, truth }
    }

    /// Answers `s` with the newest command at `reply_at` (ns), onto the wire to the board.
    fn answer(&mut self, s: &State, reply_at: u64) {
        if let Ok((n, _)) = self.link.answer(s, self.latest.as_ref(), reply_at, &mut self.out) {
            self.deliver(n);
        }
    }

    /// The world behind the board.
    pub fn world(&self) -> &World {
        self.board.world().expect("the harness always runs a scenario world")
    }

    pub fn board(&self) -> &Board {
        &self.board
    }

    pub fn link(&self) -> &Link {
        &self.link
    }

    pub fn controller(&self) -> &C {
        &self.controller
    }

    pub fn controller_mut(&mut self) -> &mut C {
        &mut self.controller
    }
}

#[allow(dead_code)]
const _: () = assert!(TICK_US == 1000, "the harness assumes a 1 ms board tick");
