//! `proprio plot RECORDING [--out DIR] [--json]`: the paper's Figs. 3–5 from any recording.
//!
//! Per leg (FL, FR, RL, RR), against board time in seconds, four figures, each as PNG and SVG:
//! - `residual_pos_<leg>`: position residuals, offline (against the scheduled trot) and online
//!   (the predictor), rad — each drawn only while the observer marks it valid;
//! - `residual_vel_<leg>`: the same for the velocity residuals, rad/s;
//! - `tracking_<leg>`: PD tracking error `|θd − θ|` of both motors, rad: the behavior's target
//!   (`BehaviorStatus::target_theta`) in force at each state sample against the state's `theta`;
//! - `toe_force_<leg>`: the momentum observer's toe force `(Fx, Fz)`, N.
//!
//! And, when the recording has the behavior's `/terrain` messages, `terrain`: the staircase as
//! felt against the true one ([`crate::plot_terrain`]), height over x in m.
//!
//! Every figure shades the leg's expected flight windows (`BehaviorStatus::in_expected_flight`)
//! and marks the leg's detections (stair, obstacle, touchdown: from `/detection` and from the
//! residuals' latest detection) and the simulator's truth for the toe (its first contacts), so a
//! detection can be held against what really happened.
//!
//! Prints each file written with the axis ranges drawn (`--json`: one JSON document with the
//! same, plus each figure's data extent). A figure without data (no behavior status, say) is
//! skipped with a note; a recording whose recorder dropped messages is plotted with a warning.

use anyhow::{bail, Context};
use proprio_bus::{leg_pair, Detection, DetectionKind, NUM_LEGS};
use proprio_plot::{Color, Marker, Series, Span, TimeSeries};
use proprio_recording::{Channel, Recording};
use serde_json::json;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug)]
pub struct PlotArgs {
    /// The recording to plot (a `recording.mcap` written by `proprio sim` or `proprio run`).
    pub recording: PathBuf,
    /// Directory to write the figures into [default: the recording's directory].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the figures written, with their axis ranges and data extents, as one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// Leg names, by leg index.
const LEG_NAMES: [&str; NUM_LEGS] = ["FL", "FR", "RL", "RR"];

/// The shading of the expected flight windows.
const FLIGHT: Color = Color::rgb(198, 214, 240);

/// One line of a figure, owned.
pub(crate) struct Line {
    pub name: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub color: Color,
    pub dashed: bool,
}

impl Line {
    pub(crate) fn has_data(&self) -> bool {
        self.x.iter().zip(&self.y).any(|(x, y)| x.is_finite() && y.is_finite())
    }
}

/// One figure, owning its data; [`Figure::time_series`] lends it to the plot crate.
pub(crate) struct Figure {
    pub stem: String,
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub lines: Vec<Line>,
    pub spans: Vec<Span>,
    pub markers: Vec<Marker>,
}

impl Figure {
    fn time_series(&self) -> TimeSeries<'_> {
        let mut ts = TimeSeries::new(&self.title, &self.x_label, &self.y_label);
        for l in &self.lines {
            let mut s = Series::new(&l.name, &l.x, &l.y).color(l.color);
            if l.dashed {
                s = s.dashed();
            }
            ts = ts.series(s);
        }
        for s in &self.spans {
            ts = ts.span(s.clone());
        }
        for m in &self.markers {
            ts = ts.marker(m.clone());
        }
        ts
    }

    /// The finite data's extent, `(x, y)`, if there is any.
    fn extent(&self) -> Option<((f64, f64), (f64, f64))> {
        let mut out: Option<((f64, f64), (f64, f64))> = None;
        for l in &self.lines {
            for (&x, &y) in l.x.iter().zip(&l.y) {
                if !(x.is_finite() && y.is_finite()) {
                    continue;
                }
                out = Some(match out {
                    None => ((x, x), (y, y)),
                    Some(((x0, x1), (y0, y1))) => ((x0.min(x), x1.max(x)), (y0.min(y), y1.max(y))),
                });
            }
        }
        out
    }
}

fn seconds(log_ns: u64) -> f64 {
    log_ns as f64 * 1e-9
}

