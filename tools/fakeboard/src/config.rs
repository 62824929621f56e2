//! What the simulated board is told at start: its identity and watchdog, the truth it
//! simulates (parameters scaled from robot.toml, the actuation delay, the supply), its
//! sensors and the faults it injects. Plain data with defaults; [`BoardConfig::validate`]
//! names the first bad value.

use std::fmt;

use proprio_model::{LegParams, Vec2};

use crate::faults::{FaultConfig, Stall};
use crate::sensors::SensorConfig;
use proprio_sim::Scenario;

/// A board setting outside its allowed range, or truth the model cannot simulate.
#[derive(Debug, Clone, PartialEq)]
pub enum BoardError {
    /// `key = value` is not allowed; `allowed` says what is.
    OutOfRange { key: String, value: String, allowed: String },
    /// The robot config's motor map is inconsistent (it did not come through
    /// `proprio_config::load`).
    HardwareMap(String),
    /// A `--truth` list that does not parse.
    Truth(String),
    /// The scenario's world cannot be built for this robot.
    World(String),
}

impl fmt::Display for BoardError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BoardError::OutOfRange { key, value, allowed } => {
                write!(f, "{key} = {value} is out of range (allowed: {allowed})")
            }
            BoardError::HardwareMap(why) => write!(f, "robot motor_map: {why}"),
            BoardError::Truth(why) => write!(f, "truth scaling: {why}"),
            BoardError::World(why) => write!(f, "scenario: {why}"),
        }
    }
}

impl std::error::Error for BoardError {}

pub(crate) fn out_of_range(
    key: &str,
    value: impl fmt::Display,
    allowed: impl Into<String>,
) -> BoardError {
    BoardError::OutOfRange {
        key: key.to_owned(),
        value: value.to_string(),
        allowed: allowed.into(),
    }
}

/// Per-parameter factors applied to the nominal (robot.toml) parameters to get the truth the
/// board simulates, so that an observer using the nominal ones does not match by construction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthScale {
    pub i1: f64,
    pub i2: f64,
    pub jr: f64,
    pub kt: f64,
    pub r: f64,
    pub m1: f64,
    pub m2: f64,
    pub b_j: f64,
    pub tau_s: f64,
    pub tau_k: f64,
    pub b_m: f64,
}

impl Default for TruthScale {
    fn default() -> Self {
        Self::NOMINAL
    }
}

impl TruthScale {
    /// Every factor 1: the truth is robot.toml.
    pub const NOMINAL: TruthScale = TruthScale {
        i1: 1.0,
        i2: 1.0,
        jr: 1.0,
        kt: 1.0,
        r: 1.0,
        m1: 1.0,
        m2: 1.0,
        b_j: 1.0,
        tau_s: 1.0,
        tau_k: 1.0,
        b_m: 1.0,
    };

    /// The keys accepted by [`TruthScale::set`] and [`TruthScale::parse`], spelled as in
    /// robot.toml.
    pub const KEYS: [&'static str; 11] =
        ["I1", "I2", "Jr", "Kt", "R", "m1", "m2", "b_j", "tau_s", "tau_k", "b_m"];

    fn slot(&mut self, key: &str) -> Option<&mut f64> {
        Some(match key {
            "I1" => &mut self.i1,
            "I2" => &mut self.i2,
            "Jr" => &mut self.jr,
            "Kt" => &mut self.kt,
            "R" => &mut self.r,
            "m1" => &mut self.m1,
            "m2" => &mut self.m2,
            "b_j" => &mut self.b_j,
            "tau_s" => &mut self.tau_s,
            "tau_k" => &mut self.tau_k,
            "b_m" => &mut self.b_m,
            _ => return None,
        })
    }

    /// Sets one factor by its robot.toml name.
    pub fn set(&mut self, key: &str, factor: f64) -> Result<(), BoardError> {
        let slot = self.slot(key).ok_or_else(|| {
            BoardError::Truth(format!(
                "unknown parameter `{key}` (known: {})",
                Self::KEYS.join(", ")
            ))
        })?;
        *slot = factor;
        Ok(())
    }

    /// Parses `I1=1.1,Kt=0.97,...` (whitespace allowed, empty list = nominal).
    pub fn parse(text: &str) -> Result<Self, BoardError> {
        let mut scale = Self::NOMINAL;
        for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let (key, value) = item.split_once('=').ok_or_else(|| {
                BoardError::Truth(format!("`{item}` is not KEY=FACTOR (e.g. Kt=0.97)"))
            })?;
            let factor: f64 = value.trim().parse().map_err(|_| {
                BoardError::Truth(format!("`{item}`: `{}` is not a number", value.trim()))
            })?;
            scale.set(key.trim(), factor)?;
        }
        Ok(scale)
    }

