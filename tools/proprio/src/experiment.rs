//! `proprio experiment`: the paper's experiments, re-run on the simulated robot.
//!
//! # `proprio experiment table2`
//! Paper Table II (section II.D): the online observer's position residual r_θ (eq. 6) summed
//! over one free-swing cycle at 1.25 strides/s, full model (eq. 1) against reduced (eq. 8),
//! at 1000 and 200 Hz; and the residual-against-tracking-error plots of Figs. 3 (free swing)
//! and 4 (trotting on the floor).
//!
//! ## The run
//! The simulated board with the scenario's world (`--scenario`, default
//! `config/scenarios/free-swing.toml`: the body held in the air, truth parameters a few per cent
//! off the nominal ones, quantised and noisy encoders) runs in the lockstep harness (gateway
//! core, real byte path, simulated clock: deterministic). A PD controller (eq. 5, gains from
//! `gait.toml` `[pd]`) drives every leg around the ground-trot triangle of `gait.toml` `[trot]`
//! (period 800 ms = 1.25 strides/s, diagonal pairs half a period apart) from board time 0. After
//! `--settle-cycles` periods (default 3: the legs start at rest under the hips and are on the
//! periodic motion within about 100 ms), one period of 800 samples is measured. The plots use
//! front-left leg; the table the four legs.
//!
//! ## What Table II's numbers are here
//! - **1000 Hz**: the online observer predicting H = 5 ms ahead (from the state measured 5 ms
//!   ago and the PWM that acted since), updated on every 1 ms sample.
//! - **200 Hz**: the same 5 ms prediction, updated on every 5th sample only: the paper's
//!   observer step "extended to 5 ms" at 200 Hz (II.D). `observer.toml` reads the same way: the
//!   rate is `update_every_ms` ("5 = the paper's 200 Hz"), the horizon a separate 5 ms.
//!   Why 5 ms at 1000 Hz too: the paper finds the lower rate changes the error by 1.5 % and the
//!   reduced/full ratio not at all (2.19 against 2.20), which is what resampling one prediction
//!   gives, not what a 1 ms against a 5 ms prediction gives; and over 1 ms the two models
//!   differ by ~1e-5 rad, far below a 14-bit encoder count (3.8e-4 rad), so a one-step (H = 1
//!   ms) sum measures the encoders, not the model. That one-step reading is printed beside the
//!   table (and kept in `table2.json`), not used as a row. (The observer crate's own Table II
//!   test, on ideal sensors, labels H = 1 ms "1000 Hz" and also runs H = 5 ms at 1 kHz.)
//! - **Error**: for each leg, the sum over the cycle's 800 one-millisecond samples of the
//!   observer's latest r_θ, which between two 200 Hz updates is held, so each 5 ms update counts
//!   5 times: the sum is on the per-millisecond scale at both rates (the paper's cost was "total
//!   error per millisecond (per update)", II.B). The table gives the mean of the four legs' sums,
//!   rad.
//! - The PD loop runs at 1 kHz in all four rows, so they all see the very same leg motion (the
//!   paper, too, compared the models on one recorded motion). Everything else about the
//!   observer (integrator, PWM source) comes from `--observer-config`.
//!
//! ## Which command the observer is given
//! In the lockstep harness (as with the processes) the command computed from state k reaches
//! the board, which pushes it into its actuation delay, [`COMMAND_LAG_TICKS`] ticks later. The
//! observer is handed, with state k, the command the board takes in at tick k, so its own delay
//! line (robot.toml `actuation.delay_ms`) reproduces the PWM that really acts (with
//! `online.pwm = "applied"` it is handed the board's acting PWM instead). The lag is checked
//! against the board on every tick. The offline reference (the observer crate's
//! [`OfflineReference`]) is simulated with the loop's whole delay, actuation delay plus that lag.
//!
//! ## The plots (`--out DIR`, default `runs/table2-<UTC timestamp>`)
//! `fig3a-free-swing-position`, `fig3b-free-swing-velocity` (from `--scenario`) and
//! `fig4a-floor-position`, `fig4b-floor-velocity` (from `--floor-scenario`, default
//! `config/scenarios/flat.toml`: the same trot on the floor), each as `.png` and `.svg`, for the
//! front-left leg over the measured cycle: the offline residual, the online residual (the
//! observer as `--observer-config` sets it) and the PD tracking error, with the expected stance
//! shaded green as in the paper, and on the floor the truth's touchdown and lift-off marked.
//! - Position tracking error `(|θd0 − θ0| + |θd1 − θ1|)/2`: the same mean of absolute values as
//!   r_θ, so the curves compare like for like.
//! - Velocity tracking error `(|θ̇d0 − θ̇0| + |θ̇d1 − θ̇1|)/2` with θ̇d the trajectory's own rate
//!   (`J(θd)⁻¹ · dP/dt` along the triangle). The PD law itself uses θ̇d = 0 (eq. 5), but the
//!   paper's Figs. 3b/4b plot the error against the trajectory, and against 0 the "error" would
//!   be just the leg's speed.
//! - `table2.json` beside them holds the rows and the settings.

