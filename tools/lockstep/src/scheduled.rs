//! The scheduled trot: until the behavior exists, tests and the harness publish its status
//! from a trot run on a fixed schedule.
//!
//! - [`TrotSchedule`] — the command source: the gait crate's ground trot (or any [`Trot`])
//!   tracked with PD (paper eq. 5) to `target_theta(leg, t)` on each state, with the gains of
//!   `gait.toml`, and the [`BehaviorStatus`] the behavior would publish with it (mode trot,
//!   gait ground trot, gait time, per-leg phase, expected flight and touchdown, targets, gains,
//!   the supply of the state). The gait time is the board time since the first state. One
//!   definition, called by [`ScheduledTrot`] here and by the `proprio trot` process.
//!   [`TrotSchedule::reported_as_bound`] reports the same motion as a bound, for the
//!   observer's obstacle rule.
//! - [`ScheduledTrot`] — a [`Controller`] for the harness: the schedule plus the
//!   [`Observer`] run on every state with the command just computed from it (what the
//!   observer process pairs by `Command::state_seq`), or the one the board takes in
//!   ([`ScheduledTrot::with_command_lag`]), through the observer's own [`Pairing`] (so a board
//!   whose motors are off gives it zero PWM, as in the observer process), its link lag
//!   following the gateway core's measurement ([`Controller::link_health`]). It keeps the
//!   latest [`Residuals`] and every [`Detection`].
//! - [`hold_body_for_free_swing`] — a scenario's body held in the air, so the same trot is a
//!   free swing (the paper's Table II set-up; `free-swing.toml` already holds it).
//!
//! Nothing here allocates per step except [`ScheduledTrot`]'s detection list beyond the
//! capacity reserved at construction ([`DETECTIONS_RESERVED`]), which a sane run never
//! reaches (a run on the simulated clock, where an allocation costs no deadline anyway).

use crate::controller::Controller;
use proprio_bus::{
    set_leg_pair, BehaviorStatus, Command, Detection, GaitId, LinkHealth, Mode, Residuals, State,
};
use proprio_config::RobotConfig;
use proprio_gait::{GaitConfig, GaitError, Leg, Trot, TrotKind};
use proprio_model::motor::pd;
use proprio_model::{LegParams, Vec2};
use proprio_observer::{Observer, ObserverConfig, ObserverError, Pairing};
use proprio_sim::Scenario;
use proprio_wire::Status;

/// Detections [`ScheduledTrot`] makes room for at construction.
pub const DETECTIONS_RESERVED: usize = 4096;

/// Height of the held body in [`hold_body_for_free_swing`], m: the toes (at most 0.3 m below
/// the hips) stay 0.2 m clear of the floor, as in `free-swing.toml`.
pub const FREE_SWING_HEIGHT_M: f64 = 0.5;

/// Holds the body of `scenario` still at its start pose, at least [`FREE_SWING_HEIGHT_M`]
/// high, so that the legs swing freely in the air: the scheduled trot becomes the paper's free
/// swing. Obstacles and stairs stay where they are (an obstacle tall enough still meets a
/// swinging toe).
pub fn hold_body_for_free_swing(scenario: &mut Scenario) {
    scenario.world.fixed_body = true;
    scenario.robot.start_z = scenario.robot.start_z.max(FREE_SWING_HEIGHT_M);
}

/// A trot on a fixed schedule: PD commands and the matching behavior status.
#[derive(Debug, Clone)]
pub struct TrotSchedule {
    trot: Trot,
    params: LegParams,
    gait: GaitId,
    mode: Mode,
    /// Reported as a bound from this gait time on, s (no gait before).
    bound: Option<(Mode, f64)>,
    start_us: Option<u64>,
    seq: u64,
    armed_seen: bool,
}

impl TrotSchedule {
    /// The ground trot of `gait` for the robot of `robot` (its nominal leg, whose inverse
    /// kinematics give the targets), with `gait.toml`'s PD gains.
    pub fn ground(robot: &RobotConfig, gait: &GaitConfig) -> Result<Self, GaitError> {
        let params = robot.leg_params();
        Ok(Self::new(Trot::ground(gait, &params)?, params))
    }

    /// Any trot; `params` give its inverse kinematics (the trot must be reachable for them).
    pub fn new(trot: Trot, params: LegParams) -> Self {
        let (gait, mode) = match trot.kind() {
            TrotKind::Ground => (GaitId::GroundTrot, Mode::Trot),
            TrotKind::Tread => (GaitId::TreadTrot, Mode::TreadTrot),
        };
        Self { trot, params, gait, mode, bound: None, start_us: None, seq: 0, armed_seen: false }
    }

