//! `proprio plot`: from a synthetic recording with known ranges, it writes a PNG and an SVG per
//! figure whose axes cover the data, with the flight windows and detections it was given; a
//! damaged recording is an error naming the file.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use common::{proprio, TempDir};
use proprio_bus::{
    leg_pair, motor_index, set_leg_pair, BehaviorStatus, Detection, DetectionKind, Residuals,
    State, TerrainEstimate, NUM_LEGS,
};
use proprio_recording::{Overflow, Recorder, RecorderConfig};
use proprio_sim::{ContactKind, Event, TruthEvent};
use serde_json::Value;
use std::f64::consts::TAU;
use std::path::Path;

/// Samples of the synthetic run: 2.5 s at 1 kHz.
const N: u64 = 2500;
/// Each leg's flight window toggles every this many samples.
const FLIGHT_TOGGLE: u64 = 250;

/// What the test recorded, to compare against what the plot reports.
struct Expected {
    /// Per leg: offline and online position residuals (NaN where not valid), velocity residuals,
    /// tracking errors of both motors, toe forces.
    r_pos: [Vec<f64>; NUM_LEGS],
    r_vel: [Vec<f64>; NUM_LEGS],
    tracking: [Vec<f64>; NUM_LEGS],
    force: [Vec<f64>; NUM_LEGS],
}

fn t_of(i: u64) -> f64 {
    i as f64 * 1e-3
}

fn record(path: &Path) -> Expected {
    let rec = Recorder::create(path, RecorderConfig::with_overflow(Overflow::Block)).unwrap();
    let mut ex = Expected {
        r_pos: Default::default(),
        r_vel: Default::default(),
        tracking: Default::default(),
        force: Default::default(),
    };
    let mut detections_total = 0;
    let mut last_detection = Detection::default();
    for i in 0..N {
        let t = t_of(i);
        let log_ns = i * 1_000_000;
        let mut s = State { seq: i, board_time_us: i * 1000, ..State::default() };
        let mut b = BehaviorStatus { seq: i, gait_time_s: t, ..BehaviorStatus::default() };
        let mut r = Residuals { seq: i, ..Residuals::default() };
        // Offline residuals valid for the first 60 %, online after the first 10 %.
        r.offline_valid = u8::from(i < N * 6 / 10);
        r.online_valid = u8::from(i >= N / 10);
        for leg in 0..NUM_LEGS {
            let k = (leg + 1) as f64;
            let phase = TAU * 2.0 * t + leg as f64;
            for j in 0..2 {
                let m = motor_index(leg, j);
                s.theta[m] = 1.0 + 0.3 * phase.sin() - j as f64 * 2.0;
                b.target_theta[m] = s.theta[m] + 0.01 * k * (phase + j as f64).cos();
                ex.tracking[leg].push((b.target_theta[m] - s.theta[m]).abs());
            }
            b.in_expected_flight[leg] = u8::from((i / FLIGHT_TOGGLE + leg as u64) % 2 == 1);
            r.offline_r_pos[leg] = 0.02 * k * phase.sin();
            r.online_r_pos[leg] = 0.005 * k * phase.cos() + 0.01;
            r.offline_r_vel[leg] = 0.4 * k * phase.cos();
            r.online_r_vel[leg] = -0.1 * k * phase.sin();
            set_leg_pair(
                &mut r.toe_force,
                leg,
                [5.0 * k * phase.sin(), -40.0 * k * (0.5 + 0.5 * phase.cos())],
            );
            if r.offline_valid == 1 {
                ex.r_pos[leg].push(r.offline_r_pos[leg]);
                ex.r_vel[leg].push(r.offline_r_vel[leg]);
            }
            if r.online_valid == 1 {
                ex.r_pos[leg].push(r.online_r_pos[leg]);
                ex.r_vel[leg].push(r.online_r_vel[leg]);
            }
            ex.force[leg].push(leg_pair(&r.toe_force, leg)[0]);
            ex.force[leg].push(leg_pair(&r.toe_force, leg)[1]);
        }
        // Leg 0: a stair detection at 1.0 s on /detection, a touchdown at 1.5 s seen only in
        // the residuals.
        if i == 1000 {
            let d = Detection {
                t_s: t,
                r_pos: 0.03,
                r_vel: 0.1,
                seq: i,
                leg: 0,
                kind: DetectionKind::Stair.code(),
            };
            rec.detection(log_ns, &d);
            detections_total += 1;
            last_detection = d;
        }
        if i == 1500 {
            last_detection = Detection {
                t_s: t,
                seq: i,
                leg: 0,
                kind: DetectionKind::Touchdown.code(),
                ..Detection::default()
            };
            detections_total += 1;
        }
        r.detection = last_detection;
        r.detections_total = detections_total;
        if i == 990 {
            let e = TruthEvent {
                time_s: t,
                event: Event::ToeFirstContact { leg: 0, kind: ContactKind::Riser(1) },
            };
            rec.truth(log_ns, &e);
        }
        rec.state(log_ns, &s);
        rec.behavior(log_ns, &b);
        rec.residuals(log_ns, &r);
    }
    // The staircase as felt: two steps, the second's riser 0.3 m after the first.
    let mut terrain = TerrainEstimate { seq: 1, measurements: 4, steps: 2, ..Default::default() };
    terrain.riser_x[..2].copy_from_slice(&[1.0, 1.3]);
    terrain.tread_z[..2].copy_from_slice(&[0.15, 0.3]);
    rec.terrain(N * 1_000_000 / 2, &terrain);
    let stats = rec.finish().unwrap();
    assert_eq!(stats.dropped.total(), 0);
    ex
}

