//! The gateway's exit report (`--report FILE`, `gateway.json`): the final link health plus what
//! the handshake and the decoder dropped. One type, written by the gateway and read back by the
//! supervisor (`proprio sim`, `proprio run`, `proprio loopback`); a key renamed or missing is an
//! error when it is read, not a zero.

use proprio_bus::{CommandLag, LatencyStats, LinkHealth};
use serde::{Deserialize, Serialize};

/// The whole of the gateway's report.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GatewayReport {
    /// Valid state frames decoded.
    pub frames_ok: u64,
    /// Frames rejected by their CRC.
    pub crc_errors: u64,
    /// Frames with bad COBS or a wrong length for their kind.
    pub malformed: u64,
    /// Frames longer than the largest frame.
    pub oversize: u64,
    /// Frames of an unknown kind byte.
    pub unknown_kind: u64,
    /// Times the decoder skipped bytes to find the next frame.
    pub resyncs: u64,
    /// Bytes the decoder skipped.
    pub bytes_discarded: u64,
    /// Missing state sequence numbers (sum of the gaps).
    pub seq_gaps: u64,
    /// Duplicated state frames dropped.
    pub duplicates: u64,
    /// State frames dropped because they came before the board's hello.
    pub before_hello: u64,
    /// Valid frames of a kind the gateway has no use for.
    pub unexpected: u64,
    /// Command frames written (the disarm at exit included).
    pub commands_sent: u64,
    /// Commands sent as zero PWM because none fresher than the command timeout was on the bus.
    pub commands_zeroed_by_timeout: u64,
    /// The board's last status bits.
    pub board_status: u32,
    /// Board sends a state → the board reports the command computed from it applied, µs.
    pub round_trip_us: LatencyStats,
    /// State frame in → command frame out, µs.
    pub frame_in_to_out_us: LatencyStats,
    /// Board time of the first state answered under an e-stop (SIGUSR1), s; absent without one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estop_at_board_s: Option<f64>,
    /// With an answer wait (`bus.answer_wait_us`, `--answer-wait-us`): states whose command
    /// did not come within the wait.
    #[serde(default)]
    pub answers_waited_out: u64,
    /// How late the answers acted, in board ticks: 1 for the command computed from the state
    /// answered, 2 for the newest command at once ([`CommandLag`]).
    pub command_lag: CommandLag,
}

impl GatewayReport {
    /// The report of link health `h` and the decoder's and handshake's drops.
    pub fn new(h: &LinkHealth, before_hello: u64, unexpected: u64, bytes_discarded: u64) -> Self {
        Self {
            frames_ok: h.frames_ok,
            crc_errors: h.crc_errors,
            malformed: h.malformed,
            oversize: h.oversize,
            unknown_kind: h.unknown_kind,
            resyncs: h.resyncs,
            bytes_discarded,
            seq_gaps: h.seq_gaps,
            duplicates: h.duplicates,
            before_hello,
            unexpected,
            commands_sent: h.commands_sent,
            commands_zeroed_by_timeout: h.commands_zeroed_by_timeout,
            board_status: h.board_status,
            round_trip_us: h.round_trip_us,
            frame_in_to_out_us: h.frame_in_to_out_us,
            estop_at_board_s: None,
            answers_waited_out: h.answers_waited_out,
            command_lag: h.command_lag,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_report_reads_back_and_refuses_a_renamed_key() {
        let h = LinkHealth {
            frames_ok: 10,
            commands_zeroed_by_timeout: 2,
            round_trip_us: LatencyStats { p50: 1.0, p99: 2.0, p999: 3.0, max: 4.0, count: 5 },
            ..LinkHealth::default()
        };
        let mut h = h;
        h.answers_waited_out = 4;
        h.command_lag.ticks[1] = 9;
        h.command_lag.ticks[2] = 1;
        let r = GatewayReport::new(&h, 1, 2, 3);
        assert_eq!((r.answers_waited_out, r.command_lag), (4, h.command_lag));
        let text = serde_json::to_string_pretty(&r).unwrap();
        assert_eq!(serde_json::from_str::<GatewayReport>(&text).unwrap(), r);
        let renamed = text.replace("\"frames_ok\"", "\"frames_good\"");
        let e = serde_json::from_str::<GatewayReport>(&renamed).unwrap_err().to_string();
        assert!(e.contains("frames_good"), "{e}");
        // The lag histogram is no optional extra: a report without it is refused.
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(v["command_lag"]["ticks"][1], 9);
        v.as_object_mut().unwrap().remove("command_lag");
        let e = serde_json::from_value::<GatewayReport>(v).unwrap_err().to_string();
        assert!(e.contains("command_lag"), "{e}");
    }
}
