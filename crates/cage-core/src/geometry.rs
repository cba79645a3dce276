//! Collision shapes as the user wrote them, and their parry counterparts.
//!
//! Entry points: [`ShapeSpec`] (URDF convention: cylinders and capsules along z),
//! [`Collider`] (the spec plus the parry shape, its AABB and its bounding capsule in the link
//! frame), [`MeshMode`],
//! [`resolve_uri`] (relative paths, `file://`, `package://NAME/...` from a search path),
//! [`load_mesh`] / [`load_mesh_bytes`] (STL, OBJ, COLLADA, bounded by [`MAX_MESH_BYTES`]
//! and [`MAX_MESH_TRIANGLES`]; the reader's panics become errors, see [`in_mesh_reader`]),
//! [`mesh_shape`] (the one mesh file → collision shape path, for links and obstacles).
//!
//! parry's cylinders and capsules lie along y; the one rotation that converts them lives in
//! [`Collider::new`].

use std::path::{Path, PathBuf};
use std::sync::Arc;

use nalgebra::{Point3, UnitQuaternion};
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::shape::SharedShape;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::math::{Pose, Real, Vec3};
use crate::narrow::{BoundingCapsule, HullSupport, Primitive};

/// How mesh collision geometry is represented.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MeshMode {
    /// The convex hull of the mesh's vertices (default: fast and robust).
    #[default]
    ConvexHull,
    /// The exact triangle mesh (slower; surfaces only, no volume).
    Trimesh,
}

/// A collision shape in the URDF convention, placed by `origin` in its link's frame.
#[derive(Debug, Clone, PartialEq)]
pub enum ShapeKind {
    /// A box with the given half extents.
    Box { half_extents: [Real; 3] },
    /// A cylinder along z, centred at its origin.
    Cylinder { radius: Real, length: Real },
    /// A capsule along z (length of the cylindrical part), centred at its origin.
    Capsule { radius: Real, length: Real },
    /// A sphere.
    Sphere { radius: Real },
    /// A convex polyhedron (the hull of a mesh), vertices and outward triangles.
    Convex {
        vertices: Arc<Vec<[Real; 3]>>,
        faces: Arc<Vec<[u32; 3]>>,
    },
    /// A triangle mesh.
    Trimesh {
        vertices: Arc<Vec<[Real; 3]>>,
        faces: Arc<Vec<[u32; 3]>>,
    },
}

impl ShapeKind {
    /// A short name: box, cylinder, capsule, sphere, convex, trimesh.
    pub fn name(&self) -> &'static str {
        match self {
            ShapeKind::Box { .. } => "box",
            ShapeKind::Cylinder { .. } => "cylinder",
            ShapeKind::Capsule { .. } => "capsule",
            ShapeKind::Sphere { .. } => "sphere",
            ShapeKind::Convex { .. } => "convex",
            ShapeKind::Trimesh { .. } => "trimesh",
        }
    }
}

/// A shape and where it sits in its link's frame (URDF convention).
#[derive(Debug, Clone)]
pub struct ShapeSpec {
    pub kind: ShapeKind,
    pub origin: Pose,
}

/// A shape ready for queries: the spec, the parry shape with its parry-convention pose in the
/// link frame, and its axis-aligned bounding box in the link frame for culling.
#[derive(Clone)]
pub struct Collider {
    pub spec: ShapeSpec,
    pub shape: SharedShape,
    /// Pose of the parry shape in the link frame.
    pub local: Pose,
    /// Bounding box of the shape in the link frame.
    pub local_aabb: Aabb,
    /// A capsule around the shape in the link frame, tested before the narrow phase.
    pub bound: Option<BoundingCapsule>,
    /// A large hull's vertex graph, for GJK's support points.
    pub hull: Option<Arc<HullSupport>>,
    /// A primitive shape (box, cylinder, capsule, ball, cone), by value: support points in
    /// a few flops, called directly.
    pub prim: Option<Primitive>,
}

impl std::fmt::Debug for Collider {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Collider")
            .field("kind", &self.spec.kind.name())
            .field("origin", &self.spec.origin)
            .field("local_aabb", &self.local_aabb)
            .finish()
    }
}

