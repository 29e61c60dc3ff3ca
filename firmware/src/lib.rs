#![no_std]
#![forbid(unsafe_code)]
#![warn(missing_docs)]
#![doc = include_str!("../README.md")]

pub mod control_loop;
pub mod controllers;
/// The critic is a part of every controller ([`controllers::critic`]); this path is kept.
pub use controllers::critic;
pub mod learning;
pub mod link;
pub mod math;
pub mod nets;
pub mod rng;
