//! The supervision policy of a multi-process run: what the supervisor does when a child dies.
//!
//! Each service has one of two policies:
//! - **stop-all**: its death stops every child and fails the run (`ended_by: "failed"`), as
//!   it always did;
//! - **restart**: it is started again after a backoff — `--restart-backoff-ms`, doubled at
//!   each restart of that child, at most [`BACKOFF_CAP`] — up to `--restart-max` times per run;
//!   one more death fails the run as under stop-all.
//!
//! Only the observer and the behavior can be restarted. Both are stateless across a restart
//! by construction: a new behavior's state machine starts in `Mode::Stand` and acts on the
//! states it receives from then on, a new observer primes its history from fresh states. The
//! gateway cannot: it holds the link to the board and is what keeps the board safe while a
//! command source is gone (zero PWM once no command is fresher than `command_timeout_ms`),
//! and the simulated board is the world itself.
//!
//! Defaults differ by command: `proprio sim` stops all (a simulated run is an experiment — a
//! death is a bug to see, not to hide), `proprio run` restarts the observer and the behavior
//! (on the robot, a service that dies should not end the session). `--restart` chooses for
//! either.
//!
//! This module also reclaims a dead child's bus resources before it is started again
//! ([`remove_dead_nodes_of`]): iceoryx2 keeps a killed process's nodes, with their
//! publishers' and subscribers' slots in each service, until someone removes them, and a
//! service has a fixed number of slots ([`proprio_bus::qos::MAX_PUBLISHERS`]).

use proprio_bus::iceoryx2::config::Config;
use proprio_bus::iceoryx2::node::{Node, NodeState, NodeView};
use proprio_bus::iceoryx2::prelude::CallbackProgression;
use proprio_bus::iceoryx2::service::ipc;
use std::time::Duration;

/// The longest backoff before a restart, however many restarts came before.
pub const BACKOFF_CAP: Duration = Duration::from_secs(30);

/// `--restart-max` unless given.
pub const RESTART_MAX: u32 = 5;

/// `--restart-backoff-ms` unless given.
pub const RESTART_BACKOFF_MS: u64 = 100;

/// A service that can be restarted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Restartable {
    Observer,
    Behavior,
}

impl Restartable {
    pub const ALL: [Restartable; 2] = [Restartable::Observer, Restartable::Behavior];

    /// Its child's name ([`crate::supervise::ChildSpec::name`]).
    pub const fn name(self) -> &'static str {
        match self {
            Restartable::Observer => "observer",
            Restartable::Behavior => "behavior",
        }
    }
}

/// What `--restart` says: the services to restart (empty: `none`, stop-all for every one).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RestartSet(pub Vec<Restartable>);

const ALLOWED: &str = "none, or a comma-separated list of observer, behavior";

/// `--restart`'s parser: `none`, or `observer`, `behavior` or both, comma-separated. Any other
/// name — the gateway and the board included — is refused naming it and what is allowed.
pub fn parse_restart(text: &str) -> Result<RestartSet, String> {
    if text.trim() == "none" {
        return Ok(RestartSet(Vec::new()));
    }
    let mut set = Vec::new();
    for name in text.split(',').map(str::trim) {
        let service =
            Restartable::ALL.into_iter().find(|s| s.name() == name).ok_or_else(|| match name {
                "gateway" | "board" | "fakeboard" => format!(
                    "the {name} cannot be restarted: its death always stops the run (allowed: \
                     {ALLOWED})"
                ),
                _ => format!("`{name}` is not a restartable service (allowed: {ALLOWED})"),
            })?;
        if !set.contains(&service) {
            set.push(service);
        }
    }
    set.sort();
    Ok(RestartSet(set))
}

/// The policy of a run, resolved from the flags and the command's defaults.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Policy {
    /// The services restarted on death; every other child's death stops the run.
    pub restart: Vec<Restartable>,
    /// Restarts of one child a run allows; its next death fails the run.
    pub restart_max: u32,
    /// The backoff before a child's first restart; doubled at each of its next ones, at most
    /// [`BACKOFF_CAP`].
    pub backoff: Duration,
}

impl Policy {
    /// `proprio sim`'s default: stop-all.
    pub fn sim_default() -> RestartSet {
        RestartSet(Vec::new())
    }

    /// `proprio run`'s default: restart the observer and the behavior.
    pub fn run_default() -> RestartSet {
        RestartSet(Restartable::ALL.to_vec())
    }

    /// Whether the child named `child` is restarted on death.
    pub fn restarts(&self, child: &str) -> bool {
        self.restart.iter().any(|s| s.name() == child)
    }

    /// The backoff before the restart of a child restarted `done` times so far.
    pub fn backoff_after(&self, done: u32) -> Duration {
        // 2^done overflows nothing: the shift is capped, and so is the product.
        let factor = 1u32 << done.min(16);
        self.backoff.saturating_mul(factor).min(BACKOFF_CAP)
    }