/// Every detection in the recording, once: the `/detection` channel's and the residuals'
/// latest detection wherever `detections_total` grew (a run that records only residuals
/// still shows them).
fn detections(rec: &Recording) -> Vec<Detection> {
    let mut seen = BTreeSet::new();
    let mut out = Vec::new();
    let mut add = |d: &Detection| {
        if d.kind == DetectionKind::None.code() {
            return;
        }
        if seen.insert((d.seq, d.leg, d.kind, d.t_s.to_bits())) {
            out.push(*d);
        }
    };
    for (_, d) in &rec.detections {
        add(d);
    }
    let mut total = 0;
    for (_, r) in &rec.residuals {
        if r.detections_total > total {
            add(&r.detection);
        }
        total = total.max(r.detections_total);
    }
    out.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    out
}

/// The expected flight windows of `leg`, from the behavior status.
fn flight_spans(rec: &Recording, leg: usize) -> Vec<Span> {
    let mut spans = Vec::new();
    let mut start: Option<f64> = None;
    for (t, b) in &rec.behavior {
        let t = seconds(*t);
        match (b.is_in_expected_flight(leg), start) {
            (true, None) => start = Some(t),
            (false, Some(s)) => {
                spans.push(Span::new(s, t).color(FLIGHT).label("expected flight"));
                start = None;
            }
            _ => {}
        }
    }
    if let (Some(s), Some((t, _))) = (start, rec.behavior.last()) {
        spans.push(Span::new(s, seconds(*t)).color(FLIGHT).label("expected flight"));
    }
    spans
}

fn markers(rec: &Recording, detections: &[Detection], leg: usize) -> Vec<Marker> {
    let mut out = Vec::new();
    for d in detections.iter().filter(|d| usize::from(d.leg) == leg) {
        let (label, color) = match d.kind() {
            Some(DetectionKind::Stair) => ("stair", Color::RED),
            Some(DetectionKind::Obstacle) => ("obstacle", Color::ORANGE),
            Some(DetectionKind::Touchdown) => ("td", Color::PURPLE),
            _ => ("detection", Color::BLUE),
        };
        out.push(Marker::new(d.t_s, label).color(color));
    }
    for (_, e) in &rec.truth {
        if let proprio_sim::Event::ToeFirstContact { leg: l, kind } = e.event {
            if usize::from(l) == leg {
                out.push(Marker::new(e.time_s, format!("truth {kind:?}")).color(Color::GREY));
            }
        }
    }
    out
}

/// Per leg, the residual, tracking and toe force figures.
fn figures(rec: &Recording) -> Vec<Figure> {
    let dets = detections(rec);
    let t_res: Vec<f64> = rec.residuals.iter().map(|(t, _)| seconds(*t)).collect();
    let mut out = Vec::new();
    for (leg, name) in LEG_NAMES.iter().enumerate() {
        let spans = flight_spans(rec, leg);
        let marks = markers(rec, &dets, leg);
        let gated = |valid: fn(&proprio_bus::Residuals) -> bool,
                     value: &dyn Fn(&proprio_bus::Residuals) -> f64|
         -> Vec<f64> {
            rec.residuals.iter().map(|(_, r)| if valid(r) { value(r) } else { f64::NAN }).collect()
        };
        let offline = |r: &proprio_bus::Residuals| r.offline_valid == 1;
        let online = |r: &proprio_bus::Residuals| r.online_valid == 1;
        let line = |name: &str, y: Vec<f64>, color: Color, dashed: bool| Line {
            name: name.to_string(),
            x: t_res.clone(),
            y,
            color,
            dashed,
        };
        let figure = |stem: &str, title: String, y_label: &str, lines: Vec<Line>| Figure {
            stem: format!("{stem}_{name}"),
            title,
            x_label: "board time (s)".into(),
            y_label: y_label.to_string(),
            lines: lines.into_iter().filter(Line::has_data).collect(),
            spans: spans.clone(),
            markers: marks.clone(),
        };

        out.push(figure(
            "residual_pos",
            format!("{name}: position residual"),
            "residual (rad)",
            vec![
                line("offline", gated(offline, &|r| r.offline_r_pos[leg]), Color::RED, false),
                line("online", gated(online, &|r| r.online_r_pos[leg]), Color::BLACK, true),
            ],
        ));
        out.push(figure(
            "residual_vel",
            format!("{name}: velocity residual"),
            "residual (rad/s)",
            vec![
                line("offline", gated(offline, &|r| r.offline_r_vel[leg]), Color::RED, false),
                line("online", gated(online, &|r| r.online_r_vel[leg]), Color::BLACK, true),
            ],
        ));
        out.push(figure(
            "toe_force",
            format!("{name}: estimated toe force"),
            "force (N)",
            vec![
                line(
                    "Fx",
                    rec.residuals.iter().map(|(_, r)| leg_pair(&r.toe_force, leg)[0]).collect(),
                    Color::BLUE,
                    false,
                ),
                line(
                    "Fz",
                    rec.residuals.iter().map(|(_, r)| leg_pair(&r.toe_force, leg)[1]).collect(),
                    Color::GREEN,
                    false,
                ),
            ],
        ));
        out.push(figure(
            "tracking",
            format!("{name}: PD tracking error"),
            "|target - theta| (rad)",
            tracking_lines(rec, leg),
        ));
    }
    out
}

