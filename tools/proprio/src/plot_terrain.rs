//! `proprio plot`'s `terrain` figure: the staircase as the behavior felt it (the last
//! `/terrain` message of the recording: each known riser face and tread height) drawn as a
//! profile, against the true staircase where the run's `summary.json` beside the recording
//! holds it (simulated runs: each estimated step's `true_riser_x` and `true_rise`).

use crate::plot_cmd::{Figure, Line};
use crate::summary::Summary;
use proprio_bus::TerrainEstimate;
use proprio_plot::Color;
use proprio_recording::Recording;
use std::path::Path;

/// A profile: x ahead of where the body's centre started, m, and height, m; NaN breaks it.
pub(crate) type Profile = (Vec<f64>, Vec<f64>);

/// How far the profile runs on before the first riser and after the last known tread, m.
const LEAD_M: f64 = 0.2;

/// The felt profile of `t`: floor, then per step its riser (vertical) and tread (horizontal)
/// where both its riser and the heights either side are known; a gap where they are not.
pub(crate) fn felt(t: &TerrainEstimate) -> Profile {
    let steps = t.steps as usize;
    let riser = |k: usize| t.step(k).and_then(|s| s.0);
    let tread = |k: usize| if k == 0 { Some(0.0) } else { t.step(k).and_then(|s| s.1) };
    let (mut x, mut y) = (Vec::new(), Vec::new());
    let Some(first) = (1..=steps).find_map(riser) else { return (x, y) };
    x.push(first - LEAD_M);
    y.push(0.0);
    for k in 1..=steps {
        match (riser(k), tread(k - 1), tread(k)) {
            (Some(rx), Some(below), Some(above)) => {
                x.extend([rx, rx]);
                y.extend([below, above]);
            }
            _ => {
                x.push(f64::NAN);
                y.push(f64::NAN);
            }
        }
    }
    // The last known tread runs on a little (no riser beyond the known steps is known).
    if let (Some(&last_x), Some(&last_y)) = (x.last(), y.last().filter(|v| v.is_finite())) {
        x.push(last_x + LEAD_M);
        y.push(last_y);
    }
    (x, y)
}

/// The true profile over the steps `summary` has estimates of, if it has the truth.
pub(crate) fn truth(summary: &Summary) -> Profile {
    let (mut x, mut y) = (Vec::new(), Vec::new());
    let steps: Vec<_> = summary
        .terrain
        .iter()
        .filter_map(|s| Some((s.estimate.step, s.true_riser_x?, s.true_rise?, s.true_run?)))
        .collect();
    let Some(&(_, x0, ..)) = steps.first() else { return (x, y) };
    x.push(x0 - LEAD_M);
    y.push(0.0);
    for &(k, rx, rise, _) in &steps {
        let (below, above) = ((k - 1) as f64 * rise, k as f64 * rise);
        x.extend([rx, rx]);
        y.extend([below, above]);
    }
    if let Some(&(k, rx, rise, run)) = steps.last() {
        x.push(rx + run);
        y.push(k as f64 * rise);
    }
    (x, y)
}

/// The `terrain` figure of `rec` (none without a `/terrain` message), with the truth from
/// the `summary.json` beside `recording` when it has one.
pub(crate) fn figure(rec: &Recording, recording: &Path) -> Option<Figure> {
    let (_, last) = rec.terrain.last()?;
    let (fx, fy) = felt(last);
    let mut lines =
        vec![Line { name: "felt".into(), x: fx, y: fy, color: Color::RED, dashed: false }];
    if let Some(s) = summary_beside(recording) {
        let (tx, ty) = truth(&s);
        lines.push(Line { name: "true".into(), x: tx, y: ty, color: Color::BLACK, dashed: true });
    }
    Some(Figure {
        stem: "terrain".into(),
        title: format!("The staircase as felt ({} measurements)", last.measurements),
        x_label: "x ahead of the body's start (m)".into(),
        y_label: "height (m)".into(),
        lines: lines.into_iter().filter(Line::has_data).collect(),
        spans: Vec::new(),
        markers: Vec::new(),
    })
}

/// The run's summary beside `recording`, if there is one that reads.
pub(crate) fn summary_beside(recording: &Path) -> Option<Summary> {
    let path = recording.parent()?.join("summary.json");
    let text = std::fs::read_to_string(path).ok()?;
    serde_json::from_str(&text).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_felt_profile_climbs_each_known_step_and_breaks_at_unknown_ones() {
        let mut t = TerrainEstimate { steps: 3, ..TerrainEstimate::default() };
        t.riser_x[0] = 1.0;
        t.tread_z[0] = 0.15;
        t.riser_x[1] = 1.26;
        t.tread_z[1] = 0.30;
        // Step 3: its riser felt, its tread not yet.
        t.riser_x[2] = 1.52;
        let (x, y) = felt(&t);
        assert_eq!(x[..5], [0.8, 1.0, 1.0, 1.26, 1.26]);
        assert_eq!(y[..5], [0.0, 0.0, 0.15, 0.15, 0.30]);
        assert!(x[5].is_nan() && y[5].is_nan());
        assert_eq!(x.len(), 6, "no tread after a gap: {x:?}");
        // Nothing felt: nothing drawn.
        assert_eq!(felt(&TerrainEstimate::default()), (vec![], vec![]));
    }
}
