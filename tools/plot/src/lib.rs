//! `proprio-plot`: the figures proprio writes, on the `plotters` crate, as PNG and SVG.
//!
//! Free of proprio's own types: data are plain `f64`s and strings. The figures:
//!
//! - [`TimeSeries`]: several named lines against a shared x axis, optional shaded x spans (the
//!   expected stance phase of a gait cycle, say), optional vertical event markers, axis
//!   labels, a title and a legend. [`cdf`] turns a sample into the staircase of its empirical
//!   distribution, to draw as one of its series.
//! - [`HeatMap`]: a grid of cells coloured red → yellow → green over a value range (a success
//!   rate over rise × run, say), each with an optional centred label, and a colour bar.
//! - [`Bars`]: vertical bars with a name under and the value over each (failures by cause).
//!
//! Each is built with chained methods and written by `write(dir, stem)` as `dir/stem.png` and
//! `dir/stem.svg` ([`Written`]), or rendered in memory by `render_png` and `render_svg`. Bad
//! input is a [`PlotError`], never a panic, and nothing is written: an empty figure (no finite
//! point, no heat-map cell, no bar) is [`PlotError::Empty`], values or labels that are not rows
//! × columns [`PlotError::Shape`], a figure under 200×150 px [`PlotError::Size`]. NaN and
//! infinite values are no value: a gap in a line, a grey heat-map cell, a bar not drawn.
//!
//! ```no_run
//! use proprio_plot::{Color, Marker, Series, Span, TimeSeries};
//! let t: Vec<f64> = (0..800).map(f64::from).collect();
//! let r: Vec<f64> = t.iter().map(|t| (t / 100.0).sin().abs() * 0.01).collect();
//! let fig = TimeSeries::new("Residual", "time in cycle (ms)", "residual (rad)")
//!     .series(Series::new("r_θ", &t, &r).color(Color::RED))
//!     .span(Span::new(0.0, 300.0).label("expected stance"))
//!     .marker(Marker::new(500.0, "touchdown"));
//! let files = fig.write(std::path::Path::new("out"), "residual").unwrap();
//! println!("{} {}", files.png.display(), files.svg.display());
//!
//! let (x, y) = proprio_plot::cdf(&[0.8, 1.2, 0.9, 2.5]);
//! TimeSeries::new("Time to climb", "time (s)", "fraction of trials")
//!     .series(Series::new("all", &x, &y))
//!     .write(std::path::Path::new("out"), "climb_cdf")
//!     .unwrap();
//! ```
//!
//! # Fonts
//! Text is laid out and rasterised with `ab_glyph` from DejaVu Sans embedded in the binary (the
//! `dejavu` crate), registered once as plotters' `sans-serif`: no system font lookup, so the
//! PNGs have their labels on any machine. SVGs name `sans-serif` and leave the glyphs to the
//! viewer. The rasteriser places glyphs from their boxes without shaping: combining marks
//! (such as the dot of θ̇) land beside their letter in PNGs; labels meant for both formats
//! are best written without them.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{Color as _, FontStyle};
use std::path::{Path, PathBuf};
use std::sync::Once;

mod bars;
mod cdf;
mod figure;
mod heatmap;

pub use bars::Bars;
pub use cdf::cdf;
use figure::Figure;
pub use heatmap::HeatMap;