    /// The truth parameters: `nominal` with each factor applied.
    pub fn apply(&self, nominal: &LegParams) -> LegParams {
        LegParams {
            i1: nominal.i1 * self.i1,
            i2: nominal.i2 * self.i2,
            jr: nominal.jr * self.jr,
            kt: nominal.kt * self.kt,
            r: nominal.r * self.r,
            m1: nominal.m1 * self.m1,
            m2: nominal.m2 * self.m2,
            b_j: nominal.b_j * self.b_j,
            tau_s: nominal.tau_s * self.tau_s,
            tau_k: nominal.tau_k * self.tau_k,
            b_m: nominal.b_m * self.b_m,
            ..*nominal
        }
    }

    fn validate(&self) -> Result<(), BoardError> {
        let TruthScale { i1, i2, jr, kt, r, m1, m2, b_j, tau_s, tau_k, b_m } = *self;
        // Inertias, masses and motor constants must stay physical; friction may be switched
        // off entirely.
        for (key, f) in
            [("I1", i1), ("I2", i2), ("Jr", jr), ("Kt", kt), ("R", r), ("m1", m1), ("m2", m2)]
        {
            if !(f.is_finite() && f > 0.0 && f <= 10.0) {
                return Err(out_of_range(&format!("truth.{key}"), f, "> 0 and <= 10"));
            }
        }
        for (key, f) in [("b_j", b_j), ("tau_s", tau_s), ("tau_k", tau_k), ("b_m", b_m)] {
            if !(f.is_finite() && (0.0..=10.0).contains(&f)) {
                return Err(out_of_range(&format!("truth.{key}"), f, "0 to 10"));
            }
        }
        Ok(())
    }
}

/// Where the legs start, at rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InitialPose {
    /// Toe point `(x, z)` of each leg in its leg frame (m), through inverse kinematics.
    Toe([Vec2; 4]),
    /// Model motor angles `θ = (θ0, θ1)` of each leg (rad).
    Theta([Vec2; 4]),
}

impl InitialPose {
    /// A comfortable stand: every toe straight below its hip at 0.2 m (ψ ≈ 0.97 rad).
    pub const STANDING: InitialPose = InitialPose::Toe([Vec2::new(0.0, -0.2); 4]);
}

impl Default for InitialPose {
    fn default() -> Self {
        Self::STANDING
    }
}

/// Everything the simulated board is configured with besides robot.toml.
#[derive(Debug, Clone, PartialEq)]
pub struct BoardConfig {
    /// Seed of every random choice (sensor noise, faults).
    pub seed: u64,
    /// The id this board announces in its Hello.
    pub board_id: u32,
    /// Protocol version announced in the Hello; [`proprio_wire::PROTOCOL_VERSION`] unless a
    /// test wants the host to refuse the board. The frames themselves are always this build's.
    pub protocol_version: u16,
    /// No valid command for this long → zero PWM and a latched watchdog timeout, ms.
    pub board_timeout_ms: u32,
    /// Physics substeps per 1 ms tick (10 → RK4 at 0.1 ms).
    pub substeps: u32,
    /// Supply voltage at start, V; `None` → robot.toml's nominal voltage.
    pub supply_v: Option<f64>,
    /// Linear supply sag, V/s (the voltage never goes below 0).
    pub sag_v_per_s: f64,
    /// Truth parameter factors.
    pub truth: TruthScale,
    /// Truth actuation delay, ms; `None` → robot.toml's `actuation.delay_ms`.
    pub truth_delay_ms: Option<f64>,
    pub initial_pose: InitialPose,
    pub sensors: SensorConfig,
    pub faults: FaultConfig,
    /// The world to simulate instead of free-air legs: body, terrain, contacts, IMU
    /// (`proprio-sim`). Its truth, delay, supply and start pose then come from the scenario.
    pub world: Option<Scenario>,
}

