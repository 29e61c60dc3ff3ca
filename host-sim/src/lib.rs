#![doc = include_str!("../../README.md")]
#![warn(missing_docs)]

pub mod bench;
pub mod cli;
pub mod delayed;
pub mod draw;
pub mod experiments;
pub mod footprint;
pub mod limits;
pub mod link;
pub mod outputs;
pub mod plots;
pub mod render;
pub mod report;
pub mod runner;
pub mod study;
pub mod validate;
pub mod view;
pub mod world;
