//! Orthographic pictures of a scene's collision geometry.
//!
//! Entry points: [`scene_picture`] (a problem at (q, rho), optionally with the hand alone at
//! a grasp), [`grasp_picture`] (a grasp set around the handle), [`task_picture`] (a whole
//! task, one panel per stage), [`render_panels`] (panels in a grid), [`render_svg`] /
//! [`render_svg_with`] (SVG text from layers and markers), [`write_image`] (`.svg`, or
//! `.png` rasterized by resvg; written atomically), [`View`], [`Layer`]. Each shape is
//! projected to the view plane and drawn as the convex outline of its projection, far to
//! near. Built with the `render` feature (default on).

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::{Point3, Vector3};

use crate::collision::{Group, PlacedShape};
use crate::error::{Error, Result};
use crate::geometry::ShapeKind;
use crate::math::{Pose, Real};

/// A view direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum View {
    /// Looking along +y: x to the right, z up.
    Front,
    /// Looking along −x: y to the right, z up.
    Side,
    /// Looking down −z: x to the right, y up.
    Top,
}

impl View {
    pub fn name(self) -> &'static str {
        match self {
            View::Front => "front (looking +y)",
            View::Side => "side (looking -x)",
            View::Top => "top (looking -z)",
        }
    }

    /// Parses `front`, `side`, `top`, or `all`.
    pub fn parse_list(s: &str) -> Result<Vec<View>> {
        match s {
            "front" => Ok(vec![View::Front]),
            "side" => Ok(vec![View::Side]),
            "top" => Ok(vec![View::Top]),
            "all" => Ok(vec![View::Front, View::Side, View::Top]),
            other => Err(Error::Invalid {
                what: "view".into(),
                message: format!("`{other}` is not one of front, side, top, all"),
            }),
        }
    }

    /// (right, up, towards the viewer).
    fn axes(self) -> (Vector3<Real>, Vector3<Real>, Vector3<Real>) {
        match self {
            View::Front => (Vector3::x(), Vector3::z(), -Vector3::y()),
            View::Side => (Vector3::y(), Vector3::z(), Vector3::x()),
            View::Top => (Vector3::x(), Vector3::y(), Vector3::z()),
        }
    }
}

/// One thing to draw: a shape with a style.
#[derive(Debug, Clone)]
pub struct Layer<'a> {
    pub shape: PlacedShape<'a>,
    pub fill: &'static str,
    pub stroke: &'static str,
    pub opacity: Real,
    /// The hand drawn alone at a grasp (not part of the placed robot).
    pub ghost: bool,
}

/// Colours by group (and the hand and handle, which matter most here).
pub fn style(group: Group, is_hand: bool, is_handle: bool) -> (&'static str, &'static str) {
    match (group, is_hand, is_handle) {
        (Group::Robot, true, _) => ("#f0a04b", "#8a5311"),
        (Group::Robot, false, _) => ("#aab4bf", "#4a5561"),
        (Group::Object, _, true) => ("#d9534f", "#7a1f1c"),
        (Group::Object, _, false) => ("#d8b48a", "#7a5a35"),
        (Group::Environment, _, _) => ("#9cc7e6", "#3b6f94"),
    }
}