    /// The same motion reported as a bound (`gait` bound, mode `mode`) from gait time
    /// `from_s` on; before it, no gait (mode stand: the legs are getting from rest onto the
    /// motion, which is no bound's swing). The observer then watches each swing with its online
    /// prediction and the obstacle rule, comparing a leg with the other of its front or rear
    /// pair, as it will for the behavior's bounds. The trot's pairs are half a period apart, so
    /// the partner of a swinging leg stands.
    pub fn reported_as_bound(mut self, mode: Mode, from_s: f64) -> Self {
        self.bound = Some((mode, from_s));
        self
    }

    pub fn trot(&self) -> &Trot {
        &self.trot
    }

    /// The gait and mode the status reports at gait time `t`.
    pub fn reported_at(&self, t: f64) -> (GaitId, Mode) {
        match self.bound {
            Some((mode, from_s)) if t >= from_s => (GaitId::Bound, mode),
            Some(_) => (GaitId::None, Mode::Stand),
            None => (self.gait, self.mode),
        }
    }

    /// Gait time of `state`: board time since the first state this schedule saw, s.
    pub fn gait_time_s(&mut self, state: &State) -> f64 {
        let t0 = *self.start_us.get_or_insert(state.board_time_us);
        state.board_time_us.saturating_sub(t0) as f64 * 1e-6
    }

    /// The command computed from `state` at host time `now_ns` and the status that goes with
    /// it, both numbered with the same `seq` (the observer process pairs them by it). The
    /// command arms the drivers and asks the board to clear a latched watchdog timeout until
    /// the board first reports itself armed (as `proprio hold` does).
    pub fn step(&mut self, state: &State, now_ns: u64) -> (Command, BehaviorStatus) {
        let board = Status(state.board_status);
        if board.driving() {
            self.armed_seen = true;
        }
        let t = self.gait_time_s(state);
        let (gait, mode) = self.reported_at(t);
        self.seq += 1;
        let gains = self.trot.gains();
        let mut command = Command {
            seq: self.seq,
            pwm: [0.0; 8],
            arm: 1,
            rearm: u8::from(!self.armed_seen),
            state_seq: state.seq,
            computed_ns: now_ns,
        };
        let mut status = BehaviorStatus {
            seq: self.seq,
            time_ns: now_ns,
            gait_time_s: t,
            kp: gains.kp,
            kd: gains.kd,
            supply_v: state.supply_v,
            mode: mode.code(),
            gait: gait.code(),
            ..BehaviorStatus::default()
        };
        let period = self.trot.period_s();
        let flight = self.trot.flight_window();
        for leg in Leg::ALL {
            let l = leg.index();
            let phase = self.trot.phase(leg, t);
            // The toe targets were checked reachable when the trot was built; were one not, the
            // leg would hold its angles (zero proportional term) rather than fail the loop.
            let motors = state.leg(l);
            let (theta, dtheta) = (Vec2::from(motors.theta), Vec2::from(motors.dtheta));
            let target = self.trot.theta_at_phase(&self.params, phase).unwrap_or(theta);
            let u = pd(gains, target, theta, dtheta);
            set_leg_pair(&mut command.pwm, l, u.into());
            set_leg_pair(&mut status.target_theta, l, target.into());
            status.phase[l] = phase;
            status.in_expected_flight[l] = u8::from(self.trot.in_expected_flight(phase));
            // The current swing's touchdown, or the last one's, kept through the stance (the
            // observer's touchdown window extends past it; before the first swing it lies
            // before the trot started). From the whole cycle number, so that it has the same
            // bits throughout one swing and the stance after it: the observer re-arms its
            // touchdown rule when it changes.
            let cycle = (t / period + leg.trot_offset() - phase).round();
            let swing = if phase < flight.start { cycle - 1.0 } else { cycle };
            status.expect_touchdown_s[l] = (swing + flight.end - leg.trot_offset()) * period;
        }
        (command, status)
    }
}

