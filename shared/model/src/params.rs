//! The physical parameters of one leg: paper Table I, in SI units.
//!
//! The model crate holds plain numbers; `proprio-config` reads and validates them from
//! `config/robot.toml` and builds a [`LegParams`].

/// Limb, motor and friction parameters of one leg (paper Table I) plus gravity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegParams {
    /// Upper link length, m.
    pub l1: f64,
    /// Lower link length, m.
    pub l2: f64,
    /// Upper link mass, kg.
    pub m1: f64,
    /// Lower link mass, kg.
    pub m2: f64,
    /// Upper link inertia about its centre, kg·m².
    pub i1: f64,
    /// Lower link inertia about its centre, kg·m².
    pub i2: f64,
    /// Rotor inertia, kg·m².
    pub jr: f64,
    /// Torque constant (and back-EMF constant), N·m/A.
    pub kt: f64,
    /// Armature resistance, Ω.
    pub r: f64,
    /// Motor static friction, N·m.
    pub tau_s: f64,
    /// Motor kinetic (Coulomb) friction, N·m.
    pub tau_k: f64,
    /// Motor viscous friction, N·m·s/rad.
    pub b_m: f64,
    /// Joint viscous friction at the knees and the toe, N·m·s/rad.
    pub b_j: f64,
    /// Below this motor rate (rad/s) a motor counts as at rest and static friction may hold it.
    pub stick_velocity: f64,
    /// Gravity, m/s².
    pub g: f64,
}

impl LegParams {
    /// Paper Table I with g = 9.81 and a stick threshold of 1 mrad/s.
    pub const TABLE_I: LegParams = LegParams {
        l1: 0.1,
        l2: 0.2,
        m1: 0.040,
        m2: 0.081,
        i1: 0.00023,
        i2: 0.00068,
        jr: 0.00005,
        kt: 0.0959,
        r: 0.180,
        tau_s: 0.056,
        tau_k: 0.023,
        b_m: 0.00013,
        b_j: 0.0037,
        stick_velocity: 1e-3,
        g: 9.81,
    };

    /// The same leg with every friction term off (for energy-conservation checks and the
    /// reduced model's assumptions).
    pub fn frictionless(mut self) -> Self {
        self.tau_s = 0.0;
        self.tau_k = 0.0;
        self.b_m = 0.0;
        self.b_j = 0.0;
        self
    }

    /// Inertia that each upper link, with its rotor, presents about the hip axis:
    /// `I1 + m1·(l1/2)² + Jr`.
    pub fn upper_inertia_about_hip(&self) -> f64 {
        self.i1 + self.m1 * 0.25 * self.l1 * self.l1 + self.jr
    }

    /// Shortest leg, `l2 − l1` (ψ = π).
    pub fn r_min(&self) -> f64 {
        self.l2 - self.l1
    }

    /// Longest leg, `l1 + l2` (ψ = 0).
    pub fn r_max(&self) -> f64 {
        self.l1 + self.l2
    }
}

impl Default for LegParams {
    fn default() -> Self {
        Self::TABLE_I
    }
}
