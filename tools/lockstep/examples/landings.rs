//! Where each bound's toes landed on their treads, for many scenarios: one tab-separated line
//! per bounding leg at the end of its bound (the tread trot's start).
//!
//! `cargo run --release -p proprio-lockstep --example landings -- GAIT SCENARIO...`

mod support;

use proprio_bus::Mode;
use proprio_sim::Scenario;
use std::error::Error;

fn main() -> Result<(), Box<dyn Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let gait = std::path::PathBuf::from(args.first().ok_or("usage: landings GAIT SCENARIO...")?);
    println!("case\tpair\tleg\tstep\tpast_face\trun\trise\tfell");
    for path in &args[1..] {
        let scenario = Scenario::load(path)?;
        let Some(st) = scenario.world.stairs else { continue };
        let mut h = support::climb(&scenario, &gait)?;
        let ticks = (scenario.run.duration_s * 1000.0) as u64;
        let mut last = Mode::Stand;
        let mut lines = Vec::new();
        let mut pair = Mode::Stand;
        for _ in 0..ticks {
            h.step();
            let mode = h.controller().behavior().mode();
            if matches!(mode, Mode::BoundFront | Mode::BoundRear) {
                pair = mode;
            }
            if mode != last
                && mode == Mode::TreadTrot
                && matches!(last, Mode::BoundFront | Mode::BoundRear | Mode::Recover)
            {
                let legs: &[usize] = match pair {
                    Mode::BoundFront => &[0, 1],
                    Mode::BoundRear => &[2, 3],
                    _ => &[],
                };
                for &l in legs {
                    let x = h.world().output().toes[l].position.x;
                    let k = ((x - st.start_x) / st.run).floor();
                    let past = x - st.start_x - k * st.run;
                    lines.push(format!(
                        "{}\t{}\t{l}\t{}\t{past:.3}\t{}\t{}",
                        path,
                        if l < 2 { "front" } else { "rear" },
                        k + 1.0,
                        st.run,
                        st.rise
                    ));
                }
            }
            last = mode;
            if h.world().fell().is_some() || mode.is_final() {
                break;
            }
        }
        let fell = h.world().fell().is_some();
        for l in lines {
            println!("{l}\t{fell}");
        }
    }
    Ok(())
}
