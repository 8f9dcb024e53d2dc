//! Rendering tests for `rescue_sim::viz::figures`: every figure kind is rendered to a temporary
//! directory, decoded again with `image`, and checked for size and for pixel colours at known
//! places. Set `FIGURES_SAMPLE_DIR=/tmp/figs` to also write sample figures there for inspection.
mod common;

use std::path::{Path, PathBuf};

use rescue_sim::viz::figures::{
    palette, Arrow, Background, FigureError, LineChart, MapFigure, Marker, MarkerShape, Rgb,
    Series, Trajectory, LINE_CHART_SIZE, MASKED_COLOR,
};

fn decode(path: &Path) -> image::RgbImage {
    image::open(path)
        .unwrap_or_else(|e| panic!("{} does not decode: {e}", path.display()))
        .to_rgb8()
}

/// The pixel at world point `p` of a rendered map.
fn pixel_at(img: &image::RgbImage, fig: &MapFigure, p: [f64; 2]) -> Rgb {
    let (x, y) = fig.layout().unwrap().world_to_pixel(p);
    img.get_pixel(x.floor() as u32, y.floor() as u32).0
}

const FREE: Rgb = [255, 255, 255];
const WALL: Rgb = [0, 0, 0];
const INFLATED: Rgb = [250, 180, 180];

fn classes_palette() -> Vec<(String, Rgb)> {
    vec![
        ("free".into(), FREE),
        ("wall".into(), WALL),
        ("inflated".into(), INFLATED),
    ]
}

/// A 20 m x 10 m, 20 x 10 cell map: left half free, right half wall, cell (2, 0) inflated.
fn small_classes_map() -> MapFigure {
    let (w, h) = (20, 10);
    let mut classes = vec![0u8; w * h];
    for row in 0..h {
        for col in 10..w {
            classes[row * w + col] = 1;
        }
    }
    classes[2] = 2; // (col 2, row 0): bottom-left corner region
    MapFigure {
        title: "Classes map".into(),
        width: w,
        height: h,
        extent: [0.0, 0.0, 20.0, 10.0],
        background: Background::Classes {
            classes,
            palette: classes_palette(),
        },
        arrows: vec![],
        arrow_color: [0, 0, 0],
        trajectories: vec![Trajectory {
            label: "robot 1".into(),
            color: palette(0),
            points: vec![[1.0, 5.0], [5.0, 5.0], [8.0, 8.0]],
            width_px: 4,
        }],
        markers: vec![
            Marker {
                label: "victim".into(),
                pos: [7.0, 2.0],
                color: [220, 20, 60],
                shape: MarkerShape::Star,
                show_in_legend: true,
            },
            Marker {
                label: "exit".into(),
                pos: [15.0, 8.0],
                color: [0, 158, 115],
                shape: MarkerShape::Square,
                show_in_legend: false,
            },
        ],
        legend_markers: vec![],
        image_width_px: 1000,
    }
}

#[test]
fn classes_map_renders_palette_colours_with_row_zero_at_the_bottom() {
    let dir = common::tempdir().unwrap();
    let path = dir.path().join("classes.png");
    let fig = small_classes_map();
    fig.render_png(&path).unwrap();
    let img = decode(&path);
    let lay = fig.layout().unwrap();
    assert_eq!(img.dimensions(), lay.image_size);
    assert_eq!(img.width(), 1000);
    // 1:1 aspect ratio of the map area.
    let (pw, ph) = lay.plot_size_px;
    assert!((pw as f64 / ph as f64 - 2.0).abs() < 0.02, "{pw}x{ph}");

    assert_eq!(pixel_at(&img, &fig, [3.5, 2.5]), FREE);
    assert_eq!(pixel_at(&img, &fig, [12.5, 4.5]), WALL);
    // Row 0 is at the bottom: cell (2, 0) is inflated, cell (2, 9) is not.
    assert_eq!(pixel_at(&img, &fig, [2.5, 0.5]), INFLATED);
    assert_eq!(pixel_at(&img, &fig, [2.5, 9.5]), FREE);
    // The trajectory's horizontal segment is drawn in its colour.
    assert_eq!(pixel_at(&img, &fig, [3.2, 5.0]), palette(0));
    // The star marker is filled with its colour at its centre.
    assert_eq!(pixel_at(&img, &fig, [7.0, 2.0]), [220, 20, 60]);
}

