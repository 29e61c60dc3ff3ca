//! Score-by-delay charts: drawn by [`crate::plots::score`], re-exported here for the
//! studies.

pub use crate::plots::score::{Series, score_chart, score_chart_sized};