/// Why a figure could not be drawn or written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Nothing to draw: a time series without a finite point in any series (or without a
    /// series), a heat map without a row or without a column, bars without a bar.
    #[error(
        "figure `{title}`: no data to plot (no series with a finite point, no heat-map cell, or \
         no bar)"
    )]
    Empty { title: String },
    /// A series whose x and y slices differ in length.
    #[error("figure `{title}`: series `{name}` has {x} x values but {y} y values")]
    LengthMismatch { title: String, name: String, x: usize, y: usize },
    /// Input whose shape does not fit the figure: a heat map whose values or labels are not
    /// rows × columns.
    #[error("figure `{title}`: {message}")]
    Shape { title: String, message: String },
    /// A figure too small to hold its axes.
    #[error("figure `{title}`: {width}×{height} px is too small (at least 200×150)")]
    Size { title: String, width: u32, height: u32 },
    /// An explicit axis range that is not a finite, increasing interval.
    #[error("figure `{title}`: the {axis} range {lo}..{hi} is not a finite increasing interval")]
    Range { title: String, axis: &'static str, lo: f64, hi: f64 },
    /// The drawing backend failed.
    #[error("figure `{title}`: drawing failed: {message}")]
    Draw { title: String, message: String },
    #[error("figure `{title}`: PNG encoding failed: {source}")]
    Png {
        title: String,
        #[source]
        source: png::EncodingError,
    },
    #[error("cannot write {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// A colour, 8 bits per channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Color {
    pub r: u8,
    pub g: u8,
    pub b: u8,
}

impl Color {
    pub const BLACK: Color = Color::rgb(0, 0, 0);
    pub const RED: Color = Color::rgb(214, 39, 40);
    pub const BLUE: Color = Color::rgb(31, 119, 180);
    pub const ORANGE: Color = Color::rgb(255, 127, 14);
    pub const GREEN: Color = Color::rgb(44, 160, 44);
    pub const PURPLE: Color = Color::rgb(148, 103, 189);
    pub const GREY: Color = Color::rgb(127, 127, 127);
    /// The paper's stance shading (Figs. 3–4).
    pub const LIGHT_GREEN: Color = Color::rgb(190, 235, 190);

    pub const fn rgb(r: u8, g: u8, b: u8) -> Self {
        Self { r, g, b }
    }

    /// `#rrggbb`, as the SVG backend writes colours.
    pub fn hex(self) -> String {
        format!("#{:02X}{:02X}{:02X}", self.r, self.g, self.b)
    }

    fn plotters(self) -> RGBColor {
        RGBColor(self.r, self.g, self.b)
    }
}

/// Colours given to series without one, in order.
pub const PALETTE: [Color; 6] =
    [Color::RED, Color::BLACK, Color::BLUE, Color::ORANGE, Color::PURPLE, Color::GREY];

/// Line style of a series.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LineStyle {
    #[default]
    Solid,
    Dashed,
}

/// One named line: `y[i]` at `x[i]`. Non-finite points break the line there.
#[derive(Debug, Clone, Copy)]
pub struct Series<'a> {
    pub name: &'a str,
    pub x: &'a [f64],
    pub y: &'a [f64],
    pub color: Option<Color>,
    pub style: LineStyle,
    /// Stroke width, px.
    pub width: u32,
}

impl<'a> Series<'a> {
    pub fn new(name: &'a str, x: &'a [f64], y: &'a [f64]) -> Self {
        Self { name, x, y, color: None, style: LineStyle::Solid, width: 2 }
    }

    pub fn color(mut self, color: Color) -> Self {
        self.color = Some(color);
        self
    }

    pub fn dashed(mut self) -> Self {
        self.style = LineStyle::Dashed;
        self
    }

    pub fn width(mut self, px: u32) -> Self {
        self.width = px.max(1);
        self
    }

    fn points(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.x.iter().copied().zip(self.y.iter().copied())
    }

    /// Runs of consecutive finite points.
    fn runs(&self) -> Vec<Vec<(f64, f64)>> {
        let mut runs = Vec::new();
        let mut run = Vec::new();
        for (x, y) in self.points() {
            if x.is_finite() && y.is_finite() {
                run.push((x, y));
            } else if !run.is_empty() {
                runs.push(std::mem::take(&mut run));
            }
        }
        if !run.is_empty() {
            runs.push(run);
        }
        runs
    }
}

/// A shaded band over `start..end` on the x axis, the full height of the plot.
#[derive(Debug, Clone, PartialEq)]
pub struct Span {
    pub start: f64,
    pub end: f64,
    /// Legend entry; spans with the same label share one entry.
    pub label: Option<String>,
    pub color: Color,
    /// Opacity, 0 to 1.
    pub opacity: f64,
}