    /// `stop-all` or `restart` for `child`, as docs and logs say it.
    pub fn describe(&self, child: &str) -> &'static str {
        if self.restarts(child) {
            "restart"
        } else {
            "stop-all"
        }
    }
}

/// Removes the stale bus resources of the dead process `pid`'s nodes (its nodes'
/// registrations and its ports' slots in every service it used); how many nodes were removed.
/// Nodes of live processes are never touched, nor dead nodes of other processes: those are
/// not this run's to judge.
pub fn remove_dead_nodes_of(pid: u32) -> anyhow::Result<u64> {
    let mut dead = Vec::new();
    // The bus's own configuration (`proprio_bus` uses the built-in defaults, never a file).
    Node::<ipc::Service>::list(&Config::default(), |state| {
        if let NodeState::Dead(view) = state {
            if view.details().as_ref().is_some_and(|d| d.process_id().value() == pid as i32) {
                dead.push(view);
            }
        }
        CallbackProgression::Continue
    })
    .map_err(|e| anyhow::anyhow!("cannot list the bus nodes: {e:?}"))?;
    let mut removed = 0;
    for view in dead {
        // Another process may be removing the same node right now: wait for it a little.
        match view.blocking_remove_stale_resources(Duration::from_millis(500)) {
            Ok(()) => removed += 1,
            Err(e) => tracing::warn!(pid, "cannot remove a dead node's resources: {e:?}"),
        }
    }
    Ok(removed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn restart_lists_name_only_restartable_services() {
        use Restartable::*;
        assert_eq!(parse_restart("none").unwrap(), RestartSet(vec![]));
        assert_eq!(parse_restart("behavior").unwrap(), RestartSet(vec![Behavior]));
        assert_eq!(
            parse_restart("behavior, observer,behavior").unwrap(),
            RestartSet(vec![Observer, Behavior])
        );
        let e = parse_restart("observer,gateway").unwrap_err();
        assert!(e.contains("the gateway cannot be restarted") && e.contains(ALLOWED), "{e}");
        let e = parse_restart("behaviour").unwrap_err();
        assert!(e.contains("`behaviour` is not a restartable service"), "{e}");
        assert!(parse_restart("").is_err() && parse_restart("observer,").is_err());
    }

    /// Run as a child of [`a_dead_processs_nodes_are_reclaimed_and_no_others`]: holds a bus
    /// node under `$PROPRIO_TEST_NODE_PREFIX` until killed.
    #[test]
    #[ignore = "a helper process of another test"]
    fn bus_node_holder() {
        let Ok(prefix) = std::env::var("PROPRIO_TEST_NODE_PREFIX") else { return };
        let _bus = proprio_bus::Bus::named(&prefix, "holder", proprio_bus::Wake::Spin).unwrap();
        println!("node up");
        std::thread::sleep(Duration::from_secs(60));
    }

    #[test]
    fn a_dead_processs_nodes_are_reclaimed_and_no_others() {
        use std::io::BufRead;
        let prefix = format!("proprio-test-reclaim-{}", std::process::id());
        let mut holder = std::process::Command::new(std::env::current_exe().unwrap())
            .args(["--exact", "sim::policy::tests::bus_node_holder", "--ignored", "--nocapture"])
            .env("PROPRIO_TEST_NODE_PREFIX", &prefix)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        let pid = holder.id();
        let stdout = holder.stdout.take().unwrap();
        let up = std::io::BufReader::new(stdout)
            .lines()
            .map_while(Result::ok)
            .any(|l| l.contains("node up"));
        // Ours, alive: never touched.
        let live = proprio_bus::Bus::named(&prefix, "live", proprio_bus::Wake::Spin).unwrap();
        holder.kill().unwrap();
        holder.wait().unwrap();
        assert!(up, "the holder did not start");
        assert_eq!(remove_dead_nodes_of(std::process::id()).unwrap(), 0, "a live one");
        assert_eq!(remove_dead_nodes_of(pid).unwrap(), 1);
        assert!(!proprio_bus::dead_node_pids().unwrap().contains(&(pid as i32)));
        let left: Vec<String> =
            proprio_bus::nodes_under(&prefix).unwrap().into_iter().map(|n| n.name).collect();
        assert_eq!(left, ["live"]);
        drop(live);
    }

    #[test]
    fn defaults_differ_by_command_and_backoff_doubles_to_its_cap() {
        assert!(Policy::sim_default().0.is_empty());
        assert_eq!(Policy::run_default().0, Restartable::ALL);
        let p = Policy {
            restart: vec![Restartable::Behavior],
            restart_max: 3,
            backoff: Duration::from_millis(100),
        };
        assert!(p.restarts("behavior") && !p.restarts("observer") && !p.restarts("gateway"));
        assert_eq!(p.describe("gateway"), "stop-all");
        let ms: Vec<u128> = (0..4).map(|n| p.backoff_after(n).as_millis()).collect();
        assert_eq!(ms, [100, 200, 400, 800]);
        assert_eq!(p.backoff_after(40), BACKOFF_CAP);
    }
}