use anyhow::{bail, ensure, Context};
use clap::{Args, Subcommand};
use proprio_bus::{motor_index, set_leg_pair, BehaviorStatus, Command, State, NUM_MOTORS};
use proprio_config::RobotConfig;
use proprio_gait::{GaitConfig, Leg, Trot};
use proprio_gateway::Limits;
use proprio_lockstep::{Answering, Controller, Harness, TrotSchedule};
use proprio_model::motor::{clamp_pwm, pwm_limit};
use proprio_model::{LegKinematics, LegParams, LegState, Vec2};
use proprio_observer::config::ModelChoice;
use proprio_observer::{
    Observer, ObserverConfig, OfflineReference, OfflineSettings, PwmSource, SAMPLE_PERIOD_S,
};
use proprio_plot::{Color, Marker, Series, Span, TimeSeries};
use proprio_sim::{ContactKind, Scenario};
use serde_json::json;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct ExperimentArgs {
    #[command(subcommand)]
    command: ExperimentCommand,
}

#[derive(Subcommand, Debug)]
enum ExperimentCommand {
    /// Paper Table II: online residuals of the full and reduced models at 1000 and 200 Hz over
    /// one free-swing cycle, and the residual plots of Figs. 3 and 4.
    Table2(Table2Args),
}

#[derive(Args, Debug)]
pub struct Table2Args {
    /// Directory for the plots and table2.json (default runs/table2-<UTC timestamp>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print only the table, as JSON: [{"model", "rate_hz", "error_rad"}].
    #[arg(long)]
    json: bool,
    /// Robot description (Table I).
    #[arg(long, default_value = "config/robot.toml")]
    robot: PathBuf,
    /// Observer settings (integrator, PWM source; the model and rate are set per row).
    #[arg(long, default_value = "config/observer.toml")]
    observer_config: PathBuf,
    /// The gaits: the ground trot and the PD gains.
    #[arg(long, default_value = "config/gait.toml")]
    gait: PathBuf,
    /// The free-swing world of Table II and Fig. 3.
    #[arg(long, default_value = "config/scenarios/free-swing.toml")]
    scenario: PathBuf,
    /// The floor world of Fig. 4.
    #[arg(long, default_value = "config/scenarios/flat.toml")]
    floor_scenario: PathBuf,
    /// Trot periods run before the measured one.
    #[arg(long, default_value_t = 3, value_parser = proprio_config::cli::count(1u32..=100))]
    settle_cycles: u32,
}

pub fn run(args: &ExperimentArgs) -> anyhow::Result<()> {
    match &args.command {
        ExperimentCommand::Table2(a) => table2(a),
    }
}