impl Collider {
    /// Builds the parry shape for a spec. `what` names the element for errors.
    pub fn new(spec: ShapeSpec, what: &str) -> Result<Self> {
        let bad = |message: String| Error::Invalid {
            what: what.to_string(),
            message,
        };
        let positive = |name: &str, v: Real| -> Result<()> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(bad(format!("{name} must be positive and finite, got {v}")))
            }
        };
        // parry's cylinder/capsule axis is y; URDF's is z. Rx(+90°) maps y to z.
        let y_to_z = Pose::from_parts(
            nalgebra::Translation3::identity(),
            UnitQuaternion::from_axis_angle(&Vec3::x_axis(), std::f64::consts::FRAC_PI_2),
        );
        let (shape, local) = match &spec.kind {
            ShapeKind::Box { half_extents: h } => {
                // Named as the files give it: the full size, twice the half extent.
                for (i, &v) in h.iter().enumerate() {
                    positive(&format!("box size[{i}]"), 2.0 * v)?;
                }
                (SharedShape::cuboid(h[0], h[1], h[2]), spec.origin)
            }
            ShapeKind::Cylinder { radius, length } => {
                positive("cylinder radius", *radius)?;
                positive("cylinder length", *length)?;
                (
                    SharedShape::cylinder(length / 2.0, *radius),
                    spec.origin * y_to_z,
                )
            }
            ShapeKind::Capsule { radius, length } => {
                positive("capsule radius", *radius)?;
                if !(length.is_finite() && *length >= 0.0) {
                    return Err(bad(format!("capsule length must be ≥ 0, got {length}")));
                }
                (
                    SharedShape::capsule_y(length / 2.0, *radius),
                    spec.origin * y_to_z,
                )
            }
            ShapeKind::Sphere { radius } => {
                positive("sphere radius", *radius)?;
                (SharedShape::ball(*radius), spec.origin)
            }
            ShapeKind::Convex { vertices, faces } => {
                let pts: Vec<Point3<Real>> = vertices.iter().map(|v| Point3::from(*v)).collect();
                let shape = SharedShape::convex_mesh(pts, faces).ok_or_else(|| {
                    bad("degenerate convex hull (flat or fewer than 4 points)".into())
                })?;
                (shape, spec.origin)
            }
            ShapeKind::Trimesh { vertices, faces } => {
                let pts: Vec<Point3<Real>> = vertices.iter().map(|v| Point3::from(*v)).collect();
                let shape = SharedShape::trimesh(pts, faces.to_vec())
                    .map_err(|e| bad(format!("invalid triangle mesh: {e}")))?;
                (shape, spec.origin)
            }
        };
        let local_aabb = shape.compute_aabb(&local);
        let bound = BoundingCapsule::of_collider_shape(shape.as_ref(), &local);
        let hull = shape
            .as_convex_polyhedron()
            .and_then(HullSupport::new)
            .map(Arc::new);
        let prim = Primitive::of(shape.as_ref());
        Ok(Collider {
            local_aabb,
            bound,
            hull,
            prim,
            shape,
            local,
            spec,
        })
    }

    /// The same shape in another frame: `t` maps this collider's frame into the new one
    /// (an item's shapes, from the item's frame into the hand's when it is picked up).
    pub fn moved(&self, t: &Pose) -> Collider {
        let local = t * self.local;
        Collider {
            spec: ShapeSpec {
                kind: self.spec.kind.clone(),
                origin: t * self.spec.origin,
            },
            shape: self.shape.clone(),
            local_aabb: self.shape.compute_aabb(&local),
            bound: self.bound.map(|b| b.moved(t)),
            hull: self.hull.clone(),
            prim: self.prim,
            local,
        }
    }
}

/// Resolves a mesh URI from a URDF: `package://NAME/rest` (searched in `package_paths`, then
/// in the `CAGE_PACKAGE_PATH` environment variable, colon-separated), `file://path`, or a
/// path relative to `base_dir` (the URDF's folder). Never shells out to ROS tools.
pub fn resolve_uri(
    uri: &str,
    base_dir: Option<&Path>,
    package_paths: &[PathBuf],
) -> std::result::Result<PathBuf, (String, String)> {
    if let Some(rest) = uri.strip_prefix("package://") {
        let (package, tail) = rest.split_once('/').unwrap_or((rest, ""));
        let searched = package_roots(package_paths);
        if package.is_empty() || package == "." || package == ".." || package.contains('\\') {
            return Err((package.to_string(), "(not a package name)".into()));
        }
        for dir in &searched {
            let candidate = dir.join(package);
            if candidate.is_dir() {
                return Ok(candidate.join(tail));
            }
            if dir.file_name().is_some_and(|n| n == package) && dir.is_dir() {
                return Ok(dir.join(tail));
            }
        }
        let list = searched
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ");
        return Err((package.to_string(), list));
    }
    let path = uri.strip_prefix("file://").unwrap_or(uri);
    let p = PathBuf::from(path);
    Ok(match base_dir {
        Some(b) if p.is_relative() => b.join(p),
        _ => p,
    })
}

/// The folders `package://` URIs are searched in: `package_paths`, then the
/// `CAGE_PACKAGE_PATH` environment variable (colon-separated).
pub fn package_roots(package_paths: &[PathBuf]) -> Vec<PathBuf> {
    let mut roots: Vec<PathBuf> = package_paths.to_vec();
    if let Ok(env) = std::env::var("CAGE_PACKAGE_PATH") {
        roots.extend(env.split(':').filter(|s| !s.is_empty()).map(PathBuf::from));
    }
    roots
}