/// Why a [`ScheduledTrot`] could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScheduledError {
    #[error("gait: {0}")]
    Gait(#[from] GaitError),
    #[error("observer: {0}")]
    Observer(#[from] ObserverError),
}

/// Most ticks [`ScheduledTrot::with_command_lag`] delays the observer's command by.
pub const MAX_COMMAND_LAG: usize = 8;

/// The scheduled trot with the observer watching it: a [`Controller`] for the harness.
///
/// By default the observer is handed, with each state, the command computed from it — what
/// the observer process does (it pairs them by `Command::state_seq`) — so its delay line must
/// stand for the whole loop: the link's lag, the ticks the command takes to reach the board's
/// delay (1 when the gateway answers each state frame with the command computed from it, 2
/// with the newest, the one computed from the previous state; the board applies it at its
/// next tick; measured from the link health as the observer process does), plus the board's
/// own. See [`with_command_lag`](Self::with_command_lag) for the other choice.
#[derive(Debug)]
pub struct ScheduledTrot {
    schedule: TrotSchedule,
    observer: Observer,
    pairing: Pairing,
    /// Commands computed from the last states, newest at `lag_head`.
    lag_ring: [[f64; 8]; MAX_COMMAND_LAG + 1],
    lag_head: usize,
    lag: usize,
    status: BehaviorStatus,
    residuals: Residuals,
    detections: Vec<Detection>,
    published: u64,
    steps: u64,
}

impl ScheduledTrot {
    /// The ground trot of `gait` and an observer built from `robot`, `observer` and `gait`
    /// (this builds the offline references: tens of ms).
    pub fn new(
        robot: &RobotConfig,
        observer: &ObserverConfig,
        gait: &GaitConfig,
    ) -> Result<Self, ScheduledError> {
        let schedule = TrotSchedule::ground(robot, gait)?;
        Ok(Self::with_parts(schedule, Observer::new(robot, observer, gait)?))
    }

    /// A given schedule (e.g. [`TrotSchedule::reported_as_bound`]) and observer.
    pub fn with_parts(schedule: TrotSchedule, observer: Observer) -> Self {
        Self {
            schedule,
            observer,
            pairing: Pairing::new(),
            lag_ring: [[0.0; 8]; MAX_COMMAND_LAG + 1],
            lag_head: 0,
            lag: 0,
            status: BehaviorStatus::default(),
            residuals: Residuals::default(),
            detections: Vec::with_capacity(DETECTIONS_RESERVED),
            published: 0,
            steps: 0,
        }
    }

    /// Hands the observer, with state k, the command computed from state k − `ticks` (zero
    /// PWM before the first), at most [`MAX_COMMAND_LAG`]: with `ticks` the link's lag it is
    /// the command the board takes into its actuation delay at tick k, so that, with the
    /// observer's own link lag 0, robot.toml's delay need only be the board's.
    pub fn with_command_lag(mut self, ticks: usize) -> Self {
        self.lag = ticks.min(MAX_COMMAND_LAG);
        self
    }

    /// The residuals of the last state.
    pub fn residuals(&self) -> &Residuals {
        &self.residuals
    }

    /// The status published with the last command.
    pub fn status(&self) -> &BehaviorStatus {
        &self.status
    }

    /// Every detection so far, in order.
    pub fn detections(&self) -> &[Detection] {
        &self.detections
    }

    /// States seen so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    pub fn observer(&self) -> &Observer {
        &self.observer
    }

    pub fn schedule(&self) -> &TrotSchedule {
        &self.schedule
    }
}

impl Controller for ScheduledTrot {
    fn step(&mut self, state: &State, now_ns: u64) -> Command {
        let (command, status) = self.schedule.step(state, now_ns);
        let n = self.lag_ring.len();
        self.lag_head = (self.lag_head + 1) % n;
        self.lag_ring[self.lag_head] = command.pwm;
        let pwm = self.lag_ring[(self.lag_head + n - self.lag) % n];
        // The lagged PWM with this state's status: the board applies it now (or nothing).
        let inputs = self.pairing.computed(state, Command { pwm, ..command }, status);
        let r = self.observer.step(state, &inputs.pwm, &inputs.status);
        // The observer publishes at most one new detection per sample.
        if r.detections_total > self.published {
            self.published = r.detections_total;
            self.detections.push(r.detection);
        }
        self.residuals = *r;
        self.status = status;
        self.steps += 1;
        command
    }

    fn link_health(&mut self, health: &LinkHealth) {
        // The estimate's lags (1–7 ticks) on robot.toml's delay (≤ 50 ms) fit the observer's
        // delay lines; were one not to, the observer would keep its lag.
        let _ = self.observer.link_health(health);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proprio_bus::leg_pair;
    use std::path::PathBuf;

    fn path(name: &str) -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config").join(name)
    }

    fn configs() -> (RobotConfig, GaitConfig, ObserverConfig) {
        (
            proprio_config::load(path("robot.toml")).unwrap(),
            proprio_config::load(path("gait.toml")).unwrap(),
            proprio_config::load(path("observer.toml")).unwrap(),
        )
    }

    fn state(ms: u64) -> State {
        State {
            seq: 100 + ms,
            board_time_us: 5_000 + ms * 1000,
            supply_v: 16.0,
            ..State::default()
        }
    }