/// Ticks from the state a command was computed from to the board taking it in: the harness
/// answers as a gateway without answer wait ([`Answering::Newest`]), so the command computed
/// from state k answers state frame k + 1 and is applied at tick k + 2. Kept at the timing
/// Table II was measured with (docs/results.md §Table II); the observers are handed the
/// command the board takes in, so the lag drops out of what they compare either way.
pub const COMMAND_LAG_TICKS: usize = 2;

/// The paper's Table II, rad.
const PAPER: [(ModelChoice, u32, f64); 4] = [
    (ModelChoice::Full, 1000, 7.57),
    (ModelChoice::Full, 200, 7.68),
    (ModelChoice::Reduced, 1000, 16.60),
    (ModelChoice::Reduced, 200, 16.86),
];

/// Horizon and update period, ms, of the observer at `rate_hz`.
fn horizon_for(rate_hz: u32) -> (f64, f64) {
    match rate_hz {
        1000 => (5.0, 1.0),
        _ => (5.0, 5.0),
    }
}

fn model_name(m: ModelChoice) -> &'static str {
    match m {
        ModelChoice::Full => "full",
        ModelChoice::Reduced => "reduced",
    }
}

/// Everything loaded from the files.
struct Setup {
    robot: RobotConfig,
    observer: ObserverConfig,
    gait: GaitConfig,
    params: LegParams,
    trot: Trot,
}

impl Setup {
    fn load(a: &Table2Args) -> anyhow::Result<Self> {
        let robot: RobotConfig = proprio_config::load(&a.robot)
            .context("cannot load the robot description (pass --robot FILE)")?;
        let observer: ObserverConfig = proprio_config::load(&a.observer_config)
            .context("cannot load the observer settings (pass --observer-config FILE)")?;
        let gait: GaitConfig =
            proprio_config::load(&a.gait).context("cannot load the gaits (pass --gait FILE)")?;
        let params = robot.leg_params();
        let trot = Trot::ground(&gait, &params).context("the ground trot cannot be run")?;
        ensure!(
            trot.steps_per_period(SAMPLE_PERIOD_S).is_some(),
            "the trot's period {} s is not a whole number of 1 ms samples",
            trot.period_s()
        );
        Ok(Self { robot, observer, gait, params, trot })
    }

    /// The gateway's limits: its default command timeout and no cap beyond the drivers'.
    fn limits(&self) -> Limits {
        Limits::for_robot(&self.robot, 5.0, 30.0)
    }

    fn samples_per_period(&self) -> usize {
        self.trot.steps_per_period(SAMPLE_PERIOD_S).unwrap_or(1)
    }

    /// The observer settings with `model` at `rate_hz`.
    fn observer_at(&self, model: ModelChoice, rate_hz: u32) -> ObserverConfig {
        let (horizon, every) = horizon_for(rate_hz);
        let mut c = self.observer.clone();
        c.online.model = model;
        c.online.horizon_ms = horizon;
        c.online.update_every_ms = every;
        // It is handed the command the board takes in, already [`COMMAND_LAG_TICKS`] late.
        c.online.link_lag_ticks = 0;
        c
    }
}

/// The scheduled ground trot (lockstep's [`TrotSchedule`]: PD on the trot's motor-angle
/// targets, paper eq. 5), keeping the behavior status it computed with each command so that
/// several observers can be run side by side on the one motion.
struct TrotPd {
    schedule: TrotSchedule,
    status: BehaviorStatus,
}

impl TrotPd {
    fn new(trot: Trot, params: LegParams) -> Self {
        Self { schedule: TrotSchedule::new(trot, params), status: BehaviorStatus::default() }
    }
}

impl Controller for TrotPd {
    fn step(&mut self, s: &State, now_ns: u64) -> Command {
        let (command, status) = self.schedule.step(s, now_ns);
        self.status = status;
        command
    }
}

