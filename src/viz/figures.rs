//! PNG figures for the paper: maps (categorical or value heatmaps) with trajectories, markers and
//! policy arrows, and simple line charts.
//!
//! Everything renders headless: the DejaVu Sans font is embedded in the binary and registered with
//! plotters once, so no system fonts are needed.
//!
//! Conventions: world coordinates are metres with y pointing up. Grid cells are row-major with
//! row 0 at the bottom (lowest y): `index = row * width + col`, and cell `(col, row)` covers
//! `x in x0 + [col, col + 1) * cell_w`, `y in y0 + [row, row + 1) * cell_h`, where
//! `cell_w = (x1 - x0) / width` and `cell_h = (y1 - y0) / height`.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::ranged1d::{AsRangedCoord, Ranged, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{FontStyle, FontTransform};

/// An RGB colour, 8 bits per channel.
pub type Rgb = [u8; 3];

/// The colour of masked (blocked) cells in a [`Background::Values`] heatmap, and of unmasked cells
/// whose value is not finite.
pub const MASKED_COLOR: Rgb = [64, 64, 64];

/// Size in pixels (width, height) of every [`LineChart`] PNG.
pub const LINE_CHART_SIZE: (u32, u32) = (1400, 800);

/// The font family name the embedded font is registered under.
const FONT: &str = "sans-serif";
static FONT_BYTES: &[u8] = include_bytes!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/assets/fonts/DejaVuSans.ttf"
));
static FONT_REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();

/// Errors from rendering or writing a figure.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// The PNG file could not be created or written.
    #[error("cannot write figure {}: {source}", path.display())]
    Io {
        /// The file that could not be written.
        path: PathBuf,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// Drawing or encoding failed (font, plotting backend, PNG encoder).
    #[error("cannot render figure: {message}")]
    Render {
        /// What went wrong.
        message: String,
    },
    /// The figure description is inconsistent (e.g. cell count differs from width * height).
    #[error("invalid figure: {message}")]
    InvalidInput {
        /// What is wrong with the input.
        message: String,
    },
}

fn render_err<E: std::fmt::Display>(e: E) -> FigureError {
    FigureError::Render {
        message: e.to_string(),
    }
}

fn invalid(message: impl Into<String>) -> FigureError {
    FigureError::InvalidInput {
        message: message.into(),
    }
}

/// Registers the embedded font with plotters (once per process).
fn ensure_font() -> Result<(), FigureError> {
    FONT_REGISTERED
        .get_or_init(|| {
            for name in [FONT, "DejaVu Sans"] {
                for style in [FontStyle::Normal, FontStyle::Bold] {
                    plotters::style::register_font(name, style, FONT_BYTES)
                        .map_err(|_| "embedded font DejaVuSans.ttf is invalid".to_string())?;
                }
            }
            Ok(())
        })
        .clone()
        .map_err(|message| FigureError::Render { message })
}

/// A distinct, colour-blind-friendly colour for robot/series `i` (Okabe-Ito first, then a few
/// tab10 colours; cycles after 11). Black and grey are avoided: they are used for walls and masks.
pub fn palette(i: usize) -> Rgb {
    const COLORS: [Rgb; 11] = [
        [0, 114, 178],   // blue
        [213, 94, 0],    // vermillion
        [0, 158, 115],   // bluish green
        [204, 121, 167], // reddish purple
        [230, 159, 0],   // orange
        [86, 180, 233],  // sky blue
        [240, 228, 66],  // yellow
        [140, 86, 75],   // brown
        [148, 103, 189], // purple
        [188, 189, 34],  // olive
        [23, 190, 207],  // cyan
    ];
    COLORS[i % COLORS.len()]
}

/// What fills the map area, cell by cell (row 0 at the bottom, see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub enum Background {
    /// Categorical cells: `classes[i]` indexes `palette`; each palette entry has a legend label.
    Classes {
        /// One class index per cell, row-major, row 0 at the bottom.
        classes: Vec<u8>,
        /// Legend label and colour of each class.
        palette: Vec<(String, Rgb)>,
    },
    /// A scalar field drawn with the viridis colormap; cells where `masked[i]` (and unmasked
    /// non-finite values) are drawn [`MASKED_COLOR`]; a colorbar with `label` is drawn at the right.
    Values {
        /// One value per cell, row-major, row 0 at the bottom.
        values: Vec<f64>,
        /// `true` for blocked cells (drawn dark grey); same length as `values`.
        masked: Vec<bool>,
        /// Colorbar label.
        label: String,
        /// Colour limits (values outside are clamped); `None` = min/max of unmasked finite values.
        limits: Option<(f64, f64)>,
    },
}

/// A robot trajectory: a polyline in world metres with a dot at its start.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Legend label (empty = not in the legend).
    pub label: String,
    /// Line colour.
    pub color: Rgb,
    /// Points in world metres, in time order.
    pub points: Vec<[f64; 2]>,
    /// Line width in pixels.
    pub width_px: u32,
}

/// Shape of a [`Marker`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MarkerShape {
    /// A circle with a radius in world metres (e.g. a robot's disc), semi-transparent fill.
    Circle {
        /// Radius in metres.
        radius_m: f64,
    },
    /// An X.
    Cross,
    /// A five-pointed star.
    Star,
    /// A filled square.
    Square,
    /// A filled upward triangle.
    Triangle,
}

/// A labelled point of interest (victim, exit, robot start, ...).
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    /// Text drawn next to the marker (and in the legend if `show_in_legend`); may be empty.
    pub label: String,
    /// Position in world metres.
    pub pos: [f64; 2],
    /// Fill colour.
    pub color: Rgb,
    /// Shape.
    pub shape: MarkerShape,
    /// Whether the marker gets a legend entry.
    pub show_in_legend: bool,
}

/// A policy arrow from `from` to `from + delta`, in world metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arrow {
    /// Tail position (metres).
    pub from: [f64; 2],
    /// Displacement from tail to head (metres).
    pub delta: [f64; 2],
}