/// `path` with `..` and symlinks resolved, when it lies inside one of `roots` (resolved the
/// same way): cage reads mesh files only under the folder of the file that names them and
/// the package search roots, so that a file cannot make it read `/etc/passwd` or a path a
/// symlink points outside. The reason when it does not, or when it does not exist.
pub fn confined(path: &Path, roots: &[PathBuf]) -> std::result::Result<PathBuf, String> {
    let real = std::fs::canonicalize(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => format!("file {} does not exist", path.display()),
        _ => format!("file {} cannot be opened ({e})", path.display()),
    })?;
    let resolved: Vec<PathBuf> = roots
        .iter()
        .filter_map(|r| std::fs::canonicalize(r).ok())
        .collect();
    if resolved.iter().any(|r| real.starts_with(r)) {
        return Ok(real);
    }
    Err(format!(
        "{} resolves to {}, outside the folders cage reads meshes from ({}); put the mesh there or add its folder with --package-path",
        path.display(),
        real.display(),
        if resolved.is_empty() {
            "none".to_string()
        } else {
            resolved
                .iter()
                .map(|r| r.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        }
    ))
}

/// Vertices and triangles (indices into the vertices).
pub type TriangleSoup = (Vec<[Real; 3]>, Vec<[u32; 3]>);

/// The collision shape of a mesh file: checked to exist, loaded, scaled, and kept as its
/// convex hull or as triangles. The one mesh → shape path (URDF links and obstacles).
pub fn mesh_shape(
    path: &Path,
    scale: [Real; 3],
    mode: MeshMode,
) -> std::result::Result<ShapeKind, String> {
    if !path.is_file() {
        return Err(format!("file {} does not exist", path.display()));
    }
    let (vertices, faces) = load_mesh(path, scale)?;
    Ok(match mode {
        MeshMode::ConvexHull => {
            let (v, f) = convex_hull(&vertices)?;
            ShapeKind::Convex {
                vertices: v.into(),
                faces: f.into(),
            }
        }
        MeshMode::Trimesh => ShapeKind::Trimesh {
            vertices: vertices.into(),
            faces: faces.into(),
        },
    })
}

/// The largest mesh file cage reads (bytes): a collision mesh is never this large, and a
/// bigger file is refused before it is read.
pub const MAX_MESH_BYTES: u64 = 256 << 20;
/// The most triangles one mesh file may hold (all its meshes together).
pub const MAX_MESH_TRIANGLES: usize = 2_000_000;

/// Loads a mesh file (STL, OBJ, COLLADA) as vertices and triangles, scaled. Files over
/// [`MAX_MESH_BYTES`] or [`MAX_MESH_TRIANGLES`] are refused.
pub fn load_mesh(path: &Path, scale: [Real; 3]) -> std::result::Result<TriangleSoup, String> {
    let size = std::fs::metadata(path)
        .map_err(|e| format!("{e} ({})", path.display()))?
        .len();
    if size > MAX_MESH_BYTES {
        return Err(format!(
            "{} is {size} bytes, over the {MAX_MESH_BYTES} cage reads for a mesh (decimate it)",
            path.display()
        ));
    }
    let bytes = std::fs::read(path).map_err(|e| format!("{e} ({})", path.display()))?;
    load_mesh_bytes(&bytes, path, scale)
}

/// [`load_mesh`] on bytes already read; `path` names them and its extension gives the
/// format. Every face index is checked against its mesh's vertices, every vertex is finite.
pub fn load_mesh_bytes(
    bytes: &[u8],
    path: &Path,
    scale: [Real; 3],
) -> std::result::Result<TriangleSoup, String> {
    let scene = read_mesh_scene(bytes, path)?;
    let triangles: usize = scene.meshes.iter().map(|m| m.faces.len()).sum();
    if triangles > MAX_MESH_TRIANGLES {
        return Err(format!(
            "{} has {triangles} triangles, over the {MAX_MESH_TRIANGLES} cage accepts for a mesh (decimate it)",
            path.display()
        ));
    }
    let mut vertices: Vec<[Real; 3]> = Vec::new();
    let mut faces = Vec::with_capacity(triangles);
    for mesh in &scene.meshes {
        let offset = vertices.len();
        let n = mesh.vertices.len();
        if let Some(f) = mesh
            .faces
            .iter()
            .find(|f| f.iter().any(|&i| i as usize >= n))
        {
            return Err(format!(
                "{}: a face {:?} names a vertex beyond the mesh's {n}",
                path.display(),
                f
            ));
        }
        if offset + n > u32::MAX as usize {
            return Err(format!("{}: too many vertices", path.display()));
        }
        for v in &mesh.vertices {
            let p = [
                v[0] as Real * scale[0],
                v[1] as Real * scale[1],
                v[2] as Real * scale[2],
            ];
            if p.iter().any(|x| !x.is_finite()) {
                return Err(format!(
                    "{}: a vertex {:?} is not finite",
                    path.display(),
                    v
                ));
            }
            vertices.push(p);
        }
        let o = offset as u32;
        faces.extend(mesh.faces.iter().map(|f| [f[0] + o, f[1] + o, f[2] + o]));
    }
    if vertices.is_empty() {
        return Err(format!("no vertices in {}", path.display()));
    }
    Ok((vertices, faces))
}

