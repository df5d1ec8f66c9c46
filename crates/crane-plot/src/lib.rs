//! Time-series figures of crane runs, written as PNG and SVG.
//!
//! A [`Figure`] is a title, a shared time axis and one or more stacked [`Panel`]s, each
//! with any number of [`Series`] (solid lines for data, dashed ones for references and
//! bounds such as the paper's eq. (15) envelope, built with [`exponential_bound`]).
//! [`Figure::write`] renders it twice, to `STEM.png` and `STEM.svg`.
//!
//! Nothing here needs a system library: the bitmap is drawn in memory and encoded by the
//! pure-Rust `png` crate, text is rendered with `ab_glyph` from the DejaVu Sans font
//! compiled into the crate (`fonts/`, licence beside it), and no fontconfig or freetype
//! is looked for. Errors are [`PlotError`]s naming the file; nothing panics.
//!
//! ```
//! use crane_plot::{Figure, Panel, Series, PALETTE};
//!
//! let t: Vec<f64> = (0..=100).map(|k| k as f64 * 0.1).collect();
//! let x = t.iter().map(|&t| (t, 0.4 * (1.0 - (-t).exp()))).collect();
//! let figure = Figure::new("a move", "t (s)")
//!     .panel(Panel::new("x (m)").series(Series::line("x", x, PALETTE[0])));
//! let stem = std::env::temp_dir().join(format!("crane-plot-doc-{}", std::process::id()));
//! let written = figure.write(&stem)?;
//! assert!(std::fs::read(&written.png)?.starts_with(b"\x89PNG"));
//! # std::fs::remove_file(&written.png)?; std::fs::remove_file(&written.svg)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use plotters::coord::Shift;
use plotters::prelude::*;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The bundled font (DejaVu Sans 2.37, Bitstream Vera licence: `fonts/LICENSE-DejaVu.txt`).
static FONT_TTF: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

/// The family name the font is registered under and every text style uses.
const FONT: &str = "sans-serif";

/// Default figure size in pixels (PNG) and user units (SVG).
pub const DEFAULT_SIZE: (u32, u32) = (900, 700);

/// Each series is thinned to at most this many points per pixel of plot width (keeping
/// the extremes of each stretch), so files stay small whatever the sampling rate.
const POINTS_PER_PIXEL: usize = 1;

/// A colour, 8 bits per channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rgb(pub u8, pub u8, pub u8);

impl Rgb {
    /// Black, for references and bounds.
    pub const BLACK: Rgb = Rgb(0, 0, 0);
    /// Mid grey.
    pub const GREY: Rgb = Rgb(110, 110, 110);
}

/// Ten colours that stay distinguishable side by side (the Tableau 10 palette).
pub const PALETTE: [Rgb; 10] = [
    Rgb(31, 119, 180),
    Rgb(255, 127, 14),
    Rgb(44, 160, 44),
    Rgb(214, 39, 40),
    Rgb(148, 103, 189),
    Rgb(140, 86, 75),
    Rgb(227, 119, 194),
    Rgb(127, 127, 127),
    Rgb(188, 189, 34),
    Rgb(23, 190, 207),
];

/// One curve: `(t, y)` points in time order, drawn as a line.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text; empty for no legend entry.
    pub label: String,
    /// The points; non-finite ones are skipped.
    pub points: Vec<(f64, f64)>,
    /// Line colour.
    pub color: Rgb,
    /// Dashed (references, bounds) instead of solid (data).
    pub dashed: bool,
    /// Unjoined dots (a scatter of runs) instead of a line; every point is drawn.
    pub markers: bool,
}

impl Series {
    /// A solid data line.
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>, color: Rgb) -> Self {
        Series {
            label: label.into(),
            points,
            color,
            dashed: false,
            markers: false,
        }
    }

    /// Dots, not joined: one per point, in any order (a scatter of runs).
    pub fn markers(label: impl Into<String>, points: Vec<(f64, f64)>, color: Rgb) -> Self {
        Series {
            markers: true,
            ..Series::line(label, points, color)
        }
    }

    /// A dashed line, e.g. a set-point.
    pub fn dashed(label: impl Into<String>, points: Vec<(f64, f64)>, color: Rgb) -> Self {
        Series {
            dashed: true,
            ..Series::line(label, points, color)
        }
    }

    /// A bound curve: dashed black.
    pub fn bound(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series::dashed(label, points, Rgb::BLACK)
    }
}

