//! The base error a plan survives (filled below).
