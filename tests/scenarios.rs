//! Every shipped scenario through the simulated board over a pseudo-terminal, with the gateway
//! and a PD holder as processes: the world runs behind the serial protocol and its truth comes
//! back in the board's report and truth log.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use common::{config, proprio, read_line_starting, realtime_slot, unique_prefix, Proc, TempDir};
use serde_json::Value;
use std::process::Stdio;
use std::time::Duration;

#[test]
fn every_scenario_runs_through_the_simulated_board() {
    let _slot = realtime_slot();
    for name in ["flat", "stairs", "stairs-obstacle", "free-swing"] {
        let prefix = unique_prefix(name);
        let dir = TempDir::new(name);
        let (report, truth) = (dir.path("board.json"), dir.path("truth.jsonl"));
        let mut cmd = proprio();
        cmd.arg("fakeboard")
            .arg("--robot")
            .arg(config("robot.toml"))
            .arg("--scenario")
            .arg(config(&format!("scenarios/{name}.toml")))
            .arg("--report")
            .arg(&report)
            .arg("--truth-log")
            .arg(&truth)
            .stdout(Stdio::piped());
        let mut board = Proc::spawn("fakeboard", cmd);
        let (pty, _) = read_line_starting(board.take_stdout(), "PTY ");
        let mut gw = proprio();
        gw.args(["gateway", "--port", &pty, "--prefix", &prefix])
            .arg("--config")
            .arg(config("gateway.toml"))
            .arg("--robot")
            .arg(config("robot.toml"));
        let mut gw = Proc::spawn("gateway", gw);
        let mut hold = proprio();
        hold.args(["hold", "--prefix", &prefix, "--json"])
            .arg("--robot")
            .arg(config("robot.toml"))
            .stdout(Stdio::piped());
        let mut hold = Proc::spawn("hold", hold);
        std::thread::sleep(Duration::from_millis(1500));
        assert!(hold.stop(Duration::from_secs(5)).success(), "{name}: holder");
        let mut summary = String::new();
        std::io::Read::read_to_string(&mut hold.take_stdout(), &mut summary).unwrap();
        let summary: Value = serde_json::from_str(summary.trim()).unwrap();
        assert!(gw.stop(Duration::from_secs(5)).success(), "{name}: gateway");
        assert!(board.stop(Duration::from_secs(5)).success(), "{name}: board");

        assert!(summary["states"].as_u64().unwrap() > 500, "{name}: {summary}");
        let r: Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
        let world = &r["world"];
        assert!(world.is_object(), "{name}: the report has no world: {r}");
        assert!(world["fell"].is_null(), "{name}: fell while held standing: {world}");
        assert_eq!(world["stairs_climbed"], 0, "{name}");
        // Standing at the start touches no stair or obstacle: the truth log stays empty.
        assert_eq!(
            std::fs::read_to_string(&truth).unwrap(),
            "",
            "{name}: truth events while standing"
        );
        assert!(r["board"]["commands_ok"].as_u64().unwrap() > 500, "{name}: {}", r["board"]);
    }
}
