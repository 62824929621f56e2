//! Sample payloads with every field set to something other than its default, and a sink that
//! stalls until released.
#![allow(dead_code)]

use proprio_bus::{
    BehaviorStatus, Command, Detection, LatencyStats, LinkHealth, Residuals, State, TerrainEstimate,
};
use proprio_sim::{ContactKind, Event, FallReason, TruthEvent};
use std::io::{Cursor, Seek, SeekFrom, Write};
use std::sync::{Arc, Condvar, Mutex};

/// A value that differs per sample `i` and per field `k`, exactly representable.
pub fn v(i: u64, k: u64) -> f64 {
    (i as f64) * 0.001 + (k as f64) * 0.125 - 3.0
}

pub fn state(i: u64) -> State {
    State {
        seq: i,
        board_time_us: 1000 * i + 7,
        theta: std::array::from_fn(|k| v(i, k as u64)),
        dtheta: std::array::from_fn(|k| v(i, 10 + k as u64)),
        supply_v: 16.0 + v(i, 1),
        imu_orientation: [v(i, 20), v(i, 21), v(i, 22)],
        imu_rate: [v(i, 23), v(i, 24), v(i, 25)],
        imu_accel: [v(i, 26), v(i, 27), 9.81],
        board_status: (i % 7) as u32,
        last_command_seq: (i as u32).wrapping_sub(1),
        received_ns: 5_000_000_000 + i * 1_000_000,
    }
}

pub fn command(i: u64) -> Command {
    Command {
        seq: i + 1,
        pwm: std::array::from_fn(|k| v(i, k as u64) / 10.0),
        arm: 1,
        rearm: (i % 2) as u8,
        state_seq: i,
        computed_ns: 5_000_000_000 + i * 1_000_000 + 300,
    }
}

pub fn detection(i: u64) -> Detection {
    Detection {
        t_s: i as f64 * 0.001,
        r_pos: v(i, 3),
        r_vel: v(i, 4),
        seq: i,
        leg: (i % 4) as u8,
        kind: (1 + i % 3) as u8,
    }
}

pub fn residuals(i: u64) -> Residuals {
    Residuals {
        seq: i,
        time_ns: 5_000_000_000 + i * 1_000_000 + 500,
        offline_r_pos: std::array::from_fn(|k| v(i, 30 + k as u64)),
        offline_r_vel: std::array::from_fn(|k| v(i, 34 + k as u64)),
        online_r_pos: std::array::from_fn(|k| v(i, 38 + k as u64)),
        online_r_vel: std::array::from_fn(|k| v(i, 42 + k as u64)),
        prediction_theta: std::array::from_fn(|k| v(i, 46 + k as u64)),
        prediction_dtheta: std::array::from_fn(|k| v(i, 54 + k as u64)),
        toe_force: std::array::from_fn(|k| v(i, 62 + k as u64) * 10.0),
        detection: detection(i / 2),
        detections_total: i / 2,
        offline_valid: 1,
        online_valid: (i % 2) as u8,
    }
}

pub fn behavior(i: u64) -> BehaviorStatus {
    BehaviorStatus {
        seq: i,
        time_ns: 5_000_000_000 + i * 1_000_000 + 200,
        gait_time_s: i as f64 * 0.001,
        phase: std::array::from_fn(|k| (v(i, k as u64) + 4.0).fract()),
        expect_touchdown_s: [0.25, -1.0, 0.5, -1.0],
        target_theta: std::array::from_fn(|k| v(i, 70 + k as u64)),
        kp: 0.75,
        kd: 0.0125,
        supply_v: 16.5,
        mode: (i % 8) as u8,
        gait: (i % 4) as u8,
        in_expected_flight: [(i % 2) as u8, 1 - (i % 2) as u8, 0, 1],
    }
}

pub fn link(i: u64) -> LinkHealth {
    let lat = |k: u64| LatencyStats {
        p50: v(i, k) + 10.0,
        p99: v(i, k + 1) + 20.0,
        p999: v(i, k + 2) + 30.0,
        max: 99.5,
        count: i * 100,
    };
    LinkHealth {
        frames_ok: i * 100,
        crc_errors: i,
        malformed: 2 * i,
        oversize: 3,
        unknown_kind: 4,
        resyncs: 5,
        seq_gaps: 6,
        duplicates: 7,
        commands_sent: i * 99,
        commands_zeroed_by_timeout: 8,
        board_status: 9,
        port_open: 1,
        round_trip_us: lat(1),
        frame_in_to_out_us: lat(5),
        answers_waited_out: i % 3,
        command_lag: proprio_bus::CommandLag {
            ticks: [0, i * 90, i * 9, 1, 0, 0, 0, 2],
            beyond: 3,
            none: 8,
        },
    }
}

/// A terrain estimate with some steps unknown (NaN must come back NaN) and some known.
pub fn terrain(i: u64) -> TerrainEstimate {
    let mut t = TerrainEstimate {
        seq: i,
        time_ns: 7_000_000_000 + i,
        board_time_us: i * 1000,
        measurements: i + 1,
        body_x: v(i, 9),
        standing_on: [(i % 3) as u32, (i % 2) as u32],
        steps: (i % 5) as u32,
        ..TerrainEstimate::default()
    };
    for k in 0..(i % 5) as usize {
        t.riser_x[k] = v(i, 10 + k as u64);
        t.tread_z[k] = 0.15 * (k + 1) as f64;
        t.tread_z_sd[k] = 0.02;
    }
    t
}

pub fn truth(i: u64) -> TruthEvent {
    let event = match i % 4 {
        0 => Event::ToeFirstContact { leg: (i % 4) as u8, kind: ContactKind::Riser(1 + i as u32) },
        1 => Event::BodyContact { kind: ContactKind::Edge(2) },
        2 => Event::StairsClimbed { tread: i as u32 },
        _ => Event::Fell { reason: FallReason::Pitch { pitch: 1.25 } },
    };
    TruthEvent { time_s: i as f64 * 0.5, event }
}

/// An in-memory sink whose every write waits until [`Gate::open`].
#[derive(Clone)]
pub struct GatedSink {
    pub data: Arc<Mutex<Cursor<Vec<u8>>>>,
    gate: Arc<(Mutex<bool>, Condvar)>,
}

impl GatedSink {
    pub fn new() -> Self {
        Self {
            data: Arc::new(Mutex::new(Cursor::new(Vec::new()))),
            gate: Arc::new((Mutex::new(false), Condvar::new())),
        }
    }

    pub fn open(&self) {
        *self.gate.0.lock().unwrap() = true;
        self.gate.1.notify_all();
    }

    pub fn bytes(&self) -> Vec<u8> {
        self.data.lock().unwrap().get_ref().clone()
    }

    fn wait(&self) {
        let mut open = self.gate.0.lock().unwrap();
        while !*open {
            open = self.gate.1.wait(open).unwrap();
        }
    }
}

impl Write for GatedSink {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.wait();
        self.data.lock().unwrap().write(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Seek for GatedSink {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.wait();
        self.data.lock().unwrap().seek(pos)
    }
}

/// A scratch directory removed when dropped.
pub struct TempDir(pub std::path::PathBuf);

impl TempDir {
    pub fn new(test: &str) -> Self {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .subsec_nanos();
        let dir = std::env::temp_dir()
            .join(format!("proprio-recording-{test}-{}-{nanos}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        Self(dir)
    }

    pub fn path(&self, name: &str) -> std::path::PathBuf {
        self.0.join(name)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