impl BoardConfig {
    /// The board of a scenario: its world, and its `[sensors]` (encoders), `[power]`,
    /// `[truth]` delay, `[link]` faults and `[run]` seed.
    pub fn for_scenario(scenario: &Scenario) -> Self {
        let l = scenario.link;
        Self {
            seed: scenario.run.seed,
            supply_v: scenario.power.voltage,
            sag_v_per_s: scenario.power.sag_v_per_s,
            truth_delay_ms: scenario.truth.delay_ms,
            sensors: SensorConfig {
                encoder_bits: scenario.sensors.encoder_bits,
                encoder_noise_rad: scenario.sensors.encoder_noise,
                velocity_noise_rad_s: scenario.sensors.velocity_noise,
            },
            faults: FaultConfig {
                corrupt_rate: l.corrupt_rate,
                drop_rate: l.drop_rate,
                duplicate_rate: l.duplicate_rate,
                garbage_rate: l.garbage_rate,
                stall: l.stall().map(|(at_ms, ms)| Stall { at_ms, ms }),
            },
            world: Some(scenario.clone()),
            ..Self::default()
        }
    }
}

impl Default for BoardConfig {
    fn default() -> Self {
        Self {
            seed: 0,
            board_id: 0x00B0_A4D1,
            protocol_version: proprio_wire::PROTOCOL_VERSION,
            board_timeout_ms: 50,
            substeps: 10,
            supply_v: None,
            sag_v_per_s: 0.0,
            truth: TruthScale::NOMINAL,
            truth_delay_ms: None,
            initial_pose: InitialPose::STANDING,
            sensors: SensorConfig::default(),
            faults: FaultConfig::default(),
            world: None,
        }
    }
}

impl BoardConfig {
    /// Checks every value; the error names the first bad one.
    pub fn validate(&self) -> Result<(), BoardError> {
        if !(1..=60_000).contains(&self.board_timeout_ms) {
            return Err(out_of_range("board_timeout_ms", self.board_timeout_ms, "1 to 60000"));
        }
        if !(1..=1000).contains(&self.substeps) {
            return Err(out_of_range("substeps", self.substeps, "1 to 1000"));
        }
        if let Some(v) = self.supply_v {
            if !(v.is_finite() && (0.0..=60.0).contains(&v)) {
                return Err(out_of_range("supply_v", v, "0 to 60 V"));
            }
        }
        if !(self.sag_v_per_s.is_finite() && (0.0..=60.0).contains(&self.sag_v_per_s)) {
            return Err(out_of_range("sag_v_per_s", self.sag_v_per_s, "0 to 60 V/s"));
        }
        if let Some(d) = self.truth_delay_ms {
            if !(d.is_finite() && (0.0..=50.0).contains(&d)) {
                return Err(out_of_range("truth_delay_ms", d, "0 to 50 ms"));
            }
        }
        self.truth.validate()?;
        self.sensors.validate()?;
        self.faults.validate()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn truth_list_parses_and_names_bad_items() {
        let s = TruthScale::parse(" I1=1.1, Kt=0.97 ,tau_s=0").unwrap();
        assert_eq!(s.i1, 1.1);
        assert_eq!(s.kt, 0.97);
        assert_eq!(s.tau_s, 0.0);
        assert_eq!(s.r, 1.0);
        assert_eq!(TruthScale::parse("").unwrap(), TruthScale::NOMINAL);
        let e = TruthScale::parse("Q=2").unwrap_err().to_string();
        assert!(e.contains("unknown parameter `Q`"), "{e}");
        assert!(TruthScale::parse("Kt").is_err());
        assert!(TruthScale::parse("Kt=abc").is_err());
        let bad =
            BoardConfig { truth: TruthScale::parse("Kt=0").unwrap(), ..BoardConfig::default() };
        assert!(bad.validate().unwrap_err().to_string().contains("truth.Kt"));
    }

    #[test]
    fn scale_applies_to_the_named_parameter_only() {
        let nominal = LegParams::TABLE_I;
        let truth = TruthScale::parse("R=2").unwrap().apply(&nominal);
        assert_eq!(truth.r, 2.0 * nominal.r);
        assert_eq!(truth.kt, nominal.kt);
        assert_eq!(truth.l1, nominal.l1);
    }

    #[test]
    fn defaults_validate() {
        BoardConfig::default().validate().unwrap();
        let bad = BoardConfig { substeps: 0, ..BoardConfig::default() };
        assert!(bad.validate().unwrap_err().to_string().starts_with("substeps = 0"));
    }
}