/// Observers run side by side on one motion, at most.
const MAX_OBSERVERS: usize = 8;

/// One measured sample of the cycle.
#[derive(Debug, Clone, Copy)]
struct Sample {
    theta: [f64; NUM_MOTORS],
    dtheta: [f64; NUM_MOTORS],
    target: [f64; NUM_MOTORS],
    target_rate: [f64; NUM_MOTORS],
    /// Offline residuals per leg, (r_θ, r_θ̇).
    offline: [(f64, f64); 4],
    /// Online residuals per observer and leg, (r_θ, r_θ̇).
    online: [[(f64, f64); 4]; MAX_OBSERVERS],
    /// The truth's toe contact per leg.
    contact: [bool; 4],
}

impl Sample {
    fn tracking(&self, leg: usize) -> (f64, f64) {
        let m = [motor_index(leg, 0), motor_index(leg, 1)];
        let pos = m.iter().map(|&i| (self.target[i] - self.theta[i]).abs()).sum::<f64>() / 2.0;
        let vel =
            m.iter().map(|&i| (self.target_rate[i] - self.dtheta[i]).abs()).sum::<f64>() / 2.0;
        (pos, vel)
    }
}

/// A measured cycle.
struct Cycle {
    /// First tick of the cycle.
    start_tick: usize,
    samples: Vec<Sample>,
    /// Largest change of the truth's motor angles from the period before, rad.
    periodicity_rad: f64,
}

/// Runs `scenario_file` with the trot and the `observers`, and measures the cycle after
/// `settle` periods.
fn run_cycle(
    setup: &Setup,
    scenario_file: &Path,
    observers: &[ObserverConfig],
    settle: u32,
) -> anyhow::Result<Cycle> {
    ensure!(observers.len() <= MAX_OBSERVERS, "at most {MAX_OBSERVERS} observers");
    let scenario = Scenario::load(scenario_file)
        .with_context(|| format!("cannot load the scenario {}", scenario_file.display()))?;
    let controller = TrotPd::new(setup.trot, setup.params);
    let mut harness = Harness::new(&setup.robot, &scenario, None, setup.limits(), controller)
        .context("cannot start the simulated board")?
        .answering(Answering::Newest);
    let mut obs: Vec<Observer> = observers
        .iter()
        .map(|c| Observer::new(&setup.robot, c, &setup.gait))
        .collect::<Result<_, _>>()
        .context("cannot build the observer")?;

    let n = setup.samples_per_period();
    let start = settle as usize * n;
    let total = start + n;
    // Commands, indexed by the tick of the state they were computed from.
    let mut commands: Vec<[f64; NUM_MOTORS]> = Vec::with_capacity(total);
    let mut truth_theta: Vec<[f64; NUM_MOTORS]> = Vec::with_capacity(total);
    let mut samples = Vec::with_capacity(n);
    let mut offline: Option<OfflineReference> = None;
    let loop_delay_s = setup.robot.delay_s() + COMMAND_LAG_TICKS as f64 * SAMPLE_PERIOD_S;
    let settings = OfflineSettings::from_config(&setup.observer.offline, setup.robot.motor.i_max);

    for k in 0..total {
        let step = harness.step();
        let truth = *step.truth;
        let (Some(state), Some(command)) = (step.state, step.command) else {
            bail!("no state frame at tick {k}: the scenario's link faults break the experiment");
        };
        ensure!(state.board_time_us == k as u64 * 1000, "state of tick {k} out of order");
        commands.push(command.pwm);
        truth_theta.push(truth.theta());
        let status = harness.controller().status;
        let taken = k.checked_sub(COMMAND_LAG_TICKS).map_or([0.0; NUM_MOTORS], |i| commands[i]);
        let board = harness.board();
        if k >= 50 {
            check_lag(k, &taken, &board.applied_pwm(), setup, state.supply_v)?;
        }
        let acting: [f64; NUM_MOTORS] = std::array::from_fn(|m| board.acting_pwm(m / 2)[m % 2]);
        let mut online = [[(0.0, 0.0); 4]; MAX_OBSERVERS];
        for (i, (o, c)) in obs.iter_mut().zip(observers).enumerate() {
            let pwm = match c.online.pwm {
                PwmSource::Commanded => &taken,
                PwmSource::Applied => &acting,
            };
            let r = o.step(&state, pwm, &status);
            ensure!(k < start || r.online_valid == 1, "online residuals not valid at tick {k}");
            online[i] = std::array::from_fn(|l| (r.online_r_pos[l], r.online_r_vel[l]));
        }
        if k < start {
            continue;
        }
        // Built at the supply measured when the cycle starts, as the observer rebuilds it.
        let reference = match &mut offline {
            Some(r) => r,
            slot @ None => slot.insert(
                OfflineReference::new(
                    &setup.params,
                    &setup.trot,
                    state.supply_v,
                    loop_delay_s,
                    &settings,
                )
                .context("cannot build the offline reference")?,
            ),
        };
        let mut sample = Sample {
            theta: state.theta,
            dtheta: state.dtheta,
            target: status.target_theta,
            target_rate: [0.0; NUM_MOTORS],
            offline: [(0.0, 0.0); 4],
            online,
            contact: truth.toes.map(|t| t.kind != ContactKind::None),
        };
        for l in 0..4 {
            let measured =
                LegState::new(Vec2::from(state.leg(l).theta), Vec2::from(state.leg(l).dtheta));
            let r = reference.residual(status.phase[l], &measured);
            sample.offline[l] = (r.pos, r.vel);
            let rate = target_rate(setup, status.phase[l]);
            set_leg_pair(&mut sample.target_rate, l, rate.into());
        }
        samples.push(sample);
    }
    if let Some(fall) = harness.world().fell() {
        bail!("the robot fell in {}: {fall:?}", scenario_file.display());
    }
    let periodicity_rad = (start..total)
        .flat_map(|k| {
            let (a, b) = (truth_theta[k], truth_theta[k - n]);
            (0..NUM_MOTORS).map(move |m| (a[m] - b[m]).abs())
        })
        .fold(0.0, f64::max);
    Ok(Cycle { start_tick: start, samples, periodicity_rad })
}

