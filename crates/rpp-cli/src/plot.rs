//! Figures of a plan (plotters, SVG backend), after the paper's Fig. 6 to 9: the Phase-1 learning
//! curve, the end-effector path among the obstacles, the joint angles along the trajectory and the
//! arm at every node. Drawing only: every number drawn comes from the plan or the core (FK, capsules).

use crate::{CliError, CliResult};
use plotters::coord::ranged3d::Cartesian3d;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use rpp_core::collision::{Obstacle, Shape};
use rpp_core::nalgebra::Vector3;
use rpp_core::plan::Plan;
use rpp_core::Problem;
use std::error::Error;
use std::path::{Path, PathBuf};

type DrawResult = Result<(), Box<dyn Error>>;

/// The legend box every figure uses, at `position` with `font_size` text.
fn legend<'a, 'b: 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, SVGBackend<'b>, CT>,
    position: SeriesLabelPosition,
    font_size: u32,
) -> DrawResult {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .label_font((FONT, font_size))
        .draw()?;
    Ok(())
}
type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
type Chart3d<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian3d<RangedCoordf64, RangedCoordf64, RangedCoordf64>>;

/// Distinguishable line colours (the "tab10" palette), one per joint.
const JOINT_COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];
const START_COLOUR: RGBColor = RGBColor(0, 150, 60);
const TARGET_COLOUR: RGBColor = RGBColor(230, 120, 0);
const OBSTACLE_COLOUR: RGBColor = RGBColor(200, 30, 30);
const FONT: &str = "sans-serif";

/// Writes `learning.svg`, `path3d.svg`, `joints.svg` and `arm.svg` into `dir` (created if missing);
/// returns the paths written.
pub fn write_all(dir: &Path, problem: &Problem, plan: &Plan) -> CliResult<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|e| CliError::output(dir, e))?;
    let data = PlotData::new(problem, plan);
    type Figure = fn(&Area, &PlotData) -> DrawResult;
    let figures: [(&str, (u32, u32), Figure); 4] = [
        ("learning.svg", (960, 560), learning),
        ("path3d.svg", (900, 800), path3d),
        ("joints.svg", (960, 560), joints),
        ("arm.svg", (900, 800), arm),
    ];
    let mut written = Vec::new();
    for (name, size, draw) in figures {
        let path = dir.join(name);
        // Drawn into memory, then written atomically (as `-o`): a failed write keeps the old figure.
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
            draw(&root, &data).map_err(|e| CliError::output(&path, format!("drawing failed: {e}")))?;
            root.present().map_err(|e| CliError::output(&path, e))?;
        }
        crate::write_atomic(&path, &svg)?;
        written.push(path);
    }
    Ok(written)
}

/// What the figures need, computed once.
struct PlotData<'a> {
    plan: &'a Plan,
    obstacles: &'a [Obstacle],
    /// End-effector position of every trajectory sample (core FK).
    ee: Vec<[f64; 3]>,
    /// Capsule centre segments `(a, b)` of the arm at every node, in execution order.
    arms: Vec<Vec<([f64; 3], [f64; 3])>>,
    /// The workspace box.
    bmin: [f64; 3],
    bmax: [f64; 3],
    /// Capsule radius of link 1 (for the caption).
    link_radius: f64,
}

impl<'a> PlotData<'a> {
    fn new(problem: &'a Problem, plan: &'a Plan) -> Self {
        let rad = |d: &[f64; 6]| d.map(f64::to_radians);
        let scene = problem.scene();
        let checker = problem.checker();
        let ee = plan.tool_path(problem.robot());
        let arms = plan
            .nodes
            .iter()
            .map(|n| {
                checker.capsules(&rad(&n.joints_deg)).iter().map(|c| (c.a.coords.into(), c.b.coords.into())).collect()
            })
            .collect();
        PlotData {
            plan,
            obstacles: &scene.obstacles,
            ee,
            arms,
            bmin: scene.workspace.min,
            bmax: scene.workspace.max,
            link_radius: scene.robot.link_radii()[0],
        }
    }
}

