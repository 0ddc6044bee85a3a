//! Small line charts (PNG or SVG) for reports: step responses, recordings against models, residuals.
//!
//! Text uses a system TrueType font (DejaVu Sans on Debian, or `EPA_FONT`), loaded once at run time so
//! the crate needs no font build dependency; without a font, charts are refused with a clear error.

use std::path::Path;
use std::sync::OnceLock;

use plotters::prelude::*;
use plotters::style::FontStyle;

#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("no TrueType font found for chart text (tried {0}); set EPA_FONT to a .ttf file")]
    NoFont(String),
    #[error("cannot draw chart {0}: {1}")]
    Draw(String, String),
}

const FONT_CANDIDATES: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
];

fn ensure_font() -> Result<(), PlotError> {
    static FONT: OnceLock<Result<(), String>> = OnceLock::new();
    FONT.get_or_init(|| {
        let env = std::env::var("EPA_FONT").ok();
        let candidates: Vec<String> = env.into_iter().chain(FONT_CANDIDATES.iter().map(|s| s.to_string())).collect();
        for c in &candidates {
            if let Ok(bytes) = std::fs::read(c) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return Ok(());
                }
            }
        }
        Err(candidates.join(", "))
    })
    .clone()
    .map_err(PlotError::NoFont)
}

/// One trace of a chart.
pub struct Series<'a> {
    pub label: String,
    pub x: &'a [f64],
    pub y: &'a [f64],
    /// A fixed colour (RGB), so that one role keeps its colour across charts; else the palette's
    /// next.
    pub colour: Option<(u8, u8, u8)>,
}

/// A chart: title, axis labels, traces, and optional shaded x-intervals (e.g. located windows).
pub struct Chart<'a> {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series<'a>>,
    pub shaded: Vec<(f64, f64)>,
}

impl<'a> Chart<'a> {
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Self {
        Chart {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: Vec::new(),
            shaded: Vec::new(),
        }
    }

    pub fn line(mut self, label: &str, x: &'a [f64], y: &'a [f64]) -> Self {
        self.series.push(Series { label: label.into(), x, y, colour: None });
        self
    }

    /// A trace in a fixed colour (RGB).
    pub fn line_coloured(mut self, label: &str, x: &'a [f64], y: &'a [f64], colour: (u8, u8, u8)) -> Self {
        self.series.push(Series { label: label.into(), x, y, colour: Some(colour) });
        self
    }

    pub fn shade(mut self, windows: &[(f64, f64)]) -> Self {
        self.shaded.extend_from_slice(windows);
        self
    }

    /// Write a PNG of `w × h` pixels, whole or not at all ([`crate::fsio`]).
    pub fn save_png(&self, path: &Path, w: u32, h: u32) -> Result<(), PlotError> {
        ensure_font()?;
        crate::fsio::write_by_path(path, |p| self.draw(BitMapBackend::new(p, (w, h)).into_drawing_area()))
            .map_err(|e| PlotError::Draw(path.display().to_string(), e))
    }

