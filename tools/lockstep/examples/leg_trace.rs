//! A developer's per-millisecond trace of one leg of one lockstep climb between two times: its
//! phase, the offline and online residuals, the estimated toe force and the toe's true world
//! position and contact, and the footing's extra depth of that leg, for looking at why a contact was or was not detected.
//!
//! `cargo run --release -p proprio-lockstep --example leg_trace -- SCENARIO LEG T0 T1 [GAIT]`

mod support;

use proprio_sim::Scenario;
use std::error::Error;

fn main() -> Result<(), Box<dyn Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: leg_trace SCENARIO LEG T0 T1 [GAIT]";
    let scenario = Scenario::load(args.first().ok_or(usage)?)?;
    let leg: usize = args.get(1).ok_or(usage)?.parse()?;
    let foot = proprio_gait::Leg::from_index(leg).ok_or("LEG is 0 to 3")?;
    let t0: f64 = args.get(2).ok_or(usage)?.parse()?;
    let t1: f64 = args.get(3).ok_or(usage)?.parse()?;
    let gait = args.get(4).map_or(support::config_dir().join("gait.toml"), Into::into);
    let mut h = support::climb(&scenario, &gait)?;
    println!("t\tmode\tphase\toff_rpos\ton_rpos\ton_rvel\tFx_leg\tFz_leg\ttoe_x\ttoe_z\tcontact\tfooting_extra");
    while h.world().time_s() < t1 && h.world().fell().is_none() {
        h.step();
        let w = h.world().output();
        if w.time_s < t0 {
            continue;
        }
        let c = h.controller();
        let r = c.residuals();
        let toe = &w.toes[leg];
        println!(
            "{:.3}\t{:?}\t{:.3}\t{:.3}\t{:.3}\t{:.1}\t{:.1}\t{:.1}\t{:.4}\t{:.4}\t{:?}\t{:.4}",
            w.time_s,
            c.behavior().mode(),
            c.status().phase[leg],
            r.offline_r_pos[leg],
            r.online_r_pos[leg],
            r.online_r_vel[leg],
            r.toe_force[2 * leg],
            r.toe_force[2 * leg + 1],
            toe.position.x,
            toe.position.y,
            toe.kind,
            c.behavior().footing().extra(foot),
        );
    }
    Ok(())
}
