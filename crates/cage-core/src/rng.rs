//! Random streams: every random number cage draws comes from one stream named here.
//!
//! Entry point: [`stream`]`(seed, `[`Stream`]`)`. A stream is a function of the user's seed
//! and its domain only, never of thread count or call order, so grasp sets, plans and
//! experiments repeat bit for bit on any number of threads, from Rust, the CLI or Python.
//!
//! Each domain maps to a key pair `(a, b)` mixed with the seed. The keys of different
//! domains never coincide: grasp trees use `(configuration, 0)` and robustness tests
//! `(configuration, node + 1)` with `configuration < 100` (the `[grasps]` bound), and every
//! other domain has its own `a` at or above [`DOMAIN_BASE`]. (Before this module the
//! seed-grasp check drew from `(99, 0)`, the stream of tree 99.)

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

/// First key of the named (non-grasp-tree) domains.
pub const DOMAIN_BASE: u64 = 1 << 40;

/// The domain of a stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Stream {
    /// The RRT of grasp-set configuration `configuration` (< 100).
    GraspTree { configuration: usize },
    /// The robustness test of node `node` of tree `configuration`.
    RobustTest { configuration: usize, node: usize },
    /// The cage test of the seed grasp at configuration `configuration`.
    SeedCheck { configuration: usize },
    /// A cage or robustness test asked for directly (CLI, Python), not during generation.
    Query,
    /// The random base placement of experiment trial `trial`.
    Placement { trial: usize },
    /// The planner seed of experiment trial `trial`.
    TrialSeed { trial: usize },
    /// The Randomized A* planner's draws.
    Randomized,
    /// Free motion `segment` of a whole task (RRT-Connect and shortcutting).
    Motion { segment: usize },
    /// A base-error study's draws (`trial` = 0) and trial `trial - 1`'s measurement noise.
    BaseError { trial: usize },
}

impl Stream {
    /// The key pair mixed with the seed.
    fn keys(self) -> (u64, u64) {
        match self {
            Stream::GraspTree { configuration } => (configuration as u64, 0),
            Stream::RobustTest {
                configuration,
                node,
            } => (configuration as u64, node as u64 + 1),
            // Kept from before this module so that experiment records do not change.
            Stream::Placement { trial } => (0x5eed_91ace, trial as u64),
            Stream::TrialSeed { trial } => (0x7121a1, trial as u64),
            Stream::SeedCheck { configuration } => (DOMAIN_BASE + 1, configuration as u64),
            Stream::Query => (DOMAIN_BASE + 2, 0),
            Stream::Randomized => (DOMAIN_BASE + 3, 0),
            Stream::Motion { segment } => (DOMAIN_BASE + 4, segment as u64),
            Stream::BaseError { trial } => (DOMAIN_BASE + 5, trial as u64),
        }
    }
}

/// The stream of `domain` for `seed`.
pub fn stream(seed: u64, domain: Stream) -> Pcg64Mcg {
    if domain == Stream::Randomized {
        // The planner's stream as it was before this module (plans and README figures stay).
        return Pcg64Mcg::seed_from_u64(seed ^ 0x5eed_a57a);
    }
    let (a, b) = domain.keys();
    // SplitMix-style mixing of (seed, a, b) into one stream seed.
    let mut z =
        seed ^ a.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ b.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    Pcg64Mcg::seed_from_u64(z ^ (z >> 31))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;
    use std::collections::HashSet;

    #[test]
    fn domains_have_distinct_keys() {
        let mut seen = HashSet::new();
        let mut all = vec![Stream::Query, Stream::Randomized];
        all.extend((0..10).map(|segment| Stream::Motion { segment }));
        for c in 0..100 {
            all.push(Stream::GraspTree { configuration: c });
            all.push(Stream::SeedCheck { configuration: c });
            for n in 0..50 {
                all.push(Stream::RobustTest {
                    configuration: c,
                    node: n,
                });
            }
        }
        for t in 0..1000 {
            all.push(Stream::Placement { trial: t });
            all.push(Stream::TrialSeed { trial: t });
            all.push(Stream::BaseError { trial: t });
        }
        for d in all {
            assert!(seen.insert(d.keys()), "{d:?} shares its keys");
        }
    }

    #[test]
    fn seed_check_is_not_tree_99() {
        let a: u64 = stream(0, Stream::SeedCheck { configuration: 0 }).random();
        let b: u64 = stream(0, Stream::GraspTree { configuration: 99 }).random();
        assert_ne!(a, b);
    }
}
