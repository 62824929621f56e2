//! [`Bars`]: vertical bars, one per name.

use crate::figure::{self, Figure};
use crate::{tick_label, Color, PlotError, Written};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::Color as _;
use std::path::Path;

/// Vertical bars with a name under each and its value above it (e.g. failures by cause), left
/// to right in the order they were added, all in one colour ([`Color::BLUE`] unless set).
///
/// The y axis runs from 0 (or the lowest value, if negative) to the highest value with room
/// for its label; a negative value's bar hangs from 0 with its value under it. A bar whose
/// value is NaN or infinite is not drawn and its value reads `–`. Values are written as
/// [`tick_label`] writes them (`7`, `0.25`).
///
/// [`Bars::write`] fails with [`PlotError::Empty`] if there is no bar and [`PlotError::Size`]
/// if the figure is under 200×150 px.
///
/// ```no_run
/// use proprio_plot::Bars;
/// let fig = Bars::new("Failures by cause", "trials").bar("slip", 3.0).bar("stub toe", 1.0);
/// fig.write(std::path::Path::new("out"), "failures").unwrap();
/// ```
#[derive(Debug, Clone)]
pub struct Bars {
    title: String,
    y_label: String,
    bars: Vec<(String, f64)>,
    color: Color,
    size: (u32, u32),
}

/// Layout, px.
const NAME_FONT_MAX: u32 = 15;
const NAME_FONT_MIN: u32 = 9;
const VALUE_FONT: u32 = 15;
/// Fraction of the axis left empty beyond the longest bar, for its label.
const HEADROOM: f64 = 0.12;
/// Fraction of a bar's slot it fills.
const BAR_FILL: f64 = 0.7;

impl Bars {
    /// The value label of a bar without a finite value.
    pub const NO_VALUE_LABEL: &'static str = "–";

    pub fn new(title: impl Into<String>, y_label: impl Into<String>) -> Self {
        Self {
            title: title.into(),
            y_label: y_label.into(),
            bars: Vec::new(),
            color: Color::BLUE,
            size: (800, 500),
        }
    }

    /// Adds a bar right of the others.
    pub fn bar(mut self, name: impl Into<String>, value: f64) -> Self {
        self.bars.push((name.into(), value));
        self
    }

    /// The bars' colour.
    pub fn color(mut self, c: Color) -> Self {
        self.color = c;
        self
    }

    /// Width and height, px (also the SVG's size); 800×500 by default.
    pub fn size(mut self, width: u32, height: u32) -> Self {
        self.size = (width, height);
        self
    }

