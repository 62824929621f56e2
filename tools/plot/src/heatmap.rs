//! [`HeatMap`]: a grid of cells coloured by their value.

use crate::figure::{self, Figure};
use crate::{tick_label, Color, PlotError, Written};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::Color as _;
use std::path::Path;

/// A grid of cells coloured by a value in `lo..hi` (by default `0..1`), e.g. a success rate
/// over rise × run; each cell may carry a text label (e.g. `"7/8"`), drawn centred in black.
///
/// The colour scale runs red ([`HeatMap::LOW`], at `lo`) through yellow ([`HeatMap::MID`]) to
/// green ([`HeatMap::HIGH`], at `hi`); values outside the range take the colour of its nearer
/// end. A colour bar on the right shows the scale with `lo` and `hi`. A cell without a value
/// (`None`, NaN or infinite) is grey ([`HeatMap::NO_VALUE`]) and labelled `–` unless given a
/// non-empty label; a cell with a value and no (or an empty) label has no text.
///
/// [`HeatMap::write`] fails with [`PlotError::Shape`] unless the values (and the labels, if
/// given) are rows × columns, [`PlotError::Empty`] if there is no row or no column,
/// [`PlotError::Range`] if `lo..hi` is not a finite increasing interval, and
/// [`PlotError::Size`] if the figure is under 200×150 px.
///
/// ```no_run
/// use proprio_plot::HeatMap;
/// let fig = HeatMap::new("Success rate", "run (mm)", "rise (mm)")
///     .columns(vec!["200".into(), "250".into()])
///     .rows(vec!["150".into(), "180".into()])
///     .values(vec![vec![Some(1.0), Some(0.875)], vec![Some(0.5), None]])
///     .labels(vec![vec!["8/8".into(), "7/8".into()], vec!["4/8".into(), String::new()]]);
/// fig.write(std::path::Path::new("out"), "success").unwrap();
/// ```
#[derive(Debug, Clone)]
pub struct HeatMap {
    title: String,
    x_label: String,
    y_label: String,
    columns: Vec<String>,
    rows: Vec<String>,
    values: Vec<Vec<Option<f64>>>,
    labels: Option<Vec<Vec<String>>>,
    range: (f64, f64),
    size: (u32, u32),
}

/// Layout, px.
const COLORBAR_AREA_W: u32 = 110;
const COLORBAR_W: i32 = 22;
const COLORBAR_STEPS: i32 = 64;
const NAME_FONT: u32 = 15;
const DESC_FONT: u32 = 18;
const CELL_FONT_MAX: u32 = 18;
const CELL_FONT_MIN: u32 = 8;