    /// Render as an SVG document (for embedding in HTML reports).
    pub fn to_svg(&self, w: u32, h: u32) -> Result<String, PlotError> {
        ensure_font()?;
        let mut out = String::new();
        {
            let root = SVGBackend::with_string(&mut out, (w, h)).into_drawing_area();
            self.draw(root).map_err(|e| PlotError::Draw(self.title.clone(), e))?;
        }
        Ok(out)
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, plotters::coord::Shift>) -> Result<(), String> {
        let err = |e: &dyn std::fmt::Display| e.to_string();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for s in &self.series {
            for (&x, &y) in s.x.iter().zip(s.y) {
                if x.is_finite() && y.is_finite() {
                    x0 = x0.min(x);
                    x1 = x1.max(x);
                    y0 = y0.min(y);
                    y1 = y1.max(y);
                }
            }
        }
        if !x0.is_finite() {
            (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
        }
        if x1 <= x0 {
            x1 = x0 + 1.0;
        }
        let pad = ((y1 - y0) * 0.05).max(1e-9);
        let (y0, y1) = (y0 - pad, y1 + pad);
        let mut chart = ChartBuilder::on(&root)
            .caption(&self.title, ("sans-serif", 20))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .label_style(("sans-serif", 13))
            .x_label_formatter(&|v| tick_label(*v, x1 - x0))
            .y_label_formatter(&|v| tick_label(*v, y1 - y0))
            .draw()
            .map_err(|e| err(&e))?;
        for &(a, b) in &self.shaded {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(a, y0), (b, y1)],
                    RGBColor(255, 220, 150).mix(0.5).filled(),
                )))
                .map_err(|e| err(&e))?;
        }
        for (i, s) in self.series.iter().enumerate() {
            let color = match s.colour {
                Some((r, g, b)) => RGBColor(r, g, b).to_rgba(),
                None => Palette99::pick(i).to_rgba(),
            };
            chart
                .draw_series(LineSeries::new(s.x.iter().copied().zip(s.y.iter().copied()), color.stroke_width(2)))
                .map_err(|e| err(&e))?
                .label(s.label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        }
        if self.series.len() > 1 {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(|e| err(&e))?;
        }
        root.present().map_err(|e| err(&e))?;
        Ok(())
    }
}

/// An axis label for tick value `v` on an axis spanning `span`: one decimal finer than a tenth of
/// the span (about plotters' tick step), trailing zeros trimmed, and a rounding-error tick at zero
/// printed as "0" rather than "-0.0".
fn tick_label(v: f64, span: f64) -> String {
    let step = span.abs() / 10.0;
    let decimals =
        if step > 0.0 && step.is_finite() { (1.0 - step.log10().floor()).clamp(0.0, 9.0) as usize } else { 3 };
    let mut s = format!("{v:.decimals$}");
    if s.contains('.') {
        s = s.trim_end_matches('0').trim_end_matches('.').to_string();
    }
    if s == "-0" {
        s = "0".into();
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_are_short_and_never_negative_zero() {
        assert_eq!(tick_label(-1e-17, 1.0), "0");
        assert_eq!(tick_label(-0.0, 0.02), "0");
        assert_eq!(tick_label(0.25, 2.0), "0.25");
        assert_eq!(tick_label(-0.004, 0.02), "-0.004");
        assert_eq!(tick_label(150.0, 300.0), "150");
        assert_eq!(tick_label(35.5, 40.0), "35.5");
    }

    #[test]
    fn writes_png_and_svg() {
        let x: Vec<f64> = (0..100).map(|k| k as f64 * 0.01).collect();
        let y: Vec<f64> = x.iter().map(|t| 1.0 - (-t / 0.2f64).exp()).collect();
        let chart = Chart::new("step", "time (s)", "y (m)").line("y", &x, &y).line("r", &x, &x).shade(&[(0.2, 0.4)]);
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.png");
        chart.save_png(&p, 640, 400).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names, vec![std::ffi::OsString::from("a.png")], "no temporary file left behind");
        let svg = chart.to_svg(640, 400).unwrap();
        assert!(svg.contains("<svg") && svg.contains("step"));
    }

    #[test]
    fn a_fixed_colour_is_drawn_whatever_the_trace_order() {
        let x = [0.0, 1.0, 2.0];
        let stroke = |c: (u8, u8, u8)| format!("stroke=\"#{:02X}{:02X}{:02X}\"", c.0, c.1, c.2);
        let c = (38, 139, 210);
        let first = Chart::new("a", "x", "y").line_coloured("m", &x, &x, c).line("n", &x, &x).to_svg(320, 200).unwrap();
        let second =
            Chart::new("a", "x", "y").line("n", &x, &x).line_coloured("m", &x, &x, c).to_svg(320, 200).unwrap();
        // The trace and its legend mark, in both charts.
        assert_eq!(first.matches(&stroke(c)).count(), 2, "{first}");
        assert_eq!(second.matches(&stroke(c)).count(), 2);
    }
}