impl Span {
    pub fn new(start: f64, end: f64) -> Self {
        Self { start, end, label: None, color: Color::LIGHT_GREEN, opacity: 0.6 }
    }

    pub fn label(mut self, label: impl Into<String>) -> Self {
        self.label = Some(label.into());
        self
    }

    pub fn color(mut self, color: Color) -> Self {
        self.color = color;
        self
    }

    pub fn opacity(mut self, opacity: f64) -> Self {
        self.opacity = opacity.clamp(0.0, 1.0);
        self
    }
}

/// A vertical line at `x` marking an event, labelled at the top of the plot.
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    pub x: f64,
    pub label: String,
    pub color: Color,
}

impl Marker {
    pub fn new(x: f64, label: impl Into<String>) -> Self {
        Self { x, label: label.into(), color: Color::BLUE }
    }

    pub fn color(mut self, color: Color) -> Self {
        self.color = color;
        self
    }
}

/// The axes' ranges of a figure, as drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ranges {
    pub x: (f64, f64),
    pub y: (f64, f64),
}

/// The files a figure's `write` wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Written {
    pub png: PathBuf,
    pub svg: PathBuf,
}

/// Lines against a shared x axis (usually time), with shaded spans, event markers, axis
/// labels and a legend.
#[derive(Debug, Clone)]
pub struct TimeSeries<'a> {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series<'a>>,
    pub spans: Vec<Span>,
    pub markers: Vec<Marker>,
    /// Width and height, px (also the SVG's size).
    pub size: (u32, u32),
    /// Fixed axis ranges; by default the data's extent (x exactly, y with a margin).
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
}

/// Fraction of the data's y extent added above and below.
const Y_MARGIN: f64 = 0.05;