/// Where a panel's legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Corner {
    /// Top right (the default).
    #[default]
    UpperRight,
    /// Bottom right, e.g. for a curve that rises to a set-point.
    LowerRight,
    /// Top left.
    UpperLeft,
    /// Bottom left.
    LowerLeft,
}

/// One chart of a figure: a y axis and its series, all on the figure's time axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Axis label, with its unit.
    pub y_label: String,
    /// The curves, drawn in order (later ones on top).
    pub series: Vec<Series>,
    /// Where the legend of the labelled series goes.
    pub legend_at: Corner,
}

impl Panel {
    /// An empty panel with this y-axis label.
    pub fn new(y_label: impl Into<String>) -> Self {
        Panel {
            y_label: y_label.into(),
            series: Vec::new(),
            legend_at: Corner::default(),
        }
    }

    /// The panel with its legend in another corner.
    pub fn legend_at(mut self, corner: Corner) -> Self {
        self.legend_at = corner;
        self
    }

    /// The panel with one more series.
    pub fn series(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }
}

/// A titled figure of panels stacked over one shared time axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Title above the panels.
    pub title: String,
    /// Label of the shared x axis (below the last panel).
    pub x_label: String,
    /// The panels, top to bottom.
    pub panels: Vec<Panel>,
    /// Width and height in pixels.
    pub size: (u32, u32),
}

/// The files [`Figure::write`] wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Written {
    /// `STEM.png`.
    pub png: PathBuf,
    /// `STEM.svg`.
    pub svg: PathBuf,
}

/// Why a figure could not be written. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The file could not be created or written.
    #[error("{}: cannot write: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// Drawing failed inside the plotting backend.
    #[error("{}: cannot draw: {message}", path.display())]
    Draw {
        /// The file.
        path: PathBuf,
        /// The backend's message.
        message: String,
    },
    /// The bitmap could not be encoded as PNG.
    #[error("{}: cannot encode PNG: {message}", path.display())]
    Encode {
        /// The file.
        path: PathBuf,
        /// The encoder's message.
        message: String,
    },
    /// The bundled font could not be loaded (a build defect).
    #[error("{}: the bundled font cannot be loaded", path.display())]
    Font {
        /// The file being drawn.
        path: PathBuf,
    },
    /// The figure cannot be drawn as specified.
    #[error("{}: {message}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

impl Figure {
    /// An empty figure of [`DEFAULT_SIZE`].
    pub fn new(title: impl Into<String>, x_label: impl Into<String>) -> Self {
        Figure {
            title: title.into(),
            x_label: x_label.into(),
            panels: Vec::new(),
            size: DEFAULT_SIZE,
        }
    }

    /// The figure with one more panel (below the others).
    pub fn panel(mut self, p: Panel) -> Self {
        self.panels.push(p);
        self
    }

    /// The figure at another size in pixels.
    pub fn with_size(mut self, width: u32, height: u32) -> Self {
        self.size = (width, height);
        self
    }

    /// Render to `STEM.png` and `STEM.svg` (the extensions are appended to `stem`).
    pub fn write(&self, stem: &Path) -> Result<Written, PlotError> {
        let written = Written {
            png: with_suffix(stem, ".png"),
            svg: with_suffix(stem, ".svg"),
        };
        self.check(&written.png)?;
        ensure_font(&written.png)?;

        let png = self.render_png(&written.png)?;
        write_file(&written.png, &png)?;
        let svg = self.render_svg(&written.svg)?;
        write_file(&written.svg, svg.as_bytes())?;
        Ok(written)
    }

