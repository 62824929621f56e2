//! Command-line flags and their translation into a [`BoardConfig`].

use std::path::PathBuf;

use crate::config::{BOARD_TIMEOUT_MS, SUBSTEPS};
use crate::sensors::ENCODER_BITS;
use crate::{
    parse_truth, BoardConfig, BoardError, FaultConfig, InitialPose, PaceRule, SensorConfig, Stall,
    TruthScale,
};
use anyhow::{anyhow, Context, Result};
use clap::Parser;
use proprio_config::cli;
use proprio_model::Vec2;
use proprio_sim::Scenario;

/// The flag that sets each key [`BoardConfig::validate`] can name in free air, besides the
/// `truth.*` ones (`--truth`, `--truth-delay-ms`). With `--scenario` the scenario sets them, and
/// these flags cannot be given.
const FLAG_OF_KEY: [(&str, &str); 11] = [
    ("board_timeout_ms", "--board-timeout-ms"),
    ("substeps", "--substeps"),
    ("supply_v", "--supply-v"),
    ("sag_v_per_s", "--sag-v-per-s"),
    ("encoder_bits", "--encoder-bits"),
    ("encoder_noise_rad", "--encoder-noise"),
    ("velocity_noise_rad_s", "--velocity-noise"),
    ("corrupt_rate", "--corrupt-rate"),
    ("drop_rate", "--drop-rate"),
    ("duplicate_rate", "--duplicate-rate"),
    ("garbage_rate", "--garbage-rate"),
];