/// Verifies that the board took in, at tick `k`, the command computed [`COMMAND_LAG_TICKS`]
/// ticks before: the observer's PWM would otherwise be misaligned with the truth's.
fn check_lag(
    k: usize,
    expected: &[f64; NUM_MOTORS],
    applied: &[f64; NUM_MOTORS],
    setup: &Setup,
    supply_v: f64,
) -> anyhow::Result<()> {
    let l = setup.limits();
    let limit = pwm_limit(l.i_max, l.r, supply_v).min(l.max_pwm);
    // The wire carries 1/32767 steps; the gateway clamps at the voltage it last measured.
    let worst = expected
        .iter()
        .zip(applied)
        .map(|(e, a)| (clamp_pwm(*e, limit) - a).abs())
        .fold(0.0, f64::max);
    ensure!(
        worst < 2e-4,
        "tick {k}: the board applied a PWM {worst:.2e} away from the command of {COMMAND_LAG_TICKS} \
         ticks before: the harness's command timing changed (COMMAND_LAG_TICKS)"
    );
    Ok(())
}

/// θ̇d of the trajectory at `phase`: `J(θd)⁻¹ · dP/dt`.
fn target_rate(setup: &Setup, phase: f64) -> Vec2 {
    let Ok(theta_d) = setup.trot.theta_at_phase(&setup.params, phase) else {
        return Vec2::zeros();
    };
    let toe_rate = setup.trot.path().toe_rate(phase) / setup.trot.period_s();
    let j = LegKinematics::new(&setup.params, theta_d).jacobian();
    j.try_inverse().map_or(Vec2::zeros(), |inv| inv * toe_rate)
}

