//! Command-line flags and their translation into a [`BoardConfig`].

use std::path::PathBuf;

use crate::{
    parse_truth, BoardConfig, FaultConfig, InitialPose, PaceRule, SensorConfig, Stall, TruthScale,
};
use anyhow::{bail, Context, Result};
use clap::Parser;
use proprio_model::Vec2;
use proprio_sim::Scenario;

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
    /// Baud rate for --port (a pseudo-terminal ignores it).
    #[arg(long, default_value_t = 3_000_000)]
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
    /// Exit after this much board time, s (default: run until SIGINT/SIGTERM).
    #[arg(long, value_name = "S")]
    pub seconds: Option<f64>,
    /// Board id announced in the Hello.
    #[arg(long, default_value_t = BoardConfig::default().board_id)]
    pub board_id: u32,
    /// Protocol version announced in the Hello (to test that a host refuses a mismatch).
    #[arg(long, value_name = "N", default_value_t = proprio_wire::PROTOCOL_VERSION)]
    pub protocol_version: u16,
    /// No valid command for this long → zero PWM and a latched watchdog timeout.
    #[arg(long, value_name = "MS", default_value_t = 50)]
    pub board_timeout_ms: u32,
    /// RK4 substeps per 1 ms tick.
    #[arg(long, default_value_t = 10)]
    pub substeps: u32,
    /// Encoder resolution, bits per revolution (0: no quantisation).
    #[arg(long, value_name = "BITS", default_value_t = SensorConfig::default().encoder_bits)]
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
    /// Start pose of every leg as a toe point X,Z in the leg frame, m.
    #[arg(long, value_name = "X,Z", allow_hyphen_values = true)]
    pub toe: Option<String>,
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
    /// Start of a stall (nothing sent), ms of board time.
    #[arg(long, value_name = "T", requires = "stall_ms")]
    pub stall_at_ms: Option<u64>,
    /// Length of the stall, ms.
    #[arg(long, value_name = "N", requires = "stall_at_ms")]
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
    #[arg(long, value_name = "MS", default_value_t = PaceRule::default().after_ticks, requires = "pace_prefix")]
    pub pace_after_ms: u64,
    /// Longest hold of one tick, ms of wall time (1–60000); a host behind for longer is not
    /// waited for again until it publishes a newer command.
    #[arg(long, value_name = "MS", default_value_t = PaceRule::default().max_hold_ns / 1_000_000, requires = "pace_prefix")]
    pub pace_max_ms: u64,
}

impl Args {
    /// The host-pacing rule, if --pace-prefix asks for it.
    pub fn pace_rule(&self) -> Result<Option<(String, PaceRule)>> {
        let Some(prefix) = &self.pace_prefix else { return Ok(None) };
        if !(1..=1000).contains(&self.pace_after_ms) {
            bail!("--pace-after-ms {}: must be 1–1000 ms", self.pace_after_ms);
        }
        if !(1..=60_000).contains(&self.pace_max_ms) {
            bail!("--pace-max-ms {}: must be 1–60000 ms", self.pace_max_ms);
        }
        let rule =
            PaceRule { after_ticks: self.pace_after_ms, max_hold_ns: self.pace_max_ms * 1_000_000 };
        Ok(Some((prefix.clone(), rule)))
    }

    /// The board configuration these flags describe.
    pub fn board_config(&self) -> Result<BoardConfig> {
        if let Some(s) = self.seconds {
            if !(s.is_finite() && s >= 0.0) {
                bail!("--seconds {s}: must be a non-negative number of seconds");
            }
        }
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
        let initial_pose = match &self.toe {
            None => InitialPose::STANDING,
            Some(text) => InitialPose::Toe([parse_point(text).context("--toe")?; 4]),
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
            world: None,
        })
    }

    /// Ticks to run, `None` for until a signal.
    pub fn ticks(&self) -> Option<u64> {
        self.seconds.map(|s| (s * 1000.0).round() as u64)
    }
}

fn parse_point(text: &str) -> Result<Vec2> {
    let (x, z) = text.split_once(',').with_context(|| format!("`{text}` is not X,Z"))?;
    let x: f64 = x.trim().parse().with_context(|| format!("`{x}` is not a number"))?;
    let z: f64 = z.trim().parse().with_context(|| format!("`{z}` is not a number"))?;
    Ok(Vec2::new(x, z))
}
