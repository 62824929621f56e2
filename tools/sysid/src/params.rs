//! The parameters `proprio sysid` can fit (paper II.B: "the limb inertia, torque constant,
//! armature resistance, rotor inertia of the motor, and time delay"), how they are chosen and
//! how a candidate vector maps onto the model's [`LegParams`].
//!
//! **I1 and Jr are not separately identifiable** in the model of docs/model.md: both enter only
//! through the hip-axis inertia of each upper link with its rotor,
//! `I_u = I1 + m1·(l1/2)² + Jr` ([`LegParams::upper_inertia_about_hip`]) — the rotor and the
//! upper link turn at the same rate θ̇_i, nothing else in the dynamics sees either. So when both
//! are asked for, the fit has one coordinate for their sum `I1+Jr` ([`Coord::I1PlusJr`]); the
//! estimate keeps the nominal ratio's split only for writing a robot.toml fragment (the
//! dynamics are the same for any split) and says so.

use proprio_model::LegParams;
use serde::{Deserialize, Serialize};
use std::fmt;

/// A parameter the user may ask to fit (`--params`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Param {
    I1,
    I2,
    Kt,
    Jr,
    R,
    /// Actuation delay of the board, ms (fractional).
    Delay,
}

impl Param {
    pub const ALL: [Param; 6] =
        [Param::I1, Param::I2, Param::Kt, Param::Jr, Param::R, Param::Delay];

    /// The name used on the command line, in config and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Param::I1 => "I1",
            Param::I2 => "I2",
            Param::Kt => "Kt",
            Param::Jr => "Jr",
            Param::R => "R",
            Param::Delay => "delay",
        }
    }

    /// Unit, for tables.
    pub fn unit(self) -> &'static str {
        match self {
            Param::I1 | Param::I2 | Param::Jr => "kg·m²",
            Param::Kt => "N·m/A",
            Param::R => "Ω",
            Param::Delay => "ms",
        }
    }

    /// Parses one name (case-insensitive; `delay_ms` also accepted for the delay).
    pub fn parse(s: &str) -> Option<Param> {
        let s = s.trim();
        Param::ALL
            .into_iter()
            .find(|p| p.name().eq_ignore_ascii_case(s))
            .or_else(|| s.eq_ignore_ascii_case("delay_ms").then_some(Param::Delay))
    }

    /// Parses a comma-separated list such as `I1,I2,Kt,Jr,R,delay`.
    pub fn parse_list(s: &str) -> Result<Vec<Param>, String> {
        let mut out = Vec::new();
        for part in s.split(',').filter(|p| !p.trim().is_empty()) {
            let p = Param::parse(part).ok_or_else(|| {
                format!("unknown parameter `{}` (allowed: I1, I2, Kt, Jr, R, delay)", part.trim())
            })?;
            if !out.contains(&p) {
                out.push(p);
            }
        }
        if out.is_empty() {
            return Err("no parameter to fit (allowed: I1, I2, Kt, Jr, R, delay)".into());
        }
        out.sort();
        Ok(out)
    }
}

impl fmt::Display for Param {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// One coordinate of the fit: a parameter, or the identifiable sum `I1 + Jr`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Coord {
    One(Param),
    /// `I1 + Jr`, kg·m², when both were asked for.
    I1PlusJr,
}

impl Coord {
    pub fn name(self) -> &'static str {
        match self {
            Coord::One(p) => p.name(),
            Coord::I1PlusJr => "I1+Jr",
        }
    }

    pub fn unit(self) -> &'static str {
        match self {
            Coord::One(p) => p.unit(),
            Coord::I1PlusJr => "kg·m²",
        }
    }
}

/// The physical values that a fit may change: the model's leg parameters and the delay.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Values {
    #[serde(rename = "I1")]
    pub i1: f64,
    #[serde(rename = "I2")]
    pub i2: f64,
    #[serde(rename = "Kt")]
    pub kt: f64,
    #[serde(rename = "Jr")]
    pub jr: f64,
    #[serde(rename = "R")]
    pub r: f64,
    pub delay_ms: f64,
}

impl Values {
    /// The values of `p` and `delay_ms`.
    pub fn of(p: &LegParams, delay_ms: f64) -> Self {
        Self { i1: p.i1, i2: p.i2, kt: p.kt, jr: p.jr, r: p.r, delay_ms }
    }

