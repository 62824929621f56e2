//! The four legs and the trot's pairing of them (docs/model.md §Frames and angles).

/// A leg of the robot; the index is the one the bus and the model use (0 FL, 1 FR, 2 RL, 3 RR).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Leg {
    FrontLeft = 0,
    FrontRight = 1,
    RearLeft = 2,
    RearRight = 3,
}

impl Leg {
    /// Every leg, in index order.
    pub const ALL: [Leg; 4] = [Leg::FrontLeft, Leg::FrontRight, Leg::RearLeft, Leg::RearRight];

    /// The leg with bus/model index `index`, if there is one.
    pub const fn from_index(index: usize) -> Option<Leg> {
        match index {
            0 => Some(Leg::FrontLeft),
            1 => Some(Leg::FrontRight),
            2 => Some(Leg::RearLeft),
            3 => Some(Leg::RearRight),
            _ => None,
        }
    }

    /// Bus/model index, 0..4.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The other leg of the same front or rear pair, the pair that swings together in a bound.
    pub const fn bound_partner(self) -> Leg {
        match self {
            Leg::FrontLeft => Leg::FrontRight,
            Leg::FrontRight => Leg::FrontLeft,
            Leg::RearLeft => Leg::RearRight,
            Leg::RearRight => Leg::RearLeft,
        }
    }

    /// Phase offset in a trot, as a fraction of the period: the diagonal pair FL + RR leads
    /// the cycle, FR + RL run half a period behind.
    pub const fn trot_offset(self) -> f64 {
        match self {
            Leg::FrontLeft | Leg::RearRight => 0.0,
            Leg::FrontRight | Leg::RearLeft => 0.5,
        }
    }
}