fn values_map(w: usize, h: usize, extent: [f64; 4]) -> MapFigure {
    let mut values = vec![0.0; w * h];
    let mut masked = vec![false; w * h];
    for row in 0..h {
        for col in 0..w {
            let i = row * w + col;
            values[i] = (col + row) as f64;
            // A blocked rectangle in the middle.
            masked[i] = (w / 3..w / 2).contains(&col) && (h / 4..h / 2).contains(&row);
        }
    }
    let (cw, chh) = (
        (extent[2] - extent[0]) / w as f64,
        (extent[3] - extent[1]) / h as f64,
    );
    let mut arrows = Vec::new();
    if w <= 64 {
        for row in 0..h {
            for col in 0..w {
                if masked[row * w + col] {
                    continue;
                }
                let c = [
                    extent[0] + (col as f64 + 0.5) * cw,
                    extent[1] + (row as f64 + 0.5) * chh,
                ];
                // Policy: climb towards the top-right corner (right on even rows, up on odd).
                let d = if row % 2 == 0 {
                    [0.6 * cw, 0.0]
                } else {
                    [0.0, 0.6 * chh]
                };
                arrows.push(Arrow {
                    from: [c[0] - d[0] / 2.0, c[1] - d[1] / 2.0],
                    delta: d,
                });
            }
        }
    }
    MapFigure {
        title: format!("Value function, {w}x{h} cells"),
        width: w,
        height: h,
        extent,
        background: Background::Values {
            values,
            masked,
            label: "V(s)".into(),
            limits: None,
        },
        arrows,
        arrow_color: [255, 255, 255],
        trajectories: vec![],
        markers: vec![Marker {
            label: "goal".into(),
            pos: [extent[2] - 0.5 * cw, extent[3] - 0.5 * chh],
            color: [213, 94, 0],
            shape: MarkerShape::Star,
            show_in_legend: true,
        }],
        legend_markers: vec![],
        image_width_px: 1400,
    }
}

fn dist(a: Rgb, b: Rgb) -> i32 {
    (0..3).map(|k| (a[k] as i32 - b[k] as i32).abs()).sum()
}

#[test]
fn values_heatmap_draws_masked_cells_dark_grey_and_arrows() {
    let dir = common::tempdir().unwrap();
    let path = dir.path().join("values.png");
    let fig = values_map(30, 20, [0.0, 0.0, 30.0, 20.0]);
    fig.render_png(&path).unwrap();
    let img = decode(&path);
    assert_eq!(img.dimensions(), fig.layout().unwrap().image_size);
    assert_eq!(img.width(), 1400);
    // Masked cell (11, 6): dark grey, no arrow drawn into it.
    assert_eq!(pixel_at(&img, &fig, [11.5, 6.5]), MASKED_COLOR);
    // Lowest value (bottom-left) is viridis purple; take a cell corner, away from the arrow.
    assert!(dist(pixel_at(&img, &fig, [0.1, 0.1]), [68, 1, 84]) < 20);
    // Highest value (top-right cell) is viridis yellow; its corner is clear of arrow and goal marker.
    assert!(dist(pixel_at(&img, &fig, [29.95, 19.95]), [254, 232, 37]) < 10);
    // Arrow shaft in cell (0, 0) points right, drawn in the arrow colour.
    assert_eq!(pixel_at(&img, &fig, [0.4, 0.5]), [255, 255, 255]);
    // Arrow in cell (0, 1) points up.
    assert_eq!(pixel_at(&img, &fig, [0.5, 1.4]), [255, 255, 255]);
}

