//! Experiment figures drawn with plotters (SVG; PNG through [`crate::render::write_image`]).
//!
//! Entry points: [`feasibility_map`] (paper Fig. 6: base positions coloured by outcome, one
//! panel per planner, the object and the nominal base marked; cells of the share solved
//! above [`crate::experiment::MAX_DOTS`] placements) and [`time_histogram`] (the
//! distribution of planning times per planner), both from an experiment's
//! [`Tally`], and with `sim` [`sim_trace`] (a simulation's
//! object against its plan). Text uses a system sans-serif font, found
//! once through fontdb; without one the figures are refused with a clear error.

use std::sync::OnceLock;

use plotters::prelude::*;

use crate::error::{Error, Result};
use crate::experiment::{CELLS, Outcome, PlannerTally, Tally};
use crate::math::Real;
use crate::planning::PlannerKind;
use crate::problem::Problem;

const FONT: &str = "sans-serif";

fn ensure_font() -> Result<()> {
    static FONT_OK: OnceLock<std::result::Result<(), String>> = OnceLock::new();
    FONT_OK
        .get_or_init(|| {
            let mut db = resvg::usvg::fontdb::Database::new();
            db.load_system_fonts();
            let q = resvg::usvg::fontdb::Query {
                families: &[resvg::usvg::fontdb::Family::SansSerif],
                ..Default::default()
            };
            let id = db
                .query(&q)
                .or_else(|| db.faces().next().map(|f| f.id))
                .ok_or("no system font found for the figures' text")?;
            let data = db
                .with_face_data(id, |d, _| d.to_vec())
                .ok_or("the system font could not be read")?;
            let bytes: &'static [u8] = Box::leak(data.into_boxed_slice());
            plotters::style::register_font(FONT, FontStyle::Normal, bytes)
                .map_err(|_| "the system font is not a usable TrueType font".to_string())
        })
        .clone()
        .map_err(|m| Error::Invalid {
            what: "figure".into(),
            message: m,
        })
}

fn draw_err<E: std::fmt::Debug>(e: E) -> Error {
    Error::Invalid {
        what: "figure".into(),
        message: format!("{e:?}"),
    }
}

/// Outcome colours: solved, failed, base inside something.
const SOLVED: RGBColor = RGBColor(30, 140, 60);
const FAILED: RGBColor = RGBColor(210, 70, 60);
const BLOCKED: RGBColor = RGBColor(160, 160, 160);
const OBSTACLE: RGBColor = RGBColor(60, 60, 60);
const OBJECT_START: RGBColor = RGBColor(150, 90, 30);
const OBJECT_GOAL: RGBColor = RGBColor(230, 150, 40);

/// A shape seen from above: the outline (convex, counter-clockwise) of its link-frame
/// bounding box's corners placed at `pose` and dropped onto the floor.
fn footprint(pose: &crate::math::Pose, c: &crate::geometry::Collider) -> Vec<(Real, Real)> {
    let (lo, hi) = (c.local_aabb.mins, c.local_aabb.maxs);
    let mut pts: Vec<(Real, Real)> = (0..8)
        .map(|k| {
            let p = nalgebra::Point3::new(
                if k & 1 == 0 { lo.x } else { hi.x },
                if k & 2 == 0 { lo.y } else { hi.y },
                if k & 4 == 0 { lo.z } else { hi.z },
            );
            let w = pose * p;
            (w.x, w.y)
        })
        .collect();
    convex_hull_2d(&mut pts)
}