/// The simulated motor board: four free-air Minitaur legs behind the board's serial protocol,
/// at 1 kHz of its own clock, with the board's watchdog and seeded link faults.
///
/// Without --port it creates a pseudo-terminal pair and prints `PTY <path>` (the path a host
/// opens) as the first line on stdout. Tracing goes to stderr (RUST_LOG filters it, default
/// info). On --seconds, SIGINT or SIGTERM it writes the report and exits 0.
#[derive(Debug, Parser)]
#[command(name = "proprio-fakeboard", version)]
pub struct Args {
    /// Serial device to open instead of creating a pseudo-terminal.
    #[arg(long, value_name = "PATH")]
    pub port: Option<String>,
    /// Baud rate for --port, 9600 to 100000000 as gateway.toml's serial.baud (a
    /// pseudo-terminal ignores it).
    #[arg(long, default_value_t = 3_000_000, value_parser = cli::count(9600u32..=100_000_000))]
    pub baud: u32,
    /// Robot description: Table I parameters, supply, motor map.
    #[arg(long, value_name = "FILE", default_value = "config/robot.toml")]
    pub robot: PathBuf,
    /// Seed of all sensor noise and fault injection (default 0, or the scenario's `[run]` seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Simulate the whole robot in this scenario's world (config/scenarios/*.toml) instead of
    /// four legs in free air. The scenario then sets the truth, delay, supply, sensors, link
    /// faults and start pose, so those flags cannot be given with it.
    #[arg(long, value_name = "FILE", conflicts_with_all = [
        "truth", "truth_delay_ms", "supply_v", "sag_v_per_s", "encoder_bits", "encoder_noise",
        "velocity_noise", "toe", "corrupt_rate", "drop_rate", "duplicate_rate", "garbage_rate",
        "stall_at_ms", "stall_ms", "substeps",
    ])]
    pub scenario: Option<PathBuf>,
    /// Write each truth event of the scenario's world here as a JSON line, as it happens.
    #[arg(long, value_name = "PATH", requires = "scenario")]
    pub truth_log: Option<PathBuf>,
    /// Time each state frame on the wire → the command computed from it decoded, into the
    /// report's `loop_timing` (host clock). The command source must stamp the state in its PWM,
    /// as `proprio bench loop`'s does (`proprio_fakeboard::looptime`).
    #[arg(long)]
    pub loop_timing: bool,
    /// With --loop-timing: stop (as on SIGINT, the report written) once this many states were
    /// answered, 1 to 100000000.
    #[arg(long, value_name = "N", requires = "loop_timing", value_parser = cli::count(1u64..=100_000_000))]
    pub loop_answers: Option<u64>,
    /// Exit after this much board time, s, 0 to 1000000 (default: run until SIGINT/SIGTERM).
    #[arg(long, value_name = "S", value_parser = cli::within(0.0, cli::MAX_SECONDS))]
    pub seconds: Option<f64>,
    /// Board id announced in the Hello.
    #[arg(long, default_value_t = BoardConfig::default().board_id)]
    pub board_id: u32,
    /// Protocol version announced in the Hello (to test that a host refuses a mismatch).
    #[arg(long, value_name = "N", default_value_t = proprio_wire::PROTOCOL_VERSION)]
    pub protocol_version: u16,
    /// No valid command for this long → zero PWM and a latched watchdog timeout, 1 to 60000.
    #[arg(long, value_name = "MS", default_value_t = 50, value_parser = cli::count(BOARD_TIMEOUT_MS))]
    pub board_timeout_ms: u32,
    /// RK4 substeps per 1 ms tick, 1 to 1000.
    #[arg(long, default_value_t = 10, value_parser = cli::count(SUBSTEPS))]
    pub substeps: u32,
    /// Encoder resolution, bits per revolution, 0 (no quantisation) to 24.
    #[arg(long, value_name = "BITS", default_value_t = SensorConfig::default().encoder_bits, value_parser = cli::count(ENCODER_BITS))]
    pub encoder_bits: u32,
    /// Encoder noise, standard deviation in rad.
    #[arg(long, value_name = "RAD", default_value_t = SensorConfig::default().encoder_noise_rad)]
    pub encoder_noise: f64,
    /// Rate noise, standard deviation in rad/s.
    #[arg(long, value_name = "RAD_S", default_value_t = SensorConfig::default().velocity_noise_rad_s)]
    pub velocity_noise: f64,
    /// Supply voltage at start, V (default: robot.toml's nominal voltage).
    #[arg(long, value_name = "V")]
    pub supply_v: Option<f64>,
    /// Linear supply sag, V/s.
    #[arg(long, value_name = "V_PER_S", default_value_t = 0.0)]
    pub sag_v_per_s: f64,
    /// Truth parameter factors, e.g. I1=1.1,Kt=0.97 (keys: I1 I2 Jr Kt R m1 m2 b_j tau_s
    /// tau_k b_m).
    #[arg(long, value_name = "LIST", default_value = "")]
    pub truth: String,
    /// Truth actuation delay, ms (default: robot.toml's actuation.delay_ms).
    #[arg(long, value_name = "MS")]
    pub truth_delay_ms: Option<f64>,
    /// Start pose of every leg as a toe point X,Z in the leg frame, m, each -0.3 to 0.3 (as a
    /// scenario's robot.toe_x and toe_z).
    #[arg(long, value_name = "X,Z", allow_hyphen_values = true, value_parser = cli::pair(-0.3, 0.3))]
    pub toe: Option<[f64; 2]>,
    /// Per-byte probability of flipping one bit of a sent frame.
    #[arg(long, value_name = "R", default_value_t = 0.0)]
    pub corrupt_rate: f64,
    /// Per-frame probability of not sending it.
    #[arg(long, value_name = "R", default_value_t = 0.0)]
    pub drop_rate: f64,
    /// Per-frame probability of sending it twice.
    #[arg(long, value_name = "R", default_value_t = 0.0)]
    pub duplicate_rate: f64,
    /// Per-tick probability of a burst of 1–64 random bytes.
    #[arg(long, value_name = "R", default_value_t = 0.0)]
    pub garbage_rate: f64,
    /// Start of a stall (nothing sent), ms of board time, 0 to 86400000 (as a scenario's
    /// link.stall_at_ms).
    #[arg(long, value_name = "T", requires = "stall_ms", value_parser = cli::count(0u64..=86_400_000))]
    pub stall_at_ms: Option<u64>,
    /// Length of the stall, ms, 0 to 3600000 (as a scenario's link.stall_ms).
    #[arg(long, value_name = "N", requires = "stall_at_ms", value_parser = cli::count(0u64..=3_600_000))]
    pub stall_ms: Option<u64>,
    /// Write the JSON report (counters, truth) here at exit; it also goes to stderr.
    #[arg(long, value_name = "PATH")]
    pub report: Option<PathBuf>,
    /// Write a CSV line per frame tried: seq,board_time_us,corrupted,dropped,p0..p7,kind.
    #[arg(long, value_name = "PATH")]
    pub sent_log: Option<PathBuf>,
    /// Simulation only: read the host's commands on the bus under this prefix and hold the
    /// world's next tick while the host lags more than --pace-after-ms behind (a machine
    /// stall the robot would not see; see `proprio_fakeboard::pacing`).
    #[arg(long, value_name = "PREFIX")]
    pub pace_prefix: Option<String>,
    /// Host lag that still runs in real time, board ms (1–1000).
    #[arg(long, value_name = "MS", default_value_t = PaceRule::default().after_ticks, requires = "pace_prefix", value_parser = cli::count(1u64..=1000))]
    pub pace_after_ms: u64,
    /// Longest hold of one tick, ms of wall time (1–60000); a host behind for longer is not
    /// waited for again until it publishes a newer command.
    #[arg(long, value_name = "MS", default_value_t = PaceRule::default().max_hold_ns / 1_000_000, requires = "pace_prefix", value_parser = cli::count(1u64..=60_000))]
    pub pace_max_ms: u64,
    /// Real-time setup of this process: --cpu N, --lock-memory.
    #[command(flatten)]
    pub rt: proprio_rt::RtArgs,
}