impl HeatMap {
    /// The colour of `lo`.
    pub const LOW: Color = Color::rgb(222, 60, 50);
    /// The colour of the middle of the range.
    pub const MID: Color = Color::rgb(250, 225, 80);
    /// The colour of `hi`.
    pub const HIGH: Color = Color::rgb(60, 170, 80);
    /// The colour of a cell without a value.
    pub const NO_VALUE: Color = Color::rgb(200, 200, 200);
    /// The label of a cell without a value and without a label of its own.
    pub const NO_VALUE_LABEL: &'static str = "–";

    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            columns: Vec::new(),
            rows: Vec::new(),
            values: Vec::new(),
            labels: None,
            range: (0.0, 1.0),
            size: (900, 600),
        }
    }

    /// Column names, left to right (x axis).
    pub fn columns(mut self, names: Vec<String>) -> Self {
        self.columns = names;
        self
    }

    /// Row names, bottom to top (y axis).
    pub fn rows(mut self, names: Vec<String>) -> Self {
        self.rows = names;
        self
    }

    /// `values[row][col]`; rows.len() × columns.len() (a mismatch is a [`PlotError::Shape`]
    /// from [`HeatMap::write`]). NaN and infinite values are no value.
    pub fn values(mut self, values: Vec<Vec<Option<f64>>>) -> Self {
        self.values = values;
        self
    }

    /// `labels[row][col]`; the same shape as the values; optional.
    pub fn labels(mut self, labels: Vec<Vec<String>>) -> Self {
        self.labels = Some(labels);
        self
    }

    /// The value range of the colour scale (default `0..1`).
    pub fn range(mut self, lo: f64, hi: f64) -> Self {
        self.range = (lo, hi);
        self
    }

    /// Width and height, px (also the SVG's size); 900×600 by default.
    pub fn size(mut self, width: u32, height: u32) -> Self {
        self.size = (width, height);
        self
    }

    /// The colour of a cell with `value` on this map's scale; [`HeatMap::NO_VALUE`] for
    /// `None`, NaN and infinities (and for any value if the range is not valid).
    pub fn color_of(&self, value: Option<f64>) -> Color {
        let (lo, hi) = self.range;
        match value {
            Some(v) if v.is_finite() && valid_range(lo, hi) => {
                let t = ((v - lo) / (hi - lo)).clamp(0.0, 1.0);
                scale(t)
            }
            _ => Self::NO_VALUE,
        }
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

    fn shape_error(&self, message: String) -> PlotError {
        PlotError::Shape { title: self.title.clone(), message }
    }

    /// The text of cell (`row`, `col`), if any.
    fn label_of(&self, row: usize, col: usize, value: Option<f64>) -> Option<&str> {
        let given = self
            .labels
            .as_ref()
            .and_then(|l| l.get(row))
            .and_then(|r| r.get(col))
            .map(String::as_str)
            .filter(|l| !l.is_empty());
        match (given, value.filter(|v| v.is_finite())) {
            (Some(l), _) => Some(l),
            (None, None) => Some(Self::NO_VALUE_LABEL),
            (None, Some(_)) => None,
        }
    }
}

fn valid_range(lo: f64, hi: f64) -> bool {
    lo.is_finite() && hi.is_finite() && lo < hi
}

/// The scale's colour at `t` in 0..1: LOW → MID → HIGH, linear in sRGB.
fn scale(t: f64) -> Color {
    let lerp = |a: Color, b: Color, s: f64| {
        let c = |x: u8, y: u8| (f64::from(x) + (f64::from(y) - f64::from(x)) * s).round() as u8;
        Color::rgb(c(a.r, b.r), c(a.g, b.g), c(a.b, b.b))
    };
    if t <= 0.5 {
        lerp(HeatMap::LOW, HeatMap::MID, t * 2.0)
    } else {
        lerp(HeatMap::MID, HeatMap::HIGH, (t - 0.5) * 2.0)
    }
}

/// The largest font size, `max` down to `CELL_FONT_MIN`, at which `text` is at most `width`
/// px wide (the smallest if none is).
fn fit_font<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    max: u32,
    width: i32,
) -> Result<u32, DrawingAreaErrorKind<DB::ErrorType>> {
    let mut size = max.max(CELL_FONT_MIN);
    while size > CELL_FONT_MIN {
        let (w, _) = area.estimate_text_size(text, &TextStyle::from(("sans-serif", size)))?;
        if w as i32 <= width {
            break;
        }
        size -= 1;
    }
    Ok(size)
}

impl Figure for HeatMap {
    fn title(&self) -> &str {
        &self.title
    }

    fn size(&self) -> (u32, u32) {
        self.size
    }