/// One row of Table II.
#[derive(Debug, Clone, Copy)]
struct Row {
    model: ModelChoice,
    rate_hz: u32,
    error_rad: f64,
    paper_rad: f64,
}

/// Per leg, the sum over the cycle of `value`; the mean of the four legs.
fn summed(cycle: &Cycle, value: impl Fn(&Sample, usize) -> f64) -> f64 {
    let per_leg = (0..4).map(|l| cycle.samples.iter().map(|s| value(s, l)).sum::<f64>());
    per_leg.sum::<f64>() / 4.0
}

/// What the run found besides the table.
struct Extras {
    /// The one-step reading at 1000 Hz (H = 1 ms): full, reduced.
    one_step: (f64, f64),
    /// The offline residual over the same cycle.
    offline: f64,
}

fn table2(a: &Table2Args) -> anyhow::Result<()> {
    let setup = Setup::load(a)?;
    let mut configs: Vec<ObserverConfig> =
        PAPER.iter().map(|&(m, rate, _)| setup.observer_at(m, rate)).collect();
    // The one-step reading of "1000 Hz", reported beside the table.
    for model in [ModelChoice::Full, ModelChoice::Reduced] {
        let mut c = setup.observer.clone();
        c.online.model = model;
        c.online.horizon_ms = 1.0;
        c.online.update_every_ms = 1.0;
        configs.push(c);
    }
    // The plots' online residual: the observer as configured.
    configs.push(setup.observer.clone());
    let plot_observer = configs.len() - 1;

    let swing = run_cycle(&setup, &a.scenario, &configs, a.settle_cycles)?;
    let online_sum = |i: usize| summed(&swing, |s, l| s.online[i][l].0);
    let rows: Vec<Row> = PAPER
        .iter()
        .enumerate()
        .map(|(i, &(model, rate_hz, paper_rad))| Row {
            model,
            rate_hz,
            error_rad: online_sum(i),
            paper_rad,
        })
        .collect();
    let extras = Extras {
        one_step: (online_sum(PAPER.len()), online_sum(PAPER.len() + 1)),
        offline: summed(&swing, |s, l| s.offline[l].0),
    };
    let floor = run_cycle(&setup, &a.floor_scenario, &configs[plot_observer..], a.settle_cycles)?;

    let out =
        a.out.clone().unwrap_or_else(|| PathBuf::from(format!("runs/table2-{}", timestamp())));
    let online = &setup.observer.online;
    let online_name = format!(
        "{}, H {} ms, every {} ms",
        model_name(online.model),
        online.horizon_ms,
        online.update_every_ms
    );
    let mut files = Vec::new();
    for (cycle, index, figure) in
        [(&swing, plot_observer, Figure::FreeSwing), (&floor, 0, Figure::Floor)]
    {
        files.extend(plot_cycle(&setup, cycle, index, figure, &online_name, &out)?);
    }

    let row_json = |model: ModelChoice, rate_hz: u32, error_rad: f64| json!({"model": model_name(model), "rate_hz": rate_hz, "error_rad": error_rad});
    let json_rows: Vec<_> =
        rows.iter().map(|r| row_json(r.model, r.rate_hz, r.error_rad)).collect();
    let report = json!({
        "rows": json_rows,
        "paper": rows.iter().map(|r| row_json(r.model, r.rate_hz, r.paper_rad)).collect::<Vec<_>>(),
        "definition": {
            "error": "per leg, the sum over the cycle's 1 ms samples of the online observer's latest r_θ (eq. 6; held between updates, so per-ms scale at both rates), mean of the four legs, rad",
            "1000_hz": "horizon 5 ms, updated every 1 ms sample",
            "200_hz": "horizon 5 ms, updated every 5th sample",
            "pd_rate_hz": 1000,
        },
        "one_step_1000_hz": {
            "horizon_ms": 1,
            "full": extras.one_step.0,
            "reduced": extras.one_step.1,
        },
        "offline_error_rad": extras.offline,
        "scenario": a.scenario,
        "floor_scenario": a.floor_scenario,
        "cycle_start_tick": swing.start_tick,
        "samples": swing.samples.len(),
        "periodicity_rad": swing.periodicity_rad,
        "plots": files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>(),
    });
    let table_file = out.join("table2.json");
    std::fs::write(&table_file, serde_json::to_string_pretty(&report)? + "\n")
        .with_context(|| format!("cannot write {}", table_file.display()))?;

    if a.json {
        println!("{}", serde_json::Value::Array(json_rows));
        return Ok(());
    }
    print_table(&rows, &extras, &swing, a);
    println!("plots and table2.json in {}:", out.display());
    for f in &files {
        println!("  {}", f.display());
    }
    Ok(())
}