/// Fig. 6: the number of steps of every Phase-1 episode, and the length of the greedy roll-out.
fn learning(root: &Area, d: &PlotData) -> DrawResult {
    root.fill(&WHITE)?;
    let curve = &d.plan.learning_curve;
    let p1 = &d.plan.metrics.phase1;
    if curve.is_empty() {
        let (w, h) = root.dim_in_pixel();
        let style = TextStyle::from((FONT, 24).into_font()).pos(Pos::new(HPos::Center, VPos::Center));
        root.draw(&Text::new(
            format!("Phase 1 used {}: no learning curve", p1.search.as_str()),
            (w as i32 / 2, h as i32 / 2 - 20),
            style.clone(),
        ))?;
        root.draw(&Text::new(
            "(an exact search has no episodes; plan with --search dyna-q or q-learning for Fig. 6)",
            (w as i32 / 2, h as i32 / 2 + 20),
            TextStyle::from((FONT, 16).into_font()).pos(Pos::new(HPos::Center, VPos::Center)),
        ))?;
        return Ok(());
    }
    let n = curve.len();
    // Log scale: the first episodes wander for hundreds of steps, the learned path takes a few.
    let ymax = curve.iter().map(|e| e.steps).max().unwrap_or(1).max(2) as f64 * 1.3;
    let runs = if p1.runs > 1 { format!(", last of {} runs", p1.runs) } else { String::new() };
    let mut chart = ChartBuilder::on(root)
        .caption(format!("Phase 1 learning curve ({}{runs})", p1.search.as_str()), (FONT, 24))
        .margin(20)
        .margin_right(40)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(1f64..(n.max(2)) as f64, (0.8f64..ymax).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("episode")
        .y_desc("moves (steps), log scale")
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .axis_desc_style((FONT, 18))
        .label_style((FONT, 14))
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    let steps_style = ShapeStyle::from(&JOINT_COLOURS[0].mix(0.35)).stroke_width(1);
    chart
        .draw_series(LineSeries::new(
            curve.iter().enumerate().map(|(i, e)| ((i + 1) as f64, e.steps as f64)),
            steps_style,
        ))?
        .label("steps taken in the episode")
        .legend(line_legend(steps_style));
    // A centred moving mean over 1% of the episodes shows the trend under the noise.
    let win = (n / 100).max(1);
    let mut prefix = vec![0.0; n + 1];
    for (i, e) in curve.iter().enumerate() {
        prefix[i + 1] = prefix[i] + e.steps as f64;
    }
    let mean_style = ShapeStyle::from(&JOINT_COLOURS[0]).stroke_width(2);
    chart
        .draw_series(LineSeries::new(
            (0..n).map(|i| {
                let (a, b) = (i.saturating_sub(win / 2), (i + win / 2 + 1).min(n));
                ((i + 1) as f64, (prefix[b] - prefix[a]) / (b - a) as f64)
            }),
            mean_style,
        ))?
        .label(format!("mean over {win} episode(s)"))
        .legend(line_legend(mean_style));
    // The greedy length exists only once the roll-out reaches the goal: one line per stretch.
    let greedy_style = ShapeStyle::from(&JOINT_COLOURS[3]).stroke_width(2);
    let mut labelled = false;
    let mut run: Vec<(f64, f64)> = Vec::new();
    let mut stretches = Vec::new();
    for (i, e) in curve.iter().enumerate() {
        match e.greedy_steps {
            Some(g) => run.push(((i + 1) as f64, g as f64)),
            None if !run.is_empty() => stretches.push(std::mem::take(&mut run)),
            None => {}
        }
    }
    if !run.is_empty() {
        stretches.push(run);
    }
    for s in stretches {
        let series = chart.draw_series(LineSeries::new(s, greedy_style))?;
        if !labelled {
            series.label("moves of the greedy path (when it reaches the goal)").legend(line_legend(greedy_style));
            labelled = true;
        }
    }
    if let Some(c) = p1.converged_episode {
        let style = ShapeStyle::from(&BLACK.mix(0.6)).stroke_width(1);
        chart
            .draw_series(std::iter::once(PathElement::new(vec![(c as f64, 0.8), (c as f64, ymax)], style)))?
            .label(format!("converged at episode {c}"))
            .legend(line_legend(style));
    }
    legend(&mut chart, SeriesLabelPosition::UpperRight, 15)?;
    Ok(())
}

/// World (x, y, z) to plotters' 3D coordinates (X, Y, Z), whose Y is the vertical: Y = z up.
/// The cyclic order (X, Y, Z) = (y, z, x) keeps the frame right-handed (swapping only y and z
/// would show the mirror image of the scene).
fn w(p: [f64; 3]) -> (f64, f64, f64) {
    (p[1], p[2], p[0])
}

/// A cube (so spheres stay round) around the box and every point given, with a margin.
fn cube(d: &PlotData, extra: &[[f64; 3]]) -> ([f64; 3], f64) {
    let mut lo = d.bmin;
    let mut hi = d.bmax;
    for p in extra {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let c = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, (lo[2] + hi[2]) / 2.0];
    let half = (0..3).map(|a| (hi[a] - lo[a]) / 2.0).fold(0.5, f64::max) * 1.05;
    (c, half)
}

/// A 3D chart over the cube, z up, axes labelled in metres.
fn chart3d<'a, 'b>(
    root: &'a Area<'b>,
    caption: &str,
    c: [f64; 3],
    half: f64,
) -> Result<Chart3d<'a, 'b>, Box<dyn Error>> {
    root.fill(&WHITE)?;
    let r = |a: usize| (c[a] - half)..(c[a] + half);
    let mut chart =
        ChartBuilder::on(root).caption(caption, (FONT, 22)).margin(10).build_cartesian_3d(r(1), r(2), r(0))?;
    chart.with_projection(|mut pb| {
        pb.yaw = 0.6;
        pb.pitch = 0.35;
        pb.scale = 0.85;
        pb.into_matrix()
    });
    chart
        .configure_axes()
        .label_style((FONT, 13))
        .light_grid_style(BLACK.mix(0.06))
        .bold_grid_style(BLACK.mix(0.15))
        .max_light_lines(1)
        .draw()?;
    // Axis names beyond the tick labels, which plotters puts (at this yaw) on the front edges: world
    // y along X = y, Y = z_min, Z = x_max; world x along X = y_max, Y = z_min; z on the left upright.
    let font = TextStyle::from((FONT, 17).into_font()).pos(Pos::new(HPos::Center, VPos::Center));
    let (lo, hi) = ([c[0] - half, c[1] - half, c[2] - half], [c[0] + half, c[1] + half, c[2] + half]);
    let out = 0.32 * half;
    chart.draw_series([
        Text::new("y (m)", w([hi[0] + out, c[1], lo[2] - 0.1 * half]), font.clone()),
        Text::new("x (m)", w([c[0], hi[1] + out, lo[2] - 0.1 * half]), font.clone()),
        Text::new("z (m)", w([hi[0], lo[1], hi[2] + 0.12 * half]), font),
    ])?;
    Ok(chart)
}

/// Pixel radius of a sphere of radius `r` at `p` (the projection is orthographic and the cube keeps
/// the scale the same on every axis, so the projected lengths of the three axes give it).
fn pixel_radius(chart: &Chart3d, p: [f64; 3], r: f64) -> i32 {
    let spec = chart.as_coord_spec();
    let c = spec.translate(&w(p));
    let sq: f64 = (0..3)
        .map(|a| {
            let mut q = p;
            q[a] += r;
            let e = spec.translate(&w(q));
            ((e.0 - c.0) as f64).powi(2) + ((e.1 - c.1) as f64).powi(2)
        })
        .sum();
    ((sq / 2.0).sqrt().round() as i32).max(2)
}

/// Spheres as shaded discs, boxes (turned as they lie) and cylinders as wire frames, capsules as
/// shaded bands with round ends, each with its index (the `obstacle` of `rpp collide`).
fn draw_obstacles(chart: &mut Chart3d, obstacles: &[Obstacle], label: bool) -> DrawResult {
    let fill = OBSTACLE_COLOUR.mix(0.35).filled();
    let edge = ShapeStyle::from(&OBSTACLE_COLOUR).stroke_width(1);
    for (i, o) in obstacles.iter().enumerate() {
        let centre = match &o.shape {
            Shape::Sphere { center, radius } => {
                let p = [center.x, center.y, center.z];
                let px = pixel_radius(chart, p, *radius);
                chart.draw_series([Circle::new(w(p), px, fill), Circle::new(w(p), px, edge)])?;
                p
            }
            Shape::Box { center, half_extents: h, rotation } => {
                let c = [center.x, center.y, center.z];
                // Corners in the box's own frame, turned into the world: the box is drawn as it lies.
                let corner = |s: [f64; 3]| {
                    let v = rotation * Vector3::new(s[0] * h.x, s[1] * h.y, s[2] * h.z);
                    [c[0] + v.x, c[1] + v.y, c[2] + v.z]
                };
                let mut edges = Vec::new();
                for a in 0..3 {
                    for s1 in [-1.0, 1.0] {
                        for s2 in [-1.0, 1.0] {
                            let (b1, b2) = ((a + 1) % 3, (a + 2) % 3);
                            let mut p = [0.0; 3];
                            let mut q = [0.0; 3];
                            p[a] = -1.0;
                            q[a] = 1.0;
                            p[b1] = s1;
                            q[b1] = s1;
                            p[b2] = s2;
                            q[b2] = s2;
                            edges.push(PathElement::new(vec![w(corner(p)), w(corner(q))], edge.stroke_width(2)));
                        }
                    }
                }
                chart.draw_series(edges)?;
                c
            }
            Shape::Cylinder { center, radius, length, rotation } => {
                // The two end rings and four lines along the axis.
                let c = [center.x, center.y, center.z];
                let at = |angle: f64, z: f64| {
                    let v = rotation * Vector3::new(radius * angle.cos(), radius * angle.sin(), z);
                    [c[0] + v.x, c[1] + v.y, c[2] + v.z]
                };
                let n = 32;
                let angles: Vec<f64> = (0..=n).map(|k| std::f64::consts::TAU * k as f64 / n as f64).collect();
                let mut lines = Vec::new();
                for z in [-length / 2.0, length / 2.0] {
                    lines.push(PathElement::new(
                        angles.iter().map(|&t| w(at(t, z))).collect::<Vec<_>>(),
                        edge.stroke_width(2),
                    ));
                }
                for k in 0..4 {
                    let t = std::f64::consts::FRAC_PI_2 * k as f64;
                    lines.push(PathElement::new(
                        vec![w(at(t, -length / 2.0)), w(at(t, length / 2.0))],
                        edge.stroke_width(2),
                    ));
                }
                chart.draw_series(lines)?;
                c
            }
            Shape::Capsule { a, b, radius } => {
                // Its swept disc: a band as wide as the capsule along the axis, round ends.
                let (pa, pb) = ([a.x, a.y, a.z], [b.x, b.y, b.z]);
                let px = pixel_radius(chart, pa, *radius).max(pixel_radius(chart, pb, *radius));
                chart.draw_series([PathElement::new(
                    vec![w(pa), w(pb)],
                    OBSTACLE_COLOUR.mix(0.35).stroke_width(2 * px as u32),
                )])?;
                chart.draw_series([Circle::new(w(pa), px, fill), Circle::new(w(pb), px, fill)])?;
                chart.draw_series([PathElement::new(vec![w(pa), w(pb)], edge.stroke_width(2))])?;
                [(a.x + b.x) / 2.0, (a.y + b.y) / 2.0, (a.z + b.z) / 2.0]
            }
        };
        if label {
            chart.draw_series([Text::new(format!("{i}"), w(centre), (FONT, 11).into_font().color(&BLACK))])?;
        }
    }
    Ok(())
}

/// Start and target markers with their names, and the anchor of an end off the lattice (SPEC
/// §8.2) as a hollow square in the end's colour.
fn draw_ends(chart: &mut Chart3d, start: [f64; 3], target: [f64; 3], plan: &Plan) -> DrawResult {
    let anchors = [plan.header.start.anchor, plan.header.target.anchor];
    for ((p, name, colour), anchor) in
        [(start, "start", START_COLOUR), (target, "target", TARGET_COLOUR)].into_iter().zip(anchors)
    {
        chart.draw_series([EmptyElement::at(w(p))
            + Circle::new((0, 0), 7, colour.filled())
            + Text::new(name, (9, -16), (FONT, 16))])?;
        if let Some(a) = anchor {
            chart.draw_series([EmptyElement::at(w(a))
                + Rectangle::new([(-6, -6), (6, 6)], ShapeStyle::from(&colour).stroke_width(2))
                + Text::new("anchor", (9, 4), (FONT, 12))])?;
        }
    }
    Ok(())
}

/// A legend entry for a line style.
fn line_legend(style: ShapeStyle) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style)
}