/// A map figure: a cell background, optional policy arrows, trajectories and markers, with metre
/// axes, a title, a legend outside the map and (for [`Background::Values`]) a colorbar.
#[derive(Debug, Clone, PartialEq)]
pub struct MapFigure {
    /// Title drawn at the top.
    pub title: String,
    /// Number of cell columns.
    pub width: usize,
    /// Number of cell rows.
    pub height: usize,
    /// World extent `[x0, y0, x1, y1]` in metres covered by the cells.
    pub extent: [f64; 4],
    /// The cell layer.
    pub background: Background,
    /// Policy arrows (world metres).
    pub arrows: Vec<Arrow>,
    /// Colour of all arrows.
    pub arrow_color: Rgb,
    /// Trajectories, drawn over the arrows.
    pub trajectories: Vec<Trajectory>,
    /// Markers, drawn on top.
    pub markers: Vec<Marker>,
    /// Legend rows of marker kinds whose markers have no row of their own (victims, exits,
    /// starts, ...: one row a kind, not one a marker): colour, shape, text.
    pub legend_markers: Vec<(Rgb, MarkerShape, String)>,
    /// Width of the PNG in pixels (the height follows from the map's aspect ratio).
    pub image_width_px: u32,
}

/// Where things land in a rendered [`MapFigure`] PNG (see [`MapFigure::layout`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapLayout {
    /// PNG size (width, height) in pixels.
    pub image_size: (u32, u32),
    /// Top-left pixel of the map area.
    pub plot_origin_px: (i32, i32),
    /// Size of the map area in pixels (width, height).
    pub plot_size_px: (u32, u32),
    /// The world extent `[x0, y0, x1, y1]` the map area shows.
    pub extent: [f64; 4],
}

impl MapLayout {
    /// Pixel coordinates (x right, y down, fractional) of a world point in metres.
    pub fn world_to_pixel(&self, p: [f64; 2]) -> (f64, f64) {
        let [x0, y0, x1, y1] = self.extent;
        let (ox, oy) = self.plot_origin_px;
        let (w, h) = self.plot_size_px;
        (
            ox as f64 + (p[0] - x0) / (x1 - x0) * w as f64,
            oy as f64 + (y1 - p[1]) / (y1 - y0) * h as f64,
        )
    }

    /// Pixels per metre (equal in x and y).
    pub fn px_per_m(&self) -> f64 {
        self.plot_size_px.0 as f64 / (self.extent[2] - self.extent[0])
    }
}

/// Font sizes and spacing, scaled with the image width (1.0 at 1400 px).
#[derive(Debug, Clone, Copy)]
struct Sizes {
    s: f64,
    title: f64,
    axis: f64,
    tick: f64,
    legend: f64,
    marker: f64,
}

impl Sizes {
    fn new(width_px: u32) -> Self {
        let s = (width_px as f64 / 1400.0).max(0.35);
        Sizes {
            s,
            title: 30.0 * s,
            axis: 23.0 * s,
            tick: 19.0 * s,
            legend: 20.0 * s,
            marker: 20.0 * s,
        }
    }
    fn px(&self, v: f64) -> i32 {
        (v * self.s).round() as i32
    }
}

fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

fn text_style(size: f64, color: &'static RGBColor, pos: Pos) -> TextStyle<'static> {
    TextStyle::from((FONT, size).into_font())
        .color(color)
        .pos(pos)
}

fn text_width(text: &str, size: f64) -> Result<i32, FigureError> {
    let (w, _) = (FONT, size)
        .into_font()
        .box_size(text)
        .map_err(render_err)?;
    Ok(w as i32)
}

/// One legend row.
#[derive(Debug, Clone)]
enum LegendItem {
    Patch(Rgb),
    Line(Rgb, u32),
    Marker(Rgb, MarkerShape),
}

struct Legend {
    items: Vec<(LegendItem, String)>,
    row_h: i32,
    swatch_w: i32,
    pad: i32,
    width: i32,
}

impl Legend {
    fn new(items: Vec<(LegendItem, String)>, sz: &Sizes) -> Result<Self, FigureError> {
        let row_h = (sz.legend * 1.7).round() as i32;
        let swatch_w = sz.px(40.0);
        let pad = sz.px(12.0);
        let mut text_w = 0;
        for (_, label) in &items {
            text_w = text_w.max(text_width(label, sz.legend)?);
        }
        let width = if items.is_empty() {
            0
        } else {
            pad + swatch_w + pad + text_w + pad
        };
        Ok(Legend {
            items,
            row_h,
            swatch_w,
            pad,
            width,
        })
    }

    fn height(&self) -> i32 {
        if self.items.is_empty() {
            0
        } else {
            self.items.len() as i32 * self.row_h + self.pad
        }
    }

    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        (x, y): (i32, i32),
        sz: &Sizes,
    ) -> Result<(), FigureError> {
        if self.items.is_empty() {
            return Ok(());
        }
        area.draw(&Rectangle::new(
            [(x, y), (x + self.width, y + self.height())],
            RGBColor(255, 255, 255).filled(),
        ))
        .map_err(render_err)?;
        area.draw(&Rectangle::new(
            [(x, y), (x + self.width, y + self.height())],
            RGBColor(150, 150, 150).stroke_width(1),
        ))
        .map_err(render_err)?;
        for (i, (item, label)) in self.items.iter().enumerate() {
            let cy = y + self.pad / 2 + i as i32 * self.row_h + self.row_h / 2;
            let sx0 = x + self.pad;
            let sx1 = sx0 + self.swatch_w;
            let cx = (sx0 + sx1) / 2;
            match item {
                LegendItem::Patch(c) => {
                    let hh = self.row_h * 3 / 10;
                    area.draw(&Rectangle::new(
                        [(sx0, cy - hh), (sx1, cy + hh)],
                        rgb(*c).filled(),
                    ))
                    .map_err(render_err)?;
                    area.draw(&Rectangle::new(
                        [(sx0, cy - hh), (sx1, cy + hh)],
                        RGBColor(90, 90, 90).stroke_width(1),
                    ))
                    .map_err(render_err)?;
                }
                LegendItem::Line(c, w) => {
                    area.draw(&PathElement::new(
                        vec![(sx0, cy), (sx1, cy)],
                        rgb(*c).stroke_width((*w).max(2)),
                    ))
                    .map_err(render_err)?;
                    draw_start_dot(area, (sx0 + *w as i32 + 4, cy), *c, *w)?;
                }
                LegendItem::Marker(c, shape) => {
                    let shape = match shape {
                        MarkerShape::Circle { .. } => MarkerShape::Circle { radius_m: 0.0 },
                        s => *s,
                    };
                    draw_marker_shape(area, (cx, cy), *c, shape, sz.px(9.0), sz.px(9.0))?;
                }
            }
            area.draw(&Text::new(
                label.clone(),
                (sx1 + self.pad, cy),
                text_style(sz.legend, &BLACK, Pos::new(HPos::Left, VPos::Center)),
            ))
            .map_err(render_err)?;
        }
        Ok(())
    }
}

