//! What the simulated board is told at start: its identity and watchdog, the truth it
//! simulates (parameters scaled from robot.toml, the actuation delay, the supply), its
//! sensors and the faults it injects. Plain data with defaults; [`BoardConfig::validate`]
//! names the first bad value.

use std::fmt;
use std::ops::RangeInclusive;

use proprio_model::Vec2;

use crate::faults::{FaultConfig, Stall};
use crate::sensors::SensorConfig;
use proprio_sim::{Scenario, WiringSpec};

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
/// board simulates (so that an observer using the nominal ones does not match by
/// construction), and the truth delay: the world's own `[truth]` type, one definition for
/// scenario files and `--truth` flags.
pub use proprio_sim::TruthSpec as TruthScale;

/// The keys accepted by [`parse_truth`], spelled as in robot.toml.
pub const TRUTH_KEYS: [&str; 11] =
    ["I1", "I2", "Jr", "Kt", "R", "m1", "m2", "b_j", "tau_s", "tau_k", "b_m"];

fn truth_slot<'a>(t: &'a mut TruthScale, key: &str) -> Option<&'a mut f64> {
    Some(match key {
        "I1" => &mut t.i1,
        "I2" => &mut t.i2,
        "Jr" => &mut t.jr,
        "Kt" => &mut t.kt,
        "R" => &mut t.r,
        "m1" => &mut t.m1,
        "m2" => &mut t.m2,
        "b_j" => &mut t.b_j,
        "tau_s" => &mut t.tau_s,
        "tau_k" => &mut t.tau_k,
        "b_m" => &mut t.b_m,
        _ => return None,
    })
}

/// Parses `I1=1.1,Kt=0.97,...` (whitespace allowed, empty list = nominal) into factors on
/// the nominal parameters; the delay stays robot.toml's.
pub fn parse_truth(text: &str) -> Result<TruthScale, BoardError> {
    let mut scale = TruthScale::NOMINAL;
    for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (key, value) = item.split_once('=').ok_or_else(|| {
            BoardError::Truth(format!("`{item}` is not KEY=FACTOR (e.g. Kt=0.97)"))
        })?;
        let factor: f64 = value.trim().parse().map_err(|_| {
            BoardError::Truth(format!("`{item}`: `{}` is not a number", value.trim()))
        })?;
        let slot = truth_slot(&mut scale, key.trim()).ok_or_else(|| {
            BoardError::Truth(format!(
                "unknown parameter `{}` (known: {})",
                key.trim(),
                TRUTH_KEYS.join(", ")
            ))
        })?;
        *slot = factor;
    }
    Ok(scale)
}

fn validate_truth(t: &TruthScale) -> Result<(), BoardError> {
    let TruthScale { i1, i2, jr, kt, r, m1, m2, b_j, tau_s, tau_k, b_m, delay_ms } = *t;
    // Inertias, masses and motor constants must stay physical; friction may be switched off
    // entirely.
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
    if let Some(d) = delay_ms {
        if !(d.is_finite() && (0.0..=50.0).contains(&d)) {
            return Err(out_of_range("truth.delay_ms", d, "0 to 50 ms"));
        }
    }
    Ok(())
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

/// The allowed [`BoardConfig::board_timeout_ms`] (and `--board-timeout-ms`), ms.
pub const BOARD_TIMEOUT_MS: RangeInclusive<u32> = 1..=60_000;
/// The allowed [`BoardConfig::substeps`] (and `--substeps`).
pub const SUBSTEPS: RangeInclusive<u32> = 1..=1000;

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
    /// Truth parameter factors and actuation delay (`delay_ms: None` → robot.toml's).
    pub truth: TruthScale,
    pub initial_pose: InitialPose,
    pub sensors: SensorConfig,
    pub faults: FaultConfig,
    /// Mis-wirings between the wire and the physics ([`crate::wiring`]); none by default.
    pub wiring: WiringSpec,
    /// The world to simulate instead of free-air legs: body, terrain, contacts, IMU
    /// (`proprio-sim`). Its truth, delay, supply and start pose then come from the scenario.
    pub world: Option<Scenario>,
}

impl BoardConfig {
    /// The board of a scenario: its world, and its `[sensors]` (encoders), `[power]`,
    /// `[truth]` delay, `[link]` faults, `[wiring]` and `[run]` seed.
    pub fn for_scenario(scenario: &Scenario) -> Self {
        let l = scenario.link;
        Self {
            seed: scenario.run.seed,
            supply_v: scenario.power.voltage,
            sag_v_per_s: scenario.power.sag_v_per_s,
            truth: scenario.truth,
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
            wiring: scenario.wiring.clone(),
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
            initial_pose: InitialPose::STANDING,
            sensors: SensorConfig::default(),
            faults: FaultConfig::default(),
            wiring: WiringSpec::default(),
            world: None,
        }
    }
}

impl BoardConfig {
    /// Checks every value; the error names the first bad one.
    pub fn validate(&self) -> Result<(), BoardError> {
        if !BOARD_TIMEOUT_MS.contains(&self.board_timeout_ms) {
            return Err(out_of_range("board_timeout_ms", self.board_timeout_ms, "1 to 60000"));
        }
        if !SUBSTEPS.contains(&self.substeps) {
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
        validate_truth(&self.truth)?;
        self.sensors.validate()?;
        self.faults.validate()?;
        crate::wiring::Wiring::from_spec(&self.wiring)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn truth_list_parses_and_names_bad_items() {
        let s = parse_truth(" I1=1.1, Kt=0.97 ,tau_s=0").unwrap();
        assert_eq!(s.i1, 1.1);
        assert_eq!(s.kt, 0.97);
        assert_eq!(s.tau_s, 0.0);
        assert_eq!(s.r, 1.0);
        assert_eq!(parse_truth("").unwrap(), TruthScale::NOMINAL);
        let e = parse_truth("Q=2").unwrap_err().to_string();
        assert!(e.contains("unknown parameter `Q`"), "{e}");
        assert!(parse_truth("Kt").is_err());
        assert!(parse_truth("Kt=abc").is_err());
        let bad = BoardConfig { truth: parse_truth("Kt=0").unwrap(), ..BoardConfig::default() };
        assert!(bad.validate().unwrap_err().to_string().contains("truth.Kt"));
    }

    #[test]
    fn scale_applies_to_the_named_parameter_only() {
        let nominal = proprio_model::LegParams::TABLE_I;
        let truth = parse_truth("R=2").unwrap().apply(&nominal);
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