    fn check(&self) -> Result<(), PlotError> {
        figure::check_size(&self.title, self.size)?;
        let (lo, hi) = self.range;
        if !valid_range(lo, hi) {
            return Err(PlotError::Range { title: self.title.clone(), axis: "colour", lo, hi });
        }
        let (rows, cols) = (self.rows.len(), self.columns.len());
        let check = |what: &str, lens: Vec<usize>| {
            if lens.len() != rows {
                return Err(self
                    .shape_error(format!("{what} have {} rows for {rows} row names", lens.len())));
            }
            match lens.iter().enumerate().find(|(_, &n)| n != cols) {
                Some((row, n)) => Err(self.shape_error(format!(
                    "{what} of row {row} (`{}`) have {n} columns for {cols} column names",
                    self.rows[row]
                ))),
                None => Ok(()),
            }
        };
        check("the values", self.values.iter().map(Vec::len).collect())?;
        if let Some(labels) = &self.labels {
            check("the labels", labels.iter().map(Vec::len).collect())?;
        }
        if rows == 0 || cols == 0 {
            return Err(PlotError::Empty { title: self.title.clone() });
        }
        Ok(())
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError>
    where
        DB::ErrorType: 'static,
    {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| self.err_draw(e);
        let (rows, cols) = (self.rows.len(), self.columns.len());
        let (lo, hi) = self.range;
        root.fill(&WHITE).map_err(e)?;
        let body = root.titled(&self.title, ("sans-serif", 24)).map_err(e)?;
        let (width, _) = self.size;
        let (left, _) = body.split_horizontally(width.saturating_sub(COLORBAR_AREA_W));

        let name_font = TextStyle::from(("sans-serif", NAME_FONT).into_font());
        let mut names_w = 0;
        for name in &self.rows {
            names_w = names_w.max(root.estimate_text_size(name, &name_font).map_err(e)?.0);
        }
        let y_area = (names_w + 14 + DESC_FONT + 12).min(width.saturating_sub(COLORBAR_AREA_W) / 2);
        let mut chart = ChartBuilder::on(&left)
            .margin(14)
            .x_label_area_size(NAME_FONT + 14 + DESC_FONT + 14)
            .y_label_area_size(y_area)
            .build_cartesian_2d(0.0..cols as f64, 0.0..rows as f64)
            .map_err(e)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .disable_axes()
            .x_labels(0)
            .y_labels(0)
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .axis_desc_style(("sans-serif", DESC_FONT))
            .draw()
            .map_err(e)?;

        // Cells, with a white line between them.
        let cell = |row: usize, col: usize| {
            let value = self.values.get(row).and_then(|r| r.get(col)).copied().flatten();
            value.filter(|v| v.is_finite())
        };
        let cells = (0..rows).flat_map(|r| (0..cols).map(move |c| (r, c)));
        chart
            .draw_series(cells.clone().map(|(r, c)| {
                let at = [(c as f64, r as f64), (c as f64 + 1.0, r as f64 + 1.0)];
                Rectangle::new(at, self.color_of(cell(r, c)).plotters().filled())
            }))
            .map_err(e)?;
        chart
            .draw_series(cells.clone().map(|(r, c)| {
                let at = [(c as f64, r as f64), (c as f64 + 1.0, r as f64 + 1.0)];
                Rectangle::new(at, WHITE.stroke_width(2))
            }))
            .map_err(e)?;

        // The cells' labels, in the largest font (up to 18 px) at which the widest fits.
        let (x_px, y_px) = chart.plotting_area().get_pixel_range();
        let cell_w = (x_px.end - x_px.start) / cols as i32;
        let cell_h = (y_px.end - y_px.start) / rows as i32;
        let labels: Vec<_> =
            cells.filter_map(|(r, c)| self.label_of(r, c, cell(r, c)).map(|l| (r, c, l))).collect();
        let max_font = CELL_FONT_MAX.min((cell_h.max(0) as u32 * 2) / 5);
        let mut font = max_font.max(CELL_FONT_MIN);
        for (_, _, label) in &labels {
            font = font.min(fit_font(root, label, max_font, cell_w - 6).map_err(e)?);
        }
        let cell_style = TextStyle::from(("sans-serif", font).into_font())
            .pos(Pos::new(HPos::Center, VPos::Center));
        for (r, c, label) in labels {
            let at = chart.backend_coord(&(c as f64 + 0.5, r as f64 + 0.5));
            root.draw(&Text::new(label.to_string(), at, cell_style.clone())).map_err(e)?;
        }

        // Column names under the cells, row names left of them.
        let under = name_font.pos(Pos::new(HPos::Center, VPos::Top));
        for (c, name) in self.columns.iter().enumerate() {
            let (x, y) = chart.backend_coord(&(c as f64 + 0.5, 0.0));
            root.draw(&Text::new(name.clone(), (x, y + 8), under.clone())).map_err(e)?;
        }
        let beside = name_font.pos(Pos::new(HPos::Right, VPos::Center));
        for (r, name) in self.rows.iter().enumerate() {
            let (x, y) = chart.backend_coord(&(0.0, r as f64 + 0.5));
            root.draw(&Text::new(name.clone(), (x - 8, y), beside.clone())).map_err(e)?;
        }

        // The colour bar, as tall as the cells, lo at the bottom and hi at the top.
        let bar_x = width.saturating_sub(COLORBAR_AREA_W) as i32 + 16;
        let (top, bottom) = (y_px.start, y_px.end);
        let step_y = |i: i32| bottom - ((bottom - top) * i) / COLORBAR_STEPS;
        draw_stripes(root, bar_x, step_y).map_err(e)?;
        let outline = [(bar_x, top), (bar_x + COLORBAR_W, bottom)];
        root.draw(&Rectangle::new(outline, BLACK.stroke_width(1))).map_err(e)?;
        let tick_style = name_font.pos(Pos::new(HPos::Left, VPos::Center));
        let mid = lo + (hi - lo) / 2.0;
        for (v, y) in [(hi, top), (mid, (top + bottom) / 2), (lo, bottom)] {
            let tick = [(bar_x + COLORBAR_W, y), (bar_x + COLORBAR_W + 5, y)];
            root.draw(&PathElement::new(tick, BLACK.stroke_width(1))).map_err(e)?;
            let at = (bar_x + COLORBAR_W + 8, y);
            root.draw(&Text::new(tick_label(v), at, tick_style.clone())).map_err(e)?;
        }
        Ok(())
    }
}

/// The colour bar's stripes at `x`, stripe `i` from `y_of(i + 1)` to `y_of(i)`.
fn draw_stripes<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    x: i32,
    y_of: impl Fn(i32) -> i32,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    for i in 0..COLORBAR_STEPS {
        let t = (f64::from(i) + 0.5) / f64::from(COLORBAR_STEPS);
        let style = scale(t).plotters().filled();
        area.draw(&Rectangle::new([(x, y_of(i + 1)), (x + COLORBAR_W, y_of(i))], style))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scale_runs_red_yellow_green_and_clamps() {
        let fig = HeatMap::new("t", "x", "y");
        assert_eq!(fig.color_of(Some(0.0)), HeatMap::LOW);
        assert_eq!(fig.color_of(Some(0.5)), HeatMap::MID);
        assert_eq!(fig.color_of(Some(1.0)), HeatMap::HIGH);
        assert_eq!(fig.color_of(Some(-3.0)), HeatMap::LOW);
        assert_eq!(fig.color_of(Some(7.0)), HeatMap::HIGH);
        assert_eq!(fig.color_of(None), HeatMap::NO_VALUE);
        assert_eq!(fig.color_of(Some(f64::NAN)), HeatMap::NO_VALUE);
        assert_eq!(fig.color_of(Some(f64::INFINITY)), HeatMap::NO_VALUE);
        let fig = fig.range(10.0, 20.0);
        assert_eq!(fig.color_of(Some(15.0)), HeatMap::MID);
        assert_eq!(fig.color_of(Some(10.0)), HeatMap::LOW);
    }

    #[test]
    fn labels_default_to_a_dash_for_missing_values_only() {
        let fig = HeatMap::new("t", "x", "y").labels(vec![vec!["a".into(), String::new()]]);
        assert_eq!(fig.label_of(0, 0, None), Some("a"));
        assert_eq!(fig.label_of(0, 1, None), Some("–"));
        assert_eq!(fig.label_of(0, 1, Some(f64::NAN)), Some("–"));
        assert_eq!(fig.label_of(0, 1, Some(0.5)), None);
        assert_eq!(fig.label_of(0, 0, Some(0.5)), Some("a"));
    }
}
