//! Scenario files (`config/scenarios/*.toml`, docs/scenarios.md): the world
//! (stairs, obstacles, friction, a held body), where the robot starts, the truth parameters of
//! the simulated robot (docs/model.md §Simulated world: truth may differ from the observer's
//! nominal model), sensor quality, the supply, link faults and mis-wirings for the simulated
//! board, and the run.
//!
//! Parsed with unknown keys refused (`deny_unknown_fields`) and range-checked through
//! `proprio_config`'s [`Check`], so a bad file names the key, the value and the allowed range.
//! Every key has a default (listed on each field), so a scenario says only what it changes;
//! the shipped files spell out every key anyway.

use proprio_config::task::{check_duration, RunLength, ScenarioTask, DEFAULT_DURATION_S};
pub use proprio_config::task::{TaskKind, TaskSpec, MAX_STRIDES_PER_S};
use proprio_config::{Check, ConfigError, RobotConfig, Validate};
use proprio_model::{LegParams, Vec2};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Most stairs a staircase may have (the truth keeps one bit per stair and toe).
pub const MAX_STAIRS: u32 = 50;
/// Most obstacles a world may have (one bit per obstacle and toe).
pub const MAX_OBSTACLES: usize = 32;
/// Longest truth actuation delay, ms (the robot config's own limit).
pub const MAX_DELAY_MS: f64 = 50.0;

/// One scenario file.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    pub world: WorldSpec,
    pub robot: StartSpec,
    pub truth: TruthSpec,
    pub sensors: SensorSpec,
    pub power: PowerSpec,
    pub link: LinkSpec,
    pub wiring: WiringSpec,
    pub run: RunSpec,
    pub task: TaskSpec,
}

impl Scenario {
    /// Reads, parses and validates a scenario file.
    pub fn load(file: impl AsRef<Path>) -> Result<Self, ConfigError> {
        proprio_config::load(file)
    }

    /// Parses and validates scenario text; `file` names it in errors.
    pub fn parse(file: &Path, text: &str) -> Result<Self, ConfigError> {
        proprio_config::parse(file, text)
    }

    /// What the behavior reads of this scenario (its `[task]` and the run's length), as it
    /// would read it from the file.
    pub fn scenario_task(&self) -> ScenarioTask {
        ScenarioTask { task: self.task, run: RunLength { duration_s: self.run.duration_s } }
    }

    /// The simulated robot's leg parameters: robot.toml's nominal ones with the `[truth]`
    /// factors applied.
    pub fn truth_params(&self, robot: &RobotConfig) -> LegParams {
        self.truth.apply(&robot.leg_params())
    }

    /// The truth actuation delay, s: `[truth] delay_ms`, else robot.toml's.
    pub fn truth_delay_s(&self, robot: &RobotConfig) -> f64 {
        self.truth.delay_ms.map_or(robot.delay_s(), |d| d * 1e-3)
    }

    /// Supply voltage at start, V: `[power] voltage`, else robot.toml's nominal voltage.
    pub fn start_voltage(&self, robot: &RobotConfig) -> f64 {
        self.power.voltage.unwrap_or(robot.supply.nominal_voltage)
    }
}

/// `[world]`: what the robot walks on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WorldSpec {
    /// A staircase, `[world.stairs]`; none by default (flat floor).
    pub stairs: Option<StairsSpec>,
    /// Boxes on the floor or a tread, `[[world.obstacles]]`; none by default.
    pub obstacles: Vec<ObstacleSpec>,
    /// Coulomb friction coefficient μ between toes (or body) and every surface; default 0.8.
    pub friction: f64,
    /// Hold the body at its start pose (legs swing freely in the air: the paper's
    /// identification and Table II set-up); default false.
    pub fixed_body: bool,
    /// Physics substeps per 1 ms tick; default 10 (0.1 ms). Not 5: at 0.2 ms the world costs
    /// half as much, but the brick scenario climbed less often (`stairs-obstacle.toml`, seeds
    /// 1–80: 61 % to the top against 74 % at 0.1 ms and 70 % at 0.05 ms; why is not known —
    /// the contact law's caps depend on the substep), docs/results.md §Lockstep speed.
    pub substeps: u32,
}

impl Default for WorldSpec {
    fn default() -> Self {
        Self { stairs: None, obstacles: Vec::new(), friction: 0.8, fixed_body: false, substeps: 10 }
    }
}