/// A legend entry for a dot.
fn dot_legend(colour: RGBColor) -> impl Fn((i32, i32)) -> Circle<(i32, i32), i32> {
    move |(x, y)| Circle::new((x + 10, y), 5, colour.filled())
}

/// Fig. 7: the end-effector path (every trajectory sample through the core's FK) and the nodes,
/// among the obstacles, with its shadow on the floor of the box for depth.
fn path3d(root: &Area, d: &PlotData) -> DrawResult {
    let nodes: Vec<[f64; 3]> = d.plan.nodes.iter().map(|n| n.position).collect();
    let mut pts = nodes.clone();
    pts.extend(d.ee.iter().copied());
    let (c, half) = cube(d, &pts);
    let m = &d.plan.metrics;
    let caption =
        format!("End-effector path: {} nodes, {:.2} m, {} alternation(s)", m.nodes, m.path_length_m, m.alternations);
    let mut chart = chart3d(root, &caption, c, half)?;
    let floor = c[2] - half;
    let shadow = ShapeStyle::from(&BLACK.mix(0.25)).stroke_width(1);
    chart
        .draw_series(LineSeries::new(d.ee.iter().map(|p| w([p[0], p[1], floor])), shadow))?
        .label("shadow on the floor")
        .legend(line_legend(shadow));
    draw_obstacles(&mut chart, d.obstacles, true)?;
    let path_style = ShapeStyle::from(&JOINT_COLOURS[0]).stroke_width(3);
    chart
        .draw_series(LineSeries::new(d.ee.iter().map(|p| w(*p)), path_style))?
        .label("end-effector path (trajectory samples)")
        .legend(line_legend(path_style));
    chart
        .draw_series(nodes.iter().map(|p| Circle::new(w(*p), 4, BLACK.filled())))?
        .label("nodes (lattice points; off-lattice ends)")
        .legend(dot_legend(BLACK));
    chart
        .draw_series([Circle::new((0.0, 0.0, 0.0), 0, BLACK)])?
        .label("obstacles (index)")
        .legend(dot_legend(OBSTACLE_COLOUR));
    if let (Some(s), Some(t)) = (nodes.first(), nodes.last()) {
        draw_ends(&mut chart, *s, *t, d.plan)?;
    }
    legend(&mut chart, SeriesLabelPosition::UpperLeft, 14)?;
    Ok(())
}