    fn check(&self, path: &Path) -> Result<(), PlotError> {
        let invalid = |message: String| PlotError::Invalid {
            path: path.to_path_buf(),
            message,
        };
        let (w, h) = self.size;
        if !(100..=8000).contains(&w) || !(100..=8000).contains(&h) {
            return Err(invalid(format!(
                "figure size {w}x{h} is not allowed: 100 to 8000 pixels each way"
            )));
        }
        if self.panels.is_empty() {
            return Err(invalid("a figure needs at least one panel".into()));
        }
        Ok(())
    }

    /// The bitmap, RGB, row by row.
    fn render_rgb(&self, lines: Lines) -> Result<Vec<u8>, String> {
        let (w, h) = self.size;
        let mut rgb = vec![255u8; w as usize * h as usize * 3];
        {
            let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
            self.draw(&root, lines)?;
        }
        Ok(rgb)
    }

    fn render_png(&self, path: &Path) -> Result<Vec<u8>, PlotError> {
        let (w, h) = self.size;
        let rgb = self
            .render_rgb(Lines::Segments)
            .map_err(|message| PlotError::Draw {
                path: path.to_path_buf(),
                message,
            })?;
        encode_png(&rgb, w, h).map_err(|e| PlotError::Encode {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
    }

    fn render_svg(&self, path: &Path) -> Result<String, PlotError> {
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, self.size).into_drawing_area();
            self.draw(&root, Lines::Polylines)
                .map_err(|message| PlotError::Draw {
                    path: path.to_path_buf(),
                    message,
                })?;
        }
        Ok(svg)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        lines: Lines,
    ) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let body = root
            .titled(&self.title, (FONT, 22).into_font().color(&BLACK))
            .map_err(e)?;
        let x_range = x_extent(&self.panels);
        let max_points = (self.size.0 as usize) * POINTS_PER_PIXEL;
        let areas = body.split_evenly((self.panels.len(), 1));
        let last = self.panels.len() - 1;
        for (i, (panel, area)) in self.panels.iter().zip(areas.iter()).enumerate() {
            draw_panel(
                area,
                panel,
                x_range,
                max_points,
                lines,
                (i == last).then_some(&self.x_label),
            )
            .map_err(e)?;
        }
        root.present().map_err(e)
    }
}

/// How a solid data line is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Lines {
    /// One polyline per series (SVG: the viewer joins the segments, with a miter limit).
    Polylines,
    /// Each segment on its own (bitmap). The bitmap backend turns a wide polyline into
    /// one polygon with unlimited inner miter joins, so a noisy series that doubles back
    /// within a pixel column grows long spikes; separate segments have no joins.
    Segments,
}

/// The chart of one panel. `x_label` is given for the bottom panel only.
fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    (x0, x1): (f64, f64),
    max_points: usize,
    lines: Lines,
    x_label: Option<&String>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let (y0, y1) = y_extent(panel);
    let mut chart = ChartBuilder::on(area)
        .margin_left(10)
        .margin_right(20)
        .margin_top(6)
        .margin_bottom(4)
        .x_label_area_size(if x_label.is_some() { 42 } else { 24 })
        .y_label_area_size(72)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    let label_font = (FONT, 14).into_font();
    let mut mesh = chart.configure_mesh();
    mesh.x_labels(11)
        .y_labels(6)
        .label_style(label_font.clone())
        .axis_desc_style((FONT, 16).into_font())
        .bold_line_style(RGBColor(215, 215, 215))
        .light_line_style(RGBColor(240, 240, 240))
        .max_light_lines(1)
        .y_desc(panel.y_label.as_str());
    if let Some(label) = x_label {
        mesh.x_desc(label.as_str());
    }
    mesh.draw()?;

    let mut legend = false;
    for s in &panel.series {
        let color = RGBColor(s.color.0, s.color.1, s.color.2);
        let style = ShapeStyle::from(&color).stroke_width(2);
        let kept = if s.markers {
            s.points.clone()
        } else {
            decimate(&s.points, max_points)
        };
        let points: Vec<(f64, f64)> = kept
            .into_iter()
            .filter(|(t, y)| t.is_finite() && y.is_finite())
            .collect();
        let anno = match (s.dashed, lines) {
            _ if s.markers => {
                chart.draw_series(points.iter().map(|&p| Circle::new(p, 3, style.filled())))?
            }
            (true, _) => chart.draw_series(DashedLineSeries::new(points, 8, 5, style))?,
            (false, Lines::Polylines) => chart.draw_series(LineSeries::new(points, style))?,
            (false, Lines::Segments) => chart.draw_series(
                points
                    .windows(2)
                    .map(|w| PathElement::new(vec![w[0], w[1]], style)),
            )?,
        };
        if !s.label.is_empty() {
            legend = true;
            // Two segments either way (one closure type); a gap between them if dashed.
            let gap = if s.dashed { (8, 13) } else { (10, 10) };
            anno.label(s.label.as_str()).legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(0, 0), (gap.0, 0)], style)
                    + PathElement::new(vec![(gap.1, 0), (20, 0)], style)
            });
        }
    }
    if legend {
        chart
            .configure_series_labels()
            .position(match panel.legend_at {
                Corner::UpperRight => SeriesLabelPosition::UpperRight,
                Corner::LowerRight => SeriesLabelPosition::LowerRight,
                Corner::UpperLeft => SeriesLabelPosition::UpperLeft,
                Corner::LowerLeft => SeriesLabelPosition::LowerLeft,
            })
            .label_font(label_font)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .draw()?;
    }
    Ok(())
}

