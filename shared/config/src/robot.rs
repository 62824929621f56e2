//! `config/robot.toml`: paper Table I, supply, gravity, body and the motor mapping.

use crate::hardware::{HardwareMap, MotorMap};
use crate::{Check, Validate};
use proprio_model::LegParams;
use serde::{Deserialize, Serialize};

/// The whole robot description.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    pub limb: Limb,
    pub motor: Motor,
    pub joint: JointFriction,
    pub actuation: Actuation,
    pub supply: Supply,
    pub world: World,
    pub body: Body,
    /// One entry per board channel, 8 in all.
    pub motor_map: Vec<MotorMap>,
}

/// Link geometry and inertia (Table I, "Limb").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limb {
    pub l1: f64,
    pub l2: f64,
    pub m1: f64,
    pub m2: f64,
    #[serde(rename = "I1")]
    pub i1: f64,
    #[serde(rename = "I2")]
    pub i2: f64,
}

/// Motor constants and friction (Table I, "Motor") and the driver current limit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Motor {
    #[serde(rename = "Kt")]
    pub kt: f64,
    #[serde(rename = "R")]
    pub r: f64,
    #[serde(rename = "Jr")]
    pub jr: f64,
    pub tau_s: f64,
    pub tau_k: f64,
    pub b_m: f64,
    pub stick_velocity: f64,
    #[serde(rename = "I_max")]
    pub i_max: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointFriction {
    pub b_j: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Actuation {
    /// Actuation delay, ms.
    pub delay_ms: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Supply {
    /// Nominal battery voltage, V.
    pub nominal_voltage: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct World {
    pub g: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Body {
    pub mass: f64,
    pub pitch_inertia: f64,
    pub hip_x: f64,
}

impl RobotConfig {
    /// The leg model's parameters.
    pub fn leg_params(&self) -> LegParams {
        LegParams {
            l1: self.limb.l1,
            l2: self.limb.l2,
            m1: self.limb.m1,
            m2: self.limb.m2,
            i1: self.limb.i1,
            i2: self.limb.i2,
            jr: self.motor.jr,
            kt: self.motor.kt,
            r: self.motor.r,
            tau_s: self.motor.tau_s,
            tau_k: self.motor.tau_k,
            b_m: self.motor.b_m,
            b_j: self.joint.b_j,
            stick_velocity: self.motor.stick_velocity,
            g: self.world.g,
        }
    }

    /// Actuation delay, s.
    pub fn delay_s(&self) -> f64 {
        self.actuation.delay_ms * 1e-3
    }

    /// The validated motor mapping. Infallible on a config that came through
    /// [`crate::load`]; `None` otherwise if the mapping is inconsistent.
    pub fn hardware_map(&self) -> Option<HardwareMap> {
        HardwareMap::new(&self.motor_map).ok()
    }
}

impl Validate for RobotConfig {
    fn validate(&self, c: &mut Check) {
        let l = &self.limb;
        c.positive("limb.l1", l.l1);
        c.greater_than("limb.l2", l.l2, "limb.l1", l.l1);
        c.positive("limb.m1", l.m1);
        c.positive("limb.m2", l.m2);
        c.positive("limb.I1", l.i1);
        c.positive("limb.I2", l.i2);
        let m = &self.motor;
        c.positive("motor.Kt", m.kt);
        c.positive("motor.R", m.r);
        c.positive("motor.Jr", m.jr);
        c.non_negative("motor.tau_k", m.tau_k);
        if !(m.tau_s.is_finite() && m.tau_s >= m.tau_k) {
            c.fail("motor.tau_s", m.tau_s, format!(">= motor.tau_k ({})", m.tau_k));
        }
        c.non_negative("motor.b_m", m.b_m);
        c.within("motor.stick_velocity", m.stick_velocity, 1e-9, 1.0);
        c.positive("motor.I_max", m.i_max);
        c.non_negative("joint.b_j", self.joint.b_j);
        c.within("actuation.delay_ms", self.actuation.delay_ms, 0.0, 50.0);
        c.within("supply.nominal_voltage", self.supply.nominal_voltage, 1.0, 60.0);
        c.within("world.g", self.world.g, 0.0, 30.0);
        c.positive("body.mass", self.body.mass);
        c.positive("body.pitch_inertia", self.body.pitch_inertia);
        c.positive("body.hip_x", self.body.hip_x);
        if let Err((key, value, allowed)) = HardwareMap::new(&self.motor_map) {
            c.fail(&key, value, allowed);
        }
    }
}
