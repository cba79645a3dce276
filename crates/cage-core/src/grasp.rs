//! Grasp sets: hand poses in the task frame that cage the handle, grown offline from one
//! seed grasp, and the contact subset that holds the object at its goal.
//!
//! Entry points: [`GraspSet::generate`] (RRT over hand poses at several object
//! configurations around a seed grasp, the cage and robustness tests, union,
//! farthest-point subsets), [`GraspSet::save`] / [`GraspSet::load`] (versioned JSON with a
//! geometry hash, so a stale file is refused), [`GraspSet::cached`] (the one cache policy:
//! reuse an up-to-date file, never overwrite one that does not fit unless forced),
//! [`GraspOptions`] (every default documented), [`Progress`] (how long-running work
//! reports).
//!
//! Determinism: each configuration's tree runs on its own RNG stream derived from
//! (seed, configuration), and each node's robustness test on one derived from (seed,
//! configuration, node), so the output is identical whatever the thread count.

use std::path::{Path, PathBuf};

use rand::Rng;
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::caging::{
    CageOptions, ContactOptions, RobustOptions, cage_test, cages, contact_test, range, robust_test,
};
use crate::collision::CollisionWorld;
use crate::error::{Error, Result};
use crate::math::{Pose, Real, pose_distance_sq, pose_from_xyz_quat_wxyz, quat_wxyz};
use crate::problem::Problem;
use crate::rng::{Stream, stream};

/// Options of grasp-set generation. Defaults in brackets.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct GraspOptions {
    /// [300] Size of the spanning subset (farthest-point selection).
    pub size: usize,
    /// [100] Size of the contact subset.
    pub contact_size: usize,
    /// [3] Object configurations explored, spread over the task range.
    pub configurations: usize,
    /// [2000] Caging nodes grown per configuration.
    pub nodes: usize,
    /// [60000] RRT iterations per configuration at most.
    pub max_iterations: usize,
    /// [0.0025] RRT step in (translation m, quaternion components).
    pub step: Real,
    /// [0.2] Probability of perturbing a random node instead of extending towards a sample.
    pub perturb_probability: Real,
    /// [0.5] Half size (m) of the translation sampling region around the seed grasp.
    pub region: Real,
    /// [0.4] Weight of the quaternion term in the grasp metric.
    pub rotation_weight: Real,
    /// [0.001] Edge check resolution in translation (m).
    pub edge_translation: Real,
    /// [0.01] Edge check resolution per quaternion component.
    pub edge_rotation: Real,
    pub cage: CageOptions,
    pub robust: RobustOptions,
    pub contact: ContactOptions,
}

impl Default for GraspOptions {
    fn default() -> Self {
        GraspOptions {
            size: 300,
            contact_size: 100,
            configurations: 3,
            nodes: 2000,
            max_iterations: 60_000,
            step: 0.0025,
            perturb_probability: 0.2,
            region: 0.5,
            rotation_weight: 0.4,
            edge_translation: 0.001,
            edge_rotation: 0.01,
            cage: CageOptions::default(),
            robust: RobustOptions::default(),
            contact: ContactOptions::default(),
        }
    }
}

impl GraspOptions {
    /// Refuses out-of-range values, naming the allowed range.
    pub fn validate(&self) -> Result<()> {
        range("size", self.size as Real, 1.0, 1e6)?;
        range("contact_size", self.contact_size as Real, 0.0, 1e6)?;
        range("configurations", self.configurations as Real, 1.0, 100.0)?;
        range("nodes", self.nodes as Real, 1.0, 1e7)?;
        range("max_iterations", self.max_iterations as Real, 1.0, 1e9)?;
        range("step", self.step, 1e-5, 0.1)?;
        range("perturb_probability", self.perturb_probability, 0.0, 1.0)?;
        range("region", self.region, 0.0, 5.0)?;
        range("rotation_weight", self.rotation_weight, 0.0, 100.0)?;
        range("edge_translation", self.edge_translation, 1e-5, 0.1)?;
        range("edge_rotation", self.edge_rotation, 1e-5, 0.5)?;
        self.cage.validate()?;
        self.robust.validate()?;
        self.contact.validate()
    }
}