fn draw_start_dot<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: (i32, i32),
    c: Rgb,
    width_px: u32,
) -> Result<(), FigureError> {
    let r = width_px as i32 + 4;
    area.draw(&Circle::new(p, r + 2, WHITE.filled()))
        .map_err(render_err)?;
    area.draw(&Circle::new(p, r, rgb(c).filled()))
        .map_err(render_err)?;
    Ok(())
}

/// Draws a marker centred at `p`; `half` is the half-size in pixels for fixed-size shapes,
/// `radius_px` the radius for circles.
fn draw_marker_shape<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (x, y): (i32, i32),
    c: Rgb,
    shape: MarkerShape,
    half: i32,
    radius_px: i32,
) -> Result<(), FigureError> {
    let fill = rgb(c);
    let outline = RGBColor(0, 0, 0).stroke_width(2);
    // White halo, fill, black outline: readable on white floors and black walls alike.
    let polygon = |pts: Vec<(i32, i32)>| -> Result<(), FigureError> {
        let mut closed = pts.clone();
        if let Some(&first) = closed.first() {
            closed.push(first);
        }
        area.draw(&PathElement::new(closed.clone(), WHITE.stroke_width(6)))
            .map_err(render_err)?;
        area.draw(&Polygon::new(pts, fill.filled()))
            .map_err(render_err)?;
        area.draw(&PathElement::new(closed, outline))
            .map_err(render_err)?;
        Ok(())
    };
    match shape {
        MarkerShape::Circle { .. } => {
            let r = radius_px.max(half);
            area.draw(&Circle::new((x, y), r, fill.mix(0.45).filled()))
                .map_err(render_err)?;
            area.draw(&Circle::new((x, y), r, fill.stroke_width(3)))
                .map_err(render_err)?;
        }
        MarkerShape::Cross => {
            let h = half;
            for (w, col) in [(10, WHITE), (7, BLACK), (4, fill)] {
                let style = col.stroke_width(w);
                area.draw(&PathElement::new(
                    vec![(x - h, y - h), (x + h, y + h)],
                    style,
                ))
                .map_err(render_err)?;
                area.draw(&PathElement::new(
                    vec![(x - h, y + h), (x + h, y - h)],
                    style,
                ))
                .map_err(render_err)?;
            }
        }
        MarkerShape::Square => {
            let h = half * 85 / 100;
            polygon(vec![
                (x - h, y - h),
                (x + h, y - h),
                (x + h, y + h),
                (x - h, y + h),
            ])?;
        }
        MarkerShape::Triangle => {
            let h = half as f64 * 1.1;
            polygon(vec![
                (x, y - h.round() as i32),
                (x + (h * 0.95).round() as i32, y + (h * 0.7).round() as i32),
                (x - (h * 0.95).round() as i32, y + (h * 0.7).round() as i32),
            ])?;
        }
        MarkerShape::Star => {
            let ro = half as f64 * 1.35;
            let ri = ro * 0.42;
            let pts = (0..10)
                .map(|k| {
                    let r = if k % 2 == 0 { ro } else { ri };
                    let a = -std::f64::consts::FRAC_PI_2 + k as f64 * std::f64::consts::PI / 5.0;
                    (
                        x + (r * a.cos()).round() as i32,
                        y + (r * a.sin()).round() as i32,
                    )
                })
                .collect();
            polygon(pts)?;
        }
    }
    Ok(())
}

/// "Nice" tick values covering `[lo, hi]`, about `target` of them.
/// A box in plot pixels: `[x0, y0, x1, y1]`, corners included.
pub type PixelBox = [i32; 4];

/// A label to place: its marker's pixel, the marker's half-size, the label box's size.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LabelWant {
    /// The marker's centre.
    pub at: (i32, i32),
    /// The marker's half-size (pixels).
    pub extent: i32,
    /// The label box's width and height (pixels).
    pub size: (i32, i32),
}

/// Where a label went.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Placed {
    /// Its box.
    pub bx: PixelBox,
    /// Drawn away from its marker: a leader line joins them.
    pub leader: bool,
}

fn overlaps(a: &PixelBox, b: &PixelBox) -> bool {
    a[0] <= b[2] && b[0] <= a[2] && a[1] <= b[3] && b[1] <= a[3]
}

fn overlap_area(a: &PixelBox, b: &PixelBox) -> i64 {
    let w = (a[2].min(b[2]) - a[0].max(b[0]) + 1).max(0) as i64;
    let h = (a[3].min(b[3]) - a[1].max(b[1]) + 1).max(0) as i64;
    w * h
}