impl Args {
    /// The host-pacing rule, if --pace-prefix asks for it.
    pub fn pace_rule(&self) -> Result<Option<(String, PaceRule)>> {
        let Some(prefix) = &self.pace_prefix else { return Ok(None) };
        let rule =
            PaceRule { after_ticks: self.pace_after_ms, max_hold_ns: self.pace_max_ms * 1_000_000 };
        Ok(Some((prefix.clone(), rule)))
    }

    /// The board configuration these flags describe.
    pub fn board_config(&self) -> Result<BoardConfig> {
        if let Some(path) = &self.scenario {
            let mut scenario = Scenario::load(path)?;
            if let Some(seed) = self.seed {
                scenario.run.seed = seed;
            }
            return Ok(BoardConfig {
                board_id: self.board_id,
                protocol_version: self.protocol_version,
                board_timeout_ms: self.board_timeout_ms,
                ..BoardConfig::for_scenario(&scenario)
            });
        }
        let initial_pose = match self.toe {
            None => InitialPose::STANDING,
            Some(toe) => InitialPose::Toe([Vec2::from(toe); 4]),
        };
        Ok(BoardConfig {
            seed: self.seed.unwrap_or(0),
            board_id: self.board_id,
            protocol_version: self.protocol_version,
            board_timeout_ms: self.board_timeout_ms,
            substeps: self.substeps,
            supply_v: self.supply_v,
            sag_v_per_s: self.sag_v_per_s,
            truth: TruthScale {
                delay_ms: self.truth_delay_ms,
                ..parse_truth(&self.truth).context("--truth")?
            },
            initial_pose,
            sensors: SensorConfig {
                encoder_bits: self.encoder_bits,
                encoder_noise_rad: self.encoder_noise,
                velocity_noise_rad_s: self.velocity_noise,
            },
            faults: FaultConfig {
                corrupt_rate: self.corrupt_rate,
                drop_rate: self.drop_rate,
                duplicate_rate: self.duplicate_rate,
                garbage_rate: self.garbage_rate,
                stall: match (self.stall_at_ms, self.stall_ms) {
                    (Some(at_ms), Some(ms)) => Some(Stall { at_ms, ms }),
                    _ => None,
                },
            },
            wiring: Default::default(),
            world: None,
        })
    }

    /// `e` in the words of the flag that set the value, when a flag did (the board's own check
    /// is the flags' range check): `--drop-rate = 1.5 is out of range (allowed: 0 to 1)`.
    pub fn name_flag(&self, e: BoardError) -> anyhow::Error {
        let BoardError::OutOfRange { key, value, allowed } = &e else { return e.into() };
        let from_flags = self.scenario.is_none();
        match key.strip_prefix("truth.") {
            // Without --truth-delay-ms the delay is robot.toml's (too long for --substeps).
            Some("delay_ms") if self.truth_delay_ms.is_none() => e.into(),
            Some("delay_ms") => {
                anyhow!("--truth-delay-ms = {value} is out of range (allowed: {allowed})")
            }
            Some(name) if from_flags => {
                anyhow!("--truth {name}={value} is out of range (allowed: {allowed})")
            }
            Some(_) => e.into(),
            None => match FLAG_OF_KEY.iter().find(|(k, _)| *k == key.as_str()) {
                Some((k, flag)) if from_flags || *k == "board_timeout_ms" => {
                    anyhow!("{flag} = {value} is out of range (allowed: {allowed})")
                }
                _ => e.into(),
            },
        }
    }

    /// Ticks to run, `None` for until a signal.
    pub fn ticks(&self) -> Option<u64> {
        self.seconds.map(|s| (s * 1000.0).round() as u64)
    }
}