/// `[world.stairs]`: a straight staircase ending in a 2 m landing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StairsSpec {
    /// World x of the first riser, m.
    pub start_x: f64,
    /// Height of every step, m.
    pub rise: f64,
    /// Depth of every tread, m.
    pub run: f64,
    /// Number of risers; the top of the last one is the landing.
    pub count: u32,
}

/// Which side's legs an obstacle is in front of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// Met by the left legs (0 FL, 2 RL).
    Left,
    /// Met by the right legs (1 FR, 3 RR).
    Right,
    /// Met by every leg.
    Both,
}

/// `[[world.obstacles]]`: a box resting on whatever is under it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    /// World x of its near (rear) face, m.
    pub x: f64,
    /// Height above the surface it rests on, m.
    pub height: f64,
    /// Depth along x, m.
    pub length: f64,
    pub side: Side,
}

/// `[robot]`: the start pose.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StartSpec {
    /// World x of the body centre, m; default 0.
    pub start_x: f64,
    /// World height of the body centre (= hip height), m; default 0.21 (toes 0.2 m below the
    /// hips just touching the floor).
    pub start_z: f64,
    /// Body pitch, rad, nose-up positive; default 0.
    pub start_pitch: f64,
    /// Every toe's start point in its leg frame (x forward, z up from the hip), m: the legs
    /// start at rest at its inverse kinematics. Default (0, −0.2).
    pub toe_x: f64,
    pub toe_z: f64,
}

impl Default for StartSpec {
    fn default() -> Self {
        Self { start_x: 0.0, start_z: 0.21, start_pitch: 0.0, toe_x: 0.0, toe_z: -0.2 }
    }
}

impl StartSpec {
    /// The start toe point in the leg frame.
    pub fn toe(&self) -> Vec2 {
        Vec2::new(self.toe_x, self.toe_z)
    }
}

/// `[truth]`: factors on robot.toml's nominal parameters for the simulated robot (each
/// default 1.0, the nominal value), and its actuation delay.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TruthSpec {
    #[serde(rename = "I1")]
    pub i1: f64,
    #[serde(rename = "I2")]
    pub i2: f64,
    #[serde(rename = "Jr")]
    pub jr: f64,
    #[serde(rename = "Kt")]
    pub kt: f64,
    #[serde(rename = "R")]
    pub r: f64,
    pub m1: f64,
    pub m2: f64,
    pub b_j: f64,
    pub tau_s: f64,
    pub tau_k: f64,
    pub b_m: f64,
    /// Truth actuation delay, ms; default robot.toml's `actuation.delay_ms`.
    pub delay_ms: Option<f64>,
}

impl Default for TruthSpec {
    fn default() -> Self {
        Self::NOMINAL
    }
}

impl TruthSpec {
    /// Every factor 1, the robot's own delay.
    pub const NOMINAL: TruthSpec = TruthSpec {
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
        delay_ms: None,
    };

    /// `nominal` with each factor applied.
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
}

/// `[sensors]`: what the (simulated) board measures with.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorSpec {
    /// Encoder resolution, bits per revolution, 0 = ideal; default 14.
    pub encoder_bits: u32,
    /// Encoder noise (standard deviation), rad; default 1e-4.
    pub encoder_noise: f64,
    /// Motor rate noise, rad/s; default 0.01.
    pub velocity_noise: f64,
    /// IMU pitch noise, rad; default 0.002.
    pub imu_pitch_noise: f64,
    /// IMU pitch-rate noise, rad/s; default 0.01.
    pub imu_rate_noise: f64,
    /// IMU accelerometer noise per axis, m/s²; default 0.05.
    pub imu_accel_noise: f64,
}

impl Default for SensorSpec {
    fn default() -> Self {
        Self {
            encoder_bits: 14,
            encoder_noise: 1e-4,
            velocity_noise: 0.01,
            imu_pitch_noise: 0.002,
            imu_rate_noise: 0.01,
            imu_accel_noise: 0.05,
        }
    }
}

impl SensorSpec {
    /// No quantisation, no noise.
    pub const IDEAL: SensorSpec = SensorSpec {
        encoder_bits: 0,
        encoder_noise: 0.0,
        velocity_noise: 0.0,
        imu_pitch_noise: 0.0,
        imu_rate_noise: 0.0,
        imu_accel_noise: 0.0,
    };
}