/// Places labels beside their markers so that no two labels overlap, in order: each takes
/// the first free spot of the ring next to its marker (upper right first, as before, then the
/// other seven places around it), staying off other markers where it can; when the whole
/// ring is taken it goes to the next ring outwards, joined to its marker by a leader line.
/// Only when every spot of every ring inside the plot is taken does a label overlap another
/// (the least). Deterministic.
pub fn place_labels(
    wanted: &[LabelWant],
    markers: &[PixelBox],
    plot: (i32, i32),
    gap: i32,
) -> Vec<Placed> {
    const RINGS: i32 = 12;
    let mut placed: Vec<Placed> = Vec::with_capacity(wanted.len());
    for (i, w) in wanted.iter().enumerate() {
        let (x, y) = w.at;
        let (bw, bh) = w.size;
        let inside = |b: &PixelBox| b[0] >= 0 && b[1] >= 0 && b[2] < plot.0 && b[3] < plot.1;
        let mut best: Option<(i64, Placed)> = None;
        let mut chosen: Option<Placed> = None;
        'rings: for ring in 0..RINGS {
            let d = w.extent + gap + ring * (bh + gap);
            // Upper right, lower right, upper left, lower left, above, below, right, left.
            let spots = [
                (x + d, y - d / 2 - bh),
                (x + d, y + d / 2),
                (x - d - bw, y - d / 2 - bh),
                (x - d - bw, y + d / 2),
                (x - bw / 2, y - d - bh),
                (x - bw / 2, y + d),
                (x + d, y - bh / 2),
                (x - d - bw, y - bh / 2),
            ];
            let mut free_of_labels = None;
            for (lx, ly) in spots {
                let bx = [lx, ly, lx + bw, ly + bh];
                if !inside(&bx) {
                    continue;
                }
                let cand = Placed {
                    bx,
                    leader: ring > 0,
                };
                let hit: i64 = placed.iter().map(|p| overlap_area(&p.bx, &bx)).sum();
                if hit == 0 {
                    let on_marker = markers
                        .iter()
                        .enumerate()
                        .any(|(k, m)| k != i && overlaps(m, &bx));
                    if !on_marker {
                        chosen = Some(cand);
                        break 'rings;
                    }
                    free_of_labels.get_or_insert(cand);
                } else if best.is_none_or(|(h, _)| hit < h) {
                    best = Some((hit, cand));
                }
            }
            if let Some(c) = free_of_labels {
                chosen = Some(c);
                break;
            }
        }
        let p = chosen.or(best.map(|(_, p)| p)).unwrap_or(Placed {
            // No spot inside the plot at all (a plot smaller than the label): as before.
            bx: [x + w.extent + gap, y - bh, x + w.extent + gap + bw, y],
            leader: false,
        });
        placed.push(p);
    }
    placed
}

fn nice_ticks(lo: f64, hi: f64, target: usize) -> (Vec<f64>, usize) {
    let span = hi - lo;
    if !(span.is_finite() && span > 0.0) {
        return (vec![lo], 2);
    }
    let raw = span / target.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let step = mag
        * if norm < 1.5 {
            1.0
        } else if norm < 3.5 {
            2.0
        } else if norm < 7.5 {
            5.0
        } else {
            10.0
        };
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    let first = (lo / step).ceil() * step;
    let mut ticks = Vec::new();
    let mut k = 0;
    loop {
        let v = first + k as f64 * step;
        if v > hi + step * 1e-9 || k > 1000 {
            break;
        }
        ticks.push(if v.abs() < step * 1e-9 { 0.0 } else { v });
        k += 1;
    }
    (ticks, decimals)
}

fn format_tick(v: f64, decimals: usize) -> String {
    if v != 0.0 && (v.abs() >= 1e6 || v.abs() < 1e-4) {
        format!("{v:.2e}")
    } else {
        format!("{v:.decimals$}")
    }
}

/// Viridis lookup table with 256 entries.
fn viridis_lut() -> Vec<Rgb> {
    (0..256)
        .map(|i| {
            let c = ViridisRGB::get_color(i as f64 / 255.0);
            [c.0, c.1, c.2]
        })
        .collect()
}

fn lut_color(lut: &[Rgb], v: f64, lo: f64, hi: f64) -> Rgb {
    let t = if hi > lo {
        ((v - lo) / (hi - lo)).clamp(0.0, 1.0)
    } else {
        0.5
    };
    lut[(t * 255.0).round() as usize]
}

/// Colour limits for a Values background, always with lo < hi.
fn value_limits(values: &[f64], masked: &[bool], limits: Option<(f64, f64)>) -> (f64, f64) {
    let (mut lo, mut hi) = match limits {
        Some((a, b)) if a.is_finite() && b.is_finite() => (a.min(b), a.max(b)),
        _ => {
            let mut lo = f64::INFINITY;
            let mut hi = f64::NEG_INFINITY;
            for (v, m) in values.iter().zip(masked) {
                if !m && v.is_finite() {
                    lo = lo.min(*v);
                    hi = hi.max(*v);
                }
            }
            if lo > hi {
                (0.0, 1.0)
            } else {
                (lo, hi)
            }
        }
    };
    if hi <= lo {
        let d = if lo.abs() > 0.0 { lo.abs() * 0.05 } else { 0.5 };
        lo -= d;
        hi += d;
    }
    (lo, hi)
}

/// Geometry of a map figure (all pixels).
struct MapGeom {
    sz: Sizes,
    layout: MapLayout,
    y_label_area: i32,
    x_label_area: i32,
    legend: Legend,
    colorbar: Option<ColorbarGeom>,
    legend_x: i32,
}

struct ColorbarGeom {
    x: i32,
    bar_w: i32,
    ticks: Vec<(f64, String)>,
    lo: f64,
    hi: f64,
    label: String,
    height: i32,
}

impl MapFigure {
    fn validate(&self) -> Result<(), FigureError> {
        let [x0, y0, x1, y1] = self.extent;
        if !self.extent.iter().all(|v| v.is_finite()) || x1 <= x0 || y1 <= y0 {
            return Err(invalid(format!(
                "extent {:?} must be finite with x1 > x0 and y1 > y0",
                self.extent
            )));
        }
        if self.width == 0 || self.height == 0 {
            return Err(invalid("grid width and height must be positive"));
        }
        if self.image_width_px < 300 || self.image_width_px > 20_000 {
            return Err(invalid(format!(
                "image_width_px {} must be in 300..=20000",
                self.image_width_px
            )));
        }
        let n = self
            .width
            .checked_mul(self.height)
            .ok_or_else(|| invalid("grid too large"))?;
        match &self.background {
            Background::Classes { classes, palette } => {
                if classes.len() != n {
                    return Err(invalid(format!(
                        "{} classes for a {}x{} grid",
                        classes.len(),
                        self.width,
                        self.height
                    )));
                }
                if let Some(c) = classes.iter().find(|&&c| c as usize >= palette.len()) {
                    return Err(invalid(format!(
                        "class {c} has no palette entry ({} entries)",
                        palette.len()
                    )));
                }
            }
            Background::Values { values, masked, .. } => {
                if values.len() != n || masked.len() != n {
                    return Err(invalid(format!(
                        "{} values and {} mask flags for a {}x{} grid",
                        values.len(),
                        masked.len(),
                        self.width,
                        self.height
                    )));
                }
            }
        }
        Ok(())
    }

