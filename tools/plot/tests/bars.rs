//! The bar chart: its files, its text, its errors.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use proprio_plot::{Bars, Color, PlotError};
use std::path::PathBuf;

/// A fresh directory for one test's files, under cargo's scratch directory for tests.
fn out_dir(test: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("bars").join(test);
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

fn failures() -> Bars {
    Bars::new("Failures by cause", "trials")
        .bar("slip", 7.0)
        .bar("stubbed toe", 3.0)
        .bar("fell back", 1.0)
        .bar("timeout", 0.0)
}

#[test]
fn writes_a_png_of_the_requested_size_and_an_svg_with_title_names_and_values() {
    let dir = out_dir("failures");
    let color = Color::rgb(200, 30, 120);
    let files = failures().color(color).size(640, 400).write(&dir, "failures").unwrap();
    assert_eq!(files.png, dir.join("failures.png"));
    assert_eq!(files.svg, dir.join("failures.svg"));

    let (w, h, px) = decode(&files.png);
    assert_eq!((w, h), (640, 400));
    let bar_px = px.iter().filter(|p| **p == [color.r, color.g, color.b]).count();
    assert!(bar_px > 5000, "the bars are missing ({bar_px} px)");
    let dark = px.iter().filter(|p| p.iter().all(|&c| c < 80)).count();
    assert!(dark > 500, "labels or axes missing ({dark} dark px)");

    let svg = std::fs::read_to_string(&files.svg).unwrap();
    assert!(svg.starts_with("<svg"));
    let texts = texts(&svg);
    for text in ["Failures by cause", "trials", "slip", "stubbed toe", "fell back", "timeout"] {
        assert!(texts.contains(&text), "SVG lacks `{text}`");
    }
    for value in ["7", "3", "1", "0"] {
        assert!(texts.contains(&value), "SVG lacks the value `{value}`");
    }
    // Four bars in the bars' colour (the zero bar has no height, but is there).
    let rects = svg.lines().filter(|l| l.contains("<rect") && l.contains(&color.hex())).count();
    assert_eq!(rects, 4, "{svg}");
}

#[test]
fn negative_and_fractional_values_are_labelled() {
    let fig = Bars::new("Signed", "change").bar("up", 0.25).bar("down", -1.5);
    let svg = fig.render_svg().unwrap();
    for text in ["0.25", "-1.5", "up", "down"] {
        assert!(texts(&svg).contains(&text), "SVG lacks `{text}`");
    }
    fig.render_png().unwrap();
}

#[test]
fn no_bars_is_an_error_and_writes_nothing() {
    let dir = out_dir("empty");
    let err = Bars::new("Nothing here", "n").write(&dir, "empty").unwrap_err();
    assert!(matches!(err, PlotError::Empty { .. }), "{err:?}");
    assert!(err.to_string().contains("Nothing here"), "{err}");
    assert!(!dir.exists(), "files were written for an empty figure");
    let tiny = failures().size(100, 100).render_png();
    assert!(matches!(tiny, Err(PlotError::Size { .. })), "{tiny:?}");
}

#[test]
fn nan_and_infinite_values_do_not_panic() {
    let dir = out_dir("nan");
    let fig = Bars::new("NaN", "n")
        .bar("nan", f64::NAN)
        .bar("inf", f64::INFINITY)
        .bar("-inf", f64::NEG_INFINITY)
        .bar("two", 2.0)
        .size(400, 300);
    let files = fig.write(&dir, "nan").unwrap();
    let (w, h, _) = decode(&files.png);
    assert_eq!((w, h), (400, 300));
    let svg = std::fs::read_to_string(&files.svg).unwrap();
    let dashes = texts(&svg).iter().filter(|t| **t == Bars::NO_VALUE_LABEL).count();
    assert_eq!(dashes, 3, "{svg}");
    assert!(texts(&svg).contains(&"2"));
    // Only NaN: an empty frame with its names, not a panic.
    Bars::new("All NaN", "n").bar("a", f64::NAN).render_png().unwrap();
    // Extreme values and many long names at the smallest size.
    let mut crowded = Bars::new("Crowded", "n").size(200, 150);
    for i in 0..60 {
        crowded = crowded.bar(format!("a long bar name {i}"), f64::MAX / f64::from(i + 1));
    }
    crowded.render_png().unwrap();
    crowded.render_svg().unwrap();
}
