//! `cage`: manipulation planning with caging grasps.
//!
//! This crate is a facade: it re-exports [`cage_core`] so that a Rust controller
//! depends on one crate. See the README for the method and the command line.
pub use cage_core::*;