fn outline_points(
    kind: &ShapeKind,
    pose: &Pose,
    right: &Vector3<Real>,
    up: &Vector3<Real>,
) -> Vec<Point3<Real>> {
    let circle = |c: Point3<Real>,
                  r: Real,
                  a: Vector3<Real>,
                  b: Vector3<Real>,
                  out: &mut Vec<Point3<Real>>| {
        for k in 0..32 {
            let t = k as Real / 32.0 * std::f64::consts::TAU;
            out.push(c + (a * t.cos() + b * t.sin()) * r);
        }
    };
    let mut pts = Vec::new();
    match kind {
        ShapeKind::Box { half_extents: h } => {
            for sx in [-1.0, 1.0] {
                for sy in [-1.0, 1.0] {
                    for sz in [-1.0, 1.0] {
                        pts.push(pose * Point3::new(sx * h[0], sy * h[1], sz * h[2]));
                    }
                }
            }
        }
        ShapeKind::Cylinder { radius, length } => {
            let (a, b) = (pose.rotation * Vector3::x(), pose.rotation * Vector3::y());
            for s in [-0.5, 0.5] {
                circle(
                    pose * Point3::new(0.0, 0.0, s * length),
                    *radius,
                    a,
                    b,
                    &mut pts,
                );
            }
        }
        ShapeKind::Capsule { radius, length } => {
            for s in [-0.5, 0.5] {
                circle(
                    pose * Point3::new(0.0, 0.0, s * length),
                    *radius,
                    *right,
                    *up,
                    &mut pts,
                );
            }
        }
        ShapeKind::Sphere { radius } => {
            circle(pose * Point3::origin(), *radius, *right, *up, &mut pts)
        }
        ShapeKind::Convex { vertices, .. } | ShapeKind::Trimesh { vertices, .. } => {
            pts.extend(vertices.iter().map(|v| pose * Point3::from(*v)));
        }
    }
    pts
}

/// Andrew's monotone chain on 2-D points.
fn hull_2d(mut p: Vec<[Real; 2]>) -> Vec<[Real; 2]> {
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: [Real; 2], a: [Real; 2], b: [Real; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut h: Vec<[Real; 2]> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = h.len();
        let iter: Box<dyn Iterator<Item = &[Real; 2]>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in iter {
            while h.len() >= start + 2 && cross(h[h.len() - 2], h[h.len() - 1], q) <= 0.0 {
                h.pop();
            }
            h.push(q);
        }
        h.pop();
    }
    h
}

/// A point drawn as a small disc (e.g. a grasp's palm position).
#[derive(Debug, Clone)]
pub struct Marker {
    pub point: nalgebra::Point3<Real>,
    pub fill: &'static str,
    /// Radius in pixels.
    pub radius: Real,
}