/// Fig. 8: the six joint angles against the distance the end-effector has travelled, nodes marked.
fn joints(root: &Area, d: &PlotData) -> DrawResult {
    root.fill(&WHITE)?;
    let traj = &d.plan.trajectory;
    // Distance along the path (m); the sample index if the path has no length.
    let mut s = vec![0.0; traj.len()];
    for i in 1..traj.len() {
        let (a, b) = (d.ee[i - 1], d.ee[i]);
        s[i] = s[i - 1] + ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt();
    }
    let total = s.last().copied().unwrap_or(0.0);
    let (xs, xdesc) = if total > 1e-9 {
        (s, "distance travelled by the end-effector (m)")
    } else {
        ((0..traj.len()).map(|i| i as f64).collect(), "trajectory sample")
    };
    let xmax = xs.last().copied().unwrap_or(1.0).max(1e-9);
    let (lo, hi) = traj
        .iter()
        .flat_map(|t| t.joints_deg)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (-180.0, 180.0) };
    let pad = ((hi - lo) * 0.08).max(5.0);
    // Title on top, legend in a column on the right so it hides no line.
    let body = root.titled("Joint angles along the trajectory", (FONT, 24))?;
    let (w_px, _) = body.dim_in_pixel();
    let (plot_area, legend_area) = body.split_horizontally(w_px.saturating_sub(230));
    let mut chart = ChartBuilder::on(&plot_area)
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(0f64..xmax, (lo - pad)..(hi + pad))?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_desc(xdesc)
        .y_desc("joint angle (deg)")
        .axis_desc_style((FONT, 18))
        .label_style((FONT, 14))
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    // Node k is where segment k starts; the last node is the end of the trajectory.
    let mut node_x: Vec<f64> = Vec::new();
    for (i, t) in traj.iter().enumerate() {
        if i == 0 || t.segment != traj[i - 1].segment {
            node_x.push(xs[i]);
        }
    }
    if let Some(x) = xs.last() {
        node_x.push(*x);
    }
    let grid = ShapeStyle::from(&BLACK.mix(0.35)).stroke_width(1);
    let node_font = TextStyle::from((FONT, 13).into_font()).pos(Pos::new(HPos::Center, VPos::Top));
    for (k, x) in node_x.iter().enumerate() {
        chart.draw_series([PathElement::new(vec![(*x, lo - pad), (*x, hi + pad * 0.6)], grid)])?;
        chart.draw_series([Text::new(format!("{}", k + 1), (*x, hi + pad * 0.95), node_font.clone())])?;
    }
    let mut entries = Vec::new();
    for (j, colour) in JOINT_COLOURS.iter().enumerate() {
        let style = ShapeStyle::from(colour).stroke_width(2);
        chart.draw_series(LineSeries::new(xs.iter().zip(traj).map(|(x, t)| (*x, t.joints_deg[j])), style))?;
        entries.push((format!("joint {} (range {:.1}°)", j + 1, d.plan.metrics.joint_range_deg[j]), style));
    }
    entries.push(("node (number on top)".to_string(), grid));
    let font = TextStyle::from((FONT, 15).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    for (i, (label, style)) in entries.iter().enumerate() {
        let y = 40 + 26 * i as i32;
        legend_area.draw(&PathElement::new(vec![(8, y), (36, y)], *style))?;
        legend_area.draw(&Text::new(label.as_str(), (44, y), font.clone()))?;
    }
    Ok(())
}

