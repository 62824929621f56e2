//! A developer's trace of one lockstep climb: every `--every` ms the behavior's mode, the
//! body's true pose, the body's x by the behavior's leg odometry (`odo_x`, from where it
//! started) and each toe's world position and contact, as tab-separated text, for looking at
//! what a gait change does to one case of a survey.
//!
//! `cargo run --release -p proprio-lockstep --example trace -- SCENARIO [GAIT] [EVERY_MS]`

mod support;

use proprio_sim::Scenario;
use std::error::Error;

fn main() -> Result<(), Box<dyn Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scenario = Scenario::load(args.first().ok_or("usage: trace SCENARIO [GAIT] [EVERY_MS]")?)?;
    let gait = args.get(1).map_or(support::config_dir().join("gait.toml"), Into::into);
    let every: u64 = args.get(2).map_or(Ok(10), |s| s.parse())?;
    let mut h = support::climb(&scenario, &gait)?;
    println!("t\tmode\tx\todo_x\tz\tpitch_deg\tvx\ttoes(x,z,contact)\tbody_contact");
    let ticks = (scenario.run.duration_s * 1000.0) as u64;
    let mut final_at = None;
    for k in 0..ticks {
        h.step();
        let w = h.world().output();
        if k % every == 0 || h.world().fell().is_some() {
            let b = w.body;
            let toes: Vec<String> = w
                .toes
                .iter()
                .map(|t| format!("{:.3},{:.3},{:?}", t.position.x, t.position.y, t.kind))
                .collect();
            println!(
                "{:.3}\t{:?}\t{:.3}\t{:.3}\t{:.3}\t{:.1}\t{:.2}\t{}\t{:?}",
                w.time_s,
                h.controller().behavior().mode(),
                b.x,
                h.controller().behavior().terrain().body_x(),
                b.z,
                b.pitch.to_degrees(),
                b.vx,
                toes.join(" "),
                w.body_contact
            );
        }
        if let Some(f) = h.world().fell() {
            println!("fell {f:?}");
            break;
        }
        // Three more seconds after a final mode: does it stand?
        if h.controller().behavior().mode().is_final() {
            final_at.get_or_insert(k);
            if final_at.is_some_and(|f| k >= f + 3000) {
                break;
            }
        }
    }
    Ok(())
}