fn print_table(rows: &[Row], extras: &Extras, swing: &Cycle, a: &Table2Args) {
    println!("Table II: online position residual r_θ over one free-swing cycle, 1.25 strides/s");
    println!("{:<8} {:>9} {:>12} {:>12}", "model", "rate", "ours (rad)", "paper (rad)");
    for r in rows {
        println!(
            "{:<8} {:>6} Hz {:>12.4} {:>12.2}",
            model_name(r.model),
            r.rate_hz,
            r.error_rad,
            r.paper_rad
        );
    }
    let find = |m: ModelChoice, rate: u32| {
        rows.iter().find(|r| r.model == m && r.rate_hz == rate).copied()
    };
    let mut ordered = true;
    for rate in [1000, 200] {
        if let (Some(f), Some(r)) =
            (find(ModelChoice::Full, rate), find(ModelChoice::Reduced, rate))
        {
            println!(
                "reduced/full at {rate:>4} Hz: ours {:.2}, paper {:.2}",
                r.error_rad / f.error_rad,
                r.paper_rad / f.paper_rad
            );
            ordered &= f.error_rad < r.error_rad;
        }
    }
    println!(
        "Table II's ordering, full below reduced at both rates: {}",
        if ordered { "holds" } else { "DOES NOT HOLD" }
    );
    println!();
    println!(
        "error:   per leg, the sum over the cycle's {} samples (1 ms) of the observer's latest r_θ \
         (eq. 6),",
        swing.samples.len()
    );
    println!("         held between updates (per-ms scale at both rates); mean of the four legs");
    println!("1000 Hz: prediction horizon 5 ms, updated every sample");
    println!("200 Hz:  prediction horizon 5 ms, updated every 5th sample (the paper's 5 ms step)");
    println!("         the PD loop runs at 1 kHz in every row: all four see the same motion");
    println!(
        "one-step 1000 Hz (horizon 1 ms): full {:.4}, reduced {:.4} rad: the models differ by far \
         less than",
        extras.one_step.0, extras.one_step.1
    );
    println!(
        "         a 14-bit encoder count in 1 ms, so the encoders' noise decides that reading"
    );
    println!("offline reference over the same cycle: {:.4} rad", extras.offline);
    println!(
        "cycle:   ticks {}..{} of {} (after {} periods; truth periodic to {:.1e} rad)",
        swing.start_tick,
        swing.start_tick + swing.samples.len(),
        a.scenario.display(),
        a.settle_cycles,
        swing.periodicity_rad
    );
}

/// Which of the paper's figures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Figure {
    /// Fig. 3: free swing.
    FreeSwing,
    /// Fig. 4: trotting on the floor.
    Floor,
}