    fn geometry(&self) -> Result<MapGeom, FigureError> {
        self.validate()?;
        ensure_font()?;
        let sz = Sizes::new(self.image_width_px);
        let w_img = self.image_width_px as i32;
        let top = (sz.title * 2.3).round() as i32;
        let left_margin = sz.px(14.0);
        let y_label_area = sz.px(82.0);
        let x_label_area = sz.px(72.0);
        let bottom_margin = sz.px(8.0);
        let gap = sz.px(26.0);
        let right_margin = sz.px(16.0);

        let mut items = Vec::new();
        if let Background::Classes { palette, .. } = &self.background {
            for (label, c) in palette {
                if !label.is_empty() {
                    items.push((LegendItem::Patch(*c), label.clone()));
                }
            }
        }
        for t in &self.trajectories {
            if !t.label.is_empty() {
                items.push((LegendItem::Line(t.color, t.width_px), t.label.clone()));
            }
        }
        for m in &self.markers {
            if m.show_in_legend && !m.label.is_empty() {
                items.push((LegendItem::Marker(m.color, m.shape), m.label.clone()));
            }
        }
        for (c, shape, text) in &self.legend_markers {
            items.push((LegendItem::Marker(*c, *shape), text.clone()));
        }
        let legend = Legend::new(items, &sz)?;

        let mut colorbar = match &self.background {
            Background::Values {
                values,
                masked,
                label,
                limits,
            } => {
                let (lo, hi) = value_limits(values, masked, *limits);
                let (vals, dec) = nice_ticks(lo, hi, 6);
                let ticks: Vec<(f64, String)> =
                    vals.into_iter().map(|v| (v, format_tick(v, dec))).collect();
                let mut tw = 0;
                for (_, t) in &ticks {
                    tw = tw.max(text_width(t, sz.tick)?);
                }
                let bar_w = sz.px(28.0);
                let width = bar_w + sz.px(8.0) + tw + sz.px(12.0) + (sz.axis * 1.3) as i32;
                Some((
                    ColorbarGeom {
                        x: 0,
                        bar_w,
                        ticks,
                        lo,
                        hi,
                        label: label.clone(),
                        height: 0,
                    },
                    width,
                ))
            }
            Background::Classes { .. } => None,
        };

        let cb_w = colorbar.as_ref().map_or(0, |(_, w)| *w + gap);
        let legend_w = if legend.width > 0 {
            legend.width + gap
        } else {
            0
        };
        let avail = w_img - left_margin - y_label_area - cb_w - legend_w - right_margin;
        let mut plot_w = avail.max(sz.px(200.0)) as f64;
        let [x0, y0, x1, y1] = self.extent;
        let aspect = (y1 - y0) / (x1 - x0);
        let mut plot_h = plot_w * aspect;
        let max_h = 1.3 * w_img as f64;
        if plot_h > max_h {
            plot_h = max_h;
            plot_w = plot_h / aspect;
        }
        let plot_w = plot_w.round().max(1.0) as i32;
        let plot_h = plot_h.round().max(1.0) as i32;
        let plot_x = left_margin + y_label_area;
        let mut right = plot_x + plot_w + gap;
        let cb_min_h = sz.px(240.0);
        if let Some((cb, w)) = colorbar.as_mut() {
            cb.x = right;
            cb.height = plot_h.max(cb_min_h);
            right += *w + gap;
        }
        let legend_x = right;
        let content_h = plot_h
            .max(legend.height())
            .max(colorbar.as_ref().map_or(0, |(c, _)| c.height));
        let h_img = top + content_h + x_label_area + bottom_margin;
        let w_final = w_img.max(legend_x + legend.width + right_margin);
        Ok(MapGeom {
            sz,
            layout: MapLayout {
                image_size: (w_final as u32, h_img as u32),
                plot_origin_px: (plot_x, top),
                plot_size_px: (plot_w as u32, plot_h as u32),
                extent: self.extent,
            },
            y_label_area,
            x_label_area,
            legend,
            colorbar: colorbar.map(|(c, _)| c),
            legend_x,
        })
    }

    /// The pixel geometry [`render_png`](Self::render_png) will use: image size and where the map
    /// area is (for callers that annotate or test the PNG).
    pub fn layout(&self) -> Result<MapLayout, FigureError> {
        Ok(self.geometry()?.layout)
    }

    /// Renders the map area's cells into an RGB buffer of the plot size.
    fn rasterize_background(&self, layout: &MapLayout) -> Vec<u8> {
        let (pw, ph) = (
            layout.plot_size_px.0 as usize,
            layout.plot_size_px.1 as usize,
        );
        let cell_colors: Vec<Rgb> = match &self.background {
            Background::Classes { classes, palette } => classes
                .iter()
                .map(|&c| palette.get(c as usize).map_or(MASKED_COLOR, |p| p.1))
                .collect(),
            Background::Values {
                values,
                masked,
                limits,
                ..
            } => {
                let (lo, hi) = value_limits(values, masked, *limits);
                let lut = viridis_lut();
                values
                    .iter()
                    .zip(masked)
                    .map(|(&v, &m)| {
                        if m || !v.is_finite() {
                            MASKED_COLOR
                        } else {
                            lut_color(&lut, v, lo, hi)
                        }
                    })
                    .collect()
            }
        };
        let cols: Vec<usize> = (0..pw)
            .map(|px| {
                (((px as f64 + 0.5) / pw as f64 * self.width as f64) as usize).min(self.width - 1)
            })
            .collect();
        let mut buf = vec![0u8; pw * ph * 3];
        for py in 0..ph {
            let row = (((ph - py) as f64 - 0.5) / ph as f64 * self.height as f64) as usize;
            let row = row.min(self.height - 1);
            let base = row * self.width;
            let line = &mut buf[py * pw * 3..(py + 1) * pw * 3];
            for (px, &col) in cols.iter().enumerate() {
                line[px * 3..px * 3 + 3].copy_from_slice(&cell_colors[base + col]);
            }
        }
        buf
    }