/// `|θd − θ|` of both motors of `leg`: at each state sample, the target of the latest behavior
/// status at or before it.
fn tracking_lines(rec: &Recording, leg: usize) -> Vec<Line> {
    let mut x = Vec::new();
    let mut e = [Vec::new(), Vec::new()];
    let mut next = 0;
    let mut target: Option<&proprio_bus::BehaviorStatus> = None;
    for (t, s) in &rec.states {
        while next < rec.behavior.len() && rec.behavior[next].0 <= *t {
            target = Some(&rec.behavior[next].1);
            next += 1;
        }
        let Some(b) = target else { continue };
        x.push(seconds(*t));
        for (j, e) in e.iter_mut().enumerate() {
            let m = proprio_bus::motor_index(leg, j);
            e.push((b.target_theta[m] - s.theta[m]).abs());
        }
    }
    let [e0, e1] = e;
    vec![
        Line { name: "motor 0".into(), x: x.clone(), y: e0, color: Color::RED, dashed: false },
        Line { name: "motor 1".into(), x, y: e1, color: Color::BLUE, dashed: false },
    ]
}

pub fn run(args: &PlotArgs) -> anyhow::Result<()> {
    let rec = Recording::open(&args.recording)?;
    let out_dir = args.out.clone().unwrap_or_else(|| default_out(&args.recording));
    if !rec.is_complete() {
        let d = rec.dropped();
        let per: Vec<String> = Channel::ALL
            .iter()
            .filter(|c| d.get(**c) > 0)
            .map(|c| format!("{} {}", c.name(), d.get(*c)))
            .collect();
        eprintln!(
            "warning: {}: the recorder dropped {} messages ({}): the figures have gaps",
            args.recording.display(),
            d.total(),
            per.join(", ")
        );
    }
    let mut figures = figures(&rec);
    figures.extend(crate::plot_terrain::figure(&rec, &args.recording));
    let mut written = Vec::new();
    let mut skipped = Vec::new();
    for f in &figures {
        let Some((data_x, data_y)) = f.extent() else {
            skipped.push(f.stem.clone());
            continue;
        };
        let ts = f.time_series();
        let ranges = ts.ranges().with_context(|| format!("figure {}", f.stem))?;
        let files = ts.write(&out_dir, &f.stem)?;
        written.push((f, files, ranges, data_x, data_y));
    }
    if written.is_empty() {
        bail!(
            "{}: nothing to plot (no residuals, no state with a behavior status)",
            args.recording.display()
        );
    }
    if args.json {
        let figs: Vec<_> = written
            .iter()
            .map(|(f, files, r, dx, dy)| {
                json!({
                    "figure": f.stem,
                    "png": files.png,
                    "svg": files.svg,
                    "x_range": [r.x.0, r.x.1],
                    "y_range": [r.y.0, r.y.1],
                    "data_x": [dx.0, dx.1],
                    "data_y": [dy.0, dy.1],
                    "series": f.lines.iter().map(|l| l.name.as_str()).collect::<Vec<_>>(),
                    "spans": f.spans.len(),
                    "markers": f.markers.len(),
                })
            })
            .collect();
        let doc = json!({
            "recording": args.recording,
            "out": out_dir,
            "complete": rec.is_complete(),
            "dropped": rec.dropped(),
            "figures": figs,
            "skipped": skipped,
        });
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        for (_, files, r, ..) in &written {
            let range = format!("x {:.4}..{:.4} y {:.4}..{:.4}", r.x.0, r.x.1, r.y.0, r.y.1);
            println!("{}  {range}", files.png.display());
            println!("{}  {range}", files.svg.display());
        }
        for s in &skipped {
            println!("skipped {s}: no data");
        }
    }
    Ok(())
}

/// The recording's own directory (`.` for a bare file name).
fn default_out(recording: &Path) -> PathBuf {
    recording
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .map_or_else(|| ".".into(), Path::to_path_buf)
}