impl Figure {
    fn stem(self) -> &'static str {
        match self {
            Figure::FreeSwing => "fig3",
            Figure::Floor => "fig4",
        }
    }

    fn world(self) -> &'static str {
        match self {
            Figure::FreeSwing => "free-swing",
            Figure::Floor => "floor",
        }
    }

    fn caption(self) -> &'static str {
        match self {
            Figure::FreeSwing => "free swing (cf. paper Fig. 3",
            Figure::Floor => "trotting on the floor (cf. paper Fig. 4",
        }
    }
}

/// Figs. 3/4 a (position) and b (velocity) for the front-left leg of `cycle`.
fn plot_cycle(
    setup: &Setup,
    cycle: &Cycle,
    observer: usize,
    figure: Figure,
    online_name: &str,
    out: &Path,
) -> anyhow::Result<Vec<PathBuf>> {
    let leg = Leg::FrontLeft.index();
    let n = cycle.samples.len();
    let t: Vec<f64> = (0..n).map(|k| k as f64).collect();
    let col = |f: &dyn Fn(&Sample) -> f64| -> Vec<f64> { cycle.samples.iter().map(f).collect() };
    let off_pos = col(&|s| s.offline[leg].0);
    let off_vel = col(&|s| s.offline[leg].1);
    let on_pos = col(&|s| s.online[observer][leg].0);
    let on_vel = col(&|s| s.online[observer][leg].1);
    let track_pos = col(&|s| s.tracking(leg).0);
    let track_vel = col(&|s| s.tracking(leg).1);

    // The front-left leg's phase offset is 0 and the cycle starts on a period: phase = t/T.
    let period_ms = setup.trot.period_s() * 1e3;
    let flight = setup.trot.flight_window();
    let (lift_ms, td_ms) = (flight.start * period_ms, flight.end * period_ms);
    let stance = [Span::new(0.0, lift_ms), Span::new(td_ms, n as f64)]
        .map(|s| s.label("expected stance").color(Color::LIGHT_GREEN).opacity(0.55));
    // The truth's touchdowns and lift-offs of the leg within the cycle.
    let mut markers = Vec::new();
    for k in 1..n {
        let (before, now) = (cycle.samples[k - 1].contact[leg], cycle.samples[k].contact[leg]);
        if now && !before {
            markers.push(Marker::new(k as f64, "touchdown (truth)").color(Color::BLUE));
        } else if before && !now {
            markers.push(Marker::new(k as f64, "lift-off (truth)").color(Color::PURPLE));
        }
    }
    let online_label = format!("online residual ({online_name})");
    let mut files = Vec::new();
    let panels = [
        ("a", "position", "rad", &off_pos, &on_pos, &track_pos, "PD tracking error |θd − θ|"),
        (
            "b",
            "velocity",
            "rad/s",
            &off_vel,
            &on_vel,
            &track_vel,
            "velocity tracking error against the path's rate",
        ),
    ];
    for (panel, quantity, unit, off, on, track, track_name) in panels {
        let mut fig = TimeSeries::new(
            format!("{quantity} residual and tracking error, {} {panel})", figure.caption()),
            "time in the cycle (ms), front-left leg",
            format!("{quantity} residual, tracking error ({unit})"),
        )
        .series(Series::new("offline residual", &t, off).color(Color::RED))
        .series(Series::new(&online_label, &t, on).color(Color::ORANGE))
        .series(Series::new(track_name, &t, track).color(Color::BLACK).dashed());
        for s in &stance {
            fig = fig.span(s.clone());
        }
        for m in &markers {
            fig = fig.marker(m.clone());
        }
        let stem = format!("{}{panel}-{}-{quantity}", figure.stem(), figure.world());
        let written = fig.write(out, &stem)?;
        files.push(written.png);
        files.push(written.svg);
    }
    Ok(files)
}

/// `YYYYMMDD-HHMMSS`, UTC.
fn timestamp() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (days, rem) = (secs / 86_400, secs % 86_400);
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}{month:02}{day:02}-{:02}{:02}{:02}", rem / 3600, rem % 3600 / 60, rem % 60)
}
