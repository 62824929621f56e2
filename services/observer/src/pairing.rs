//! What the observer is given with each state: the command computed from it, the behavior
//! status that went with that command, and the PWM the board actually applies. Pure (no bus,
//! no clock, no allocation), so that the observer process ([`crate::app`]) and the in-process
//! runtime (`tools/lockstep`) feed [`Observer::step`](crate::Observer::step) the same inputs.
//!
//! # Pairing state, command and status
//! A command source publishes, for each state it computes from, its [`BehaviorStatus`] and then
//! its [`Command`], with `status.seq == command.seq` (as `proprio trot`, the behavior and the
//! lockstep crate's `TrotSchedule` do): the status that goes with a state is the one with the
//! seq of the command whose `state_seq` is the state's. A status with another seq falls back to
//! the newest one (a source that does not number them alike). When no command was computed
//! from a state (the source skipped it, or was too slow), the newest command is used and the
//! newest status *without its gait* — its phases belong to another sample, and offline
//! residuals at the wrong phase would look like a stair — so that sample has online residuals
//! but no offline ones and no schedule-based detections. Before the first command the PWM is
//! zero; before the first status the robot is taken as standing.
//!
//! # Board off
//! While the board reports its motors off (not armed, or its watchdog latched, in
//! `State::board_status`: [`Status::driving`]) the observer is given zero PWM, which is what
//! the board applies, and the status without its gait: the legs follow no schedule then.

use proprio_bus::{BehaviorStatus, Command, GaitId, State, NUM_MOTORS};
use proprio_wire::Status;

/// Commands and statuses remembered for pairing with their state.
pub const HISTORY: usize = 16;

/// The samples of a topic seen most recently, to find the one that goes with a state.
#[derive(Debug, Clone)]
struct History<T: Copy> {
    ring: [T; HISTORY],
    len: usize,
    next: usize,
    newest: Option<T>,
}

impl<T: Copy + Default> History<T> {
    fn new() -> Self {
        Self { ring: [T::default(); HISTORY], len: 0, next: 0, newest: None }
    }

    fn push(&mut self, c: T) {
        self.ring[self.next] = c;
        self.next = (self.next + 1) % HISTORY;
        self.len = (self.len + 1).min(HISTORY);
        self.newest = Some(c);
    }

    fn find(&self, mut pred: impl FnMut(&T) -> bool) -> Option<T> {
        self.ring[..self.len].iter().copied().find(|c| pred(c))
    }
}

/// Where a state's command came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommandMatch {
    /// The command computed from this state.
    Matched,
    /// None was (yet): the newest command.
    Newest,
    /// No command at all yet: zero PWM.
    None,
}

/// Where a state's status came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StatusMatch {
    /// The status published with the state's command.
    Paired,
    /// Another one (the newest; without its gait if the state had no command of its own).
    Unpaired,
    /// No status at all yet: standing.
    None,
}

/// Whether the command for a state is known yet (see [`Pairing::lookup`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Lookup {
    /// The command computed from the state.
    Found(Command),
    /// A command computed from a later state arrived: the state's own will not come.
    Passed,
    /// Neither yet: it may still come.
    Pending,
}

/// The observer's inputs for one state and how they were found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inputs {
    /// The PWM the observer is given, model frame.
    pub pwm: [f64; NUM_MOTORS],
    /// The behavior's status for this state.
    pub status: BehaviorStatus,
    pub command: CommandMatch,
    pub status_match: StatusMatch,
    /// The board reported its motors off: zero PWM and no gait.
    pub board_off: bool,
}

/// The board-off rule alone: `pwm` and `status` as the board turns them — zero PWM and no gait
/// while `state` reports the motors off (see the module docs). Returns whether they were off.
pub fn as_board_applies(
    state: &State,
    pwm: [f64; NUM_MOTORS],
    status: BehaviorStatus,
) -> ([f64; NUM_MOTORS], BehaviorStatus, bool) {
    if Status(state.board_status).driving() {
        (pwm, status, false)
    } else {
        ([0.0; NUM_MOTORS], BehaviorStatus { gait: GaitId::None.code(), ..status }, true)
    }
}

/// The commands and statuses seen lately, paired with each state (see the module docs).
#[derive(Debug, Clone)]
pub struct Pairing {
    commands: History<Command>,
    statuses: History<BehaviorStatus>,
}

impl Default for Pairing {
    fn default() -> Self {
        Self::new()
    }
}

impl Pairing {
    pub fn new() -> Self {
        Self { commands: History::new(), statuses: History::new() }
    }

    /// A command as it arrives (remembered: the last [`HISTORY`]).
    pub fn push_command(&mut self, c: Command) {
        self.commands.push(c);
    }

    /// A status as it arrives (remembered: the last [`HISTORY`]).
    pub fn push_status(&mut self, s: BehaviorStatus) {
        self.statuses.push(s);
    }

    /// The newest command seen.
    pub fn newest_command(&self) -> Option<Command> {
        self.commands.newest
    }

    /// Whether the command computed from `state` is here, will not come, or may still come.
    pub fn lookup(&self, state: &State) -> Lookup {
        if let Some(c) = self.commands.find(|c| c.state_seq == state.seq) {
            Lookup::Found(c)
        } else if self.commands.newest.is_some_and(|c| c.state_seq > state.seq) {
            Lookup::Passed
        } else {
            Lookup::Pending
        }
    }