thread_local! {
    static IN_MESH_READER: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Whether this thread is inside the mesh-file reader, where a panic of the reading library
/// (mesh-loader panics on some malformed COLLADA files) is caught and becomes an error. A
/// panic hook (the CLI's, the fuzz targets') can use it to stay quiet about those.
pub fn in_mesh_reader() -> bool {
    IN_MESH_READER.with(|c| c.get())
}

/// mesh-loader on bytes, with its panics turned into errors.
fn read_mesh_scene(bytes: &[u8], path: &Path) -> std::result::Result<mesh_loader::Scene, String> {
    IN_MESH_READER.with(|c| c.set(true));
    let read =
        std::panic::catch_unwind(|| mesh_loader::Loader::default().load_from_slice(bytes, path));
    IN_MESH_READER.with(|c| c.set(false));
    match read {
        Ok(Ok(scene)) => Ok(scene),
        Ok(Err(e)) => Err(format!("{} ({})", e, path.display())),
        Err(panic) => {
            let why = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            Err(format!(
                "{}: the mesh reader could not make sense of this file ({why}); re-export it, e.g. as binary STL",
                path.display()
            ))
        }
    }
}

/// The convex hull of a point set, as vertices and outward triangles.
pub fn convex_hull(points: &[[Real; 3]]) -> std::result::Result<TriangleSoup, String> {
    let pts: Vec<Point3<Real>> = points.iter().map(|p| Point3::from(*p)).collect();
    if pts.len() < 4 {
        return Err(format!("{} points cannot make a solid hull", pts.len()));
    }
    let (v, f) = parry3d_f64::transformation::try_convex_hull(&pts)
        .map_err(|e| format!("convex hull failed: {e:?}"))?;
    if f.is_empty() {
        return Err("degenerate (flat) mesh: empty convex hull".into());
    }
    Ok((v.iter().map(|p| [p.x, p.y, p.z]).collect(), f))
}

#[cfg(test)]
mod tests {
    use super::*;
    use parry3d_f64::query;

    #[test]
    fn urdf_cylinder_lies_along_z() {
        let spec = ShapeSpec {
            kind: ShapeKind::Cylinder {
                radius: 0.05,
                length: 1.0,
            },
            origin: Pose::identity(),
        };
        let c = Collider::new(spec, "test").unwrap();
        let ball = SharedShape::ball(0.01);
        // A point 0.45 up z is inside; 0.45 along y is not.
        let up = Pose::translation(0.0, 0.0, 0.45);
        let side = Pose::translation(0.0, 0.45, 0.0);
        assert!(query::intersection_test(&c.local, c.shape.as_ref(), &up, ball.as_ref()).unwrap());
        assert!(
            !query::intersection_test(&c.local, c.shape.as_ref(), &side, ball.as_ref()).unwrap()
        );
    }

    #[test]
    fn package_uri_resolution() {
        let dir = std::env::temp_dir().join(format!("cage-pkg-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("mypkg/meshes")).unwrap();
        let p = resolve_uri(
            "package://mypkg/meshes/a.stl",
            None,
            std::slice::from_ref(&dir),
        )
        .unwrap();
        assert_eq!(p, dir.join("mypkg/meshes/a.stl"));
        let err =
            resolve_uri("package://nopkg/a.stl", None, std::slice::from_ref(&dir)).unwrap_err();
        assert_eq!(err.0, "nopkg");
        let rel = resolve_uri("meshes/b.stl", Some(Path::new("/x/y")), &[]).unwrap();
        assert_eq!(rel, PathBuf::from("/x/y/meshes/b.stl"));
        let abs = resolve_uri("file:///m/c.stl", Some(Path::new("/x")), &[]).unwrap();
        assert_eq!(abs, PathBuf::from("/m/c.stl"));
        std::fs::remove_dir_all(dir).ok();
    }

    #[test]
    fn non_positive_sizes_are_refused() {
        let spec = ShapeSpec {
            kind: ShapeKind::Sphere { radius: -1.0 },
            origin: Pose::identity(),
        };
        assert!(Collider::new(spec, "x").is_err());
    }
}
