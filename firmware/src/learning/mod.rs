//! Learning rules over [`crate::nets::Net`]: supervised backprop helpers
//! ([`backprop`]), momentum ([`momentum`]), complementary reinforcement backprop
//! ([`crbp`]), truncated backprop through time for the recurrent nets
//! ([`bptt`]) and finite-difference gradient checks ([`gradcheck`]).

pub mod backprop;
pub mod bptt;
pub mod crbp;
pub mod gradcheck;
pub mod momentum;

pub use bptt::{Bptt, Unroll};
pub use crbp::Crbp;
pub use momentum::Momentum;