    /// The observer's inputs for `state`, whose own command is `command` if it came (from
    /// [`lookup`](Self::lookup), or computed in the same thread); push the status published
    /// with it first.
    pub fn inputs(&self, state: &State, command: Option<Command>) -> Inputs {
        let (status, status_match) = match (command, self.statuses.newest) {
            (_, None) => (BehaviorStatus::default(), StatusMatch::None),
            (Some(c), Some(newest)) => match self.statuses.find(|b| b.seq == c.seq) {
                Some(b) => (b, StatusMatch::Paired),
                None => (newest, StatusMatch::Unpaired),
            },
            (None, Some(newest)) => {
                (BehaviorStatus { gait: GaitId::None.code(), ..newest }, StatusMatch::Unpaired)
            }
        };
        let (pwm, command_match) = match (command, self.commands.newest) {
            (Some(c), _) => (c.pwm, CommandMatch::Matched),
            (None, Some(c)) => (c.pwm, CommandMatch::Newest),
            (None, None) => ([0.0; NUM_MOTORS], CommandMatch::None),
        };
        let (pwm, status, board_off) = as_board_applies(state, pwm, status);
        Inputs { pwm, status, command: command_match, status_match, board_off }
    }

    /// In one thread, where the command and its status were just computed from `state`:
    /// remembers both and returns the observer's inputs (the pairing of [`inputs`](Self::inputs)
    /// and the board-off rule, as the observer process applies them).
    pub fn computed(&mut self, state: &State, command: Command, status: BehaviorStatus) -> Inputs {
        self.push_status(status);
        self.push_command(command);
        self.inputs(state, Some(command))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proprio_bus::Mode;

    fn state(seq: u64, board: Status) -> State {
        State { seq, board_status: board.0, ..State::default() }
    }

    fn command(seq: u64, state_seq: u64) -> Command {
        Command { seq, state_seq, pwm: [0.25; NUM_MOTORS], arm: 1, ..Command::default() }
    }

    fn status(seq: u64) -> BehaviorStatus {
        BehaviorStatus {
            seq,
            gait: GaitId::GroundTrot.code(),
            mode: Mode::Trot.code(),
            ..BehaviorStatus::default()
        }
    }

    #[test]
    fn history_keeps_the_newest_and_finds_within_its_length() {
        let mut h = History::<Command>::new();
        assert!(h.newest.is_none() && h.find(|_| true).is_none());
        for k in 0..40u64 {
            h.push(Command { seq: k, state_seq: 100 + k, ..Command::default() });
        }
        assert_eq!(h.newest.map(|c| c.seq), Some(39));
        assert_eq!(h.find(|c| c.state_seq == 139).map(|c| c.seq), Some(39));
        assert_eq!(h.find(|c| c.state_seq == 124).map(|c| c.seq), Some(24));
        // Older than the ring: gone.
        assert!(h.find(|c| c.state_seq == 123).is_none());
    }

    #[test]
    fn nothing_yet_is_zero_pwm_and_standing() {
        let p = Pairing::new();
        let s = state(1, Status::ARMED);
        assert_eq!(p.lookup(&s), Lookup::Pending);
        let i = p.inputs(&s, None);
        assert_eq!((i.pwm, i.status), ([0.0; NUM_MOTORS], BehaviorStatus::default()));
        assert_eq!(
            (i.command, i.status_match, i.board_off),
            (CommandMatch::None, StatusMatch::None, false)
        );
    }

    #[test]
    fn a_state_gets_its_command_and_that_commands_status() {
        let mut p = Pairing::new();
        p.push_status(status(7));
        p.push_command(command(7, 40));
        p.push_status(status(8));
        let s = state(40, Status::ARMED);
        let Lookup::Found(c) = p.lookup(&s) else { panic!("not found") };
        let i = p.inputs(&s, Some(c));
        assert_eq!(
            (i.status.seq, i.command, i.status_match),
            (7, CommandMatch::Matched, StatusMatch::Paired)
        );
        assert_eq!((i.pwm, i.status.gait()), ([0.25; NUM_MOTORS], Some(GaitId::GroundTrot)));
        // A later state: its command may still come; one computed after it means it will not.
        assert_eq!(p.lookup(&state(41, Status::ARMED)), Lookup::Pending);
        p.push_command(command(9, 42));
        assert_eq!(p.lookup(&state(41, Status::ARMED)), Lookup::Passed);
        // Without its own command: the newest, and the newest status without its gait.
        let i = p.inputs(&state(41, Status::ARMED), None);
        assert_eq!(
            (i.command, i.status_match, i.status.seq),
            (CommandMatch::Newest, StatusMatch::Unpaired, 8)
        );
        assert_eq!(i.status.gait(), Some(GaitId::None));
    }

    #[test]
    fn a_board_that_is_off_applies_zero_pwm_and_no_gait() {
        for board in
            [Status::NONE, Status::WATCHDOG_TIMEOUT, Status::ARMED | Status::WATCHDOG_TIMEOUT]
        {
            let mut p = Pairing::new();
            let s = state(3, board);
            let i = p.computed(&s, command(1, 3), status(1));
            assert!(i.board_off, "{board:?}");
            assert_eq!((i.pwm, i.status.gait()), ([0.0; NUM_MOTORS], Some(GaitId::None)));
            // The rest of the status is kept (mode, seq).
            assert_eq!((i.status.seq, i.status.mode()), (1, Some(Mode::Trot)));
        }
        let i = Pairing::new().computed(&state(3, Status::ARMED), command(1, 3), status(1));
        assert!(!i.board_off && i.pwm == [0.25; NUM_MOTORS]);
    }
}
