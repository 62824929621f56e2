//! Scoring a run against the world's truth: each stair and obstacle detection matched to the
//! first contact it followed, the contacts never detected, and the run's outcome.
//!
//! A detection on leg `l` at `t` is matched to the latest first contact of toe `l` with a
//! stair (its riser or nosing) or an obstacle in `[t − MATCH_WINDOW_S, t]`; without one it is
//! false. A contact that no detection was matched to is missed. The window is the longest
//! latency the climb is known to need: a riser met early in a swing may be detected only when
//! the next expected flight has been checked, about one gait cycle later.

use proprio_bus::{Detection, DetectionKind};
use proprio_sim::{ContactKind, Event, Fall, FallReason, TruthEvent};
use serde::{Deserialize, Serialize};

/// How long after a contact a detection still counts as its detection, s.
pub const MATCH_WINDOW_S: f64 = 1.0;

/// What a toe touched, as the score counts it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Feature {
    /// Step `n`: its riser or its nosing, whichever the toe met first.
    Stair(u32),
    /// Obstacle `k` (index in the scenario's list).
    Obstacle(u32),
}

impl Feature {
    fn of(kind: ContactKind) -> Option<Self> {
        match kind {
            ContactKind::Riser(n) | ContactKind::Edge(n) => Some(Self::Stair(n)),
            ContactKind::Obstacle(k) => Some(Self::Obstacle(k)),
            _ => None,
        }
    }
}

/// One first contact of a toe with a stair or an obstacle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Contact {
    pub t: f64,
    pub leg: u8,
    pub feature: Feature,
}

/// The kind of a detection the score counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DetectedAs {
    Stair,
    Obstacle,
}

/// A stair or obstacle detection and the contact it followed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Matched {
    pub t: f64,
    pub leg: u8,
    pub kind: DetectedAs,
    /// The contact it is matched to; `None`: a false detection.
    pub contact: Option<Contact>,
    /// `t − contact.t`, ms.
    pub latency_ms: Option<f64>,
}

/// Why a run fell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FallCause {
    /// Pitched beyond 60°.
    Pitch,
    /// The body landed on a stair's nosing.
    BodyOnNosing,
    /// The body landed on an obstacle.
    BodyOnObstacle,
    /// The body touched a riser, tread, the landing or the floor.
    BodyOnStairs,
}

impl FallCause {
    pub fn of(reason: FallReason) -> Self {
        match reason {
            FallReason::Pitch { .. } => Self::Pitch,
            FallReason::BodyContact { kind: ContactKind::Edge(_) } => Self::BodyOnNosing,
            FallReason::BodyContact { kind: ContactKind::Obstacle(_) } => Self::BodyOnObstacle,
            FallReason::BodyContact { .. } => Self::BodyOnStairs,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Pitch => "pitch",
            Self::BodyOnNosing => "body on a nosing",
            Self::BodyOnObstacle => "body on an obstacle",
            Self::BodyOnStairs => "body on the stairs",
        }
    }
}

/// How a case ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// A front and a rear foot on the landing (stair cases).
    ReachedTop,
    /// Fell (see the row's fall cause).
    Fell,
    /// Stood in front of a step it judged out of reach, without falling (stair cases).
    Refused,
    /// Neither by the end of the case's duration (stair cases).
    Stuck,
    /// Trotted the whole duration without falling (flat cases).
    Trotted,
    /// The case could not run (see the row's error).
    Error,
}

impl Outcome {
    pub fn name(self) -> &'static str {
        match self {
            Self::ReachedTop => "reached top",
            Self::Fell => "fell",
            Self::Refused => "refused",
            Self::Stuck => "stuck",
            Self::Trotted => "trotted",
            Self::Error => "error",
        }
    }
}

/// The first contacts of `events` with stairs and obstacles, in time order (a toe meeting
/// riser n and then nosing n counts once, at the first).
pub fn contacts(events: &[TruthEvent]) -> Vec<Contact> {
    let mut out: Vec<Contact> = Vec::new();
    for e in events {
        if let Event::ToeFirstContact { leg, kind } = e.event {
            if let Some(feature) = Feature::of(kind) {
                if !out.iter().any(|c| c.leg == leg && c.feature == feature) {
                    out.push(Contact { t: e.time_s, leg, feature });
                }
            }
        }
    }
    out
}