/// The convex hull of a few points, counter-clockwise (Andrew's monotone chain).
fn convex_hull_2d(pts: &mut [(Real, Real)]) -> Vec<(Real, Real)> {
    pts.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    let cross = |o: (Real, Real), a: (Real, Real), b: (Real, Real)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut hull: Vec<(Real, Real)> = Vec::with_capacity(2 * pts.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &(Real, Real)>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// Paper Fig. 6: one panel per planner, each placement a dot at its (x, y) coloured by the
/// outcome (a tick shows the yaw), the handle's path (start to goal) and the nominal base.
/// Above [`crate::experiment::MAX_DOTS`] placements per planner the panel shows the tally's grid of cells
/// instead, each coloured by the share of its placements (over every yaw) solved, so
/// that the figure's size does not grow with the experiment.
pub fn feasibility_map(problem: &Problem, tally: &Tally) -> Result<String> {
    ensure_font()?;
    let planners = &tally.planners;
    let (mut x0, mut x1, mut y0, mut y1) = (Real::MAX, Real::MIN, Real::MAX, Real::MIN);
    let mut grow = |x: Real, y: Real| {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    };
    for p in tally.per.values() {
        for d in &p.dots {
            grow(d.x, d.y);
        }
    }
    if tally.per.values().any(|p| p.records > p.dots.len()) {
        let e = tally.extent;
        grow(e[0], e[2]);
        grow(e[1], e[3]);
    }
    let mut kin = problem.object.data();
    // The handle's trace: 20 steps along the path, every waypoint included.
    let path = problem.path();
    let handle: Vec<(Real, Real)> = path
        .sampled((path.length() / 20.0).max(1e-6))
        .iter()
        .map(|rho| {
            let p = problem.object.task_frame(rho, &mut kin).translation.vector;
            (p.x, p.y)
        })
        .collect();
    for &(x, y) in &handle {
        grow(x, y);
    }
    let b = problem.base_pose.translation.vector;
    grow(b.x, b.y);
    // Seen from above: the obstacles, and the object at its start and its goal.
    let obstacles: Vec<Vec<(Real, Real)>> = problem
        .world
        .obstacles
        .iter()
        .flat_map(|o| o.colliders.iter().map(move |c| footprint(&o.pose, c)))
        .collect();
    let object_at = |rho: &[Real]| -> Vec<Vec<(Real, Real)>> {
        let mut d = problem.object.data();
        problem.object.forward(rho, &mut d);
        problem
            .object
            .tree
            .links
            .iter()
            .enumerate()
            .flat_map(|(l, link)| {
                let pose = d.poses[l];
                link.colliders.iter().map(move |c| footprint(&pose, c))
            })
            .collect()
    };
    let (at_start, at_goal) = (object_at(&problem.start), object_at(&problem.goal));
    for &(x, y) in obstacles.iter().chain(&at_start).chain(&at_goal).flatten() {
        grow(x, y);
    }
    // The caption names only the colours that appear.
    let shown = |o: Outcome| {
        tally.per.values().any(|p| {
            p.dots.iter().any(|d| d.outcome == o)
                || p.cells.iter().any(|c| match o {
                    Outcome::Blocked => c[0] > 0 && c[1] + c[2] == 0,
                    Outcome::Failed => c[1] > 0,
                    Outcome::Solved => c[2] > 0,
                })
        })
    };
    let legend: Vec<&str> = [
        (Outcome::Solved, "green solved"),
        (Outcome::Failed, "red failed"),
        (Outcome::Blocked, "grey blocked"),
    ]
    .iter()
    .filter(|(o, _)| shown(*o))
    .map(|(_, s)| *s)
    .collect();
    // Square cells, a margin around everything.
    let span = (x1 - x0).max(y1 - y0).max(0.2) * 1.1;
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let (xr, yr) = (
        cx - span / 2.0..cx + span / 2.0,
        cy - span / 2.0..cy + span / 2.0,
    );
    let panel = 460u32;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (panel * planners.len() as u32, panel + 40))
            .into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let (title, body) = root.split_vertically(40);
        title
            .titled(
                &if legend.is_empty() {
                    format!("{}: feasible base placements (none tried)", problem.name)
                } else {
                    format!(
                        "{}: feasible base placements ({}), seen from above",
                        problem.name,
                        legend.join(", ")
                    )
                },
                (FONT, 16),
            )
            .map_err(draw_err)?;
        let areas = body.split_evenly((1, planners.len()));
        let empty = PlannerTally::default();
        for (area, kind) in areas.iter().zip(planners) {
            let mine = tally.per.get(kind).unwrap_or(&empty);
            let ok = mine.solved_seconds.len();
            let cells = mine.records > mine.dots.len();
            let caption = if cells {
                format!("{kind}: {ok} of {} (share solved per cell)", mine.records)
            } else {
                format!("{kind}: {ok} of {}", mine.records)
            };
            let mut chart = ChartBuilder::on(area)
                .caption(caption, (FONT, 15))
                .margin(8)
                .x_label_area_size(30)
                .y_label_area_size(40)
                .build_cartesian_2d(xr.clone(), yr.clone())
                .map_err(draw_err)?;
            chart
                .configure_mesh()
                .x_desc("x (m)")
                .y_desc("y (m)")
                .label_style((FONT, 11))
                .light_line_style(WHITE.mix(0.0))
                .draw()
                .map_err(draw_err)?;
            if cells {
                let [ex0, ex1, ey0, ey1] = tally.extent;
                let (w, h) = ((ex1 - ex0) / CELLS as Real, (ey1 - ey0) / CELLS as Real);
                chart
                    .draw_series(mine.cells.iter().enumerate().filter_map(|(i, c)| {
                        let [blocked, failed, solved] = c.map(|n| n as Real);
                        if blocked + failed + solved == 0.0 {
                            return None;
                        }
                        let colour = if failed + solved == 0.0 {
                            BLOCKED
                        } else {
                            let s = solved / (failed + solved);
                            let mix =
                                |a: u8, b: u8| (a as Real + s * (b as Real - a as Real)) as u8;
                            RGBColor(
                                mix(FAILED.0, SOLVED.0),
                                mix(FAILED.1, SOLVED.1),
                                mix(FAILED.2, SOLVED.2),
                            )
                        };
                        let (ix, iy) = ((i % CELLS) as Real, (i / CELLS) as Real);
                        let (a, b) = (ex0 + ix * w, ey0 + iy * h);
                        Some(Rectangle::new([(a, b), (a + w, b + h)], colour.filled()))
                    }))
                    .map_err(draw_err)?;
            } else {
                let tick = span / 60.0;
                // Failures first, so that a position where some yaw succeeds shows green.
                let mut dots = mine.dots.clone();
                dots.sort_by_key(|d| (d.outcome == Outcome::Solved, d.trial));
                for d in &dots {
                    let c = match d.outcome {
                        Outcome::Solved => SOLVED,
                        Outcome::Blocked => BLOCKED,
                        Outcome::Failed => FAILED,
                    };
                    chart
                        .draw_series(std::iter::once(Circle::new((d.x, d.y), 3, c.filled())))
                        .map_err(draw_err)?;
                    chart
                        .draw_series(std::iter::once(PathElement::new(
                            vec![
                                (d.x, d.y),
                                (d.x + tick * d.yaw.cos(), d.y + tick * d.yaw.sin()),
                            ],
                            c.stroke_width(1),
                        )))
                        .map_err(draw_err)?;
                }
            }
            let mut outline = |shapes: &[Vec<(Real, Real)>], colour: RGBColor, label: &str| {
                let mut series = chart
                    .draw_series(shapes.iter().map(|s| {
                        let mut closed = s.clone();
                        closed.extend(s.first().copied());
                        PathElement::new(closed, colour.stroke_width(1))
                    }))
                    .map_err(draw_err)?;
                if !shapes.is_empty() {
                    series = series.label(label.to_string()).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 14, y)], colour.stroke_width(2))
                    });
                }
                let _ = series;
                Ok::<(), Error>(())
            };
            outline(&obstacles, OBSTACLE, "obstacles")?;
            outline(&at_start, OBJECT_START, "object at the start")?;
            outline(&at_goal, OBJECT_GOAL, "object at the goal")?;
            chart
                .draw_series(LineSeries::new(handle.clone(), BLUE.stroke_width(3)))
                .map_err(draw_err)?
                .label("handle path")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], BLUE.stroke_width(3)));
            chart
                .draw_series(std::iter::once(Cross::new(
                    (b.x, b.y),
                    6,
                    BLACK.stroke_width(2),
                )))
                .map_err(draw_err)?
                .label("nominal base")
                .legend(|(x, y)| Cross::new((x + 7, y), 5, BLACK.stroke_width(2)));
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::LowerLeft)
                .label_font((FONT, 11))
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK.mix(0.3))
                .draw()
                .map_err(draw_err)?;
        }
        root.present().map_err(draw_err)?;
    }
    Ok(svg)
}