impl SensorSpec {
    /// One encoder count, rad (0 for an ideal encoder).
    pub fn encoder_quantum_rad(&self) -> f64 {
        if self.encoder_bits == 0 {
            0.0
        } else {
            std::f64::consts::TAU / 2f64.powi(self.encoder_bits as i32)
        }
    }
}

/// `[power]`: the battery.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PowerSpec {
    /// Supply voltage at start, V; default robot.toml's `supply.nominal_voltage`.
    pub voltage: Option<f64>,
    /// Linear sag, V/s (the voltage never drops below 0); default 0.
    pub sag_v_per_s: f64,
}

/// `[link]`: faults the simulated board injects into the serial link (parsed here, used by
/// the board). Rates are probabilities; all default 0 (a clean link).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LinkSpec {
    /// Per byte sent: flip one random bit.
    pub corrupt_rate: f64,
    /// Per frame: do not send it.
    pub drop_rate: f64,
    /// Per frame: send it twice.
    pub duplicate_rate: f64,
    /// Per tick: a burst of random bytes before the frames.
    pub garbage_rate: f64,
    /// Board time at which the board stops sending, ms.
    pub stall_at_ms: u64,
    /// How long it sends nothing, ms; 0 = no stall.
    pub stall_ms: u64,
}

impl LinkSpec {
    /// The stall as (start, length) in ms of board time, if there is one.
    pub fn stall(&self) -> Option<(u64, u64)> {
        (self.stall_ms > 0).then_some((self.stall_at_ms, self.stall_ms))
    }
}

/// Board channels (and motors) of the wiring table.
pub const WIRING_CHANNELS: u32 = 8;

/// `[wiring]`: the simulated board wired otherwise than robot.toml's `[[motor_map]]` says
/// (parsed here, applied by the board between the wire and the physics): what
/// `proprio calibrate` must catch before a PD loop drives the motors. All default to none (the
/// board is wired as the map says). Channels are board channels, 0 to 7.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WiringSpec {
    /// Channels whose motor leads are reversed: the PWM sent on the channel turns its motor
    /// the other way (its encoder reads as the map says).
    pub flipped: Vec<u32>,
    /// Two channels whose motor leads are exchanged: the PWM sent on one drives the other's
    /// motor (the encoders stay on their own channels). Empty or two different channels.
    pub swapped: Vec<u32>,
    /// Channels whose motor gets no current (a loose lead): PWM on it moves nothing.
    pub disconnected: Vec<u32>,
    /// Per channel, how far (rad) the encoder's zero is from robot.toml's `offset`: added to
    /// that channel's reading. Empty (none) or 8 values, each -π to π.
    pub encoder_offset: Vec<f64>,
}

impl WiringSpec {
    /// Whether the board is wired as the map says.
    pub fn is_nominal(&self) -> bool {
        self.flipped.is_empty()
            && self.swapped.is_empty()
            && self.disconnected.is_empty()
            && self.encoder_offset.iter().all(|&x| x == 0.0)
    }

    fn validate(&self, c: &mut Check) {
        for (key, list) in [
            ("wiring.flipped", &self.flipped),
            ("wiring.swapped", &self.swapped),
            ("wiring.disconnected", &self.disconnected),
        ] {
            for (k, &ch) in list.iter().enumerate() {
                if ch >= WIRING_CHANNELS {
                    c.fail(&format!("{key}[{k}]"), ch, "a board channel, 0 to 7");
                } else if list[..k].contains(&ch) {
                    c.fail(&format!("{key}[{k}]"), ch, "each channel once");
                }
            }
        }
        if !(self.swapped.is_empty() || self.swapped.len() == 2) {
            c.fail(
                "wiring.swapped",
                format!("{} channels", self.swapped.len()),
                "none, or two different channels",
            );
        }
        let n = self.encoder_offset.len();
        if n != 0 && n != WIRING_CHANNELS as usize {
            c.fail("wiring.encoder_offset", format!("{n} values"), "none, or 8 (one per channel)");
        }
        for (k, &x) in self.encoder_offset.iter().enumerate() {
            let pi = std::f64::consts::PI;
            c.within(&format!("wiring.encoder_offset[{k}]"), x, -pi, pi);
        }
    }
}

/// `[run]`: how long and with which seed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunSpec {
    /// Simulated duration, s; default 10.
    pub duration_s: f64,
    /// Seed of every random choice (IMU noise here; encoders and faults in the board);
    /// default 0.
    pub seed: u64,
}

impl Default for RunSpec {
    fn default() -> Self {
        Self { duration_s: DEFAULT_DURATION_S, seed: 0 }
    }
}

