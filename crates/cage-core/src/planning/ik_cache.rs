//! One run's cache of closed-form IK answers: for a non-redundant arm with a closed form,
//! every in-limit solution of a target, and each solution's collision verdict once it has
//! been checked, keyed by the exact target (base frame), object configuration and allowed
//! contacts.
//!
//! Entry point (crate-internal): [`SolutionCache`] — [`SolutionCache::look`],
//! [`SolutionCache::insert`], then [`SolutionCache::solution`] / [`SolutionCache::verdict`]
//! / [`SolutionCache::set_verdict`] on the entry found.
//!
//! A closed form's answer for a target is a finite set that does not depend on the seed; a
//! query "the collision-free solution nearest q within ε2" only orders that set by q. The
//! searches ask it again and again: every parent at one object configuration offers the
//! same grasps to its children, so the same (configuration, grasp) is solved from many
//! parents. The cache answers repeats (from the third query of a target on) with a sort of
//! at most 64 distances and no collision check, and it cannot change an answer: the key is exact (bit patterns), and a verdict is
//! the collision test's own result for that configuration.

use rustc_hash::FxHashMap;

use crate::collision::Contacts;
use crate::ik::Solutions;
use crate::math::{Pose, Real};

/// A cap on the solutions held (about 32 MB of joint values for a 6-DOF arm): a search
/// that outgrows it keeps solving directly.
const MAX_VALUES: usize = 4 << 20;

/// A cap on the targets remembered (asked once or cached): a run that outgrows it answers
/// new targets directly, so memory stays bounded however long a search runs.
const MAX_TARGETS: usize = 1 << 20;

/// Objects with more joints than this are not cached (the key is a fixed array: no
/// allocation per query).
const MAX_RHO: usize = 4;

/// A solution's collision verdict.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub(crate) enum Verdict {
    Unknown,
    Free,
    Hit,
}

#[derive(Clone, Copy)]
struct Entry {
    start: u32,
    len: u16,
}

/// See the module docs. Lives in one planning run's `Search`; never shared.
pub(crate) struct SolutionCache {
    dof: usize,
    /// `None`: asked once, answered directly (most targets of a short search are asked
    /// once, and a direct solve prunes branches beyond ε2 that the cache has to keep).
    map: FxHashMap<Key, Option<Entry>>,
    q: Vec<Real>,
    verdicts: Vec<Verdict>,
}

/// Target (translation, quaternion), object configuration and allowed contacts, as bits.
#[derive(PartialEq, Eq, Hash)]
struct Key {
    pose: [u64; 7],
    rho: [u64; MAX_RHO],
    allow: u64,
}

/// What [`SolutionCache::look`] found.
pub(crate) enum Look {
    /// Never asked: answer directly.
    First,
    /// Asked once before: solve every branch and [`SolutionCache::insert`] them.
    Again,
    Cached(Found),
}

/// The entry of one target in a [`SolutionCache`].
#[derive(Clone, Copy)]
pub(crate) struct Found(Entry);

impl Found {
    pub fn len(self) -> usize {
        self.0.len as usize
    }
}

fn key(target: &Pose, rho: &[Real], allow: Contacts) -> Option<Key> {
    if rho.len() > MAX_RHO {
        return None;
    }
    let t = &target.translation.vector;
    let r = target.rotation.quaternion().coords;
    // Unused places hold a NaN pattern no configuration has; the length is implied.
    let mut bits = [u64::MAX; MAX_RHO];
    for (b, v) in bits.iter_mut().zip(rho) {
        *b = v.to_bits();
    }
    Some(Key {
        pose: [
            t.x.to_bits(),
            t.y.to_bits(),
            t.z.to_bits(),
            r.x.to_bits(),
            r.y.to_bits(),
            r.z.to_bits(),
            r.w.to_bits(),
        ],
        rho: bits,
        allow: match allow {
            Contacts::All => 0,
            Contacts::HandOnHandle => 1,
            Contacts::HandOnObstacle(e) => 2 + e as u64,
        },
    })
}

impl SolutionCache {
    pub fn new(dof: usize) -> Self {
        SolutionCache {
            dof,
            map: FxHashMap::default(),
            q: Vec::new(),
            verdicts: Vec::new(),
        }
    }

    /// What the cache knows of `target` (base frame) with the object at `rho`; `eager`:
    /// a target never asked is to be cached at once ([`Look::Again`], not [`Look::First`]).
    pub fn look(&mut self, target: &Pose, rho: &[Real], allow: Contacts, eager: bool) -> Look {
        let Some(k) = key(target, rho, allow) else {
            return Look::First;
        };
        match self.map.get(&k) {
            Some(Some(e)) => Look::Cached(Found(*e)),
            Some(None) => Look::Again,
            None if self.map.len() >= MAX_TARGETS => Look::First,
            None if eager => Look::Again,
            None => {
                self.map.insert(k, None);
                Look::First
            }
        }
    }

    /// Stores every solution of `target` (asked before: [`Look::Again`]); `None` when the
    /// cache is full (the caller then answers from `sols` directly).
    pub fn insert(
        &mut self,
        target: &Pose,
        rho: &[Real],
        allow: Contacts,
        sols: &Solutions,
    ) -> Option<Found> {
        let k = key(target, rho, allow)?;
        let n = sols.len();
        if self.q.len() + n * self.dof > MAX_VALUES || n > u16::MAX as usize {
            return None;
        }
        let e = Entry {
            start: (self.verdicts.len()) as u32,
            len: n as u16,
        };
        for s in sols.iter() {
            self.q.extend_from_slice(s);
        }
        self.verdicts
            .resize(self.verdicts.len() + n, Verdict::Unknown);
        self.map.insert(k, Some(e));
        Some(Found(e))
    }

    /// Solution `i` of an entry.
    pub fn solution(&self, f: Found, i: usize) -> &[Real] {
        let k = f.0.start as usize + i;
        &self.q[k * self.dof..(k + 1) * self.dof]
    }

    pub fn verdict(&self, f: Found, i: usize) -> Verdict {
        self.verdicts[f.0.start as usize + i]
    }

    pub fn set_verdict(&mut self, f: Found, i: usize, v: Verdict) {
        self.verdicts[f.0.start as usize + i] = v;
    }
}