    /// Renders the figure to a PNG at `path` (the parent directory must exist).
    pub fn render_png(&self, path: &Path) -> Result<(), FigureError> {
        let g = self.geometry()?;
        let (w, h) = g.layout.image_size;
        let mut buf = vec![255u8; w as usize * h as usize * 3];
        {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            self.draw(&root, &g)?;
            root.present().map_err(render_err)?;
        }
        write_png(path, &buf, w, h)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        g: &MapGeom,
    ) -> Result<(), FigureError> {
        let sz = &g.sz;
        let lay = &g.layout;
        let (px0, py0) = lay.plot_origin_px;
        let (pw, ph) = (lay.plot_size_px.0 as i32, lay.plot_size_px.1 as i32);

        // Title, centred over the map area, shrunk and shifted to stay inside the image.
        let img_w = lay.image_size.0 as i32;
        let full = text_width(&self.title, sz.title)?.max(1);
        let size = if full > img_w - 20 {
            sz.title * (img_w - 20) as f64 / full as f64
        } else {
            sz.title
        };
        let tw = text_width(&self.title, size)?;
        let lo = 10 + tw / 2;
        let hi = (img_w - 10 - tw / 2).max(lo);
        root.draw(&Text::new(
            self.title.clone(),
            ((px0 + pw / 2).clamp(lo, hi), py0 / 2),
            text_style(size, &BLACK, Pos::new(HPos::Center, VPos::Center)),
        ))
        .map_err(render_err)?;

        // Background cells.
        let bg = self.rasterize_background(lay);
        let elem =
            BitMapElement::<(i32, i32)>::with_owned_buffer((px0, py0), (pw as u32, ph as u32), bg)
                .ok_or_else(|| render_err("background buffer size mismatch"))?;
        root.draw(&elem).map_err(render_err)?;

        let to_px = |p: [f64; 2]| -> (i32, i32) {
            let (x, y) = lay.world_to_pixel(p);
            (x.round() as i32, y.round() as i32)
        };
        let plot = root.clone().shrink((px0, py0), (pw, ph));
        let local = |p: [f64; 2]| -> (i32, i32) {
            let (x, y) = to_px(p);
            (x - px0, y - py0)
        };

        // Policy arrows.
        let ac = rgb(self.arrow_color);
        for a in &self.arrows {
            let tail = lay.world_to_pixel(a.from);
            let head = lay.world_to_pixel([a.from[0] + a.delta[0], a.from[1] + a.delta[1]]);
            let (dx, dy) = (head.0 - tail.0, head.1 - tail.1);
            let len = (dx * dx + dy * dy).sqrt();
            if !(len.is_finite() && len >= 1.0) {
                continue;
            }
            let (ux, uy) = (dx / len, dy / len);
            let head_len = (0.4 * len).min(14.0 * sz.s).max(3.0);
            let head_w = head_len * 0.55;
            let base = (head.0 - ux * head_len, head.1 - uy * head_len);
            let stroke = if len < 12.0 {
                1
            } else {
                (2.0 * sz.s).round().max(1.0) as u32
            };
            let r = |x: f64, y: f64| ((x.round() as i32) - px0, (y.round() as i32) - py0);
            plot.draw(&PathElement::new(
                vec![r(tail.0, tail.1), r(base.0, base.1)],
                ac.stroke_width(stroke),
            ))
            .map_err(render_err)?;
            plot.draw(&Polygon::new(
                vec![
                    r(head.0, head.1),
                    r(base.0 - uy * head_w, base.1 + ux * head_w),
                    r(base.0 + uy * head_w, base.1 - ux * head_w),
                ],
                ac.filled(),
            ))
            .map_err(render_err)?;
        }

        // Trajectories.
        for t in &self.trajectories {
            let pts: Vec<(i32, i32)> = t
                .points
                .iter()
                .filter(|p| p[0].is_finite() && p[1].is_finite())
                .map(|&p| local(p))
                .collect();
            if pts.len() >= 2 {
                plot.draw(&PathElement::new(
                    pts.clone(),
                    rgb(t.color).stroke_width(t.width_px.max(1)),
                ))
                .map_err(render_err)?;
            }
            if let Some(&p0) = pts.first() {
                draw_start_dot(&plot, p0, t.color, t.width_px)?;
            }
        }

        // Markers, then their labels (so no marker hides a label).
        let half = sz.px(10.0);
        let mut label_boxes = Vec::new();
        for m in &self.markers {
            if !(m.pos[0].is_finite() && m.pos[1].is_finite()) {
                continue;
            }
            let p = local(m.pos);
            let radius_px = match m.shape {
                MarkerShape::Circle { radius_m } => (radius_m * lay.px_per_m()).round() as i32,
                _ => 0,
            };
            draw_marker_shape(&plot, p, m.color, m.shape, half, radius_px)?;
            if !m.label.is_empty() {
                let extent = half.max(radius_px);
                label_boxes.push((m.label.clone(), p, extent));
            }
        }
        let mut wanted = Vec::with_capacity(label_boxes.len());
        for (label, (x, y), extent) in &label_boxes {
            let tw = text_width(label, sz.marker)?;
            let th = (sz.marker * 1.25).round() as i32;
            wanted.push(LabelWant {
                at: (*x, *y),
                extent: *extent,
                size: (tw + 8, th + 2),
            });
        }
        let markers: Vec<PixelBox> = label_boxes
            .iter()
            .map(|(_, (x, y), e)| [x - e, y - e, x + e, y + e])
            .collect();
        let placed = place_labels(&wanted, &markers, (pw, ph), sz.px(5.0));
        for ((label, (x, y), _), p) in label_boxes.into_iter().zip(placed) {
            let [x0, y0, x1, y1] = p.bx;
            if p.leader {
                let (nx, ny) = (x.clamp(x0, x1), y.clamp(y0, y1));
                plot.draw(&PathElement::new(
                    vec![(x, y), (nx, ny)],
                    RGBColor(90, 90, 90).stroke_width(1),
                ))
                .map_err(render_err)?;
            }
            plot.draw(&Rectangle::new(
                [(x0, y0), (x1, y1)],
                WHITE.mix(0.82).filled(),
            ))
            .map_err(render_err)?;
            plot.draw(&Text::new(
                label,
                (x0 + 4, (y0 + y1) / 2),
                text_style(sz.marker, &BLACK, Pos::new(HPos::Left, VPos::Center)),
            ))
            .map_err(render_err)?;
        }

        // Axes.
        let chart_area = root.clone().shrink(
            (px0 - g.y_label_area, py0),
            (pw + g.y_label_area, ph + g.x_label_area),
        );
        let [x0, y0, x1, y1] = self.extent;
        let mut chart = ChartBuilder::on(&chart_area)
            .x_label_area_size(g.x_label_area)
            .y_label_area_size(g.y_label_area)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(render_err)?;
        let (xr, yr) = chart.plotting_area().get_pixel_range();
        if xr.start != px0 || yr.start != py0 || xr.end - xr.start != pw || yr.end - yr.start != ph
        {
            return Err(render_err(format!(
                "plot area mismatch: plotters {xr:?}x{yr:?}, layout ({px0},{py0}) {pw}x{ph}"
            )));
        }
        let (xt, xdec) = nice_ticks(x0, x1, (pw as f64 / (110.0 * sz.s)).max(2.0) as usize);
        let (yt, ydec) = nice_ticks(y0, y1, (ph as f64 / (80.0 * sz.s)).max(2.0) as usize);
        let x_fmt = move |v: &f64| format_tick(*v, xdec);
        let y_fmt = move |v: &f64| format_tick(*v, ydec);
        draw_axes(&mut chart, sz, (xt.len(), yt.len()), &x_fmt, &y_fmt)?;
        root.draw(&Rectangle::new(
            [(px0 - 1, py0 - 1), (px0 + pw, py0 + ph)],
            BLACK.stroke_width(1),
        ))
        .map_err(render_err)?;

        // Colorbar.
        if let Some(cb) = &g.colorbar {
            let top = py0;
            let bh = cb.height;
            let lut = viridis_lut();
            let mut bar = vec![0u8; (cb.bar_w * bh * 3) as usize];
            for yy in 0..bh {
                let t = 1.0 - (yy as f64 + 0.5) / bh as f64;
                let c = lut[(t * 255.0).round() as usize];
                for xx in 0..cb.bar_w {
                    let i = ((yy * cb.bar_w + xx) * 3) as usize;
                    bar[i..i + 3].copy_from_slice(&c);
                }
            }
            let elem = BitMapElement::<(i32, i32)>::with_owned_buffer(
                (cb.x, top),
                (cb.bar_w as u32, bh as u32),
                bar,
            )
            .ok_or_else(|| render_err("colorbar buffer size mismatch"))?;
            root.draw(&elem).map_err(render_err)?;
            root.draw(&Rectangle::new(
                [(cb.x - 1, top - 1), (cb.x + cb.bar_w, top + bh)],
                BLACK.stroke_width(1),
            ))
            .map_err(render_err)?;
            let mut max_tw = 0;
            for (v, t) in &cb.ticks {
                let ty = top + ((cb.hi - v) / (cb.hi - cb.lo) * bh as f64).round() as i32;
                let xr = cb.x + cb.bar_w;
                root.draw(&PathElement::new(
                    vec![(xr, ty), (xr + sz.px(7.0), ty)],
                    BLACK.stroke_width(1),
                ))
                .map_err(render_err)?;
                root.draw(&Text::new(
                    t.clone(),
                    (xr + sz.px(10.0), ty),
                    text_style(sz.tick, &BLACK, Pos::new(HPos::Left, VPos::Center)),
                ))
                .map_err(render_err)?;
                max_tw = max_tw.max(text_width(t, sz.tick)?);
            }
            let lx = cb.x + cb.bar_w + sz.px(12.0) + max_tw + (sz.axis * 0.8) as i32;
            root.draw(&Text::new(
                cb.label.clone(),
                (lx, top + bh / 2),
                text_style(sz.axis, &BLACK, Pos::new(HPos::Center, VPos::Center))
                    .transform(FontTransform::Rotate270),
            ))
            .map_err(render_err)?;
        }

        g.legend.draw(root, (g.legend_x, py0), sz)?;
        Ok(())
    }
}

