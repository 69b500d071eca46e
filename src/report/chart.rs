//! A small, general chart helper: line and scatter series on linear or log₁₀ axes, written as
//! PNG and SVG with plotters and the embedded DejaVu Sans font (never a system font).
//!
//! ```no_run
//! use luxcheck::report::chart::{Chart, Scale, Series};
//! let chart = Chart::new("error vs size", "height (px)", "|relative error|")
//!     .x_scale(Scale::Log10)
//!     .y_scale(Scale::Log10)
//!     .series(Series::line("exact", vec![(16.0, 1e-15), (1024.0, 2e-16)]))
//!     .threshold(0.01, "1 %");
//! chart.write(std::path::Path::new("reports/error")).unwrap(); // error.png + error.svg
//! ```
//!
//! Log axes are drawn by plotting log₁₀(value) on a linear axis with ticks labelled `10^k`;
//! points that are non-finite (or ≤ 0 on a log axis) are left out and counted in
//! [`ChartStats::dropped_points`].

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::util::atomic_write_bytes;

/// DejaVu Sans (see `assets/fonts/LICENSE-DejaVu`), registered as plotters' "sans-serif".
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

fn register_font() {
    REGISTER.call_once(|| {
        // Only fails on an invalid font file, which include_bytes! makes a build-time constant.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// Errors writing a chart; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum ChartError {
    /// Drawing failed.
    #[error("{path}: cannot draw chart: {message}")]
    Draw { path: PathBuf, message: String },
    /// Writing the file failed.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// There is nothing drawable.
    #[error("{path}: chart has no finite points to draw")]
    Empty { path: PathBuf },
}

/// Axis scale.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Scale {
    /// Linear.
    #[default]
    Linear,
    /// Base-10 logarithmic (values ≤ 0 are dropped).
    Log10,
}

/// Where the legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Legend {
    /// Upper right corner (default).
    #[default]
    UpperRight,
    /// Upper left corner.
    UpperLeft,
    /// Lower left corner.
    LowerLeft,
    /// Lower right corner.
    LowerRight,
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// Connected line with point markers.
    Line,
    /// Markers only.
    Points,
}

/// One data series.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// (x, y) points, drawn in the given order.
    pub points: Vec<(f64, f64)>,
    /// Line or markers.
    pub style: Style,
}

impl Series {
    /// A line series.
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            style: Style::Line,
        }
    }

    /// A scatter series.
    pub fn points(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            style: Style::Points,
        }
    }
}

/// A chart: title, axes, series and optional horizontal threshold lines.
#[derive(Debug, Clone, PartialEq)]
pub struct Chart {
    /// Title.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// x-axis scale.
    pub x_scale: Scale,
    /// y-axis scale.
    pub y_scale: Scale,
    /// Series.
    pub series: Vec<Series>,
    /// Horizontal dashed lines at y with a label (e.g. a failure threshold).
    pub thresholds: Vec<(f64, String)>,
    /// Size in pixels (PNG) / user units (SVG).
    pub size: (u32, u32),
    /// Legend position.
    pub legend: Legend,
}

/// What was drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ChartStats {
    /// Points drawn.
    pub drawn_points: usize,
    /// Points left out (non-finite, or ≤ 0 on a log axis).
    pub dropped_points: usize,
}

/// Distinguishable colours (Okabe–Ito palette, colour-blind safe).
const COLOURS: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
    RGBColor(240, 228, 66),
];

fn transform(scale: Scale, v: f64) -> Option<f64> {
    match scale {
        Scale::Linear => v.is_finite().then_some(v),
        Scale::Log10 => (v.is_finite() && v > 0.0).then(|| v.log10()),
    }
}

fn tick_label(scale: Scale, v: f64) -> String {
    match scale {
        Scale::Linear => {
            if v != 0.0 && (v.abs() >= 1e5 || v.abs() < 1e-3) {
                format!("{v:.1e}")
            } else {
                format!("{}", (v * 1000.0).round() / 1000.0)
            }
        }
        Scale::Log10 => {
            let k = v.round();
            if (v - k).abs() < 1e-6 {
                match k as i64 {
                    0 => "1".to_string(),
                    1 => "10".to_string(),
                    k => format!("1e{k}"),
                }
            } else {
                format!("{:.2e}", 10f64.powf(v))
            }
        }
    }
}