/// The distribution of planning times per planner (log10 of ms), successes and failures.
pub fn time_histogram(tally: &Tally) -> Result<String> {
    ensure_font()?;
    let planners = &tally.planners;
    let lg = |s: Real| (s * 1e3).max(1e-3).log10();
    let times = |kind: PlannerKind, solved: bool| -> &[Real] {
        match tally.per.get(&kind) {
            Some(p) if solved => &p.solved_seconds,
            Some(p) => &p.failed_seconds,
            None => &[],
        }
    };
    let (lo, hi) = planners
        .iter()
        .flat_map(|&k| times(k, true).iter().chain(times(k, false)))
        .map(|&s| lg(s))
        .fold((Real::MAX, Real::MIN), |(a, b), v| (a.min(v), b.max(v)));
    let (lo, hi) = if lo > hi {
        (-1.0, 3.0)
    } else {
        (lo.floor(), hi.ceil().max(lo.floor() + 1.0))
    };
    let bins = 24usize;
    let w = (hi - lo) / bins as Real;
    let count = |kind: PlannerKind, solved: bool| -> Vec<usize> {
        let mut c = vec![0; bins];
        for &s in times(kind, solved) {
            let k = (((lg(s) - lo) / w) as usize).min(bins - 1);
            c[k] += 1;
        }
        c
    };
    let top = planners
        .iter()
        .flat_map(|&k| [count(k, true), count(k, false)])
        .flatten()
        .max()
        .unwrap_or(1)
        .max(1);
    let panel = 420u32;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (panel * planners.len() as u32, 320))
            .into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        for (area, &kind) in root.split_evenly((1, planners.len())).iter().zip(planners) {
            let mut chart = ChartBuilder::on(area)
                .caption(format!("{kind}: planning time"), (FONT, 15))
                .margin(8)
                .x_label_area_size(34)
                .y_label_area_size(40)
                .build_cartesian_2d(lo..hi, 0usize..top + 1)
                .map_err(draw_err)?;
            chart
                .configure_mesh()
                .x_desc("log10 time (ms)")
                .y_desc("placements")
                .label_style((FONT, 11))
                .draw()
                .map_err(draw_err)?;
            for (solved, c) in [(true, SOLVED), (false, FAILED)] {
                let counts = count(kind, solved);
                chart
                    .draw_series(counts.iter().enumerate().filter(|(_, n)| **n > 0).map(
                        |(i, n)| {
                            let x = lo + w * i as Real;
                            let (a, b) = if solved {
                                (x, x + w / 2.0)
                            } else {
                                (x + w / 2.0, x + w)
                            };
                            Rectangle::new([(a, 0), (b, *n)], c.mix(0.8).filled())
                        },
                    ))
                    .map_err(draw_err)?
                    .label(if solved { "solved" } else { "failed" })
                    .legend(move |(x, y)| {
                        Rectangle::new([(x, y - 4), (x + 10, y + 4)], c.filled())
                    });
            }
            chart
                .configure_series_labels()
                .label_font((FONT, 11))
                .background_style(WHITE.mix(0.8))
                .draw()
                .map_err(draw_err)?;
        }
        root.present().map_err(draw_err)?;
    }
    Ok(svg)
}