/// Draws the metre axes of a map (ticks and labels only, no grid lines over the map).
fn draw_axes<DB: DrawingBackend, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    sz: &Sizes,
    (nx, ny): (usize, usize),
    x_fmt: &dyn Fn(&f64) -> String,
    y_fmt: &dyn Fn(&f64) -> String,
) -> Result<(), FigureError>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    // plotters picks the tick positions from the requested counts; we set count and format.
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(nx.max(2))
        .y_labels(ny.max(2))
        .x_label_formatter(x_fmt)
        .y_label_formatter(y_fmt)
        .x_desc("x (m)")
        .y_desc("y (m)")
        .label_style((FONT, sz.tick))
        .axis_desc_style((FONT, sz.axis))
        .set_all_tick_mark_size(sz.px(7.0))
        .axis_style(BLACK.stroke_width(1))
        .draw()
        .map_err(render_err)
}

/// One line of a [`LineChart`].
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// Line and marker colour.
    pub color: Rgb,
    /// Data points `(x, y)`; non-finite points (and x <= 0 on a log axis) are skipped.
    pub points: Vec<(f64, f64)>,
    /// Vertical error bars `(x, low, high)` (confidence intervals), drawn in the line's colour.
    pub intervals: Vec<(f64, f64, f64)>,
}

/// A line chart (markers + lines per series) of [`LINE_CHART_SIZE`] pixels, legend at the right.
#[derive(Debug, Clone, PartialEq)]
pub struct LineChart {
    /// Title drawn at the top.
    pub title: String,
    /// X-axis label.
    pub x_label: String,
    /// Y-axis label.
    pub y_label: String,
    /// Logarithmic x axis (base 10).
    pub log_x: bool,
    /// The series.
    pub series: Vec<Series>,
    /// Fixed y range; `None` = data range with 5 % padding.
    pub y_range: Option<(f64, f64)>,
}

impl LineChart {
    fn points(&self, s: &Series) -> Vec<(f64, f64)> {
        s.points
            .iter()
            .copied()
            .filter(|(x, y)| x.is_finite() && y.is_finite() && (!self.log_x || *x > 0.0))
            .collect()
    }