impl<'a> TimeSeries<'a> {
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: Vec::new(),
            spans: Vec::new(),
            markers: Vec::new(),
            size: (1000, 560),
            x_range: None,
            y_range: None,
        }
    }

    pub fn series(mut self, s: Series<'a>) -> Self {
        self.series.push(s);
        self
    }

    pub fn span(mut self, s: Span) -> Self {
        self.spans.push(s);
        self
    }

    pub fn marker(mut self, m: Marker) -> Self {
        self.markers.push(m);
        self
    }

    pub fn size(mut self, width: u32, height: u32) -> Self {
        self.size = (width, height);
        self
    }

    pub fn x_range(mut self, lo: f64, hi: f64) -> Self {
        self.x_range = Some((lo, hi));
        self
    }

    pub fn y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }

    /// Checks the figure and computes the axes' ranges: x spans the finite data exactly, y the
    /// finite data with a 5 % margin (a flat series gets ±1, or ±10 % of its value). Explicit
    /// ranges are used as given.
    pub fn ranges(&self) -> Result<Ranges, PlotError> {
        figure::check_size(&self.title, self.size)?;
        for s in &self.series {
            if s.x.len() != s.y.len() {
                return Err(PlotError::LengthMismatch {
                    title: self.title.clone(),
                    name: s.name.to_string(),
                    x: s.x.len(),
                    y: s.y.len(),
                });
            }
        }
        let finite = || {
            self.series
                .iter()
                .flat_map(|s| s.points())
                .filter(|(x, y)| x.is_finite() && y.is_finite())
        };
        let extent = |values: &mut dyn Iterator<Item = f64>| {
            values.fold(None, |acc: Option<(f64, f64)>, v| {
                Some(acc.map_or((v, v), |(lo, hi)| (lo.min(v), hi.max(v))))
            })
        };
        let data_x = extent(&mut finite().map(|p| p.0));
        let data_y = extent(&mut finite().map(|p| p.1));
        let (Some(data_x), Some(data_y)) = (data_x, data_y) else {
            return Err(PlotError::Empty { title: self.title.clone() });
        };
        let check = |axis: &'static str, r: (f64, f64)| {
            if r.0.is_finite() && r.1.is_finite() && r.0 < r.1 {
                Ok(r)
            } else {
                Err(PlotError::Range { title: self.title.clone(), axis, lo: r.0, hi: r.1 })
            }
        };
        let x = match self.x_range {
            Some(r) => check("x", r)?,
            None => widen(data_x, 0.0),
        };
        let y = match self.y_range {
            Some(r) => check("y", r)?,
            None => widen(data_y, Y_MARGIN),
        };
        Ok(Ranges { x, y })
    }

    /// The figure as an SVG document.
    pub fn render_svg(&self) -> Result<String, PlotError> {
        figure::render_svg(self)
    }

    /// The figure as a PNG file's bytes (8-bit RGB).
    pub fn render_png(&self) -> Result<Vec<u8>, PlotError> {
        figure::render_png(self)
    }

    /// Writes `dir/stem.png` and `dir/stem.svg` (creating `dir`).
    pub fn write(&self, dir: &Path, stem: &str) -> Result<Written, PlotError> {
        figure::write(self, dir, stem)
    }

    /// The legend's entries: spans (one per distinct label), series, in drawing order.
    fn legend(&self) -> Vec<(Swatch, &str)> {
        let mut entries: Vec<(Swatch, &str)> = Vec::new();
        for span in &self.spans {
            if let Some(label) = span.label.as_deref() {
                if !entries.iter().any(|(_, l)| *l == label) {
                    entries.push((Swatch::Fill(span.color, span.opacity), label));
                }
            }
        }
        for (i, s) in self.series.iter().enumerate() {
            let color = s.color.unwrap_or(PALETTE[i % PALETTE.len()]);
            entries.push((Swatch::Line(color, s.style, s.width), s.name));
        }
        entries
    }

    fn draw_ranges<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        ranges: Ranges,
    ) -> Result<(), PlotError>
    where
        DB::ErrorType: 'static,
    {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| self.err_draw(e);
        root.fill(&WHITE).map_err(e)?;

        // The legend goes in rows under the chart, where it hides no data.
        let legend_font = TextStyle::from(("sans-serif", 15).into_font());
        let entries = self.legend();
        let (width, height) = self.size;
        let mut placed = Vec::with_capacity(entries.len());
        let (mut x, mut row) = (LEGEND_LEFT, 0u32);
        for (swatch, label) in &entries {
            let (w, _) = root.estimate_text_size(label, &legend_font).map_err(e)?;
            let item = SWATCH_W + 6 + w as i32;
            if x > LEGEND_LEFT && x + item > width as i32 - LEGEND_LEFT {
                x = LEGEND_LEFT;
                row += 1;
            }
            placed.push((x, row, *swatch, *label));
            x += item + 26;
        }
        let legend_h = if entries.is_empty() { 0 } else { (row + 1) * LEGEND_ROW + 10 };
        let (upper, lower) = root.split_vertically(height.saturating_sub(legend_h));
        for (x, row, swatch, label) in placed {
            let y = (row * LEGEND_ROW + LEGEND_ROW / 2) as i32;
            swatch.draw(&lower, x, y).map_err(e)?;
            let style = legend_font.pos(Pos::new(HPos::Left, VPos::Center));
            lower.draw(&Text::new(label.to_string(), (x + SWATCH_W + 6, y), style)).map_err(e)?;
        }

        let (x0, x1) = ranges.x;
        let (y0, y1) = ranges.y;
        let mut chart = ChartBuilder::on(&upper)
            .caption(&self.title, ("sans-serif", 24))
            .margin(14)
            .x_label_area_size(52)
            .y_label_area_size(78)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(e)?;
        let tick = |v: &f64| tick_label(*v);
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .axis_desc_style(("sans-serif", 18))
            .label_style(("sans-serif", 15))
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(205, 205, 205))
            .draw()
            .map_err(e)?;

        // Spans under the lines.
        for span in &self.spans {
            let (a, b) = (span.start.max(x0), span.end.min(x1));
            if !(a.is_finite() && b.is_finite() && a < b) {
                continue;
            }
            let style = span.color.plotters().mix(span.opacity).filled();
            chart
                .draw_series(std::iter::once(Rectangle::new([(a, y0), (b, y1)], style)))
                .map_err(e)?;
        }

        for (i, s) in self.series.iter().enumerate() {
            let color = s.color.unwrap_or(PALETTE[i % PALETTE.len()]).plotters();
            let style = color.stroke_width(s.width);
            for run in s.runs() {
                match s.style {
                    LineStyle::Solid => chart.draw_series(LineSeries::new(run, style)),
                    LineStyle::Dashed => chart.draw_series(DashedLineSeries::new(run, 8, 5, style)),
                }
                .map_err(e)?;
            }
        }

        // Markers, their labels staggered over two lines so that close events stay legible.
        let visible = self.markers.iter().filter(|m| m.x.is_finite() && m.x >= x0 && m.x <= x1);
        for (i, m) in visible.enumerate() {
            let style = m.color.plotters().stroke_width(2);
            chart
                .draw_series(DashedLineSeries::new([(m.x, y0), (m.x, y1)], 6, 4, style))
                .map_err(e)?;
            let color = m.color.plotters();
            let text_style = TextStyle::from(("sans-serif", 14).into_font()).color(&color);
            let at = chart.backend_coord(&(m.x, y1));
            let dy = 4 + 17 * (i as i32 % 2);
            upper
                .draw(&Text::new(m.label.clone(), (at.0 + 4, at.1 + dy), text_style))
                .map_err(e)?;
        }
        Ok(())
    }
}

