#![doc = include_str!("../README.md")]
//!
//! This crate is a facade: it re-exports [`cage_core`] so that a Rust controller depends on
//! one crate.
pub use cage_core::*;

#[doc(hidden)]
pub mod fuzzing;
