//! The children of a multi-process run, described as data ([`ChildSpec`]: name, arguments,
//! real-time priority, readiness, output): what [`crate::supervise::start_all`] starts.

use super::plan::Plan;
use super::SimArgs;
use crate::supervise::{Arg, ChildSpec, Output, Readiness};
use std::time::Duration;

/// The children of a multi-process run, in the order they start: the observer and the behavior
/// first, each once it reports it is ready (building the observer's references takes a while),
/// then the simulated board (unless `proprio run` names the real board's port), then the
/// gateway on the board's pseudo-terminal — so that the board's motors are unpowered only as
/// long as the gateway takes to link up: the board's clock runs from its start. Each is
/// `proprio <command> --robot R … --report DIR/<name>.json` under the run's prefix.
pub(super) fn children(args: &SimArgs, plan: &Plan, prefix: &str) -> Vec<ChildSpec> {
    let s = &args.services;
    let report = |name: &str| Arg::from(plan.out.join(format!("{name}.json")));
    let child = |name: &'static str, command: &str, extra: Vec<Arg>| {
        let mut argv: Vec<Arg> = vec![command.into(), "--robot".into(), (&s.robot).into()];
        argv.extend(extra);
        argv.extend(["--report".into(), report(name)]);
        ChildSpec {
            realtime: (!s.no_realtime).then(|| crate::realtime::priority_of(name)),
            output: Output::Prefixed { hide_report_dump: false },
            ..ChildSpec::new(name, argv)
        }
    };
    let mut kids = vec![
        ChildSpec {
            ready: Readiness::Ready(Duration::from_secs(60)),
            ..child(
                "observer",
                "observer",
                vec![
                    "--prefix".into(),
                    prefix.into(),
                    "--config".into(),
                    (&s.observer_config).into(),
                    "--gait".into(),
                    (&s.gait).into(),
                ],
            )
        },
        ChildSpec {
            ready: Readiness::Ready(Duration::from_secs(60)),
            ..child("behavior", "behavior", {
                let mut v: Vec<Arg> =
                    vec!["--prefix".into(), prefix.into(), "--gait".into(), (&s.gait).into()];
                if plan.port.is_none() {
                    // The scenario's [task]; on a real robot, the climb.
                    v.extend(["--scenario".into(), (&args.scenario).into()]);
                }
                v
            })
        },
    ];
    let port = match &plan.port {
        Some(port) => Arg::from(port),
        None => {
            let mut board: Vec<Arg> = vec![
                "--scenario".into(),
                (&args.scenario).into(),
                "--seed".into(),
                plan.seed.to_string().into(),
                "--seconds".into(),
                plan.duration_s.to_string().into(),
                "--truth-log".into(),
                plan.out.join("truth.jsonl").into(),
            ];
            if !args.no_host_pacing {
                board.extend(["--pace-prefix".into(), prefix.into()]);
            }
            kids.push(ChildSpec {
                ready: Readiness::Pty(Duration::from_secs(15)),
                // Its JSON report dump at exit is in board.json.
                output: Output::Prefixed { hide_report_dump: true },
                exit_ends_run: true,
                stop_first: true,
                ..child("board", "fakeboard", board)
            });
            Arg::BoardPty
        }
    };
    kids.push(child(
        "gateway",
        "gateway",
        vec![
            "--port".into(),
            port,
            "--prefix".into(),
            prefix.into(),
            "--config".into(),
            (&s.gateway_config).into(),
        ],
    ));
    kids
}
