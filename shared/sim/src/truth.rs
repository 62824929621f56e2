//! What really happened (docs/model.md §Simulated world; in docs/outputs.md §summary.json): the
//! first contact of each toe with each stair and each obstacle, the body touching the
//! terrain, the stairs climbed and the fall, each with its time, for holding the observer's
//! detections against.
//!
//! Definitions:
//! - a stair n is its riser, its nosing and its tread (the landing is stair `count`); a toe's
//!   first contact with any of them is one event, naming the feature it touched first;
//! - stairs climbed: the highest tread that carries a front foot and a rear foot at the same
//!   time (a foot on the nosing of step n or on an obstacle resting on tread n stands on tread
//!   n), the maximum over the run;
//! - fell: the pitch beyond 60° either way, or the body touching the terrain; the first cause
//!   is kept.
//!
//! Allocation: every event is a first of its kind, so a run has at most
//! `4·(stairs + obstacles) + stairs + 2` of them; the log is reserved for exactly that at
//! start and never grows. Each tick's events are also copied into a fixed-capacity
//! [`TickEvents`] in the tick's output.

use crate::terrain::ContactKind;

/// `f64` whose JSON form writes a non-finite value as `null` and reads `null` back as NaN (a
/// fall is also a NaN pitch).
mod finite {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() {
            s.serialize_f64(*v)
        } else {
            s.serialize_none()
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }
}

/// Pitch beyond which the robot has fallen, rad (60°).
pub const FALL_PITCH: f64 = std::f64::consts::FRAC_PI_3;

/// Why the robot fell. Its text ([`Display`](std::fmt::Display)) is `pitch 1.07 rad` or
/// `body touched the riser 3`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum FallReason {
    /// The pitch went beyond ±60°; the pitch then, rad (NaN when the body's state was lost;
    /// JSON `null`).
    Pitch {
        #[serde(with = "finite")]
        pitch: f64,
    },
    /// The body touched the terrain, at this feature.
    BodyContact { kind: ContactKind },
}

impl std::fmt::Display for FallReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FallReason::Pitch { pitch } => write!(f, "pitch {pitch:.2} rad"),
            FallReason::BodyContact { kind } => write!(f, "body touched the {kind}"),
        }
    }
}

/// One truth event. Its serde form (the truth log, the board's report, recordings) is the
/// externally tagged enum: `{"ToeFirstContact": {"leg": 1, "kind": {"Riser": 1}}}`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Event {
    /// Toe `leg`'s first contact with a stair (`kind` is the riser, nosing, tread or landing it
    /// touched) or with an obstacle.
    ToeFirstContact { leg: u8, kind: ContactKind },
    /// The body's first contact with the terrain.
    BodyContact { kind: ContactKind },
    /// A front and a rear foot stand on tread `tread` (or higher) for the first time.
    StairsClimbed { tread: u32 },
    /// The robot fell.
    Fell { reason: FallReason },
}

/// An event with its simulated time.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TruthEvent {
    /// Simulated time of the substep it happened in, s.
    #[serde(with = "finite")]
    pub time_s: f64,
    pub event: Event,
}

impl TruthEvent {
    /// The leg, for toe events.
    pub fn leg(&self) -> Option<usize> {
        match self.event {
            Event::ToeFirstContact { leg, .. } => Some(leg.into()),
            _ => None,
        }
    }
}

/// The fall, when and why. Its text ([`Display`](std::fmt::Display)) is
/// `pitch 1.07 rad at 12.345 s`, as `summary.json` writes it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Fall {
    #[serde(with = "finite")]
    pub time_s: f64,
    pub reason: FallReason,
}

impl std::fmt::Display for Fall {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} at {:.3} s", self.reason, self.time_s)
    }
}

/// Capacity of one tick's event list. A tick sees a handful of events at most (a toe meets at
/// most three features at once); any beyond are still in the world's full log and counted in
/// [`TickEvents::dropped`].
pub const TICK_EVENTS: usize = 16;

/// The events of one tick, fixed capacity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickEvents {
    items: [TruthEvent; TICK_EVENTS],
    len: usize,
    /// Events of this tick that did not fit (they are in the full log).
    pub dropped: usize,
}

impl Default for TickEvents {
    fn default() -> Self {
        Self {
            items: [TruthEvent { time_s: 0.0, event: Event::StairsClimbed { tread: 0 } };
                TICK_EVENTS],
            len: 0,
            dropped: 0,
        }
    }
}