impl Chart {
    /// An empty chart with linear axes, 900 × 560.
    pub fn new(title: impl Into<String>, x_label: impl Into<String>, y_label: impl Into<String>) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            x_scale: Scale::Linear,
            y_scale: Scale::Linear,
            series: Vec::new(),
            thresholds: Vec::new(),
            size: (900, 560),
            legend: Legend::UpperRight,
        }
    }

    /// Sets the x-axis scale.
    pub fn x_scale(mut self, scale: Scale) -> Self {
        self.x_scale = scale;
        self
    }

    /// Sets the y-axis scale.
    pub fn y_scale(mut self, scale: Scale) -> Self {
        self.y_scale = scale;
        self
    }

    /// Sets the legend position.
    pub fn legend(mut self, legend: Legend) -> Self {
        self.legend = legend;
        self
    }

    /// Adds a series.
    pub fn series(mut self, series: Series) -> Self {
        self.series.push(series);
        self
    }

    /// Adds a horizontal threshold line.
    pub fn threshold(mut self, y: f64, label: impl Into<String>) -> Self {
        self.thresholds.push((y, label.into()));
        self
    }

    fn transformed(&self) -> (Vec<Vec<(f64, f64)>>, ChartStats) {
        let mut stats = ChartStats::default();
        let series = self
            .series
            .iter()
            .map(|s| {
                s.points
                    .iter()
                    .filter_map(|&(x, y)| {
                        let p = transform(self.x_scale, x).zip(transform(self.y_scale, y));
                        if p.is_some() {
                            stats.drawn_points += 1;
                        } else {
                            stats.dropped_points += 1;
                        }
                        p
                    })
                    .collect()
            })
            .collect();
        (series, stats)
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>, data: &[Vec<(f64, f64)>]) -> Result<(), String> {
        let err = |e: &dyn std::fmt::Debug| format!("{e:?}");
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let all: Vec<(f64, f64)> = data.iter().flatten().copied().collect();
        let thresholds: Vec<(f64, &str)> = self
            .thresholds
            .iter()
            .filter_map(|(y, l)| transform(self.y_scale, *y).map(|t| (t, l.as_str())))
            .collect();
        let span = |vals: &mut dyn Iterator<Item = f64>| {
            let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
            let pad = if hi > lo { 0.05 * (hi - lo) } else { 0.5 };
            (lo - pad, hi + pad)
        };
        let (x0, x1) = span(&mut all.iter().map(|p| p.0));
        let (y0, y1) = span(&mut all.iter().map(|p| p.1).chain(thresholds.iter().map(|t| t.0)));
        let mut chart = ChartBuilder::on(&root)
            .caption(&self.title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(48)
            .y_label_area_size(78)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| err(&e))?;
        let (xs, ys) = (self.x_scale, self.y_scale);
        let x_fmt = move |v: &f64| tick_label(xs, *v);
        let y_fmt = move |v: &f64| tick_label(ys, *v);
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .label_style(("sans-serif", 14))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(|e| err(&e))?;
        for (i, (series, points)) in self.series.iter().zip(data).enumerate() {
            let colour = COLOURS[i % COLOURS.len()];
            let style = ShapeStyle::from(&colour).filled();
            let anno = if series.style == Style::Line {
                chart
                    .draw_series(LineSeries::new(points.iter().copied(), colour.stroke_width(2)))
                    .map_err(|e| err(&e))?;
                chart
                    .draw_series(points.iter().map(|&p| Circle::new(p, 3, style)))
                    .map_err(|e| err(&e))?
            } else {
                chart
                    .draw_series(points.iter().map(|&p| Circle::new(p, 4, style)))
                    .map_err(|e| err(&e))?
            };
            anno.label(series.label.clone())
                .legend(move |(x, y)| Rectangle::new([(x, y - 4), (x + 16, y + 4)], colour.filled()));
        }
        for (y, label) in thresholds {
            let grey = RGBColor(120, 120, 120);
            chart
                .draw_series(DashedLineSeries::new(vec![(x0, y), (x1, y)], 6, 4, grey.stroke_width(1)))
                .map_err(|e| err(&e))?
                .label(label.to_string())
                .legend(move |(x, yy)| PathElement::new(vec![(x, yy), (x + 16, yy)], grey));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .position(match self.legend {
                Legend::UpperRight => SeriesLabelPosition::UpperRight,
                Legend::UpperLeft => SeriesLabelPosition::UpperLeft,
                Legend::LowerLeft => SeriesLabelPosition::LowerLeft,
                Legend::LowerRight => SeriesLabelPosition::LowerRight,
            })
            .draw()
            .map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))?;
        Ok(())
    }

    /// Renders the chart as PNG bytes.
    pub fn png_bytes(&self) -> Result<(Vec<u8>, ChartStats), String> {
        register_font();
        let (data, stats) = self.transformed();
        if stats.drawn_points == 0 {
            return Err("no finite points to draw".into());
        }
        let (w, h) = self.size;
        let mut buf = vec![0u8; (w * h * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            self.draw(root, &data)?;
        }
        let img = image::RgbImage::from_raw(w, h, buf).ok_or("bitmap buffer has the wrong size")?;
        let mut png = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
            .map_err(|e| e.to_string())?;
        Ok((png, stats))
    }

    /// Renders the chart as an SVG document (text uses the font family "sans-serif").
    pub fn svg_string(&self) -> Result<(String, ChartStats), String> {
        register_font();
        let (data, stats) = self.transformed();
        if stats.drawn_points == 0 {
            return Err("no finite points to draw".into());
        }
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, self.size).into_drawing_area();
            self.draw(root, &data)?;
        }
        Ok((svg, stats))
    }

    /// Writes `<stem>.png` and `<stem>.svg` atomically; returns what was drawn.
    pub fn write(&self, stem: &Path) -> Result<ChartStats, ChartError> {
        let png_path = stem.with_extension("png");
        let svg_path = stem.with_extension("svg");
        let draw_err = |path: &Path, message: String| {
            if message.contains("no finite points") {
                ChartError::Empty { path: path.to_path_buf() }
            } else {
                ChartError::Draw {
                    path: path.to_path_buf(),
                    message,
                }
            }
        };
        let (png, stats) = self.png_bytes().map_err(|m| draw_err(&png_path, m))?;
        atomic_write_bytes(&png_path, &png).map_err(|source| ChartError::Io { path: png_path.clone(), source })?;
        let (svg, _) = self.svg_string().map_err(|m| draw_err(&svg_path, m))?;
        atomic_write_bytes(&svg_path, svg.as_bytes()).map_err(|source| ChartError::Io { path: svg_path.clone(), source })?;
        Ok(stats)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_png_and_svg_and_drops_unplottable_points() {
        let dir = tempfile::tempdir().unwrap();
        let chart = Chart::new("t", "x", "y")
            .x_scale(Scale::Log10)
            .y_scale(Scale::Log10)
            .series(Series::line("a", vec![(1.0, 1e-3), (10.0, 1e-5), (100.0, 0.0), (f64::NAN, 1.0)]))
            .series(Series::points("b", vec![(3.0, 1e-2)]))
            .threshold(0.01, "1 %");
        let stats = chart.write(&dir.path().join("c")).unwrap();
        assert_eq!(stats, ChartStats { drawn_points: 3, dropped_points: 2 });
        let png = std::fs::read(dir.path().join("c.png")).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let svg = std::fs::read_to_string(dir.path().join("c.svg")).unwrap();
        assert!(svg.contains("<svg") && svg.contains("1 %"));
        let err = Chart::new("t", "x", "y").write(&dir.path().join("e")).unwrap_err();
        assert!(matches!(err, ChartError::Empty { .. }));
    }
}