#[test]
fn large_heatmap_renders() {
    let dir = common::tempdir().unwrap();
    let path = dir.path().join("large.png");
    let fig = values_map(1024, 1024, [0.0, 0.0, 51.2, 51.2]);
    let t = std::time::Instant::now();
    fig.render_png(&path).unwrap();
    eprintln!("1024x1024 heatmap rendered in {:?}", t.elapsed());
    let img = decode(&path);
    assert_eq!(img.dimensions(), fig.layout().unwrap().image_size);
    // Centre of the masked block: cols 341..512, rows 256..512 (0.05 m cells).
    assert_eq!(pixel_at(&img, &fig, [21.3, 19.2]), MASKED_COLOR);
}

fn line_chart() -> LineChart {
    let xs = [1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0];
    LineChart {
        title: "Value iteration convergence".into(),
        x_label: "iterations".into(),
        y_label: "max |ΔV|".into(),
        log_x: true,
        series: (0..3)
            .map(|k| Series {
                label: format!("γ = 0.{}", 9 - k),
                color: palette(k),
                points: xs
                    .iter()
                    .map(|&x: &f64| (x, 10.0 / (1.0 + x.powf(0.5 + 0.2 * k as f64))))
                    .chain(std::iter::once((0.0, 1.0))) // x <= 0 is skipped on a log axis
                    .collect(),
                intervals: Vec::new(),
            })
            .collect(),
        y_range: None,
    }
}

#[test]
fn line_chart_with_log_x_renders_series_colours() {
    let dir = common::tempdir().unwrap();
    let path = dir.path().join("chart.png");
    line_chart().render_png(&path).unwrap();
    let img = decode(&path);
    assert_eq!(img.dimensions(), LINE_CHART_SIZE);
    for k in 0..3 {
        let n = img.pixels().filter(|p| p.0 == palette(k)).count();
        assert!(n > 500, "series {k} has only {n} pixels");
    }
}

#[test]
fn unwritable_path_is_an_io_error() {
    let dir = common::tempdir().unwrap();
    let bad: PathBuf = dir.path().join("missing-dir").join("x.png");
    match small_classes_map().render_png(&bad) {
        Err(FigureError::Io { path, .. }) => assert_eq!(path, bad),
        other => panic!("expected FigureError::Io, got {other:?}"),
    }
    match line_chart().render_png(&bad) {
        Err(FigureError::Io { path, .. }) => assert_eq!(path, bad),
        other => panic!("expected FigureError::Io, got {other:?}"),
    }
}

#[test]
fn inconsistent_input_is_an_error_not_a_panic() {
    let dir = common::tempdir().unwrap();
    let mut fig = small_classes_map();
    if let Background::Classes { classes, .. } = &mut fig.background {
        classes.pop();
    }
    assert!(matches!(
        fig.render_png(&dir.path().join("a.png")),
        Err(FigureError::InvalidInput { .. })
    ));
    let mut fig = small_classes_map();
    if let Background::Classes { classes, .. } = &mut fig.background {
        classes[0] = 7;
    }
    assert!(matches!(
        fig.render_png(&dir.path().join("b.png")),
        Err(FigureError::InvalidInput { .. })
    ));
}

#[test]
fn palette_colours_are_distinct() {
    for i in 0..11 {
        for j in 0..i {
            assert_ne!(palette(i), palette(j));
        }
    }
}