/// An SVG picture of the layers in the given views, side by side, with a common scale.
pub fn render_svg(layers: &[Layer<'_>], views: &[View], title: &str) -> String {
    render_svg_with(layers, &[], views, title, None)
}

/// As [`render_svg`], with markers and an optional focus (centre, half size in m) that fixes
/// the region shown instead of fitting every layer.
pub fn render_svg_with(
    layers: &[Layer<'_>],
    markers: &[Marker],
    views: &[View],
    title: &str,
    focus: Option<(nalgebra::Point3<Real>, Real)>,
) -> String {
    let panels: Vec<Panel<'_, '_>> = views
        .iter()
        .map(|&view| Panel {
            layers,
            view,
            caption: view.name().to_string(),
        })
        .collect();
    render_panels(&panels, markers, title, focus, panels.len())
}

/// One panel of [`render_panels`]: layers seen in a view, with a caption.
pub struct Panel<'p, 'a> {
    pub layers: &'p [Layer<'a>],
    pub view: View,
    pub caption: String,
}

/// Panels in a grid of `columns`, with a common scale (fitting every panel, or the
/// `focus`: centre and half size in m), the markers drawn in every panel.
pub fn render_panels(
    panels: &[Panel<'_, '_>],
    markers: &[Marker],
    title: &str,
    focus: Option<(nalgebra::Point3<Real>, Real)>,
    columns: usize,
) -> String {
    const PANEL: Real = 520.0;
    const PAD: Real = 30.0;
    let columns = columns.clamp(1, panels.len().max(1));
    let rows = panels.len().div_ceil(columns).max(1);
    // Project every panel's layers in its view.
    let mut projected: Vec<Vec<(Real, Vec<[Real; 2]>)>> = Vec::new();
    let mut extent: Real = 1e-3;
    let mut boxes = Vec::new();
    for panel in panels {
        let (v, layers) = (panel.view, panel.layers);
        let (right, up, toward) = v.axes();
        let mut polys = Vec::new();
        let (mut lo, mut hi) = ([Real::INFINITY; 2], [Real::NEG_INFINITY; 2]);
        for layer in layers {
            let pts = outline_points(layer.shape.kind, &layer.shape.pose, &right, &up);
            let depth = layer.shape.pose.translation.vector.dot(&toward);
            let p2: Vec<[Real; 2]> = pts
                .iter()
                .map(|p| [p.coords.dot(&right), p.coords.dot(&up)])
                .collect();
            for q in &p2 {
                for k in 0..2 {
                    lo[k] = lo[k].min(q[k]);
                    hi[k] = hi[k].max(q[k]);
                }
            }
            polys.push((depth, hull_2d(p2)));
        }
        if let Some((c, half)) = focus {
            let cc = [c.coords.dot(&right), c.coords.dot(&up)];
            lo = [cc[0] - half, cc[1] - half];
            hi = [cc[0] + half, cc[1] + half];
        }
        if lo[0].is_finite() {
            extent = extent.max(hi[0] - lo[0]).max(hi[1] - lo[1]);
        }
        boxes.push((lo, hi));
        projected.push(polys);
    }
    let scale = (PANEL - 2.0 * PAD) / extent;
    let width = PANEL * columns as Real;
    let height = (PANEL + 30.0) * rows as Real;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="DejaVu Sans, sans-serif">"#
    );
    let _ = writeln!(s, r##"<rect width="100%" height="100%" fill="#ffffff"/>"##);
    let _ = writeln!(
        s,
        r##"<text x="10" y="20" font-size="15" fill="#222">{}</text>"##,
        xml_escape(title)
    );
    for (i, (panel, polys)) in panels.iter().zip(&projected).enumerate() {
        let (v, layers) = (&panel.view, panel.layers);
        let (lo, hi) = boxes[i];
        let ox = (i % columns) as Real * PANEL;
        let oy = (i / columns) as Real * (PANEL + 30.0);
        let cx = (lo[0] + hi[0]) / 2.0;
        let cy = (lo[1] + hi[1]) / 2.0;
        let tx = |x: Real| ox + PANEL / 2.0 + (x - cx) * scale;
        let ty = |y: Real| oy + 30.0 + PANEL / 2.0 - (y - cy) * scale;
        // Everything drawn in a panel is clipped to it (a focused view cuts large objects).
        let _ = writeln!(
            s,
            r##"<clipPath id="panel{i}"><rect x="{}" y="{}" width="{}" height="{}"/></clipPath><g clip-path="url(#panel{i})">"##,
            ox + 2.0,
            oy + 30.0,
            PANEL - 4.0,
            PANEL - 4.0
        );
        let _ = writeln!(
            s,
            r##"<text x="{}" y="{}" font-size="13" fill="#555">{}</text>"##,
            ox + 10.0,
            oy + 48.0,
            xml_escape(&panel.caption)
        );
        let mut order: Vec<usize> = (0..polys.len()).collect();
        order.sort_by(|&a, &b| polys[a].0.total_cmp(&polys[b].0));
        for k in order {
            let (_, poly) = &polys[k];
            if poly.len() < 2 {
                continue;
            }
            let l = &layers[k];
            let pts: Vec<String> = poly
                .iter()
                .map(|p| format!("{:.1},{:.1}", tx(p[0]), ty(p[1])))
                .collect();
            let _ = writeln!(
                s,
                r#"<polygon points="{}" fill="{}" fill-opacity="{:.2}" stroke="{}" stroke-width="0.8"/>"#,
                pts.join(" "),
                l.fill,
                l.opacity,
                l.stroke
            );
        }
        let (right, up, toward) = v.axes();
        let mut order_m: Vec<usize> = (0..markers.len()).collect();
        order_m.sort_by(|&a, &b| {
            markers[a]
                .point
                .coords
                .dot(&toward)
                .total_cmp(&markers[b].point.coords.dot(&toward))
        });
        for k in order_m {
            let m = &markers[k];
            let (x, y) = (tx(m.point.coords.dot(&right)), ty(m.point.coords.dot(&up)));
            let _ = writeln!(
                s,
                r##"<circle cx="{x:.1}" cy="{y:.1}" r="{:.1}" fill="{}" fill-opacity="0.85" stroke="#222" stroke-width="0.3"/>"##,
                m.radius, m.fill
            );
        }
        s.push_str("</g>\n");
        let _ = writeln!(
            s,
            r##"<rect x="{}" y="{}" width="{}" height="{}" fill="none" stroke="#ddd"/>"##,
            ox + 2.0,
            oy + 30.0,
            PANEL - 4.0,
            PANEL - 4.0
        );
        // Scale bar: the largest of 1, 0.5, 0.2, 0.1, 0.05, 0.02 m under a third of the panel.
        let bar = [1.0, 0.5, 0.2, 0.1, 0.05, 0.02, 0.01]
            .into_iter()
            .find(|b| b * scale < PANEL / 3.0)
            .unwrap_or(0.01);
        let (bx, by) = (ox + 15.0, oy + PANEL + 15.0);
        let _ = writeln!(
            s,
            r##"<line x1="{bx}" y1="{by}" x2="{}" y2="{by}" stroke="#222" stroke-width="2"/>"##,
            bx + bar * scale
        );
        let _ = writeln!(
            s,
            r##"<text x="{}" y="{}" font-size="12" fill="#222">{} m</text>"##,
            bx + bar * scale + 6.0,
            by + 4.0,
            bar
        );
    }
    s.push_str("</svg>\n");
    s
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Writes SVG text to `path`: as is for `.svg`, rasterized for `.png`.
pub fn write_image(svg: &str, path: &Path) -> Result<()> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("svg") => crate::io::write_atomic(path, svg.as_bytes()),
        Some("png") => {
            let mut opt = resvg::usvg::Options::default();
            let db = opt.fontdb_mut();
            db.load_system_fonts();
            // The generic "sans-serif" maps to Arial, often absent: map it to a sans face
            // that is installed.
            let family = db
                .faces()
                .flat_map(|f| f.families.iter().map(|(n, _)| n.clone()))
                .find(|n| n.contains("Sans") && !n.contains("Mono"))
                .or_else(|| {
                    db.faces()
                        .next()
                        .and_then(|f| f.families.first().map(|x| x.0.clone()))
                });
            if let Some(f) = family {
                db.set_sans_serif_family(f);
            }
            let tree = resvg::usvg::Tree::from_str(svg, &opt).map_err(|e| Error::Invalid {
                what: "svg".into(),
                message: e.to_string(),
            })?;
            let size = tree.size().to_int_size();
            let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height())
                .ok_or_else(|| Error::Invalid {
                    what: "image".into(),
                    message: "empty picture".into(),
                })?;
            resvg::render(
                &tree,
                resvg::tiny_skia::Transform::default(),
                &mut pixmap.as_mut(),
            );
            let png = pixmap.encode_png().map_err(|e| Error::Invalid {
                what: "png".into(),
                message: e.to_string(),
            })?;
            crate::io::write_atomic(path, &png)
        }
        _ => Err(Error::Invalid {
            what: format!("image file {}", path.display()),
            message: "the name must end in .svg or .png".into(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_of_square_with_interior_point() {
        let h = hull_2d(vec![
            [0.0, 0.0],
            [1.0, 0.0],
            [1.0, 1.0],
            [0.0, 1.0],
            [0.5, 0.5],
        ]);
        assert_eq!(h.len(), 4);
        assert!(!h.contains(&[0.5, 0.5]));
    }
}

/// Layers for a whole scene placed in `data` (see [`crate::collision::CollisionWorld::place`]),
/// plus, when `ghost_tip` is given, the hand alone with its tip frame at that pose (drawn
/// translucent): how a seed grasp or a grasp set is looked at.
pub fn scene_layers<'a>(
    world: &'a crate::collision::CollisionWorld,
    data: &crate::collision::CollisionData,
    ghost_tip: Option<&Pose>,
) -> Vec<Layer<'a>> {
    let hand_names: Vec<&str> = world
        .robot
        .hand
        .iter()
        .map(|&l| world.robot.tree.links[l].name.as_str())
        .collect();
    let handle = world.object.tree.links[world.object.handle].name.as_str();
    let mut out: Vec<Layer<'a>> = world
        .placed_shapes(data)
        .into_iter()
        .map(|shape| {
            let is_hand = shape.group == Group::Robot && hand_names.contains(&shape.owner.as_str());
            let is_handle = shape.group == Group::Object && shape.owner == handle;
            let (fill, stroke) = style(shape.group, is_hand, is_handle);
            let opacity = if shape.group == Group::Environment {
                0.45
            } else {
                0.8
            };
            Layer {
                shape,
                fill,
                stroke,
                opacity,
                ghost: false,
            }
        })
        .collect();
    if let Some(tip) = ghost_tip {
        for (h, &l) in world.robot.hand.iter().enumerate() {
            let pose = tip * world.robot.hand_offsets[h];
            for c in &world.robot.tree.links[l].colliders {
                out.push(Layer {
                    shape: PlacedShape {
                        group: Group::Robot,
                        owner: world.robot.tree.links[l].name.clone(),
                        kind: &c.spec.kind,
                        pose: pose * c.spec.origin,
                    },
                    fill: "#2e86de",
                    stroke: "#1b4f8a",
                    opacity: 0.55,
                    ghost: true,
                });
            }
        }
    }
    out
}

/// What [`scene_picture`] draws.
#[derive(Debug, Clone)]
pub struct PictureOptions {
    pub views: Vec<View>,
    /// Also draw the hand alone at this grasp (tip frame in the handle frame; translucent
    /// blue), e.g. the seed grasp.
    pub ghost: Option<crate::math::Pose>,
    /// Draw only the object and the seed-grasp hand.
    pub hand_only: bool,
}

impl Default for PictureOptions {
    fn default() -> Self {
        PictureOptions {
            views: vec![View::Front, View::Side, View::Top],
            ghost: None,
            hand_only: false,
        }
    }
}

/// An SVG picture of a problem with the robot at `q` (nominal base) and the object at `rho`.
pub fn scene_picture(
    problem: &crate::problem::Problem,
    q: &[Real],
    rho: &[Real],
    opts: &PictureOptions,
) -> Result<String> {
    problem.robot.tree.check_q(q, "q")?;
    problem.object.check_rho(rho, "rho")?;
    let mut data = problem.world.data();
    problem.world.place(&problem.base_pose, q, rho, &mut data);
    let ghost = opts
        .ghost
        .map(|g| problem.grasp_in_world(&g, rho, &mut problem.object.data()));
    let mut layers = scene_layers(&problem.world, &data, ghost.as_ref());
    if opts.hand_only {
        layers.retain(|l| l.shape.group == Group::Object || l.ghost);
    }
    let round = |v: &[Real]| {
        v.iter()
            .map(|x| format!("{x:.3}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let title = format!(
        "{} — q = [{}], rho = [{}]",
        problem.name,
        round(q),
        round(rho)
    );
    Ok(render_svg(&layers, &opts.views, &title))
}

/// A picture of a whole task, one panel per stage: everything where the stage leaves it
/// (the arm, the object, the items; a held item in the hand), seen in `view`, in a grid of
/// `columns`.
pub fn task_picture(
    problem: &crate::problem::Problem,
    task: &crate::planning::TaskPlan,
    view: View,
    columns: usize,
) -> Result<String> {
    let frames = task.stage_frames(problem);
    let worlds: Vec<crate::problem::Problem> = frames
        .iter()
        .map(|f| {
            if problem.items.is_empty() {
                Ok(problem.clone())
            } else {
                problem.with_items(&f.items)
            }
        })
        .collect::<Result<_>>()?;
    let datas: Vec<crate::collision::CollisionData> = frames
        .iter()
        .zip(&worlds)
        .map(|(f, w)| {
            let mut d = w.world.data();
            w.world.place(&task.base, &f.q, &f.rho, &mut d);
            d
        })
        .collect();
    // Items stand out (they are obstacles while they rest).
    let is_item = |owner: &str| problem.items.iter().any(|i| i.name == owner);
    let layers: Vec<Vec<Layer<'_>>> = worlds
        .iter()
        .zip(&datas)
        .map(|(w, d)| {
            let mut l = scene_layers(&w.world, d, None);
            for layer in &mut l {
                if layer.shape.group == Group::Environment && is_item(&layer.shape.owner) {
                    (layer.fill, layer.stroke, layer.opacity) = ("#c0392b", "#7b241c", 0.9);
                }
            }
            l
        })
        .collect();
    let panels: Vec<Panel<'_, '_>> = frames
        .iter()
        .zip(&layers)
        .enumerate()
        .map(|(n, (f, l))| Panel {
            layers: l,
            view,
            caption: format!(
                "{}. {}",
                n + 1,
                task.stages.get(f.stage).map_or("", |s| s.name.as_str())
            ),
        })
        .collect();
    let title = format!(
        "{} — the task, stage by stage ({})",
        problem.name,
        view.name()
    );
    Ok(render_panels(&panels, &[], &title, None, columns))
}

/// A picture of a grasp set around the handle at `rho` (the paper's Figs. 1 and 3): the object
/// near the handle, each grasp's tip position as a dot (contact grasps green, the others
/// blue), and the hand at `seed_grasp`, translucent.
pub fn grasp_picture(
    problem: &crate::problem::Problem,
    seed_grasp: &crate::math::Pose,
    set: &crate::grasp::GraspSet,
    rho: &[Real],
    views: &[View],
) -> Result<String> {
    problem.object.check_rho(rho, "rho")?;
    let mut data = problem.world.data();
    problem
        .world
        .place(&problem.base_pose, &problem.home, rho, &mut data);
    let task = data.object_poses()[problem.object.handle];
    let ghost = task * seed_grasp;
    let mut layers = scene_layers(&problem.world, &data, Some(&ghost));
    layers.retain(|l| l.shape.group == Group::Object || l.ghost);
    let mut markers: Vec<Marker> = set
        .grasps
        .iter()
        .enumerate()
        .map(|(i, g)| {
            let contact = set.contact.contains(&i);
            Marker {
                point: task * nalgebra::Point3::from(g.translation.vector),
                fill: if contact { "#27ae60" } else { "#2e6fde" },
                radius: if contact { 2.6 } else { 2.0 },
            }
        })
        .collect();
    markers.sort_by_key(|m| m.fill == "#27ae60");
    let centre = nalgebra::Point3::from(task.translation.vector);
    let reach = markers
        .iter()
        .map(|m| (m.point - centre).norm())
        .fold(0.0, Real::max);
    let half = (reach + 0.08).max(0.12);
    let title = format!(
        "{}: {} grasps ({} contact, green) around `{}` at rho = {}",
        problem.name,
        set.grasps.len(),
        set.contact.len(),
        problem.object.tree.links[problem.object.handle].name,
        crate::math::fmt_rho(rho)
    );
    Ok(render_svg_with(
        &layers,
        &markers,
        views,
        &title,
        Some((centre, half)),
    ))
}
