//! The estimate drawn as SVG (plotters' SVG backend): a plane of the trajectory, odometry and loop
//! closures in different colours, one dot per pose, optionally another set of poses faded behind
//! (the file's initial guess or the chordal initialization), and a title.
//!
//! An edge is odometry when its two original vertex ids are consecutive, else a loop closure.

use std::path::Path;

use plotters::prelude::*;
use sesync_core::{Graph, Pose};

/// Which plane to draw.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Plane {
    /// Top-down.
    #[default]
    Xy,
    /// Side view.
    Xz,
    /// Front view.
    Yz,
}

impl Plane {
    /// The two coordinates drawn (z is 0 for a 2D graph).
    fn project(self, d: usize, p: &Pose) -> (f64, f64) {
        let z = if d == 3 { p.t[2] } else { 0.0 };
        match self {
            Plane::Xy => (p.t[0], p.t[1]),
            Plane::Xz => (p.t[0], z),
            Plane::Yz => (p.t[1], z),
        }
    }

    /// Axis names.
    fn labels(self) -> (&'static str, &'static str) {
        match self {
            Plane::Xy => ("x", "y"),
            Plane::Xz => ("x", "z"),
            Plane::Yz => ("y", "z"),
        }
    }
}

/// What to draw.
pub struct PlotInput<'a, 'g> {
    /// The graph (edges and original ids).
    pub graph: &'a Graph<'g>,
    /// The estimate, dense order.
    pub poses: &'a [Pose],
    /// Poses drawn faded behind the estimate (dense order), with a legend name.
    pub background: Option<(&'a [Pose], &'a str)>,
    /// The plane.
    pub plane: Plane,
    /// The title (status and gap).
    pub title: &'a str,
}

/// Odometry edges.
pub const ODOMETRY: RGBColor = RGBColor(31, 119, 180);
/// Loop-closure edges.
pub const LOOP_CLOSURE: RGBColor = RGBColor(214, 39, 40);
/// Pose marks.
pub const POSE: RGBColor = RGBColor(20, 20, 20);
/// The faded background estimate.
pub const BACKGROUND: RGBColor = RGBColor(150, 150, 150);

/// Whether edge (i, j) (dense indices) is odometry: consecutive original ids.
pub fn is_odometry(graph: &Graph<'_>, i: usize, j: usize) -> bool {
    graph.id(i).abs_diff(graph.id(j)) == 1
}

/// Draw `input` into an SVG file at `path`.
pub fn write_svg(path: &Path, input: &PlotInput<'_, '_>) -> Result<(), String> {
    draw(path, input).map_err(|e| format!("{}: cannot draw: {e}", path.display()))
}

fn draw(path: &Path, input: &PlotInput<'_, '_>) -> Result<(), Box<dyn std::error::Error>> {
    let g = input.graph;
    let d = g.d();
    let plane = input.plane;
    let points: Vec<(f64, f64)> = input.poses.iter().map(|p| plane.project(d, p)).collect();
    let behind: Vec<(f64, f64)> = match input.background {
        Some((poses, _)) => poses.iter().map(|p| plane.project(d, p)).collect(),
        None => Vec::new(),
    };
    let (xr, yr) = square_ranges(points.iter().chain(&behind));

    let root = SVGBackend::new(path, (800, 820)).into_drawing_area();
    root.fill(&WHITE)?;
    let (xl, yl) = plane.labels();
    let mut chart = ChartBuilder::on(&root)
        .caption(input.title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .build_cartesian_2d(xr, yr)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(xl)
        .y_desc(yl)
        .draw()?;

    if let Some((poses, name)) = input.background {
        // One faded polyline in id order: no marks, so the dots stay one per estimated pose.
        let mut order: Vec<usize> = (0..poses.len()).collect();
        order.sort_by_key(|&k| g.id(k));
        let faded = BACKGROUND.mix(0.5);
        chart
            .draw_series(std::iter::once(PathElement::new(
                order.iter().map(|&k| behind[k]).collect::<Vec<_>>(),
                faded.stroke_width(1),
            )))?
            .label(name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], faded));
    }
    for (odometry, colour, name) in [
        (true, ODOMETRY, "odometry"),
        (false, LOOP_CLOSURE, "loop closure"),
    ] {
        let segments = g.edges().iter().filter_map(|e| {
            let (i, j) = (e.i as usize, e.j as usize);
            (is_odometry(g, i, j) == odometry)
                .then(|| PathElement::new(vec![points[i], points[j]], colour.stroke_width(1)))
        });
        chart
            .draw_series(segments)?
            .label(name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour));
    }
    chart.draw_series(points.iter().map(|&p| Circle::new(p, 2, POSE.filled())))?;
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

/// Ranges with equal scale on both axes around all points, with a 5% margin.
fn square_ranges<'p>(
    points: impl Iterator<Item = &'p (f64, f64)>,
) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in points {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if x0 > x1 {
        (x0, x1, y0, y1) = (0.0, 0.0, 0.0, 0.0);
    }
    let half = 0.5 * (x1 - x0).max(y1 - y0).max(1e-9) * 1.05;
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    (cx - half..cx + half, cy - half..cy + half)
}