impl Figure for TimeSeries<'_> {
    fn title(&self) -> &str {
        &self.title
    }

    fn size(&self) -> (u32, u32) {
        self.size
    }

    fn check(&self) -> Result<(), PlotError> {
        self.ranges().map(|_| ())
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError>
    where
        DB::ErrorType: 'static,
    {
        self.draw_ranges(root, self.ranges()?)
    }
}

/// Legend layout, px.
const LEGEND_LEFT: i32 = 90;
const LEGEND_ROW: u32 = 24;
const SWATCH_W: i32 = 26;

/// What a legend entry shows.
#[derive(Debug, Clone, Copy)]
enum Swatch {
    Fill(Color, f64),
    Line(Color, LineStyle, u32),
}

impl Swatch {
    fn draw<DB: DrawingBackend>(
        self,
        area: &DrawingArea<DB, Shift>,
        x: i32,
        y: i32,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        match self {
            Swatch::Fill(color, opacity) => {
                let style = color.plotters().mix(opacity).filled();
                area.draw(&Rectangle::new([(x, y - 7), (x + SWATCH_W, y + 7)], style))
            }
            Swatch::Line(color, LineStyle::Solid, w) => {
                let style = color.plotters().stroke_width(w);
                area.draw(&PathElement::new(vec![(x, y), (x + SWATCH_W, y)], style))
            }
            Swatch::Line(color, LineStyle::Dashed, w) => {
                let style = color.plotters().stroke_width(w);
                area.draw(&PathElement::new(vec![(x, y), (x + 10, y)], style))?;
                area.draw(&PathElement::new(vec![(x + 16, y), (x + SWATCH_W, y)], style))
            }
        }
    }
}

/// A tick value without trailing zeros: `100`, `0.25`, `-3e-5`.
pub fn tick_label(v: f64) -> String {
    if v == 0.0 {
        return "0".to_string();
    }
    let a = v.abs();
    if !(1e-4..1e6).contains(&a) {
        return format!("{v:.1e}");
    }
    // Nine significant digits, then the shortest form of the rounded value.
    let digits = (9 - a.log10().floor() as i32).clamp(0, 15);
    let scale = 10f64.powi(digits);
    format!("{}", (v * scale).round() / scale)
}

/// `(lo, hi)` widened by `margin` of its length on both sides; a point gets a unit width.
fn widen((lo, hi): (f64, f64), margin: f64) -> (f64, f64) {
    let len = hi - lo;
    if len > 0.0 {
        return (lo - margin * len, hi + margin * len);
    }
    let pad = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
    (lo - pad, hi + pad)
}