    /// The y axis's range as drawn: 0 and every finite value, with headroom for the labels;
    /// `0..1` if no value is finite and non-zero.
    pub fn y_range(&self) -> (f64, f64) {
        let finite = self.bars.iter().map(|(_, v)| *v).filter(|v| v.is_finite());
        let (lo, hi) = finite.fold((0.0f64, 0.0f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
        let len = hi - lo;
        if !(len > 0.0 && len.is_finite()) {
            return (0.0, 1.0);
        }
        let pad = |v: f64, by: f64| Some(v + by).filter(|p| p.is_finite()).unwrap_or(v);
        let lo = if lo < 0.0 { pad(lo, -HEADROOM * len) } else { lo };
        let hi = if hi > 0.0 { pad(hi, HEADROOM * len) } else { hi };
        (lo, hi)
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
}

impl Figure for Bars {
    fn title(&self) -> &str {
        &self.title
    }

    fn size(&self) -> (u32, u32) {
        self.size
    }

    fn check(&self) -> Result<(), PlotError> {
        figure::check_size(&self.title, self.size)?;
        if self.bars.is_empty() {
            return Err(PlotError::Empty { title: self.title.clone() });
        }
        Ok(())
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError>
    where
        DB::ErrorType: 'static,
    {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| self.err_draw(e);
        let n = self.bars.len() as f64;
        let (y0, y1) = self.y_range();
        root.fill(&WHITE).map_err(e)?;
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 24))
            .margin(14)
            .x_label_area_size(NAME_FONT_MAX + 22)
            .y_label_area_size(78)
            .build_cartesian_2d(0.0..n, y0..y1)
            .map_err(e)?;
        let tick = |v: &f64| tick_label(*v);
        chart
            .configure_mesh()
            .disable_x_mesh()
            .y_max_light_lines(1)
            .x_labels(0)
            .y_desc(&self.y_label)
            .y_label_formatter(&tick)
            .axis_desc_style(("sans-serif", 18))
            .label_style(("sans-serif", 15))
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(205, 205, 205))
            .draw()
            .map_err(e)?;

        let fill = self.color.plotters().filled();
        let margin = (1.0 - BAR_FILL) / 2.0;
        let drawn = self.bars.iter().enumerate().filter(|(_, (_, v))| v.is_finite());
        chart
            .draw_series(drawn.map(|(i, (_, v))| {
                let i = i as f64;
                Rectangle::new([(i + margin, 0.0), (i + 1.0 - margin, *v)], fill)
            }))
            .map_err(e)?;
        if y0 < 0.0 {
            let zero = [(0.0, 0.0), (n, 0.0)];
            chart.draw_series(std::iter::once(PathElement::new(zero, BLACK))).map_err(e)?;
        }

        // Values over the bars (under those below 0), names under the axis.
        let value_font = TextStyle::from(("sans-serif", VALUE_FONT).into_font());
        let above = value_font.pos(Pos::new(HPos::Center, VPos::Bottom));
        let below = value_font.pos(Pos::new(HPos::Center, VPos::Top));
        for (i, (_, v)) in self.bars.iter().enumerate() {
            let x = i as f64 + 0.5;
            let (text, at, style, dy) = if !v.is_finite() {
                (Bars::NO_VALUE_LABEL.to_string(), chart.backend_coord(&(x, 0.0)), &above, -4)
            } else if *v < 0.0 {
                (tick_label(*v), chart.backend_coord(&(x, *v)), &below, 4)
            } else {
                (tick_label(*v), chart.backend_coord(&(x, *v)), &above, -4)
            };
            root.draw(&Text::new(text, (at.0, at.1 + dy), style.clone())).map_err(e)?;
        }
        let (x_px, _) = chart.plotting_area().get_pixel_range();
        let slot = ((x_px.end - x_px.start) as f64 / n) as i32 - 4;
        let mut font = NAME_FONT_MAX;
        for (name, _) in &self.bars {
            while font > NAME_FONT_MIN {
                let style = TextStyle::from(("sans-serif", font));
                if root.estimate_text_size(name, &style).map_err(e)?.0 as i32 <= slot {
                    break;
                }
                font -= 1;
            }
        }
        let name_style = TextStyle::from(("sans-serif", font).into_font())
            .pos(Pos::new(HPos::Center, VPos::Top));
        for (i, (name, _)) in self.bars.iter().enumerate() {
            let (x, y) = chart.backend_coord(&(i as f64 + 0.5, y0));
            root.draw(&Text::new(name.clone(), (x, y + 8), name_style.clone())).map_err(e)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_y_axis_holds_zero_every_value_and_headroom() {
        let fig = Bars::new("t", "y").bar("a", 3.0).bar("b", 1.0);
        let (lo, hi) = fig.y_range();
        assert_eq!(lo, 0.0);
        assert!(hi > 3.0 && hi < 3.5, "{hi}");
        let (lo, hi) = Bars::new("t", "y").bar("a", -2.0).bar("b", 2.0).y_range();
        assert!(lo < -2.0 && hi > 2.0);
        let (lo, hi) = Bars::new("t", "y").bar("a", -2.0).y_range();
        assert!(lo < -2.0 && hi == 0.0);
        assert_eq!(Bars::new("t", "y").bar("a", 0.0).y_range(), (0.0, 1.0));
        assert_eq!(Bars::new("t", "y").bar("a", f64::NAN).y_range(), (0.0, 1.0));
        let (lo, hi) = Bars::new("t", "y").bar("a", f64::INFINITY).bar("b", 5.0).y_range();
        assert!(lo == 0.0 && hi > 5.0 && hi.is_finite());
        let huge = Bars::new("t", "y").bar("a", f64::MAX).bar("b", -f64::MAX);
        assert_eq!(huge.y_range(), (0.0, 1.0));
        let (lo, hi) = Bars::new("t", "y").bar("a", f64::MAX).y_range();
        assert!(lo == 0.0 && hi == f64::MAX);
    }
}