/// How long-running work reports progress (the CLI draws a bar; Python and tests ignore it).
pub trait Progress: Sync {
    /// A new phase with `total` units of work.
    fn start(&self, _phase: &str, _total: u64) {}
    /// `n` more units done.
    fn advance(&self, _n: u64) {}
}

/// Reports nothing.
pub struct NoProgress;
impl Progress for NoProgress {}

/// Counts from one generation.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct GraspStats {
    /// RRT candidates tried.
    pub explored: usize,
    /// Candidates that were collision-free along their edge and caged (tree nodes).
    pub caging: usize,
    /// Tree nodes given the robustness test (lazily, as the selection reaches them).
    pub robust_tested: usize,
    /// Of those, the ones whose jittered copies all cage.
    pub robust: usize,
    /// Tree nodes that pass the contact test.
    pub contact_candidates: usize,
    /// Grasps in the set (spanning subset ∪ contact subset).
    pub kept: usize,
    /// Contact grasps in the set.
    pub contact: usize,
}

/// A grasp set: hand (tip-frame) poses in the handle frame, and which are contact grasps.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspSet {
    pub grasps: Vec<Pose>,
    /// Indices into `grasps` of the contact grasps.
    pub contact: Vec<usize>,
    /// The object configurations the trees were grown at.
    pub configurations: Vec<Vec<Real>>,
    /// Per grasp, (configuration index, node index in that tree): where it was grown and
    /// which RNG stream ([`robust_stream`]) its robustness test drew from.
    pub origins: Vec<(usize, usize)>,
    pub stats: GraspStats,
    pub seed: u64,
    pub options: GraspOptions,
    /// The seed grasp the trees grew from (tip frame in the handle frame); `None` in a file
    /// written before cage recorded it.
    pub seed_grasp: Option<Pose>,
    /// Hash of the hand and object geometry the set was made for.
    pub geometry_hash: String,
    /// The scene it was made from (for messages).
    pub scene: String,
}

const FORMAT: &str = "cage-grasps";
const VERSION: u32 = 1;

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct GraspFile {
    format: String,
    version: u32,
    cage_version: String,
    scene: String,
    /// "tip frame of <robot> in the frame of handle link <link>".
    frame: String,
    quaternion_order: String,
    geometry_hash: String,
    seed: u64,
    /// [x, y, z, qw, qx, qy, qz]: the seed grasp the set grew from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    seed_grasp: Option<[Real; 7]>,
    options: GraspOptions,
    stats: GraspStats,
    configurations: Vec<Vec<Real>>,
    /// [x, y, z, qw, qx, qy, qz] per grasp.
    grasps: Vec<[Real; 7]>,
    contact: Vec<usize>,
    /// [configuration, node] per grasp.
    origins: Vec<(usize, usize)>,
}

/// A pose as a grasp file stores it: [x, y, z, qw, qx, qy, qz].
fn stored(g: &Pose) -> [Real; 7] {
    let t = g.translation.vector;
    let q = quat_wxyz(g);
    [t.x, t.y, t.z, q[0], q[1], q[2], q[3]]
}

