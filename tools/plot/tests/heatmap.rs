//! The heat map: its files, its text, its errors.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use proprio_plot::{HeatMap, PlotError};
use std::path::PathBuf;

/// A fresh directory for one test's files, under cargo's scratch directory for tests.
fn out_dir(test: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("heatmap").join(test);
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// Decodes a PNG file: its width, height and RGB pixels.
fn decode(path: &std::path::Path) -> (u32, u32, Vec<[u8; 3]>) {
    let bytes = std::fs::read(path).unwrap();
    assert!(!bytes.is_empty(), "{} is empty", path.display());
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    let px = buf[..info.buffer_size()].chunks(3).map(|p| [p[0], p[1], p[2]]).collect();
    (info.width, info.height, px)
}

/// The texts of an SVG from plotters, which writes each on a line of its own.
fn texts(svg: &str) -> Vec<&str> {
    svg.lines().filter(|l| !l.starts_with('<')).collect()
}

fn names(prefix: &str, n: usize) -> Vec<String> {
    (0..n).map(|i| format!("{prefix}{i}")).collect()
}

/// Success over rise × run: 3 rows, 4 columns, one cell without a value.
fn survey() -> HeatMap {
    let values = vec![
        vec![Some(1.0), Some(0.875), Some(0.5), Some(0.0)],
        vec![Some(0.75), Some(0.5), None, Some(0.25)],
        vec![Some(0.125), Some(0.0), Some(0.25), Some(1.0)],
    ];
    let labels: Vec<Vec<String>> = values
        .iter()
        .map(|row| {
            row.iter()
                .map(|v| v.map(|v| format!("{}/8", (v * 8.0) as u32)).unwrap_or_default())
                .collect()
        })
        .collect();
    HeatMap::new("Climb success", "run (mm)", "rise (mm)")
        .columns(vec!["200".into(), "240".into(), "280".into(), "320".into()])
        .rows(vec!["120".into(), "150".into(), "180".into()])
        .values(values)
        .labels(labels)
}

#[test]
fn writes_a_png_of_the_requested_size_and_an_svg_with_title_and_labels() {
    let dir = out_dir("survey");
    let files = survey().size(720, 480).write(&dir, "success").unwrap();
    assert_eq!(files.png, dir.join("success.png"));
    assert_eq!(files.svg, dir.join("success.svg"));

    let (w, h, px) = decode(&files.png);
    assert_eq!((w, h), (720, 480));
    let count = |c: proprio_plot::Color| px.iter().filter(|p| **p == [c.r, c.g, c.b]).count();
    // Whole cells of each end of the scale and the grey of the missing one.
    for (name, c) in
        [("low", HeatMap::LOW), ("high", HeatMap::HIGH), ("no value", HeatMap::NO_VALUE)]
    {
        assert!(count(c) > 2000, "too few {name} pixels: {}", count(c));
    }
    let dark = px.iter().filter(|p| p.iter().all(|&c| c < 80)).count();
    assert!(dark > 500, "labels or axes missing ({dark} dark px)");

    let svg = std::fs::read_to_string(&files.svg).unwrap();
    assert!(svg.starts_with("<svg"));
    for text in [
        "Climb success",
        "run (mm)",
        "rise (mm)",
        "7/8",
        "8/8",
        "0/8",
        "320",
        "180",
        HeatMap::NO_VALUE_LABEL,
    ] {
        assert!(texts(&svg).contains(&text), "SVG lacks `{text}`");
    }
    // The colour bar's ends and middle.
    for text in ["0", "0.5", "1"] {
        assert!(texts(&svg).contains(&text), "colour bar label `{text}` missing");
    }
    assert!(svg.contains(&HeatMap::NO_VALUE.hex()));
}

#[test]
fn without_labels_only_missing_cells_have_text() {
    let fig = HeatMap::new("No labels", "x", "y")
        .columns(names("c", 2))
        .rows(names("r", 1))
        .values(vec![vec![Some(0.3), None]]);
    let svg = fig.render_svg().unwrap();
    let dashes = texts(&svg).iter().filter(|t| **t == HeatMap::NO_VALUE_LABEL).count();
    assert_eq!(dashes, 1, "{svg}");
}

#[test]
fn a_custom_range_is_shown_on_the_colour_bar() {
    let fig = HeatMap::new("Range", "x", "y")
        .columns(names("c", 2))
        .rows(names("r", 2))
        .values(vec![vec![Some(10.0), Some(20.0)], vec![Some(30.0), Some(40.0)]])
        .range(10.0, 40.0);
    let svg = fig.render_svg().unwrap();
    for text in ["10", "25", "40"] {
        assert!(texts(&svg).contains(&text), "SVG lacks `{text}`");
    }
    assert!(svg.contains(&HeatMap::LOW.hex()) && svg.contains(&HeatMap::HIGH.hex()));
    let bad = fig.clone().range(1.0, 1.0).render_png().unwrap_err();
    assert!(matches!(bad, PlotError::Range { .. }), "{bad}");
    let nan = fig.range(f64::NAN, 1.0).render_svg().unwrap_err();
    assert!(matches!(nan, PlotError::Range { .. }), "{nan}");
}

#[test]
fn a_shape_mismatch_is_an_error_and_writes_nothing() {
    let dir = out_dir("mismatch");
    let base = || HeatMap::new("Mismatch", "x", "y").columns(names("c", 3)).rows(names("r", 2));
    let cases = [
        // Too few rows.
        base().values(vec![vec![Some(1.0); 3]]),
        // A short row.
        base().values(vec![vec![Some(1.0); 3], vec![Some(1.0); 2]]),
        // No values at all.
        base(),
        // Labels of another shape.
        base().values(vec![vec![None; 3]; 2]).labels(vec![vec![String::new(); 3]; 3]),
    ];
    for fig in cases {
        let err = fig.write(&dir, "bad").unwrap_err();
        assert!(matches!(err, PlotError::Shape { .. }), "{err:?}");
        let msg = err.to_string();
        assert!(
            msg.contains("Mismatch") && msg.contains("column names") || msg.contains("row names"),
            "{msg}"
        );
    }
    assert!(!dir.exists(), "files were written for a bad figure");
    let err = base().values(vec![vec![None; 3]; 2]).labels(vec![vec![]; 2]).render_svg();
    assert!(matches!(err, Err(PlotError::Shape { .. })), "{err:?}");
}

#[test]
fn empty_and_degenerate_figures_do_not_panic() {
    let empty = HeatMap::new("Empty", "x", "y");
    assert!(matches!(empty.render_png(), Err(PlotError::Empty { .. })));
    let no_columns =
        HeatMap::new("No columns", "x", "y").rows(names("r", 2)).values(vec![vec![]; 2]);
    let err = no_columns.render_svg().unwrap_err();
    assert!(matches!(err, PlotError::Empty { .. }));
    assert!(err.to_string().contains("No columns"), "{err}");
    let tiny = survey().size(10, 10);
    assert!(matches!(tiny.render_png(), Err(PlotError::Size { .. })));
    // The smallest size, many cells, long names: drawn, however cramped.
    let crowded = HeatMap::new("Crowded", "x", "y")
        .columns(names("a very long column name ", 30))
        .rows(names("a very long row name that goes on ", 25))
        .values(vec![vec![Some(0.5); 30]; 25])
        .labels(vec![vec!["100/100".into(); 30]; 25])
        .size(200, 150);
    crowded.render_png().unwrap();
    crowded.render_svg().unwrap();
}

#[test]
fn nan_and_infinite_values_are_no_value() {
    let dir = out_dir("nan");
    let fig = HeatMap::new("NaN", "x", "y")
        .columns(names("c", 3))
        .rows(names("r", 1))
        .values(vec![vec![Some(f64::NAN), Some(f64::INFINITY), Some(f64::NEG_INFINITY)]])
        .size(400, 300);
    let files = fig.write(&dir, "nan").unwrap();
    let (w, h, px) = decode(&files.png);
    assert_eq!((w, h), (400, 300));
    let c = HeatMap::NO_VALUE;
    assert!(px.iter().filter(|p| **p == [c.r, c.g, c.b]).count() > 1000);
    let svg = std::fs::read_to_string(&files.svg).unwrap();
    let dashes = texts(&svg).iter().filter(|t| **t == HeatMap::NO_VALUE_LABEL).count();
    assert_eq!(dashes, 3, "{svg}");
}