    /// Renders the chart to a PNG at `path` (the parent directory must exist).
    pub fn render_png(&self, path: &Path) -> Result<(), FigureError> {
        ensure_font()?;
        if let Some((a, b)) = self.y_range {
            if !(a.is_finite() && b.is_finite() && b > a) {
                return Err(invalid(format!(
                    "y_range ({a}, {b}) must be finite and increasing"
                )));
            }
        }
        let (w, h) = LINE_CHART_SIZE;
        let mut buf = vec![255u8; w as usize * h as usize * 3];
        {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            self.draw(&root)?;
            root.present().map_err(render_err)?;
        }
        write_png(path, &buf, w, h)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), FigureError> {
        let sz = Sizes::new(LINE_CHART_SIZE.0);
        let (w, h) = (LINE_CHART_SIZE.0 as i32, LINE_CHART_SIZE.1 as i32);
        let top = (sz.title * 2.3).round() as i32;
        let items = self
            .series
            .iter()
            .filter(|s| !s.label.is_empty())
            .map(|s| (LegendItem::Line(s.color, 3), s.label.clone()))
            .collect();
        let legend = Legend::new(items, &sz)?;
        let gap = sz.px(26.0);
        let right = if legend.width > 0 {
            legend.width + gap + sz.px(16.0)
        } else {
            sz.px(30.0)
        };
        let left = sz.px(14.0);
        let chart_w = (w - left - right).max(200);
        let chart_h = h - top - sz.px(10.0);

        let all: Vec<(f64, f64)> = self.series.iter().flat_map(|s| self.points(s)).collect();
        let (mut xmin, mut xmax) = all
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.0), b.max(p.0))
            });
        let (mut ymin, mut ymax) = all
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.1), b.max(p.1))
            });
        if xmin > xmax {
            (xmin, xmax) = if self.log_x { (1.0, 10.0) } else { (0.0, 1.0) };
        }
        if self.log_x {
            if xmax <= xmin {
                xmin /= 2.0;
                xmax *= 2.0;
            }
            let f = (xmax / xmin).powf(0.04);
            xmin /= f;
            xmax *= f;
        } else {
            if xmax <= xmin {
                xmin -= 0.5;
                xmax += 0.5;
            }
            let d = (xmax - xmin) * 0.04;
            xmin -= d;
            xmax += d;
        }
        if let Some((a, b)) = self.y_range {
            ymin = a;
            ymax = b;
        } else {
            if ymin > ymax {
                (ymin, ymax) = (0.0, 1.0);
            }
            if ymax <= ymin {
                ymin -= 0.5;
                ymax += 0.5;
            }
            let d = (ymax - ymin) * 0.05;
            ymin -= d;
            ymax += d;
        }

        let area = root.clone().shrink((left, top), (chart_w, chart_h));
        let (_, ydec) = nice_ticks(ymin, ymax, 8);
        let y_fmt = move |v: &f64| format_tick(*v, ydec);
        if self.log_x {
            let x_fmt = |v: &f64| {
                if *v >= 1.0 && *v < 1e6 {
                    format!("{v:.0}")
                } else {
                    format!("{v:e}")
                }
            };
            self.draw_chart(
                &area,
                &sz,
                (xmin..xmax).log_scale(),
                ymin..ymax,
                &x_fmt,
                &y_fmt,
            )?;
        } else {
            let (_, xdec) = nice_ticks(xmin, xmax, 10);
            let x_fmt = move |v: &f64| format_tick(*v, xdec);
            self.draw_chart(&area, &sz, xmin..xmax, ymin..ymax, &x_fmt, &y_fmt)?;
        }
        let plot_right = left + chart_w;
        root.draw(&Text::new(
            self.title.clone(),
            ((left + sz.px(100.0) + plot_right) / 2, top / 2),
            text_style(sz.title, &BLACK, Pos::new(HPos::Center, VPos::Center)),
        ))
        .map_err(render_err)?;
        legend.draw(root, (plot_right + gap, top), &sz)?;
        Ok(())
    }

    fn draw_chart<DB: DrawingBackend, XS>(
        &self,
        area: &DrawingArea<DB, Shift>,
        sz: &Sizes,
        x_spec: XS,
        y: Range<f64>,
        x_fmt: &dyn Fn(&f64) -> String,
        y_fmt: &dyn Fn(&f64) -> String,
    ) -> Result<(), FigureError>
    where
        XS: AsRangedCoord<Value = f64>,
        XS::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
    {
        let mut chart = ChartBuilder::on(area)
            .x_label_area_size(sz.px(75.0))
            .y_label_area_size(sz.px(88.0))
            .build_cartesian_2d(x_spec, y)
            .map_err(render_err)?;
        chart
            .configure_mesh()
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(205, 205, 205))
            .x_labels(10)
            .y_labels(8)
            .x_label_formatter(x_fmt)
            .y_label_formatter(y_fmt)
            .x_desc(self.x_label.clone())
            .y_desc(self.y_label.clone())
            .label_style((FONT, sz.tick))
            .axis_desc_style((FONT, sz.axis))
            .set_all_tick_mark_size(sz.px(7.0))
            .axis_style(BLACK.stroke_width(1))
            .draw()
            .map_err(render_err)?;
        for s in &self.series {
            let pts = self.points(s);
            let c = rgb(s.color);
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(3)))
                .map_err(render_err)?;
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, sz.px(5.0), c.filled())))
                .map_err(render_err)?;
            let bars: Vec<(f64, f64, f64)> = s
                .intervals
                .iter()
                .copied()
                .filter(|(x, lo, hi)| {
                    x.is_finite() && lo.is_finite() && hi.is_finite() && (!self.log_x || *x > 0.0)
                })
                .collect();
            chart
                .draw_series(bars.iter().map(|&(x, lo, hi)| {
                    // The middle mark sits on the data point (plotters draws one there).
                    let y = pts
                        .iter()
                        .find(|p| p.0 == x)
                        .map_or((lo + hi) / 2.0, |p| p.1);
                    ErrorBar::new_vertical(
                        x,
                        lo,
                        y,
                        hi,
                        c.stroke_width(2),
                        sz.px(12.0).max(1) as u32,
                    )
                }))
                .map_err(render_err)?;
        }
        Ok(())
    }
}

fn write_png(path: &Path, buf: &[u8], w: u32, h: u32) -> Result<(), FigureError> {
    use image::ImageEncoder;
    let io_err = |source: std::io::Error| FigureError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = File::create(path).map_err(io_err)?;
    let mut writer = BufWriter::new(file);
    image::codecs::png::PngEncoder::new(&mut writer)
        .write_image(buf, w, h, image::ExtendedColorType::Rgb8)
        .map_err(|e| match e {
            image::ImageError::IoError(source) => io_err(source),
            other => render_err(other),
        })?;
    writer.flush().map_err(io_err)?;
    Ok(())
}