/// A 90 m x 52 m building-like map at 0.25 m cells: outer walls, rooms, doors, inflation.
fn building_map() -> MapFigure {
    let res = 0.25;
    let (w, h) = ((90.0 / res) as usize, (52.0 / res) as usize);
    let mut wall = vec![false; w * h];
    let set = |x0: f64, y0: f64, x1: f64, y1: f64, wall: &mut Vec<bool>| {
        let (c0, c1) = ((x0 / res) as usize, ((x1 / res) as usize).min(w - 1));
        let (r0, r1) = ((y0 / res) as usize, ((y1 / res) as usize).min(h - 1));
        for r in r0..=r1 {
            for c in c0..=c1 {
                wall[r * w + c] = true;
            }
        }
    };
    set(0.0, 0.0, 90.0, 0.5, &mut wall);
    set(0.0, 51.5, 90.0, 52.0, &mut wall);
    set(0.0, 0.0, 0.5, 52.0, &mut wall);
    set(89.5, 0.0, 90.0, 52.0, &mut wall);
    // Corridor walls at y = 20 and y = 30 with doors.
    for (a, b) in [(0.0, 8.0), (11.0, 30.0), (33.0, 58.0), (61.0, 90.0)] {
        set(a, 20.0, b, 20.5, &mut wall);
    }
    for (a, b) in [(0.0, 18.0), (21.0, 48.0), (51.0, 75.0), (78.0, 90.0)] {
        set(a, 30.0, b, 30.5, &mut wall);
    }
    // Room dividers.
    for x in [30.0, 58.0] {
        set(x, 0.0, x + 0.5, 20.0, &mut wall);
    }
    for x in [25.0, 50.0, 70.0] {
        set(x, 30.0, x + 0.5, 52.0, &mut wall);
    }
    // Inflate by 0.75 m (3 cells, square).
    let k = 3isize;
    let mut classes = vec![0u8; w * h];
    for r in 0..h as isize {
        for c in 0..w as isize {
            let i = r as usize * w + c as usize;
            if wall[i] {
                classes[i] = 1;
                continue;
            }
            'n: for dr in -k..=k {
                for dc in -k..=k {
                    let (rr, cc) = (r + dr, c + dc);
                    if rr >= 0
                        && cc >= 0
                        && (rr as usize) < h
                        && (cc as usize) < w
                        && wall[rr as usize * w + cc as usize]
                    {
                        classes[i] = 2;
                        break 'n;
                    }
                }
            }
        }
    }
    MapFigure {
        title: "Building (90 m x 52 m), inflated by robot radius".into(),
        width: w,
        height: h,
        extent: [0.0, 0.0, 90.0, 52.0],
        background: Background::Classes {
            classes,
            palette: vec![
                ("free".into(), FREE),
                ("wall".into(), WALL),
                ("inflated zone".into(), INFLATED),
            ],
        },
        arrows: vec![],
        arrow_color: [0, 0, 0],
        trajectories: vec![
            Trajectory {
                label: "robot 1".into(),
                color: palette(0),
                points: vec![
                    [5.0, 10.0],
                    [9.5, 14.0],
                    [9.5, 25.0],
                    [40.0, 25.0],
                    [49.5, 25.5],
                    [49.5, 36.0],
                    [40.0, 42.0],
                ],
                width_px: 4,
            },
            Trajectory {
                label: "robot 2".into(),
                color: palette(1),
                points: vec![
                    [80.0, 10.0],
                    [59.5, 16.0],
                    [59.5, 24.0],
                    [76.5, 26.0],
                    [76.5, 40.0],
                    [84.0, 46.0],
                ],
                width_px: 4,
            },
        ],
        markers: vec![
            Marker {
                label: "victim 1".into(),
                pos: [40.0, 42.0],
                color: [220, 20, 60],
                shape: MarkerShape::Star,
                show_in_legend: true,
            },
            Marker {
                label: "victim 2".into(),
                pos: [84.0, 46.0],
                color: [220, 20, 60],
                shape: MarkerShape::Star,
                show_in_legend: false,
            },
            Marker {
                label: "exit".into(),
                pos: [2.0, 25.0],
                color: [0, 158, 115],
                shape: MarkerShape::Square,
                show_in_legend: true,
            },
            Marker {
                label: "R1".into(),
                pos: [5.0, 10.0],
                color: palette(0),
                shape: MarkerShape::Circle { radius_m: 0.6 },
                show_in_legend: false,
            },
            Marker {
                label: "R2".into(),
                pos: [80.0, 10.0],
                color: palette(1),
                shape: MarkerShape::Circle { radius_m: 0.6 },
                show_in_legend: false,
            },
            Marker {
                label: "collision avoided".into(),
                pos: [49.5, 25.5],
                color: [240, 228, 66],
                shape: MarkerShape::Triangle,
                show_in_legend: false,
            },
            Marker {
                label: "blocked".into(),
                pos: [65.0, 45.0],
                color: [120, 120, 120],
                shape: MarkerShape::Cross,
                show_in_legend: true,
            },
        ],
        legend_markers: vec![],
        image_width_px: 1400,
    }
}