impl TickEvents {
    pub fn as_slice(&self) -> &[TruthEvent] {
        &self.items[..self.len]
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    fn clear(&mut self) {
        self.len = 0;
        self.dropped = 0;
    }

    fn push(&mut self, e: TruthEvent) {
        if self.len < TICK_EVENTS {
            self.items[self.len] = e;
            self.len += 1;
        } else {
            self.dropped += 1;
        }
    }
}

/// The truth recorder.
#[derive(Debug, Clone)]
pub struct Truth {
    stairs: u32,
    /// The step each obstacle rests on.
    obstacle_step: Vec<u32>,
    /// Per toe, bit n: stair n touched; bit k: obstacle k touched.
    stair_seen: [u64; 4],
    obstacle_seen: [u64; 4],
    body_touched: bool,
    fall: Option<Fall>,
    stairs_climbed: u32,
    log: Vec<TruthEvent>,
    tick: TickEvents,
}

impl Truth {
    /// A recorder for a staircase of `stairs` steps (0: none) and obstacles resting on the
    /// steps `obstacle_step` (0: the floor).
    pub fn new(stairs: u32, obstacle_step: Vec<u32>) -> Self {
        let bound = 4 * (stairs as usize + obstacle_step.len()) + stairs as usize + 2;
        Self {
            stairs,
            obstacle_step,
            stair_seen: [0; 4],
            obstacle_seen: [0; 4],
            body_touched: false,
            fall: None,
            stairs_climbed: 0,
            log: Vec::with_capacity(bound),
            tick: TickEvents::default(),
        }
    }

    fn record(&mut self, time_s: f64, event: Event) {
        let e = TruthEvent { time_s, event };
        // Never beyond the reserved bound (see the module docs): no allocation while running.
        if self.log.len() < self.log.capacity() {
            self.log.push(e);
        }
        self.tick.push(e);
    }

    /// Starts a new tick's event list.
    pub fn begin_tick(&mut self) {
        self.tick.clear();
    }

    /// This tick's events so far.
    pub fn tick_events(&self) -> &TickEvents {
        &self.tick
    }

    /// The stair a kind belongs to.
    pub fn stair_of(&self, kind: ContactKind) -> Option<u32> {
        match kind {
            ContactKind::Riser(n) | ContactKind::Edge(n) | ContactKind::Tread(n) => Some(n),
            ContactKind::Landing => Some(self.stairs),
            _ => None,
        }
    }

    /// The tread a foot touching `kind` stands on, if it stands at all (not on a riser).
    pub fn tread_of(&self, kind: ContactKind) -> Option<u32> {
        match kind {
            ContactKind::Floor => Some(0),
            ContactKind::Edge(n) | ContactKind::Tread(n) => Some(n),
            ContactKind::Landing => Some(self.stairs),
            ContactKind::Obstacle(k) => self.obstacle_step.get(k as usize).copied(),
            ContactKind::Riser(_) | ContactKind::None => None,
        }
    }

    /// Toe `leg` touches `kind` at `time_s`.
    pub fn toe_touch(&mut self, time_s: f64, leg: usize, kind: ContactKind) {
        let first = if let ContactKind::Obstacle(k) = kind {
            let bit = 1u64 << k;
            let first = self.obstacle_seen[leg] & bit == 0;
            self.obstacle_seen[leg] |= bit;
            first
        } else if let Some(n) = self.stair_of(kind) {
            let bit = 1u64 << n;
            let first = self.stair_seen[leg] & bit == 0;
            self.stair_seen[leg] |= bit;
            first
        } else {
            false
        };
        if first {
            self.record(time_s, Event::ToeFirstContact { leg: leg as u8, kind });
        }
    }

    /// The body touches `kind` at `time_s`: a fall.
    pub fn body_touch(&mut self, time_s: f64, kind: ContactKind) {
        if !self.body_touched {
            self.body_touched = true;
            self.record(time_s, Event::BodyContact { kind });
            self.fell(time_s, FallReason::BodyContact { kind });
        }
    }

    /// The body's pitch at `time_s`.
    pub fn pitch(&mut self, time_s: f64, pitch: f64) {
        if pitch.abs() > FALL_PITCH || pitch.is_nan() {
            self.fell(time_s, FallReason::Pitch { pitch });
        }
    }

    fn fell(&mut self, time_s: f64, reason: FallReason) {
        if self.fall.is_none() {
            self.fall = Some(Fall { time_s, reason });
            self.record(time_s, Event::Fell { reason });
        }
    }

    /// The treads the four feet stand on at `time_s` (legs 0, 1 front; 2, 3 rear).
    pub fn stance(&mut self, time_s: f64, tread: [Option<u32>; 4]) {
        let front = tread[0].max(tread[1]);
        let rear = tread[2].max(tread[3]);
        if let (Some(f), Some(r)) = (front, rear) {
            let carried = f.min(r);
            if carried > self.stairs_climbed {
                self.stairs_climbed = carried;
                self.record(time_s, Event::StairsClimbed { tread: carried });
            }
        }
    }

    pub fn stairs_climbed(&self) -> u32 {
        self.stairs_climbed
    }

    pub fn fall(&self) -> Option<Fall> {
        self.fall
    }

