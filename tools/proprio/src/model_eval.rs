//! `proprio model eval`: M, C, G, J, toe and energy of one leg at a given state, for checking
//! the model by hand or from scripts (`--json`).

use anyhow::Context;
use clap::Args;
use proprio_config::{cli, RobotConfig};
use proprio_model::dynamics::{coriolis_matrix, energy, gravity, mass_matrix};
use proprio_model::{LegKinematics, LegState, Mat2, Vec2};
use serde_json::json;
use std::path::PathBuf;

/// The largest |angle| accepted, rad (16 turns): any angle of the leg, and every output finite.
const MAX_ANGLE: f64 = 100.0;
/// The largest |rate| accepted, rad/s: far beyond the motors', and every output finite.
const MAX_RATE: f64 = 10_000.0;

#[derive(Args, Debug)]
pub struct EvalArgs {
    /// Motor angles θ0,θ1 in rad (model frame, from the downward vertical), each -100 to 100.
    #[arg(long, value_name = "A,B", value_parser = cli::pair(-MAX_ANGLE, MAX_ANGLE), allow_hyphen_values = true)]
    theta: [f64; 2],
    /// Motor rates θ̇0,θ̇1 in rad/s, each -10000 to 10000.
    #[arg(long, value_name = "C,D", value_parser = cli::pair(-MAX_RATE, MAX_RATE), allow_hyphen_values = true, default_value = "0,0")]
    dtheta: [f64; 2],
    /// Body pitch in rad, nose-up positive (tilts gravity in the leg frame), -100 to 100.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true, value_parser = cli::within(-MAX_ANGLE, MAX_ANGLE))]
    pitch: f64,
    /// Robot description (Table I).
    #[arg(long, default_value = "config/robot.toml")]
    config: PathBuf,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

/// Everything the command reports.
struct Evaluation {
    m: Mat2,
    c: Mat2,
    j: Mat2,
    g: Vec2,
    k: LegKinematics,
    kinetic: f64,
    potential: f64,
}

fn evaluate(robot: &RobotConfig, args: &EvalArgs) -> Evaluation {
    let p = robot.leg_params();
    let theta = Vec2::from(args.theta);
    let dtheta = Vec2::from(args.dtheta);
    let k = LegKinematics::new(&p, theta);
    let e = energy(&p, &LegState::new(theta, dtheta), args.pitch);
    Evaluation {
        m: mass_matrix(&p, &k),
        c: coriolis_matrix(&p, &k, dtheta),
        j: k.jacobian(),
        g: gravity(&p, &k, args.pitch),
        k,
        kinetic: e.kinetic,
        potential: e.potential,
    }
}

fn rows(m: &Mat2) -> serde_json::Value {
    json!([[m[(0, 0)], m[(0, 1)]], [m[(1, 0)], m[(1, 1)]]])
}

pub fn run(args: &EvalArgs) -> anyhow::Result<()> {
    let robot: RobotConfig = proprio_config::load(&args.config)
        .with_context(|| "cannot load the robot description (pass --config FILE)")?;
    let ev = evaluate(&robot, args);
    if args.json {
        let out = json!({
            "theta": args.theta,
            "dtheta": args.dtheta,
            "pitch": args.pitch,
            "M": rows(&ev.m),
            "C": rows(&ev.c),
            "J": rows(&ev.j),
            "G": [ev.g[0], ev.g[1]],
            "toe": [ev.k.toe[0], ev.k.toe[1]],
            "energy": ev.kinetic + ev.potential,
        });
        println!("{out}");
    } else {
        print_table(args, &ev);
    }
    Ok(())
}

fn print_table(args: &EvalArgs, ev: &Evaluation) {
    let mat = |name: &str, unit: &str, m: &Mat2| {
        println!("{name:<3} {:>14.6e} {:>14.6e}   {unit}", m[(0, 0)], m[(0, 1)]);
        println!("{:<3} {:>14.6e} {:>14.6e}", "", m[(1, 0)], m[(1, 1)]);
    };
    println!(
        "state   θ = ({}, {}) rad   θ̇ = ({}, {}) rad/s   pitch = {} rad",
        args.theta[0], args.theta[1], args.dtheta[0], args.dtheta[1], args.pitch
    );
    println!(
        "toe     P = ({:.6}, {:.6}) m   r = {:.6} m   φ = {:.6} rad   ψ = {:.6} rad",
        ev.k.toe[0], ev.k.toe[1], ev.k.r, ev.k.phi, ev.k.psi
    );
    mat("M", "kg·m²", &ev.m);
    mat("C", "kg·m²/s", &ev.c);
    mat("J", "m/rad", &ev.j);
    println!("G   {:>14.6e} {:>14.6e}   N·m", ev.g[0], ev.g[1]);
    println!(
        "energy  {:.9} J  (kinetic {:.9} + potential {:.9}, hip at height 0)",
        ev.kinetic + ev.potential,
        ev.kinetic,
        ev.potential
    );
}