fn extent(v: &[f64]) -> (f64, f64) {
    v.iter()
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| (lo.min(*x), hi.max(*x)))
}

fn pair(v: &Value) -> (f64, f64) {
    (v[0].as_f64().unwrap(), v[1].as_f64().unwrap())
}

fn assert_close(got: (f64, f64), want: (f64, f64), what: &str) {
    let tol = 1e-9 * (1.0 + want.0.abs().max(want.1.abs()));
    assert!(
        (got.0 - want.0).abs() <= tol && (got.1 - want.1).abs() <= tol,
        "{what}: {got:?}, expected {want:?}"
    );
}

fn check_png(path: &Path) {
    let bytes = std::fs::read(path).unwrap();
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert!(info.width >= 200 && info.height >= 150, "{}", path.display());
    let pixels = &buf[..info.buffer_size()];
    let ink = pixels.chunks(3).filter(|p| p.iter().any(|c| *c < 200)).count();
    assert!(ink > 2000, "{}: only {ink} dark pixels", path.display());
}

fn check_svg(path: &Path) {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(text.starts_with("<svg") && text.trim_end().ends_with("</svg>"), "{}", path.display());
    assert!(text.contains("<polyline") || text.contains("<path"), "{}: no line", path.display());
}

#[test]
fn plot_writes_every_figure_with_axes_covering_the_data() {
    let dir = TempDir::new("plot");
    let recording = dir.path("recording.mcap");
    let ex = record(&recording);
    let out = dir.path("figures");
    let run = proprio()
        .arg("plot")
        .arg(&recording)
        .arg("--out")
        .arg(&out)
        .arg("--json")
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let doc: Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(doc["complete"], true);
    assert_eq!(doc["skipped"].as_array().unwrap().len(), 0, "{doc:#}");
    let figures = doc["figures"].as_array().unwrap();
    assert_eq!(figures.len(), 17, "{doc:#}");
    // The felt staircase: floor from 0.2 m before the first riser, two steps, the last tread
    // drawn 0.2 m on; no summary.json beside the recording, so no true profile.
    let f = figures.iter().find(|f| f["figure"] == "terrain").expect("a terrain figure");
    assert_eq!(f["series"], serde_json::json!(["felt"]));
    assert_close(pair(&f["data_x"]), (0.8, 1.5), "terrain x");
    assert_close(pair(&f["data_y"]), (0.0, 0.3), "terrain y");
    check_png(Path::new(f["png"].as_str().unwrap()));
    let time = (0.0, t_of(N - 1));
    for (leg, name) in ["FL", "FR", "RL", "RR"].iter().enumerate() {
        let data = [
            ("residual_pos", &ex.r_pos[leg]),
            ("residual_vel", &ex.r_vel[leg]),
            ("tracking", &ex.tracking[leg]),
            ("toe_force", &ex.force[leg]),
        ];
        for (stem, values) in data {
            let stem = format!("{stem}_{name}");
            let f = figures
                .iter()
                .find(|f| f["figure"] == stem.as_str())
                .unwrap_or_else(|| panic!("no figure {stem}: {doc:#}"));
            let want_y = extent(values);
            // The plot read exactly the data recorded...
            assert_close(pair(&f["data_x"]), time, &format!("{stem} data x"));
            assert_close(pair(&f["data_y"]), want_y, &format!("{stem} data y"));
            // ...and its axes cover it.
            let (x, y) = (pair(&f["x_range"]), pair(&f["y_range"]));
            assert!(x.0 <= time.0 && x.1 >= time.1, "{stem}: x axis {x:?} misses {time:?}");
            assert!(y.0 <= want_y.0 && y.1 >= want_y.1, "{stem}: y axis {y:?} misses {want_y:?}");
            assert!(y.1 - y.0 < 2.0 * (want_y.1 - want_y.0), "{stem}: y axis {y:?} far too wide");
            // Flight toggles every 0.25 s: 10 windows, half of them flight.
            assert_eq!(f["spans"], 5, "{stem}");
            // Leg 0: the stair detection, the touchdown and the truth contact.
            assert_eq!(f["markers"], if leg == 0 { 3 } else { 0 }, "{stem}");
            let png = Path::new(f["png"].as_str().unwrap());
            let svg = Path::new(f["svg"].as_str().unwrap());
            assert!(png.starts_with(&out) && svg.starts_with(&out));
            check_png(png);
            check_svg(svg);
        }
        // The residual figures show both residuals.
        let f = figures.iter().find(|f| f["figure"] == format!("residual_pos_{name}")).unwrap();
        assert_eq!(f["series"], serde_json::json!(["offline", "online"]));
    }
}