/// The time range shared by all panels: the extent of every finite `t`.
fn x_extent(panels: &[Panel]) -> (f64, f64) {
    let ts = panels
        .iter()
        .flat_map(|p| p.series.iter())
        .flat_map(|s| s.points.iter().map(|&(t, _)| t));
    let (lo, hi) = padded(extent(ts), 0.0);
    // Out to the next tenth of a decade, so a run sampled up to 9.999 s ends at 10.
    let step = 10f64.powf(((hi - lo).log10()).floor()) / 10.0;
    if step.is_finite() && step > 0.0 {
        ((lo / step).floor() * step, (hi / step - 1e-9).ceil() * step)
    } else {
        (lo, hi)
    }
}

/// The y range of one panel, with a margin so no curve runs along the frame.
fn y_extent(panel: &Panel) -> (f64, f64) {
    let ys = panel
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|&(_, y)| y));
    padded(extent(ys), 0.06)
}

fn extent(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// `range` widened by `fraction` of its span on each side; a single value or no value
/// gets a unit-sized range, so an axis can always be drawn.
fn padded(range: Option<(f64, f64)>, fraction: f64) -> (f64, f64) {
    match range {
        None => (0.0, 1.0),
        Some((lo, hi)) if hi > lo => {
            let pad = (hi - lo) * fraction;
            (lo - pad, hi + pad)
        }
        Some((v, _)) => {
            let half = if v == 0.0 { 1.0 } else { v.abs() * 0.1 };
            (v - half, v + half)
        }
    }
}

/// At most about `max_points` of `points`: the series cut into equal stretches, and of
/// each stretch its lowest and highest point in time order, plus the first and last
/// points of the series. Peaks survive (a kick, a force limit); a series short enough is
/// returned as it is.
pub fn decimate(points: &[(f64, f64)], max_points: usize) -> Vec<(f64, f64)> {
    if points.len() <= max_points || max_points < 4 {
        return points.to_vec();
    }
    let per = points.len().div_ceil(max_points / 2 - 1);
    let mut out = Vec::with_capacity(max_points + 2);
    out.push(points[0]);
    for (c, chunk) in points.chunks(per).enumerate() {
        let base = c * per;
        let mut lo: Option<usize> = None;
        let mut hi: Option<usize> = None;
        for (i, &(_, y)) in chunk.iter().enumerate() {
            if !y.is_finite() {
                continue;
            }
            if lo.is_none_or(|j| y < chunk[j].1) {
                lo = Some(i);
            }
            if hi.is_none_or(|j| y > chunk[j].1) {
                hi = Some(i);
            }
        }
        let mut picks: Vec<usize> = lo.into_iter().chain(hi).map(|i| base + i).collect();
        picks.sort_unstable();
        picks.dedup();
        out.extend(picks.into_iter().map(|i| points[i]));
    }
    if let Some(&last) = points.last()
        && out.last() != Some(&last)
    {
        out.push(last);
    }
    out.dedup();
    out
}

/// The curve `(start - floor) e^{-rate t} + floor` for `t` in `[0, t_end]`, at `n + 1`
/// evenly spaced times: the prescribed-performance envelope of the paper's eq. (15).
pub fn exponential_bound(
    start: f64,
    floor: f64,
    rate_per_s: f64,
    t_end_s: f64,
    n: usize,
) -> Vec<(f64, f64)> {
    let n = n.max(1);
    (0..=n)
        .map(|k| {
            let t = t_end_s * k as f64 / n as f64;
            (t, (start - floor) * (-rate_per_s * t).exp() + floor)
        })
        .collect()
}

fn with_suffix(stem: &Path, suffix: &str) -> PathBuf {
    let mut s = OsString::from(stem.as_os_str());
    s.push(suffix);
    PathBuf::from(s)
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<(), PlotError> {
    std::fs::write(path, bytes).map_err(|source| PlotError::Write {
        path: path.to_path_buf(),
        source,
    })
}

fn encode_png(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut out, w, h);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_compression(png::Compression::High);
        let mut writer = encoder.write_header()?;
        writer.write_image_data(rgb)?;
        writer.finish()?;
    }
    Ok(out)
}