    #[test]
    fn status_follows_the_trot_and_pairs_with_its_command() {
        let (robot, gait, _) = configs();
        let mut s = TrotSchedule::ground(&robot, &gait).unwrap();
        let trot = *s.trot();
        let mut last_td = [f64::NAN; 4];
        let mut td_changes = [0u32; 4];
        for ms in 0..1600 {
            let (c, st) = s.step(&state(ms), 7);
            assert_eq!((c.seq, c.state_seq), (st.seq, 100 + ms));
            assert_eq!((st.gait(), st.mode()), (Some(GaitId::GroundTrot), Some(Mode::Trot)));
            assert!((st.gait_time_s - ms as f64 * 1e-3).abs() < 1e-12);
            assert_eq!((st.kp, st.kd, st.supply_v), (gait.pd.kp, gait.pd.kd, 16.0));
            for leg in Leg::ALL {
                let l = leg.index();
                let t = st.gait_time_s;
                assert_eq!(st.phase[l], trot.phase(leg, t));
                let flying = trot.in_expected_flight(st.phase[l]);
                assert_eq!(st.is_in_expected_flight(l), flying);
                if let Some(td) = trot.expected_touchdown(leg, t) {
                    assert!((st.expect_touchdown_s[l] - td).abs() < 1e-9, "{leg:?} at {t}");
                } else {
                    assert!(st.expect_touchdown_s[l] <= t + 1e-12);
                }
                // One value per swing and the stance after it, bit for bit.
                if st.expect_touchdown_s[l].to_bits() != last_td[l].to_bits() {
                    td_changes[l] += 1;
                    last_td[l] = st.expect_touchdown_s[l];
                }
                let target = trot.target_theta(&robot.leg_params(), leg, t).unwrap();
                assert_eq!(leg_pair(&st.target_theta, l), <[f64; 2]>::from(target));
            }
        }
        // Two periods: FL and RR start in stance (the last touchdown before the start, then
        // swings landing at 0.5 and 1.3 s), FR and RL in a swing (landing at 0.1, 0.9, 1.7 s).
        assert_eq!(td_changes, [3; 4]);
    }

    #[test]
    fn reported_as_bound_after_the_start_and_rearms_until_armed() {
        let (robot, gait, _) = configs();
        let mut s =
            TrotSchedule::ground(&robot, &gait).unwrap().reported_as_bound(Mode::BoundRear, 0.3);
        let (c, st) = s.step(&state(0), 0);
        assert_eq!(
            (st.gait(), st.mode(), c.arm, c.rearm),
            (Some(GaitId::None), Some(Mode::Stand), 1, 1)
        );
        let mut armed = state(300);
        armed.board_status = Status::ARMED.0;
        let (c, st) = s.step(&armed, 0);
        assert_eq!(
            (st.gait(), st.mode(), c.rearm),
            (Some(GaitId::Bound), Some(Mode::BoundRear), 0)
        );
        // Armed once: a later latched timeout is not cleared by this source.
        let mut latched = state(301);
        latched.board_status = Status::WATCHDOG_TIMEOUT.0;
        assert_eq!(s.step(&latched, 0).0.rearm, 0);
    }

    #[test]
    fn scheduled_trot_keeps_residuals_and_can_lag_the_observers_command() {
        let (robot, gait, observer) = configs();
        let mut a = ScheduledTrot::new(&robot, &observer, &gait).unwrap();
        let mut b = ScheduledTrot::new(&robot, &observer, &gait).unwrap().with_command_lag(2);
        let trot = *a.schedule().trot();
        for ms in 0..20 {
            // Legs 10 ms behind the trot: small, changing commands, to a board driving them
            // (a board that is off gives the observer zero PWM, lagged or not).
            let mut s = state(ms);
            s.board_status = Status::ARMED.0;
            for leg in Leg::ALL {
                let t = (ms as f64 - 10.0) * 1e-3;
                let th = trot.target_theta(&robot.leg_params(), leg, t).unwrap();
                set_leg_pair(&mut s.theta, leg.index(), th.into());
            }
            let ca = a.step(&s, 0);
            let cb = b.step(&s, 0);
            assert_eq!(ca.pwm, cb.pwm, "the lag is the observer's input only");
            assert_eq!(a.residuals().seq, s.seq);
            assert_eq!(a.status().seq, ca.seq);
        }
        assert_eq!(a.steps(), 20);
        assert!(a.detections().is_empty() && a.detections.capacity() >= DETECTIONS_RESERVED);
        // The same states, different PWM seen: different predictions.
        assert_ne!(a.residuals().prediction_theta, b.residuals().prediction_theta);
    }

    #[test]
    fn free_swing_holds_the_body_high() {
        let mut s = Scenario::default();
        hold_body_for_free_swing(&mut s);
        assert!(s.world.fixed_body);
        assert_eq!(s.robot.start_z, FREE_SWING_HEIGHT_M);
    }
}