#[test]
fn plot_defaults_to_the_recordings_directory_and_prints_the_files() {
    let dir = TempDir::new("plot-default");
    let recording = dir.path("recording.mcap");
    record(&recording);
    let run = proprio().arg("plot").arg(&recording).output().unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let stdout = String::from_utf8(run.stdout).unwrap();
    let files: Vec<&str> = stdout.lines().filter_map(|l| l.split_whitespace().next()).collect();
    assert_eq!(files.len(), 34, "{stdout}");
    for f in files {
        let p = Path::new(f);
        assert_eq!(p.parent(), Some(dir.0.as_path()), "{f}");
        assert!(std::fs::metadata(p).unwrap().len() > 0, "{f}");
    }
    assert!(dir.path("tracking_RL.png").exists() && dir.path("toe_force_FL.svg").exists());
}

#[test]
fn plot_of_a_damaged_recording_fails_naming_the_file() {
    let dir = TempDir::new("plot-damaged");
    let recording = dir.path("recording.mcap");
    record(&recording);
    let bytes = std::fs::read(&recording).unwrap();
    let cut = dir.path("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let run = proprio().arg("plot").arg(&cut).output().unwrap();
    assert!(!run.status.success());
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(stderr.contains("cut.mcap"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(!dir.path("tracking_FL.png").exists());
}
