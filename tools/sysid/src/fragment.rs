//! The estimate as a robot.toml fragment: the `[limb]`, `[motor]` and `[actuation]` keys that
//! were fitted, to paste over `config/robot.toml`'s.

use crate::fit::Report;
use crate::params::Param;
use std::fmt::Write;

/// The fragment's text, commented with where it came from. Only fitted keys are written.
pub fn robot_toml_fragment(report: &Report, source: &str) -> String {
    let e = &report.estimate;
    let fitted = |p: Param| {
        report.coords.iter().any(|c| c == p.name())
            || (report.i1_jr_merged && matches!(p, Param::I1 | Param::Jr))
    };
    let mut s = String::new();
    let _ = writeln!(s, "# proprio sysid estimate (paper II.B) from {source}");
    let _ = writeln!(
        s,
        "# cost {:.3e} rad per update at the estimate ({:.3e} at the nominal values), {} starts",
        report.best_start().cost,
        report.nominal_cost,
        report.starts.len()
    );
    if report.i1_jr_merged {
        let _ = writeln!(
            s,
            "# I1 + Jr = {:.6e} kg·m² was fitted (they are not separately identifiable); the\n\
             # split below keeps robot.toml's nominal ratio: any split gives the same dynamics.",
            e.i1 + e.jr
        );
    }
    let limb: Vec<_> = [(Param::I1, "I1", e.i1), (Param::I2, "I2", e.i2)]
        .into_iter()
        .filter(|(p, ..)| fitted(*p))
        .collect();
    if !limb.is_empty() {
        let _ = writeln!(s, "\n[limb]");
        for (_, k, v) in limb {
            let _ = writeln!(s, "{k} = {v:.6e}");
        }
    }
    let motor: Vec<_> = [(Param::Kt, "Kt", e.kt), (Param::R, "R", e.r), (Param::Jr, "Jr", e.jr)]
        .into_iter()
        .filter(|(p, ..)| fitted(*p))
        .collect();
    if !motor.is_empty() {
        let _ = writeln!(s, "\n[motor]");
        for (_, k, v) in motor {
            let _ = writeln!(s, "{k} = {v:.6e}");
        }
    }
    if fitted(Param::Delay) {
        let _ = writeln!(s, "\n[actuation]\ndelay_ms = {:.3}", e.delay_ms);
    }
    s
}