/// Fig. 9: the arm at every node (capsule centre segments, blue at the start to red at the target),
/// the end-effector path and the obstacles.
fn arm(root: &Area, d: &PlotData) -> DrawResult {
    let mut pts: Vec<[f64; 3]> = d.arms.iter().flatten().flat_map(|(a, b)| [*a, *b]).collect();
    pts.push([0.0; 3]);
    let (c, half) = cube(d, &pts);
    let caption = format!(
        "The arm at each of the {} nodes (capsule centre lines; radius {} m not drawn)",
        d.arms.len(),
        d.link_radius
    );
    let mut chart = chart3d(root, &caption, c, half)?;
    draw_obstacles(&mut chart, d.obstacles, false)?;
    let path_style = ShapeStyle::from(&BLACK.mix(0.5)).stroke_width(1);
    chart
        .draw_series(LineSeries::new(d.ee.iter().map(|p| w(*p)), path_style))?
        .label("end-effector path")
        .legend(line_legend(path_style));
    let n = d.arms.len();
    for (k, segs) in d.arms.iter().enumerate() {
        // Hue from blue (start, 0.66) to red (target, 0).
        let t = if n > 1 { k as f64 / (n - 1) as f64 } else { 0.0 };
        let colour = HSLColor(0.66 * (1.0 - t), 0.85, 0.45);
        let style = ShapeStyle::from(&colour).stroke_width(3);
        let series = chart.draw_series(
            segs.iter()
                .map(|(a, b)| PathElement::new(vec![w(*a), w(*b)], style))
                .chain(segs.iter().map(|(a, _)| PathElement::new(vec![w(*a), w(*a)], style))),
        )?;
        let label = if k == 0 {
            Some("arm at node 1 (start)".to_string())
        } else if k + 1 == n {
            Some(format!("arm at node {n} (target)"))
        } else if k == n / 2 && n > 2 {
            Some(format!("nodes 2-{}: hue from blue to red", n - 1))
        } else {
            None
        };
        if let Some(label) = label {
            series.label(label).legend(line_legend(style));
        }
        // Joint points: where consecutive segments meet.
        chart.draw_series(segs.iter().map(|(a, _)| Circle::new(w(*a), 2, colour.filled())))?;
    }
    chart.draw_series([EmptyElement::at(w([0.0; 3]))
        + Rectangle::new([(-6, -6), (6, 6)], BLACK.filled())
        + Text::new("base", (8, 4), (FONT, 14))])?;
    if let (Some(s), Some(t)) = (d.plan.nodes.first(), d.plan.nodes.last()) {
        draw_ends(&mut chart, s.position, t.position, d.plan)?;
    }
    legend(&mut chart, SeriesLabelPosition::UpperLeft, 14)?;
    Ok(())
}