    pub fn get(&self, p: Param) -> f64 {
        match p {
            Param::I1 => self.i1,
            Param::I2 => self.i2,
            Param::Kt => self.kt,
            Param::Jr => self.jr,
            Param::R => self.r,
            Param::Delay => self.delay_ms,
        }
    }

    pub fn set(&mut self, p: Param, v: f64) {
        match p {
            Param::I1 => self.i1 = v,
            Param::I2 => self.i2 = v,
            Param::Kt => self.kt = v,
            Param::Jr => self.jr = v,
            Param::R => self.r = v,
            Param::Delay => self.delay_ms = v,
        }
    }

    /// `base` with these values' inertias and motor constants.
    pub fn leg_params(&self, base: &LegParams) -> LegParams {
        LegParams { i1: self.i1, i2: self.i2, kt: self.kt, jr: self.jr, r: self.r, ..*base }
    }
}

/// Which coordinates a fit moves and how a coordinate vector becomes [`Values`].
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    coords: Vec<Coord>,
    nominal: Values,
}

impl Layout {
    /// The coordinates for fitting `params` (sorted, unique) around `nominal`.
    pub fn new(params: &[Param], nominal: Values) -> Self {
        let both = params.contains(&Param::I1) && params.contains(&Param::Jr);
        let mut coords = Vec::new();
        for &p in params {
            match p {
                Param::I1 | Param::Jr if both => {
                    if !coords.contains(&Coord::I1PlusJr) {
                        coords.push(Coord::I1PlusJr);
                    }
                }
                _ => coords.push(Coord::One(p)),
            }
        }
        Self { coords, nominal }
    }

    pub fn coords(&self) -> &[Coord] {
        &self.coords
    }

    pub fn len(&self) -> usize {
        self.coords.len()
    }

    pub fn is_empty(&self) -> bool {
        self.coords.is_empty()
    }

    pub fn nominal(&self) -> &Values {
        &self.nominal
    }

    /// True if I1 and Jr are fitted as one sum.
    pub fn merges_i1_jr(&self) -> bool {
        self.coords.contains(&Coord::I1PlusJr)
    }

    /// The value of coordinate `c` in `v`.
    pub fn coord_value(c: Coord, v: &Values) -> f64 {
        match c {
            Coord::One(p) => v.get(p),
            Coord::I1PlusJr => v.i1 + v.jr,
        }
    }

    /// The coordinate vector of `v`.
    pub fn to_coords(&self, v: &Values) -> Vec<f64> {
        self.coords.iter().map(|&c| Self::coord_value(c, v)).collect()
    }

    /// The values at coordinate vector `x` (the others nominal). A sum `I1+Jr` is split in
    /// the nominal ratio (any split gives the same dynamics).
    pub fn values(&self, x: &[f64]) -> Values {
        let mut v = self.nominal;
        for (&c, &xi) in self.coords.iter().zip(x) {
            match c {
                Coord::One(p) => v.set(p, xi),
                Coord::I1PlusJr => {
                    let n = self.nominal;
                    let share = n.i1 / (n.i1 + n.jr);
                    v.i1 = xi * share;
                    v.jr = xi * (1.0 - share);
                }
            }
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_lists_and_refuses_unknown_names() {
        assert_eq!(Param::parse_list("I1,I2,Kt,Jr,R,delay").unwrap(), Param::ALL.to_vec());
        assert_eq!(Param::parse_list("r, kt,R").unwrap(), vec![Param::Kt, Param::R]);
        let e = Param::parse_list("I1,mass").unwrap_err();
        assert!(e.contains("`mass`"), "{e}");
        assert!(Param::parse_list(" , ").is_err());
    }

    #[test]
    fn i1_and_jr_merge_into_their_sum() {
        let nominal = Values::of(&LegParams::TABLE_I, 3.0);
        let l = Layout::new(&Param::ALL, nominal);
        assert!(l.merges_i1_jr());
        assert_eq!(l.len(), 5);
        let mut x = l.to_coords(&nominal);
        let k = l.coords().iter().position(|&c| c == Coord::I1PlusJr).unwrap();
        x[k] = 0.0003;
        let v = l.values(&x);
        assert!((v.i1 + v.jr - 0.0003).abs() < 1e-18);
        let only = Layout::new(&[Param::I1, Param::Delay], nominal);
        assert!(!only.merges_i1_jr());
        assert_eq!(only.values(&[0.0001, 4.0]).jr, nominal.jr);
    }
}