impl Validate for Scenario {
    fn validate(&self, c: &mut Check) {
        let w = &self.world;
        if let Some(s) = &w.stairs {
            c.within("world.stairs.start_x", s.start_x, -100.0, 100.0);
            c.within("world.stairs.rise", s.rise, 0.01, 0.5);
            c.within("world.stairs.run", s.run, 0.05, 2.0);
            if !(1..=MAX_STAIRS).contains(&s.count) {
                c.fail("world.stairs.count", s.count, format!("1 to {MAX_STAIRS}"));
            }
        }
        if w.obstacles.len() > MAX_OBSTACLES {
            c.fail(
                "world.obstacles",
                format!("{} entries", w.obstacles.len()),
                format!("at most {MAX_OBSTACLES}"),
            );
        }
        for (k, o) in w.obstacles.iter().enumerate() {
            c.within(&format!("world.obstacles[{k}].x"), o.x, -100.0, 100.0);
            c.within(&format!("world.obstacles[{k}].height"), o.height, 0.001, 0.5);
            c.within(&format!("world.obstacles[{k}].length"), o.length, 0.005, 2.0);
        }
        c.within("world.friction", w.friction, 0.0, 2.0);
        if !(1..=100).contains(&w.substeps) {
            c.fail("world.substeps", w.substeps, "1 to 100");
        }

        let r = &self.robot;
        c.within("robot.start_x", r.start_x, -100.0, 100.0);
        c.within("robot.start_z", r.start_z, 0.0, 5.0);
        c.within("robot.start_pitch", r.start_pitch, -1.0, 1.0);
        // Reach depends on robot.toml's links; the world checks it when it is built.
        c.within("robot.toe_x", r.toe_x, -0.3, 0.3);
        c.within("robot.toe_z", r.toe_z, -0.3, 0.3);

        let t = &self.truth;
        // Inertias, masses and motor constants must stay physical; friction may be off.
        for (key, f) in [
            ("truth.I1", t.i1),
            ("truth.I2", t.i2),
            ("truth.Jr", t.jr),
            ("truth.Kt", t.kt),
            ("truth.R", t.r),
            ("truth.m1", t.m1),
            ("truth.m2", t.m2),
        ] {
            if !(f.is_finite() && f > 0.0 && f <= 10.0) {
                c.fail(key, f, "> 0 and <= 10");
            }
        }
        for (key, f) in [
            ("truth.b_j", t.b_j),
            ("truth.tau_s", t.tau_s),
            ("truth.tau_k", t.tau_k),
            ("truth.b_m", t.b_m),
        ] {
            c.within(key, f, 0.0, 10.0);
        }
        if let Some(d) = t.delay_ms {
            c.within("truth.delay_ms", d, 0.0, MAX_DELAY_MS);
        }

        let s = &self.sensors;
        if s.encoder_bits > 24 {
            c.fail("sensors.encoder_bits", s.encoder_bits, "0 (ideal) to 24");
        }
        c.within("sensors.encoder_noise", s.encoder_noise, 0.0, 0.1);
        c.within("sensors.velocity_noise", s.velocity_noise, 0.0, 100.0);
        c.within("sensors.imu_pitch_noise", s.imu_pitch_noise, 0.0, 0.5);
        c.within("sensors.imu_rate_noise", s.imu_rate_noise, 0.0, 10.0);
        c.within("sensors.imu_accel_noise", s.imu_accel_noise, 0.0, 50.0);

        if let Some(v) = self.power.voltage {
            c.within("power.voltage", v, 1.0, 60.0);
        }
        c.within("power.sag_v_per_s", self.power.sag_v_per_s, 0.0, 60.0);

        let l = &self.link;
        c.within("link.corrupt_rate", l.corrupt_rate, 0.0, 1.0);
        c.within("link.drop_rate", l.drop_rate, 0.0, 1.0);
        c.within("link.duplicate_rate", l.duplicate_rate, 0.0, 1.0);
        c.within("link.garbage_rate", l.garbage_rate, 0.0, 1.0);
        if l.stall_at_ms > 86_400_000 {
            c.fail("link.stall_at_ms", l.stall_at_ms, "0 to 86400000 ms");
        }
        if l.stall_ms > 3_600_000 {
            c.fail("link.stall_ms", l.stall_ms, "0 to 3600000 ms");
        }

        self.wiring.validate(c);

        check_duration(c, self.run.duration_s);
        self.task.check(c);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Scenario, ConfigError> {
        Scenario::parse(Path::new("t.toml"), text)
    }

    #[test]
    fn wiring_defaults_to_the_map_and_parses() {
        assert!(parse("").unwrap().wiring.is_nominal());
        let s = parse(
            "[wiring]\nflipped = [2]\nswapped = [4, 5]\ndisconnected = [7]\n\
             encoder_offset = [0, 0, 0, 0.3, 0, 0, 0, 0]\n",
        )
        .unwrap();
        assert_eq!(s.wiring.flipped, vec![2]);
        assert_eq!(s.wiring.swapped, vec![4, 5]);
        assert_eq!(s.wiring.disconnected, vec![7]);
        assert_eq!(s.wiring.encoder_offset[3], 0.3);
        assert!(!s.wiring.is_nominal());
    }

    #[test]
    fn wiring_errors_name_the_key() {
        let e = parse("[wiring]\nreversed = [1]\n").unwrap_err().to_string();
        assert!(e.contains("reversed"), "{e}");
        let e = parse("[wiring]\nflipped = [8]\n").unwrap_err().to_string();
        assert!(e.contains("wiring.flipped[0]") && e.contains("0 to 7"), "{e}");
        let e = parse("[wiring]\nflipped = [1, 1]\n").unwrap_err().to_string();
        assert!(e.contains("wiring.flipped[1]") && e.contains("each channel once"), "{e}");
        let e = parse("[wiring]\nswapped = [3]\n").unwrap_err().to_string();
        assert!(e.contains("wiring.swapped") && e.contains("two different"), "{e}");
        let e = parse("[wiring]\nswapped = [3, 3]\n").unwrap_err().to_string();
        assert!(e.contains("wiring.swapped[1]"), "{e}");
        let e = parse("[wiring]\nencoder_offset = [0.1]\n").unwrap_err().to_string();
        assert!(e.contains("wiring.encoder_offset") && e.contains("8"), "{e}");
        let e =
            parse("[wiring]\nencoder_offset = [0, 0, 0, 4, 0, 0, 0, 0]\n").unwrap_err().to_string();
        assert!(e.contains("wiring.encoder_offset[3]"), "{e}");
    }

    #[test]
    fn task_defaults_to_climb() {
        let s = parse("").unwrap();
        assert_eq!(s.task.kind, TaskKind::Climb);
        assert_eq!(s.task.from_strides_per_s, 1.0);
        assert_eq!(s.task.to_strides_per_s, 2.5);
        assert_eq!(s.task.ramp_s(s.run.duration_s), s.run.duration_s);
    }

    #[test]
    fn task_free_swing_ramp_parses() {
        let s = parse(
            "[task]\nkind = \"free_swing_ramp\"\nfrom_strides_per_s = 1.5\n\
             to_strides_per_s = 3.0\nramp_s = 4.0\n[run]\nduration_s = 8.0\n",
        )
        .unwrap();
        assert_eq!(s.task.kind, TaskKind::FreeSwingRamp);
        assert_eq!(s.task.from_strides_per_s, 1.5);
        assert_eq!(s.task.to_strides_per_s, 3.0);
        assert_eq!(s.task.ramp_s(s.run.duration_s), 4.0);
        // The behavior reads the same task from the file as from the whole scenario.
        let text = "[task]\nkind = \"free_swing_ramp\"\n[run]\nduration_s = 8.0\nseed = 2\n";
        let alone: ScenarioTask = proprio_config::parse(Path::new("t.toml"), text).unwrap();
        assert_eq!(parse(text).unwrap().scenario_task(), alone);
        assert_eq!(alone.ramp_s(), 8.0);
    }

    #[test]
    fn task_errors_name_the_key() {
        let e = parse("[task]\nspeed = 2.0\n").unwrap_err().to_string();
        assert!(e.contains("speed"), "{e}");
        let e = parse("[task]\nkind = \"dance\"\n").unwrap_err().to_string();
        assert!(e.contains("dance"), "{e}");
        let e = parse("[task]\nto_strides_per_s = 0.0\n").unwrap_err().to_string();
        assert!(e.contains("task.to_strides_per_s") && e.contains("> 0 and <= 20"), "{e}");
        let e = parse("[task]\nramp_s = -1.0\n").unwrap_err().to_string();
        assert!(e.contains("task.ramp_s") && e.contains("0 to 86400"), "{e}");
    }
}