    /// Every event so far, in order.
    pub fn events(&self) -> &[TruthEvent] {
        &self.log
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_contacts_once_per_stair_and_obstacle() {
        let mut t = Truth::new(3, vec![2]);
        t.begin_tick();
        t.toe_touch(0.1, 0, ContactKind::Riser(1));
        t.toe_touch(0.2, 0, ContactKind::Tread(1));
        t.toe_touch(0.2, 1, ContactKind::Edge(1));
        t.toe_touch(0.3, 0, ContactKind::Floor);
        t.toe_touch(0.4, 3, ContactKind::Obstacle(0));
        t.toe_touch(0.5, 3, ContactKind::Obstacle(0));
        let legs: Vec<_> = t.events().iter().map(|e| e.leg()).collect();
        assert_eq!(legs, vec![Some(0), Some(1), Some(3)]);
        assert_eq!(t.tick_events().as_slice().len(), 3);
    }

    #[test]
    fn stairs_climbed_needs_front_and_rear() {
        let mut t = Truth::new(3, vec![2]);
        t.stance(0.0, [Some(2), None, None, None]);
        assert_eq!(t.stairs_climbed(), 0);
        t.stance(0.1, [Some(2), Some(1), Some(0), None]);
        assert_eq!(t.stairs_climbed(), 0);
        t.stance(0.2, [Some(2), None, None, t.tread_of(ContactKind::Obstacle(0))]);
        assert_eq!(t.stairs_climbed(), 2);
        t.stance(0.3, [Some(1), None, Some(1), None]);
        assert_eq!(t.stairs_climbed(), 2);
        assert_eq!(t.tread_of(ContactKind::Landing), Some(3));
        assert_eq!(t.tread_of(ContactKind::Riser(2)), None);
    }

    #[test]
    fn truth_reads_back_from_its_serde_form_and_reads_in_words() {
        let events = [
            TruthEvent {
                time_s: 1.0,
                event: Event::ToeFirstContact { leg: 1, kind: ContactKind::Riser(1) },
            },
            TruthEvent { time_s: 2.0, event: Event::StairsClimbed { tread: 3 } },
            TruthEvent { time_s: 3.0, event: Event::BodyContact { kind: ContactKind::Edge(2) } },
            TruthEvent {
                time_s: 4.0,
                event: Event::Fell { reason: FallReason::Pitch { pitch: 1.2 } },
            },
            TruthEvent {
                time_s: 5.0,
                event: Event::ToeFirstContact { leg: 0, kind: ContactKind::Landing },
            },
        ];
        for e in events {
            let line = serde_json::to_string(&e).unwrap();
            assert_eq!(serde_json::from_str::<TruthEvent>(&line).unwrap(), e, "{line}");
        }
        // A fall on a lost state (NaN pitch) is written and read back too.
        let lost = TruthEvent {
            time_s: 6.0,
            event: Event::Fell { reason: FallReason::Pitch { pitch: f64::NAN } },
        };
        let line = serde_json::to_string(&lost).unwrap();
        assert_eq!(line, r#"{"time_s":6.0,"event":{"Fell":{"reason":{"Pitch":{"pitch":null}}}}}"#);
        let back: TruthEvent = serde_json::from_str(&line).unwrap();
        assert!(
            matches!(back.event, Event::Fell { reason: FallReason::Pitch { pitch } } if pitch.is_nan())
        );
        assert_eq!(
            serde_json::to_string(&events[0]).unwrap(),
            r#"{"time_s":1.0,"event":{"ToeFirstContact":{"leg":1,"kind":{"Riser":1}}}}"#
        );
        for (kind, words) in [
            (ContactKind::Riser(1), "riser 1"),
            (ContactKind::Edge(2), "edge 2"),
            (ContactKind::Tread(3), "tread 3"),
            (ContactKind::Obstacle(0), "obstacle 0"),
            (ContactKind::Landing, "landing"),
            (ContactKind::Floor, "floor"),
            (ContactKind::None, "none"),
        ] {
            assert_eq!(kind.to_string(), words);
            assert_eq!(words.parse::<ContactKind>(), Ok(kind));
        }
        for bad in ["Riser 1", "riser", "floor 2", "riser x", ""] {
            assert!(bad.parse::<ContactKind>().is_err(), "{bad}");
        }
        let f = Fall { time_s: 4.25, reason: FallReason::Pitch { pitch: 1.1 } };
        assert_eq!(f.to_string(), "pitch 1.10 rad at 4.250 s");
        let f =
            Fall { time_s: 1.0, reason: FallReason::BodyContact { kind: ContactKind::Edge(2) } };
        assert_eq!(f.to_string(), "body touched the edge 2 at 1.000 s");
    }

    #[test]
    fn fall_keeps_the_first_reason() {
        let mut t = Truth::new(0, vec![]);
        t.pitch(1.0, 0.5);
        assert!(t.fall().is_none());
        t.pitch(2.0, -1.1);
        t.body_touch(3.0, ContactKind::Floor);
        let f = t.fall().unwrap();
        assert_eq!(f.time_s, 2.0);
        assert!(matches!(f.reason, FallReason::Pitch { .. }));
        assert_eq!(t.events().len(), 2);
        assert!(t.events().len() <= t.log.capacity());
    }
}