/// Each stair and obstacle detection matched to a contact (touchdowns are left out), and
/// the contacts none was matched to.
pub fn match_detections(
    detections: &[Detection],
    contacts: &[Contact],
) -> (Vec<Matched>, Vec<Contact>) {
    let mut hit = vec![false; contacts.len()];
    let mut matched = Vec::new();
    for d in detections {
        let kind = match d.kind() {
            Some(DetectionKind::Stair) => DetectedAs::Stair,
            Some(DetectionKind::Obstacle) => DetectedAs::Obstacle,
            _ => continue,
        };
        let found = contacts
            .iter()
            .enumerate()
            .filter(|(_, c)| c.leg == d.leg && c.t <= d.t_s && d.t_s - c.t <= MATCH_WINDOW_S)
            .max_by(|a, b| a.1.t.total_cmp(&b.1.t));
        if let Some((i, _)) = found {
            hit[i] = true;
        }
        let contact = found.map(|(_, c)| *c);
        matched.push(Matched {
            t: d.t_s,
            leg: d.leg,
            kind,
            contact,
            latency_ms: contact.map(|c| (d.t_s - c.t) * 1e3),
        });
    }
    let missed = contacts.iter().zip(&hit).filter(|(_, h)| !**h).map(|(c, _)| *c).collect();
    (matched, missed)
}

/// The fall's cause and time, if the run fell.
pub fn fall(f: Option<Fall>) -> Option<(FallCause, f64)> {
    f.map(|f| (FallCause::of(f.reason), f.time_s))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn det(t_s: f64, leg: u8, kind: DetectionKind) -> Detection {
        Detection { t_s, leg, kind: kind as u8, ..Detection::default() }
    }

    fn toe(time_s: f64, leg: u8, kind: ContactKind) -> TruthEvent {
        TruthEvent { time_s, event: Event::ToeFirstContact { leg, kind } }
    }

    #[test]
    fn a_detection_is_matched_to_the_latest_contact_of_its_leg_within_the_window() {
        let events = [
            toe(1.0, 0, ContactKind::Riser(1)),
            toe(1.005, 0, ContactKind::Edge(1)),
            toe(1.2, 1, ContactKind::Riser(1)),
            toe(2.0, 0, ContactKind::Tread(1)),
            toe(3.0, 0, ContactKind::Obstacle(0)),
        ];
        let c = contacts(&events);
        assert_eq!(c.len(), 3, "riser and nosing of step 1 count once; a tread is no contact");
        let d = [
            det(1.011, 0, DetectionKind::Stair),
            det(1.5, 2, DetectionKind::Stair),
            det(3.004, 0, DetectionKind::Obstacle),
            det(3.1, 0, DetectionKind::Touchdown),
            det(5.0, 0, DetectionKind::Stair),
        ];
        let (m, missed) = match_detections(&d, &c);
        assert_eq!(m.len(), 4, "touchdowns are not scored");
        assert_eq!(m[0].contact.map(|c| c.feature), Some(Feature::Stair(1)));
        assert!((m[0].latency_ms.unwrap() - 11.0).abs() < 1e-9);
        assert_eq!(m[1].contact, None, "no contact of leg 2: false");
        assert_eq!(m[2].contact.map(|c| c.feature), Some(Feature::Obstacle(0)));
        assert_eq!(m[3].contact, None, "2 s after the obstacle: outside the window");
        assert_eq!(missed, [c[1]], "leg 1's riser was never detected");
    }

    #[test]
    fn fall_causes_name_what_the_body_met() {
        let of = |kind| FallCause::of(FallReason::BodyContact { kind });
        assert_eq!(of(ContactKind::Edge(3)), FallCause::BodyOnNosing);
        assert_eq!(of(ContactKind::Obstacle(0)), FallCause::BodyOnObstacle);
        assert_eq!(of(ContactKind::Tread(2)), FallCause::BodyOnStairs);
        assert_eq!(FallCause::of(FallReason::Pitch { pitch: 1.1 }), FallCause::Pitch);
    }
}