/// Register the bundled font once per process; `path` names the figure on failure.
fn ensure_font(path: &Path) -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED
        .get_or_init(|| plotters::style::register_font(FONT, FontStyle::Normal, FONT_TTF).is_ok());
    if ok {
        Ok(())
    } else {
        Err(PlotError::Font {
            path: path.to_path_buf(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("crane-plot-test-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("scratch dir");
        dir
    }

    fn wave(n: usize) -> Vec<(f64, f64)> {
        (0..n)
            .map(|k| {
                let t = k as f64 * 0.001;
                (t, (3.0 * t).sin())
            })
            .collect()
    }

    #[test]
    fn writes_png_and_svg() {
        let dir = scratch("write");
        let fig = Figure::new("test figure θ", "t (s)")
            .panel(Panel::new("x (m)").series(Series::line("x", wave(10_000), PALETTE[0])))
            .panel(
                Panel::new("θ (deg)")
                    .series(Series::line("a", wave(500), PALETTE[1]))
                    .series(Series::bound(
                        "bound",
                        exponential_bound(1.0, 0.1, 0.4, 10.0, 100),
                    )),
            );
        let w = fig.write(&dir.join("fig")).expect("written");
        assert_eq!(w.png, dir.join("fig.png"));
        let png = std::fs::read(&w.png).expect("png");
        assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"));
        let svg = std::fs::read_to_string(&w.svg).expect("svg");
        assert!(svg.starts_with("<svg"), "{}", &svg[..40]);
        assert!(svg.contains("test figure θ"));
        assert!(svg.len() < 200_000, "svg of {} bytes", svg.len());
        std::fs::remove_dir_all(&dir).expect("clean up");
    }

    #[test]
    fn a_missing_directory_is_an_error_naming_the_file() {
        let dir = scratch("missing");
        let stem = dir.join("no-such-dir").join("fig");
        let fig = Figure::new("t", "t (s)").panel(Panel::new("y"));
        let err = fig.write(&stem).expect_err("cannot write");
        let msg = err.to_string();
        assert!(msg.contains("no-such-dir/fig.png: cannot write"), "{msg}");
        assert!(matches!(err, PlotError::Write { .. }));
        std::fs::remove_dir_all(&dir).expect("clean up");
    }

    #[test]
    fn bad_figures_are_refused() {
        let stem = std::env::temp_dir().join("never-written");
        let none = Figure::new("t", "t (s)")
            .write(&stem)
            .expect_err("no panels");
        assert!(none.to_string().contains("at least one panel"));
        let tiny = Figure::new("t", "t (s)")
            .panel(Panel::new("y"))
            .with_size(10, 10)
            .write(&stem)
            .expect_err("too small");
        assert!(tiny.to_string().contains("10x10"));
    }

    /// Rows of the bitmap with a pixel of `color`.
    fn rows_with(rgb: &[u8], (w, _): (u32, u32), color: Rgb) -> Vec<usize> {
        let row = w as usize * 3;
        (0..rgb.len() / row)
            .filter(|&y| {
                rgb[y * row..(y + 1) * row]
                    .chunks(3)
                    .any(|p| p == [color.0, color.1, color.2])
            })
            .collect()
    }

    #[test]
    fn a_noisy_line_has_no_spikes_in_the_bitmap() {
        // A series that doubles back in every pixel column, in the middle tenth of the
        // range; a wide polyline with miter joins would spike far out of that band.
        // Deterministic noise (a linear congruential generator), as a chattering force.
        let mut state: u64 = 1;
        let zigzag = (0..10_000)
            .map(|k| {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let u = (state >> 11) as f64 / (1u64 << 53) as f64;
                (k as f64 * 0.001, 0.45 + 0.1 * u)
            })
            .collect();
        let fig = Figure::new("zigzag", "t (s)").panel(
            Panel::new("y")
                .series(Series::line("", zigzag, PALETTE[4]))
                .series(Series::bound("", vec![(0.0, 0.0), (10.0, 1.0)])),
        );
        ensure_font(Path::new("zigzag")).expect("font");
        let band = |lines| {
            let rows = rows_with(&fig.render_rgb(lines).expect("drawn"), fig.size, PALETTE[4]);
            rows.last().expect("drawn") - rows.first().expect("drawn")
        };
        // The plot area is about 600 px high for a range of 1.1: the band is ~55 px.
        let (segments, polylines) = (band(Lines::Segments), band(Lines::Polylines));
        assert!(segments < 70, "{segments}");
        assert!(
            polylines > 70,
            "the test no longer shows the spikes: {polylines}"
        );
    }

    #[test]
    fn decimation_keeps_extremes_and_ends() {
        let mut points = wave(10_000);
        points[5_000].1 = 7.0; // a one-sample spike
        let d = decimate(&points, 1_000);
        assert!(d.len() <= 1_002, "{}", d.len());
        assert_eq!(d.first(), points.first());
        assert_eq!(d.last(), points.last());
        assert!(d.contains(&points[5_000]));
        assert!(d.windows(2).all(|w| w[0].0 < w[1].0), "time order");
        assert_eq!(decimate(&points[..10], 1_000), points[..10].to_vec());
    }

    #[test]
    fn bound_is_the_eq15_envelope() {
        let b = exponential_bound(0.4, 0.05, 0.4, 10.0, 10);
        assert_eq!(b.len(), 11);
        assert_eq!(b[0], (0.0, 0.4));
        let (t, y) = b[10];
        assert_eq!(t, 10.0);
        assert!((y - (0.35 * (-4.0f64).exp() + 0.05)).abs() < 1e-15);
    }

    #[test]
    fn time_axis_ends_on_a_round_value() {
        let panel =
            Panel::new("y").series(Series::line("", vec![(0.0, 1.0), (9.999, 2.0)], Rgb::BLACK));
        let (lo, hi) = x_extent(&[panel]);
        assert_eq!(lo, 0.0);
        assert!((hi - 10.0).abs() < 1e-12, "{hi}");
    }

    #[test]
    fn ranges_are_never_empty() {
        assert_eq!(padded(None, 0.1), (0.0, 1.0));
        assert_eq!(padded(Some((0.0, 0.0)), 0.1), (-1.0, 1.0));
        assert_eq!(padded(Some((2.0, 2.0)), 0.1), (1.8, 2.2));
        assert_eq!(extent([f64::NAN, 1.0, -2.0].into_iter()), Some((-2.0, 1.0)));
    }
}