/// A hash of everything a grasp set depends on: the hand's shapes and their placement on the
/// tip, the object's shapes and kinematics (link poses at the task's start and goal).
pub fn geometry_hash(problem: &Problem) -> String {
    let mut h = Sha256::new();
    let r = &problem.robot;
    for (k, &l) in r.hand.iter().enumerate() {
        h.update(format!("hand {} {:?}", r.tree.links[l].name, r.hand_offsets[k]).as_bytes());
        for c in &r.tree.links[l].colliders {
            h.update(format!("{:?} {:?}", c.spec.kind, c.spec.origin).as_bytes());
        }
    }
    let o = &problem.object;
    let mut d = o.data();
    for rho in problem.path().points() {
        o.tree.forward(rho, &Pose::identity(), &mut d.poses);
        for (l, link) in o.tree.links.iter().enumerate() {
            h.update(format!("object {} {:?}", link.name, d.poses[l]).as_bytes());
            for c in &link.colliders {
                h.update(format!("{:?} {:?}", c.spec.kind, c.spec.origin).as_bytes());
            }
        }
    }
    h.update(
        format!(
            "handle {} joints {:?}",
            o.tree.links[o.handle].name,
            o.tree.joint_names()
        )
        .as_bytes(),
    );
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// The RNG stream of node `node` of the tree at configuration `configuration` for `seed`
/// (what its robustness test drew from during generation).
pub fn robust_stream(seed: u64, configuration: usize, node: usize) -> Pcg64Mcg {
    stream(
        seed,
        Stream::RobustTest {
            configuration,
            node,
        },
    )
}

/// 7-vector (t, q) of a pose, q in the hemisphere of `like` (the double cover).
fn coords(p: &Pose, like: Option<&[Real; 7]>) -> [Real; 7] {
    let t = p.translation.vector;
    let q = p.rotation.quaternion().coords; // x, y, z, w
    let mut v = [t.x, t.y, t.z, q.w, q.x, q.y, q.z];
    if let Some(l) = like
        && v[3] * l[3] + v[4] * l[4] + v[5] * l[5] + v[6] * l[6] < 0.0
    {
        for x in &mut v[3..] {
            *x = -*x;
        }
    }
    v
}

fn from_coords(v: &[Real; 7]) -> Pose {
    pose_from_xyz_quat_wxyz([v[0], v[1], v[2]], [v[3], v[4], v[5], v[6]])
        .expect("nonzero quaternion")
}

/// The hand, placed at T_rho·g, is free of the object at every interpolated pose from a to b.
fn edge_free(
    world: &CollisionWorld,
    a: &[Real; 7],
    b: &[Real; 7],
    rho: &[Real],
    task: &Pose,
    opts: &GraspOptions,
    data: &mut crate::collision::CollisionData,
) -> bool {
    let dt = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt();
    let dq = (3..7).map(|i| (b[i] - a[i]).abs()).fold(0.0, Real::max);
    let n = ((dt / opts.edge_translation).max(dq / opts.edge_rotation))
        .ceil()
        .max(1.0) as usize;
    // The cage test leaves the object displaced: put it back first.
    world.place_object(rho, data);
    // The new end first: it is where an extension into the handle collides (the same
    // verdict as in order, found with fewer checks).
    for i in std::iter::once(n).chain(1..n) {
        let s = i as Real / n as Real;
        let mut v = [0.0; 7];
        for k in 0..7 {
            v[k] = a[k] + s * (b[k] - a[k]);
        }
        world.place_hand(&(task * from_coords(&v)), data);
        if world.placed_hand_in_collision(false, data) {
            return false;
        }
    }
    true
}

/// One configuration's tree: the caging nodes, root first.
fn grow(
    world: &CollisionWorld,
    seed_grasp: &Pose,
    rho: &[Real],
    opts: &GraspOptions,
    rng: &mut Pcg64Mcg,
    progress: &dyn Progress,
) -> (Vec<[Real; 7]>, usize) {
    let mut data = world.data();
    world.place_object(rho, &mut data);
    let task = data.object_poses()[world.object.handle];
    let root = coords(seed_grasp, None);
    let mut nodes: Vec<[Real; 7]> = vec![root];
    let mut explored = 0;
    let w = opts.rotation_weight;
    let dist = |a: &[Real; 7], b: &[Real; 7]| {
        let dt: Real = (0..3).map(|i| (a[i] - b[i]).powi(2)).sum();
        let dq1: Real = (3..7).map(|i| (a[i] - b[i]).powi(2)).sum();
        let dq2: Real = (3..7).map(|i| (a[i] + b[i]).powi(2)).sum();
        dt + w * dq1.min(dq2)
    };
    let mut rng_cage = rng.clone();
    while nodes.len() < opts.nodes && explored < opts.max_iterations {
        explored += 1;
        let (parent, mut cand) = if rng.random_bool(opts.perturb_probability) {
            let p = rng.random_range(0..nodes.len());
            let mut c = nodes[p];
            for x in c.iter_mut() {
                *x += rng.random_range(-opts.step..=opts.step);
            }
            (p, c)
        } else {
            let mut s = [0.0; 7];
            for i in 0..3 {
                s[i] = root[i] + rng.random_range(-opts.region..=opts.region);
            }
            for x in s[3..].iter_mut() {
                *x = rng.random_range(-1.0..=1.0);
            }
            let (p, _) = nodes
                .iter()
                .enumerate()
                .fold((0, Real::INFINITY), |best, (i, n)| {
                    let d = dist(n, &s);
                    if d < best.1 { (i, d) } else { best }
                });
            let from = nodes[p];
            // The sample's quaternion in the parent's hemisphere, then one step towards it.
            let dotq: Real = (3..7).map(|i| s[i] * from[i]).sum();
            if dotq < 0.0 {
                for x in s[3..].iter_mut() {
                    *x = -*x;
                }
            }
            let len = (0..7)
                .map(|i| (s[i] - from[i]).powi(2))
                .sum::<Real>()
                .sqrt()
                .max(1e-12);
            let mut c = from;
            for i in 0..7 {
                c[i] += (s[i] - from[i]) * (opts.step / len).min(1.0);
            }
            (p, c)
        };
        let n =
            (cand[3] * cand[3] + cand[4] * cand[4] + cand[5] * cand[5] + cand[6] * cand[6]).sqrt();
        if n < 1e-9 {
            continue;
        }
        for x in cand[3..].iter_mut() {
            *x /= n;
        }
        if !edge_free(world, &nodes[parent], &cand, rho, &task, opts, &mut data) {
            continue;
        }
        if !cages(
            world,
            &from_coords(&cand),
            rho,
            &opts.cage,
            &mut rng_cage,
            &mut data,
        ) {
            continue;
        }
        nodes.push(cand);
        progress.advance(1);
    }
    (nodes, explored)
}

/// Farthest-point (k-center) selection of up to `k` of `candidates` (indices into `items`),
/// starting from `first`. `admit` is asked, lazily, whether the point about to be chosen may
/// be (the robustness test): a refused point is dropped and the next farthest is taken. This
/// equals k-center over the admitted points while testing only the points it reaches.
fn k_center(
    items: &[Pose],
    candidates: &[usize],
    k: usize,
    first: usize,
    w: Real,
    admit: &mut dyn FnMut(usize) -> bool,
) -> Vec<usize> {
    let mut alive: Vec<bool> = vec![true; candidates.len()];
    let mut chosen = Vec::new();
    let mut d: Vec<Real> = vec![Real::INFINITY; candidates.len()];
    // Start from `first` when it is a candidate, else from the first candidate.
    let mut next = candidates
        .iter()
        .position(|&i| i == first)
        .or(if candidates.is_empty() { None } else { Some(0) });
    while chosen.len() < k {
        let Some(j) = next else { break };
        alive[j] = false;
        let pick = candidates[j];
        if admit(pick) {
            chosen.push(pick);
            for (m, &i) in candidates.iter().enumerate() {
                if alive[m] {
                    d[m] = d[m].min(pose_distance_sq(&items[i], &items[pick], w));
                }
            }
        }
        next = None;
        let mut best = if chosen.is_empty() {
            Real::NEG_INFINITY
        } else {
            0.0
        };
        for (m, &x) in d.iter().enumerate() {
            if alive[m] && x > best {
                best = x;
                next = Some(m);
            }
        }
        // Points that coincide with chosen ones (distance 0) add nothing.
    }
    chosen
}

impl GraspSet {
    /// Grows a grasp set for `problem` from `seed_grasp` (tip frame in the handle frame).
    /// Errors if the seed grasp collides with the handle or does not cage it (with the
    /// clearance or the escape direction). Runs in the current rayon pool
    /// (`ThreadPool::install` to choose the thread count).
    pub fn generate(
        problem: &Problem,
        seed_grasp: &Pose,
        opts: &GraspOptions,
        seed: u64,
        progress: &dyn Progress,
    ) -> Result<GraspSet> {
        opts.validate()?;
        crate::caging::check_hand_geometry(&problem.world)?;
        let world = &*problem.world;
        let c = opts.configurations;
        let path = problem.path();
        let rhos: Vec<Vec<Real>> = (0..c)
            .map(|i| path.at_fraction((i as Real + 0.5) / c as Real))
            .collect();
        // The seed must be free and cage at every configuration explored.
        for (ci, rho) in rhos.iter().enumerate() {
            let mut data = world.data();
            let v = cage_test(
                world,
                seed_grasp,
                rho,
                &opts.cage,
                &mut stream(seed, Stream::SeedCheck { configuration: ci }),
                &mut data,
            );
            if v.starts_in_collision {
                let mut d = problem.object.data();
                let tip = problem.grasp_in_world(seed_grasp, rho, &mut d);
                let (gap, h, o) = world.hand_clearance(&tip, rho, &mut data);
                return Err(Error::Invalid {
                    what: "seed_grasp".into(),
                    message: format!(
                        "the hand collides with the object at rho = {rho:?}: `{h}` is {:.4} m into `{o}`",
                        -gap
                    ),
                });
            }
            if let Some(dir) = v.escaped {
                return Err(Error::Invalid {
                    what: "seed_grasp".into(),
                    message: format!(
                        "does not cage the handle at rho = {rho:?}: the object escapes along {dir:?} (no contact within {} of displacement); close the hand around the handle",
                        opts.cage.bound
                    ),
                });
            }
        }
        progress.start("growing trees", (c * opts.nodes) as u64);
        let trees: Vec<(Vec<[Real; 7]>, usize)> = (0..c)
            .into_par_iter()
            .map(|i| {
                grow(
                    world,
                    seed_grasp,
                    &rhos[i],
                    opts,
                    &mut stream(seed, Stream::GraspTree { configuration: i }),
                    progress,
                )
            })
            .collect();
        let total: usize = trees.iter().map(|t| t.0.len()).sum();
        // Every caging node in the task frame, with its configuration and contact flag (the
        // contact test is cheap: run it on all, in parallel).
        let mut nodes: Vec<(Pose, usize, usize)> = Vec::with_capacity(total);
        let mut stats = GraspStats::default();
        for (i, (tree, explored)) in trees.iter().enumerate() {
            stats.explored += explored;
            stats.caging += tree.len();
            nodes.extend(tree.iter().enumerate().map(|(n, v)| (from_coords(v), i, n)));
        }
        let contact_flags: Vec<bool> = nodes
            .par_iter()
            .map_init(
                || world.data(),
                |data, (g, i, _)| contact_test(world, g, &rhos[*i], &opts.contact, data),
            )
            .collect();
        stats.contact_candidates = contact_flags.iter().filter(|c| **c).count();
        // Robustness is tested lazily, as the farthest-point selection reaches each node; each
        // node's test has its own RNG stream, so the answer does not depend on the order.
        progress.start("robustness tests", (opts.size + opts.contact_size) as u64);
        let mut data = world.data();
        let mut verdicts: Vec<Option<bool>> = vec![None; nodes.len()];
        let mut tested = 0usize;
        let mut admit = |n: usize| -> bool {
            *verdicts[n].get_or_insert_with(|| {
                tested += 1;
                progress.advance(1);
                let (g, i, k) = &nodes[n];
                robust_test(
                    world,
                    g,
                    &rhos[*i],
                    &opts.cage,
                    &opts.robust,
                    &mut robust_stream(seed, *i, *k),
                    &mut data,
                )
            })
        };
        let poses: Vec<Pose> = nodes.iter().map(|(p, _, _)| *p).collect();
        let every: Vec<usize> = (0..poses.len()).collect();
        let contacts: Vec<usize> = (0..poses.len()).filter(|&i| contact_flags[i]).collect();
        let mut chosen = k_center(
            &poses,
            &every,
            opts.size,
            0,
            opts.rotation_weight,
            &mut admit,
        );
        let chosen_contact = k_center(
            &poses,
            &contacts,
            opts.contact_size,
            contacts.first().copied().unwrap_or(0),
            opts.rotation_weight,
            &mut admit,
        );
        stats.robust_tested = tested;
        stats.robust = verdicts.iter().filter(|v| **v == Some(true)).count();
        for &i in &chosen_contact {
            if !chosen.contains(&i) {
                chosen.push(i);
            }
        }
        let all: Vec<(Pose, bool)> = nodes
            .iter()
            .zip(&contact_flags)
            .map(|((p, _, _), c)| (*p, *c))
            .collect();
        let grasps: Vec<Pose> = chosen.iter().map(|&i| poses[i]).collect();
        let contact: Vec<usize> = chosen
            .iter()
            .enumerate()
            .filter(|(_, i)| all[**i].1)
            .map(|(k, _)| k)
            .collect();
        let origins: Vec<(usize, usize)> =
            chosen.iter().map(|&i| (nodes[i].1, nodes[i].2)).collect();
        stats.kept = grasps.len();
        stats.contact = contact.len();
        Ok(GraspSet {
            grasps,
            contact,
            configurations: rhos,
            origins,
            stats,
            seed,
            options: opts.clone(),
            seed_grasp: Some(*seed_grasp),
            geometry_hash: geometry_hash(problem),
            scene: problem.name.clone(),
        })
    }

    /// A set with no grasps, for a task that cages nothing (only `move`, `carry` and
    /// `release` stages): such a task needs no seed grasp and grows no set. The caging
    /// planners refuse it with a clear error.
    pub fn none(problem: &Problem) -> GraspSet {
        GraspSet {
            grasps: Vec::new(),
            contact: Vec::new(),
            configurations: Vec::new(),
            origins: Vec::new(),
            stats: GraspStats::default(),
            seed: 0,
            options: GraspOptions::default(),
            seed_grasp: None,
            geometry_hash: geometry_hash(problem),
            scene: problem.name.clone(),
        }
    }

    /// The JSON text of the set (deterministic: byte-identical for equal sets).
    pub fn to_json(&self, problem: &Problem) -> String {
        let f = GraspFile {
            format: FORMAT.into(),
            version: VERSION,
            cage_version: env!("CARGO_PKG_VERSION").into(),
            scene: self.scene.clone(),
            frame: format!(
                "tip frame `{}` of `{}` in the frame of handle link `{}`",
                problem.robot.tree.links[problem.robot.tip].name,
                problem.robot.tree.name,
                problem.object.tree.links[problem.object.handle].name
            ),
            quaternion_order: "wxyz".into(),
            geometry_hash: self.geometry_hash.clone(),
            seed: self.seed,
            seed_grasp: self.seed_grasp.as_ref().map(stored),
            options: self.options.clone(),
            stats: self.stats.clone(),
            grasps: self.grasps.iter().map(stored).collect(),
            contact: self.contact.clone(),
            configurations: self.configurations.clone(),
            origins: self.origins.clone(),
        };
        serde_json::to_string_pretty(&f).expect("serializable") + "\n"
    }

    /// Writes the set to `path` (atomically: a crash never leaves half a file).
    pub fn save(&self, problem: &Problem, path: &Path) -> Result<()> {
        crate::io::write_atomic(path, self.to_json(problem).as_bytes())
    }

    /// Reads a set and refuses one made for other geometry (or another format version).
    pub fn load(problem: &Problem, path: &Path) -> Result<GraspSet> {
        let text = crate::io::read_text(path, crate::io::MAX_DATA_FILE_BYTES)?;
        GraspSet::from_json(problem, &text, &path.display().to_string())
    }

    /// Reads [`GraspSet::to_json`]'s text (refusing other geometry, as [`GraspSet::load`]
    /// does); `file` names the text in errors.
    pub fn from_json(problem: &Problem, text: &str, file: &str) -> Result<GraspSet> {
        let file = file.to_string();
        let bad = |message: String| Error::GraspFile {
            file: file.clone(),
            message,
        };
        let f: GraspFile =
            serde_json::from_str(text).map_err(|e| bad(format!("not a grasp file: {e}")))?;
        if f.format != FORMAT || f.version != VERSION {
            return Err(bad(format!(
                "format `{}` version {} (this cage reads `{FORMAT}` version {VERSION})",
                f.format, f.version
            )));
        }
        if f.quaternion_order != "wxyz" {
            return Err(bad(format!(
                "quaternion order `{}`; expected `wxyz`",
                f.quaternion_order
            )));
        }
        let want = geometry_hash(problem);
        if f.geometry_hash != want {
            return Err(bad(format!(
                "made for other hand or object geometry (problem `{}`, hash {}…; this problem's is {}…): generate a new set",
                f.scene,
                f.geometry_hash.chars().take(12).collect::<String>(),
                want.chars().take(12).collect::<String>(),
            )));
        }
        let grasps = f
            .grasps
            .iter()
            .enumerate()
            .map(|(i, g)| {
                crate::error::check_finite(&file, &format!("grasps[{i}]"), g)?;
                crate::math::pose_from_stored_xyz_quat_wxyz(
                    [g[0], g[1], g[2]],
                    [g[3], g[4], g[5], g[6]],
                )
                .map_err(|e| bad(format!("grasps[{i}]: {e}")))
            })
            .collect::<Result<Vec<_>>>()?;
        if let Some(&i) = f.contact.iter().find(|&&i| i >= grasps.len()) {
            return Err(bad(format!(
                "contact index {i} beyond the {} grasps",
                grasps.len()
            )));
        }
        if f.origins.len() != grasps.len()
            || f.origins.iter().any(|(c, _)| *c >= f.configurations.len())
        {
            return Err(bad(format!(
                "{} origins for {} grasps and {} configurations",
                f.origins.len(),
                grasps.len(),
                f.configurations.len()
            )));
        }
        let seed_grasp = f
            .seed_grasp
            .map(|g| {
                crate::error::check_finite(&file, "seed_grasp", &g)?;
                crate::math::pose_from_stored_xyz_quat_wxyz(
                    [g[0], g[1], g[2]],
                    [g[3], g[4], g[5], g[6]],
                )
                .map_err(|e| bad(format!("seed_grasp: {e}")))
            })
            .transpose()?;
        Ok(GraspSet {
            grasps,
            contact: f.contact,
            configurations: f.configurations,
            origins: f.origins,
            stats: f.stats,
            seed: f.seed,
            seed_grasp,
            options: f.options,
            geometry_hash: f.geometry_hash,
            scene: f.scene,
        })
    }

    /// Whether this set was made with these options and seed (for cache reuse).
    pub fn made_with(&self, opts: &GraspOptions, seed: u64) -> bool {
        &self.options == opts && self.seed == seed
    }

    /// Whether the set grew from `seed_grasp` (to 1e-9 m and rad; a set that does not
    /// record its seed grasp did not).
    pub fn grew_from(&self, seed_grasp: &Pose) -> bool {
        self.seed_grasp.is_some_and(|g| {
            let d = g.inverse() * seed_grasp;
            d.translation.vector.norm() <= 1e-9 && d.rotation.angle() <= 1e-9
        })
    }

    /// Whether the file at `path` holds a set for this geometry, `opts`, `seed` and
    /// `seed_grasp`, and why not.
    pub fn cache_state(
        problem: &Problem,
        seed_grasp: &Pose,
        opts: &GraspOptions,
        seed: u64,
        path: &Path,
    ) -> CacheState {
        if !path.exists() {
            return CacheState::Missing;
        }
        match Self::load(problem, path) {
            Ok(set) if !set.made_with(opts, seed) => CacheState::Stale(
                "it was made with other [grasps] options or another seed".to_string(),
            ),
            Ok(set) if set.seed_grasp.is_none() => CacheState::Stale(
                "it does not record the seed grasp it grew from (an older cage wrote it)"
                    .to_string(),
            ),
            Ok(set) if !set.grew_from(seed_grasp) => CacheState::Stale(
                "it grew from another seed grasp ([seed_grasp] has changed since)".to_string(),
            ),
            Ok(set) => CacheState::Fits(Box::new(set)),
            Err(e) => CacheState::Stale(e.to_string()),
        }
    }

    /// The one grasp-cache policy (used by `cage plan`, `cage grasps` and Python): the set
    /// in `path` when it fits (this geometry, `opts`, `seed` and `seed_grasp`) and `force`
    /// is off; else a
    /// set generated from `seed_grasp`, saved to `path` when no file is there or `force` is
    /// on. A file that does not fit is never overwritten without `force`: the fresh set is
    /// returned with [`GraspSource::Regenerated`] saying why (for a warning).
    #[allow(clippy::too_many_arguments)]
    pub fn cached(
        problem: &Problem,
        seed_grasp: &Pose,
        opts: &GraspOptions,
        seed: u64,
        path: &Path,
        force: bool,
        progress: &dyn Progress,
    ) -> Result<(GraspSet, GraspSource)> {
        let path = path.to_path_buf();
        if !force {
            match Self::cache_state(problem, seed_grasp, opts, seed, &path) {
                CacheState::Fits(set) => return Ok((*set, GraspSource::Loaded(path))),
                CacheState::Stale(reason) => {
                    let set = Self::generate(problem, seed_grasp, opts, seed, progress)?;
                    return Ok((set, GraspSource::Regenerated { path, reason }));
                }
                CacheState::Missing => {}
            }
        }
        let set = Self::generate(problem, seed_grasp, opts, seed, progress)?;
        set.save(problem, &path)?;
        Ok((set, GraspSource::Generated(path)))
    }
}

/// What a grasp cache file holds (see [`GraspSet::cache_state`]).
#[derive(Debug, Clone, PartialEq)]
pub enum CacheState {
    /// No file.
    Missing,
    /// A set made for this geometry, these options and this seed.
    Fits(Box<GraspSet>),
    /// A file that does not fit, and why.
    Stale(String),
}

/// Where [`GraspSet::cached`] got its set.
#[derive(Debug, Clone, PartialEq)]
pub enum GraspSource {
    /// Read from the up-to-date cache file.
    Loaded(PathBuf),
    /// Generated and saved to the (new) cache file.
    Generated(PathBuf),
    /// Generated in memory: the cache file exists but does not fit (the reason); it was left
    /// as it is (`cage grasps SCENE --force` replaces it).
    Regenerated { path: PathBuf, reason: String },
    /// Generated in memory, with no cache file to use (a problem made in code).
    InMemory,
}

impl GraspSource {
    /// A warning for the user, when there is one.
    pub fn warning(&self) -> Option<String> {
        match self {
            GraspSource::Regenerated { path, reason } => Some(format!(
                "{} does not fit this problem ({reason}); using a freshly generated set and leaving the file as it is (generate with force to replace it)",
                path.display()
            )),
            _ => None,
        }
    }
}