/// Registers the embedded DejaVu Sans as plotters' `sans-serif` (once per process).
fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid TrueType font shipped by the crate; failure is impossible, and
        // would only leave text undrawn with a drawing error naming the font.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(n: usize) -> (Vec<f64>, Vec<f64>) {
        let x: Vec<f64> = (0..n).map(|i| i as f64).collect();
        let y: Vec<f64> = x.iter().map(|x| (x * 0.1).sin() * 3.0 - 1.0).collect();
        (x, y)
    }

    #[test]
    fn axes_cover_the_data() {
        let (x, y) = ramp(200);
        let y2: Vec<f64> = y.iter().map(|v| v * 2.0 + 5.0).collect();
        let fig = TimeSeries::new("t", "x", "y")
            .series(Series::new("a", &x, &y))
            .series(Series::new("b", &x, &y2));
        let r = fig.ranges().unwrap();
        let all = y.iter().chain(&y2);
        let (lo, hi) = all.fold((f64::MAX, f64::MIN), |(l, h), &v| (l.min(v), h.max(v)));
        assert_eq!(r.x, (0.0, 199.0));
        assert!(r.y.0 < lo && r.y.1 > hi, "{:?} vs {lo}..{hi}", r.y);
        // With a small margin only.
        let len = hi - lo;
        assert!(r.y.0 > lo - 0.1 * len && r.y.1 < hi + 0.1 * len);
    }

    #[test]
    fn non_finite_points_are_left_out_of_the_ranges_and_the_lines() {
        let x = [0.0, 1.0, 2.0, 3.0, 4.0];
        let y = [1.0, f64::NAN, 2.0, f64::INFINITY, 3.0];
        let s = Series::new("a", &x, &y);
        assert_eq!(s.runs().len(), 3);
        let r = TimeSeries::new("t", "x", "y").series(s).ranges().unwrap();
        assert_eq!(r.x, (0.0, 4.0));
        assert!(r.y.0 < 1.0 && r.y.1 > 3.0 && r.y.1 < 3.5);
    }

    #[test]
    fn flat_and_single_point_series_get_a_visible_range() {
        let x = [5.0];
        let y = [0.0];
        let r = TimeSeries::new("t", "x", "y").series(Series::new("a", &x, &y)).ranges().unwrap();
        assert!(r.x.0 < 5.0 && r.x.1 > 5.0);
        assert!(r.y.0 < 0.0 && r.y.1 > 0.0);
        assert!(TimeSeries::new("t", "x", "y")
            .series(Series::new("a", &x, &y))
            .render_svg()
            .is_ok());
    }

    #[test]
    fn explicit_ranges_are_used_and_checked() {
        let (x, y) = ramp(10);
        let fig = TimeSeries::new("t", "x", "y").series(Series::new("a", &x, &y));
        let r = fig.clone().x_range(-1.0, 20.0).y_range(-10.0, 10.0).ranges().unwrap();
        assert_eq!(r, Ranges { x: (-1.0, 20.0), y: (-10.0, 10.0) });
        let bad = fig.y_range(1.0, 1.0).ranges();
        assert!(matches!(bad, Err(PlotError::Range { axis: "y", .. })), "{bad:?}");
    }

    #[test]
    fn empty_input_is_a_clear_error() {
        let none = TimeSeries::new("nothing", "x", "y");
        let e = none.render_png().unwrap_err();
        assert!(matches!(e, PlotError::Empty { .. }));
        assert!(e.to_string().contains("nothing") && e.to_string().contains("no data"), "{e}");
        let empty: [f64; 0] = [];
        let fig = TimeSeries::new("t", "x", "y").series(Series::new("a", &empty, &empty));
        assert!(matches!(fig.render_svg(), Err(PlotError::Empty { .. })));
        let nan = [f64::NAN];
        let fig = TimeSeries::new("t", "x", "y").series(Series::new("a", &nan, &nan));
        assert!(matches!(fig.ranges(), Err(PlotError::Empty { .. })));
        let (x, _) = ramp(3);
        let fig = TimeSeries::new("t", "x", "y").series(Series::new("short", &x, &x[..2]));
        let e = fig.render_svg().unwrap_err();
        assert!(matches!(e, PlotError::LengthMismatch { x: 3, y: 2, .. }), "{e}");
        assert!(e.to_string().contains("short"));
        let (x, y) = ramp(3);
        let tiny = TimeSeries::new("t", "x", "y").series(Series::new("a", &x, &y)).size(10, 10);
        assert!(matches!(tiny.render_png(), Err(PlotError::Size { .. })));
    }

    #[test]
    fn svg_has_labels_legend_spans_and_markers() {
        let (x, y) = ramp(100);
        let span_color = Color::rgb(1, 200, 3);
        let marker_color = Color::rgb(250, 4, 5);
        let fig = TimeSeries::new("My title", "time (ms)", "residual (rad)")
            .series(Series::new("first series", &x, &y))
            .series(Series::new("second series", &x, &y).dashed())
            .span(Span::new(10.0, 30.0).label("stance").color(span_color))
            .span(Span::new(80.0, 120.0).label("stance").color(span_color))
            .marker(Marker::new(50.0, "touchdown").color(marker_color))
            .marker(Marker::new(1e9, "outside"));
        let svg = fig.render_svg().unwrap();
        for text in [
            "My title",
            "time (ms)",
            "residual (rad)",
            "first series",
            "second series",
            "stance",
            "touchdown",
        ] {
            assert!(svg.contains(text), "SVG lacks `{text}`");
        }
        assert!(!svg.contains("outside"), "a marker outside the axes was drawn");
        let span_rects = svg
            .lines()
            .filter(|l| {
                l.contains("<rect") && l.contains(&format!("fill=\"{}\"", span_color.hex()))
            })
            .count();
        // Two spans (the second clipped to the axes) and one legend swatch.
        assert_eq!(span_rects, 3, "{svg}");
        let stroke = format!("stroke=\"{}\"", marker_color.hex());
        let marker_lines = svg
            .lines()
            .filter(|l| (l.contains("<line") || l.contains("<polyline")) && l.contains(&stroke))
            .count();
        assert!(marker_lines >= 1, "no marker line in the SVG");
    }

    #[test]
    fn png_decodes_with_the_figure_size_and_is_not_blank() {
        let (x, y) = ramp(100);
        let fig = TimeSeries::new("t", "x label", "y label")
            .series(Series::new("a", &x, &y).color(Color::RED))
            .span(Span::new(10.0, 30.0))
            .size(640, 400);
        let bytes = fig.render_png().unwrap();
        let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (640, 400));
        let px = &buf[..info.buffer_size()];
        let red = px.chunks(3).filter(|p| p == &[214, 39, 40]).count();
        let dark = px.chunks(3).filter(|p| p.iter().all(|&c| c < 80)).count();
        assert!(red > 100, "the red series is missing ({red} px)");
        // Axes, ticks and the glyphs of the labels.
        assert!(dark > 1000, "too little black: labels or axes missing ({dark} px)");
    }

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick_label(100.0), "100");
        assert_eq!(tick_label(0.25), "0.25");
        assert_eq!(tick_label(0.1 + 0.2), "0.3");
        assert_eq!(tick_label(-2.0), "-2");
        assert_eq!(tick_label(0.0), "0");
        assert_eq!(tick_label(3e-5), "3.0e-5");
    }

    #[test]
    fn write_puts_both_files_in_the_directory() {
        let dir = std::env::temp_dir().join(format!("proprio-plot-test-{}", std::process::id()));
        let (x, y) = ramp(50);
        let files = TimeSeries::new("t", "x", "y")
            .series(Series::new("a", &x, &y))
            .write(&dir.join("sub"), "fig")
            .unwrap();
        assert!(std::fs::metadata(&files.png).unwrap().len() > 1000);
        assert!(std::fs::read_to_string(&files.svg).unwrap().starts_with("<svg"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
