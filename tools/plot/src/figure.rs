//! What every figure shares: checking, rendering to PNG and SVG, writing both files.

use crate::{register_fonts, PlotError, Written};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// The smallest figure, px: room for a title, axes and their labels.
pub(crate) const MIN_SIZE: (u32, u32) = (200, 150);

/// A figure drawn the same way on the bitmap and the SVG backend.
pub(crate) trait Figure {
    fn title(&self) -> &str;

    /// Width and height, px.
    fn size(&self) -> (u32, u32);

    /// Checks the figure before anything is drawn: every error of bad input is found here.
    fn check(&self) -> Result<(), PlotError>;

    /// Draws the figure on `root` (the whole figure); called after [`Figure::check`] passed.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError>
    where
        DB::ErrorType: 'static;

    fn err_draw(&self, e: impl std::fmt::Display) -> PlotError {
        PlotError::Draw { title: self.title().to_string(), message: e.to_string() }
    }
}

/// [`PlotError::Size`] if `size` is under [`MIN_SIZE`].
pub(crate) fn check_size(title: &str, (width, height): (u32, u32)) -> Result<(), PlotError> {
    if width < MIN_SIZE.0 || height < MIN_SIZE.1 {
        return Err(PlotError::Size { title: title.to_string(), width, height });
    }
    Ok(())
}

/// The figure as an SVG document.
pub(crate) fn render_svg(fig: &impl Figure) -> Result<String, PlotError> {
    fig.check()?;
    register_fonts();
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, fig.size()).into_drawing_area();
        fig.draw(&root)?;
        root.present().map_err(|e| fig.err_draw(e))?;
    }
    Ok(out)
}

/// The figure as a PNG file's bytes (8-bit RGB).
pub(crate) fn render_png(fig: &impl Figure) -> Result<Vec<u8>, PlotError> {
    fig.check()?;
    register_fonts();
    let (w, h) = fig.size();
    let mut rgb = vec![0u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        fig.draw(&root)?;
        root.present().map_err(|e| fig.err_draw(e))?;
    }
    let mut bytes = Vec::new();
    let png_err = |source| PlotError::Png { title: fig.title().to_string(), source };
    {
        let mut encoder = png::Encoder::new(&mut bytes, w, h);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().map_err(png_err)?;
        writer.write_image_data(&rgb).map_err(png_err)?;
        writer.finish().map_err(png_err)?;
    }
    Ok(bytes)
}

/// Writes `dir/stem.png` and `dir/stem.svg` (creating `dir`); nothing is written if the figure
/// cannot be drawn.
pub(crate) fn write(fig: &impl Figure, dir: &Path, stem: &str) -> Result<Written, PlotError> {
    let png = render_png(fig)?;
    let svg = render_svg(fig)?;
    std::fs::create_dir_all(dir)
        .map_err(|source| PlotError::Io { path: dir.to_path_buf(), source })?;
    let files =
        Written { png: dir.join(format!("{stem}.png")), svg: dir.join(format!("{stem}.svg")) };
    std::fs::write(&files.png, png)
        .map_err(|source| PlotError::Io { path: files.png.clone(), source })?;
    std::fs::write(&files.svg, svg)
        .map_err(|source| PlotError::Io { path: files.svg.clone(), source })?;
    Ok(files)
}
