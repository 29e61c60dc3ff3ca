//! What a study of the thesis is, as data: its [`Variant`]s, world, goal and the
//! thesis' numbers to compare with ([`Experiment`]). The definitions themselves are in
//! [`crate::experiments`]; running them too. This module sits below both the runner
//! and the reports, so [`crate::report`] can name a study without depending on how it
//! is run.

use protocol::{ControllerConfig, ControllerKind};

use crate::link::Goal;

/// One arm of an experiment.
#[derive(Clone, Debug, PartialEq)]
pub struct Variant {
    /// Name in reports and `--variants` (`crill-mlp`, `merge-v1`, …).
    pub name: &'static str,
    /// The controller.
    pub kind: ControllerKind,
    /// Its configuration.
    pub config: ControllerConfig,
    /// One line for the report.
    pub summary: &'static str,
}

/// A row of the thesis' table for one of our variants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThesisRow {
    /// Our variant's name.
    pub variant: &'static str,
    /// The thesis' label of the row.
    pub label: &'static str,
    /// Runs completed, percent.
    pub completed_pct: Option<f64>,
    /// Mean ticks of successful runs.
    pub mean: Option<f64>,
    /// Standard deviation.
    pub sd: Option<f64>,
}

/// An experiment definition.
#[derive(Clone, Debug, PartialEq)]
pub struct Experiment {
    /// `crill`, `merge`, `meeden`.
    pub name: &'static str,
    /// Title for reports.
    pub title: &'static str,
    /// Built-in world used unless `--world` says otherwise.
    pub default_world: &'static str,
    /// All variants, in report order.
    pub variants: Vec<Variant>,
    /// When a run succeeds.
    pub goal: Goal,
    /// Stop a run at success (false: run to the tick limit, for learning curves).
    pub stop_on_success: bool,
    /// Ticks per learning-curve bucket.
    pub curve_bucket: u32,
    /// Tick limit when neither `--tick-limit` nor the world's `max_ticks` gives one.
    pub default_tick_limit: Option<u32>,
    /// The thesis table compared with (`"Table 2"`), if any.
    pub thesis_table: Option<&'static str>,
    /// Its rows.
    pub thesis: Vec<ThesisRow>,
}

impl Experiment {
    /// The variant called `name`.
    pub fn variant(&self, name: &str) -> Option<&Variant> {
        self.variants.iter().find(|v| v.name == name)
    }

    /// The thesis row of variant `name`.
    pub fn thesis_row(&self, name: &str) -> Option<&ThesisRow> {
        self.thesis.iter().find(|r| r.variant == name)
    }
}