/// A simulation's object trace: each task joint's simulated value against the plan's over
/// time, and the hand–object force below (SVG).
#[cfg(feature = "sim")]
pub fn sim_trace(
    o: &crate::sim::SimOutcome,
    object: &crate::object::ArticulatedObject,
) -> Result<String> {
    ensure_font()?;
    let object_joints = object.tree.joint_names();
    let prismatic =
        |j: &crate::model::ActiveJoint| matches!(j.kind, crate::model::JointKind::Prismatic);
    let unit = if object.tree.active.iter().all(prismatic) {
        "object joint (m)"
    } else if object.tree.active.iter().any(prismatic) {
        "object joints (rad, m)"
    } else {
        "object joint (rad)"
    };
    let tr = &o.trace;
    let t_end = tr.t.last().copied().unwrap_or(1.0).max(1e-3);
    let (lo, hi) = tr
        .rho
        .iter()
        .chain(&tr.rho_plan)
        .flatten()
        .fold((Real::MAX, Real::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    let (lo, hi) = if lo > hi { (0.0, 1.0) } else { (lo, hi) };
    let pad = 0.05 * (hi - lo).max(1e-3);
    let fmax = tr.force.iter().copied().fold(0.0, Real::max).max(1.0);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (720, 480)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let (top, bottom) = root.split_vertically(320);
        let mut chart = ChartBuilder::on(&top)
            .caption(
                format!(
                    "object: simulated vs planned — {}",
                    if o.success {
                        "reaches the goal"
                    } else {
                        "FAILS"
                    }
                ),
                (FONT, 15),
            )
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))
            .map_err(draw_err)?;
        chart
            .configure_mesh()
            .x_desc("t (s)")
            .y_desc(unit)
            .label_style((FONT, 11))
            .draw()
            .map_err(draw_err)?;
        for (j, name) in object_joints.iter().enumerate() {
            chart
                .draw_series(LineSeries::new(
                    tr.t.iter().zip(&tr.rho_plan).map(|(&t, r)| (t, r[j])),
                    BLACK.stroke_width(1),
                ))
                .map_err(draw_err)?
                .label(format!("{name}: plan"))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], BLACK));
            chart
                .draw_series(LineSeries::new(
                    tr.t.iter().zip(&tr.rho).map(|(&t, r)| (t, r[j])),
                    SOLVED.stroke_width(2),
                ))
                .map_err(draw_err)?
                .label(format!("{name}: simulated"))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], SOLVED));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .label_font((FONT, 11))
            .background_style(WHITE.mix(0.8))
            .draw()
            .map_err(draw_err)?;
        let mut f = ChartBuilder::on(&bottom)
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..t_end, 0.0..fmax * 1.05)
            .map_err(draw_err)?;
        f.configure_mesh()
            .x_desc("t (s)")
            .y_desc("hand force (N)")
            .label_style((FONT, 11))
            .draw()
            .map_err(draw_err)?;
        f.draw_series(LineSeries::new(
            tr.t.iter().zip(&tr.force).map(|(&t, &v)| (t, v)),
            FAILED.stroke_width(1),
        ))
        .map_err(draw_err)?;
        root.present().map_err(draw_err)?;
    }
    Ok(svg)
}
