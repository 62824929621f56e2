//! What commands the robot in the harness: the services' pure step functions behind one
//! trait, called once per state sample on the harness's thread.

use proprio_bus::{set_leg_pair, Command, LinkHealth, State};
use proprio_model::motor::{pd, PdGains};
use proprio_model::{inverse_kinematics, IkError, LegParams, Vec2};

/// A controller: one bus `State` in, one bus `Command` out, no I/O, no clock (`now_ns` is the
/// simulated time), no allocation.
pub trait Controller {
    fn step(&mut self, state: &State, now_ns: u64) -> Command;

    /// The gateway core's link health, every [`HEALTH_PERIOD_TICKS`](crate::HEALTH_PERIOD_TICKS)
    /// ticks after that tick's [`step`](Self::step), as the gateway publishes it to the
    /// processes. Ignored unless the controller follows something the link measures (the
    /// [`Runtime`](crate::Runtime)'s observer takes the link's lag from it); a controller that
    /// wraps another hands it on.
    fn link_health(&mut self, _health: &LinkHealth) {}
}

/// Holds every leg's toe at one point of its leg frame with PD (paper eq. 5): the robot
/// stands. It re-arms the board until the board reports itself armed.
#[derive(Debug, Clone)]
pub struct StandingPd {
    target: Vec2,
    gains: PdGains,
    seq: u64,
    armed_seen: bool,
}

impl StandingPd {
    pub fn new(p: &LegParams, toe: Vec2, gains: PdGains) -> Result<Self, IkError> {
        Ok(Self { target: inverse_kinematics(p, toe)?, gains, seq: 0, armed_seen: false })
    }
}

impl Controller for StandingPd {
    fn step(&mut self, s: &State, now_ns: u64) -> Command {
        if proprio_wire::Status(s.board_status).driving() {
            self.armed_seen = true;
        }
        let mut pwm = [0.0; 8];
        for leg in 0..4 {
            let th = Vec2::from(s.leg(leg).theta);
            let dth = Vec2::from(s.leg(leg).dtheta);
            let out = pd(self.gains, self.target, th, dth);
            set_leg_pair(&mut pwm, leg, out.into());
        }
        self.seq += 1;
        Command {
            seq: self.seq,
            pwm,
            arm: 1,
            rearm: u8::from(!self.armed_seen),
            state_seq: s.seq,
            computed_ns: now_ns,
        }
    }
}