#[test]
fn building_map_renders() {
    let dir = common::tempdir().unwrap();
    let out = std::env::var_os("FIGURES_SAMPLE_DIR").map(PathBuf::from);
    let base = out.as_deref().unwrap_or(dir.path());
    std::fs::create_dir_all(base).unwrap();

    let fig = building_map();
    let path = base.join("building.png");
    fig.render_png(&path).unwrap();
    let img = decode(&path);
    assert_eq!(img.dimensions(), fig.layout().unwrap().image_size);
    assert_eq!(pixel_at(&img, &fig, [0.2, 40.0]), WALL);
    assert_eq!(pixel_at(&img, &fig, [1.0, 40.0]), INFLATED);
    assert_eq!(pixel_at(&img, &fig, [15.0, 40.0]), FREE);

    if out.is_some() {
        values_map(30, 20, [0.0, 0.0, 30.0, 20.0])
            .render_png(&base.join("values_30x20.png"))
            .unwrap();
        values_map(1024, 1024, [0.0, 0.0, 51.2, 51.2])
            .render_png(&base.join("values_1024.png"))
            .unwrap();
        line_chart()
            .render_png(&base.join("chart_logx.png"))
            .unwrap();
        let mut lin = line_chart();
        lin.log_x = false;
        for s in &mut lin.series {
            s.points.pop(); // the x = 0 point is only there to test log-axis filtering
        }
        lin.title = "Linear x".into();
        lin.render_png(&base.join("chart_linx.png")).unwrap();
        small_classes_map()
            .render_png(&base.join("classes_small.png"))
            .unwrap();
    }
}

/// Labels of markers at one spot (robots starting side by side, the showcase's "r2 s... start"
/// of issue 22) never overlap: each takes a free spot, farther out with a leader line.
#[test]
fn labels_of_crowded_markers_never_overlap() {
    use rescue_sim::viz::figures::{place_labels, LabelWant};
    for n in [1usize, 3, 8, 24] {
        let wanted: Vec<LabelWant> = (0..n)
            .map(|i| LabelWant {
                at: (400 + (i % 3) as i32 * 4, 300 + (i / 3) as i32 * 3),
                extent: 10,
                size: (90, 22),
            })
            .collect();
        let placed = place_labels(&wanted, &[], (800, 600), 5);
        assert_eq!(placed.len(), n);
        for (i, a) in placed.iter().enumerate() {
            let [x0, y0, x1, y1] = a.bx;
            assert!(
                x0 >= 0 && y0 >= 0 && x1 < 800 && y1 < 600,
                "{n}: {a:?} leaves the plot"
            );
            for b in &placed[i + 1..] {
                let apart = a.bx[2] < b.bx[0]
                    || b.bx[2] < a.bx[0]
                    || a.bx[3] < b.bx[1]
                    || b.bx[3] < a.bx[1];
                assert!(apart, "{n} labels: {a:?} and {b:?} overlap");
            }
        }
        // The first label goes where labels always went: up and to the right, no leader.
        assert!(!placed[0].leader && placed[0].bx[0] > 400 && placed[0].bx[3] < 300);
        if n > 8 {
            assert!(
                placed.iter().any(|p| p.leader),
                "a crowd needs leader lines"
            );
        }
    }
}

/// A label near the plot's right edge flips to the left of its marker, inside the plot.
#[test]
fn a_label_at_the_edge_stays_inside_the_plot() {
    use rescue_sim::viz::figures::{place_labels, LabelWant};
    let w = LabelWant {
        at: (790, 300),
        extent: 10,
        size: (90, 22),
    };
    let p = place_labels(&[w], &[], (800, 600), 5)[0];
    assert!(p.bx[2] < 790 && p.bx[0] >= 0 && !p.leader, "{p:?}");
}
