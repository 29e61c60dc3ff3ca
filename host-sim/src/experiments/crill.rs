//! `host-sim experiment crill`: thesis table 2 — Crill's four module variants on the
//! light-sequence task, plus the modality-limited Crill ("proved disastrous") and the
//! other reading of fig. 13.
//!
//! Variants (12 runs each by default, on `crill-lights`, tick limit 10,000):
//! `crill-mlp`, `crill-srn`, `crill-slp-fb`, `crill-slp` (table 1 v1, v2, v4, v3) with
//! the default fig.-13 reading [`ModuleTraining::Prose`] (after a punishment only the
//! module that drove learns, otherwise all three); `crill-modal` (MLP 4-4-3 modules,
//! each seeing only its own modality); `crill-mlp-figure13` (MLP modules, fig. 13's
//! pseudo-code reading: after a punishment all modules learn, otherwise only the one
//! that drove).

use protocol::{ControllerConfig, ControllerKind, ModuleTraining};

use super::{Experiment, ThesisRow, Variant};
use crate::link::Goal;

fn variant(
    name: &'static str,
    kind: ControllerKind,
    training: ModuleTraining,
    summary: &'static str,
) -> Variant {
    Variant {
        name,
        kind,
        config: ControllerConfig {
            module_training: training,
            ..ControllerConfig::default()
        },
        summary,
    }
}

/// The Crill variants (report order).
pub fn variants() -> Vec<Variant> {
    use ControllerKind as K;
    use ModuleTraining::{Figure13, Prose};
    vec![
        variant(
            "crill-mlp",
            K::CrillMlp,
            Prose,
            "3 × MLP 12-4-3 modules (table 1 v1)",
        ),
        variant(
            "crill-srn",
            K::CrillSrn,
            Prose,
            "3 × SRN 12+4 ctx → 4 → 3 modules (table 1 v2)",
        ),
        variant(
            "crill-slp-fb",
            K::CrillSlpFb,
            Prose,
            "3 × SLP 12+3 output feedback → 3 modules (table 1 v4)",
        ),
        variant(
            "crill-slp",
            K::CrillSlp,
            Prose,
            "3 × SLP 12 → 3 modules (table 1 v3)",
        ),
        variant(
            "crill-modal",
            K::CrillModal,
            Prose,
            "3 × MLP 4-4-3 modules, each limited to its own modality's 4 inputs",
        ),
        variant(
            "crill-mlp-figure13",
            K::CrillMlp,
            Figure13,
            "crill-mlp with fig. 13's reading: punishment → all modules learn, else only the driver",
        ),
    ]
}

/// Table 2 and the modality-limited remark.
pub fn thesis() -> Vec<ThesisRow> {
    vec![
        ThesisRow {
            variant: "crill-mlp",
            label: "MLP",
            completed_pct: Some(100.0),
            mean: Some(1745.33),
            sd: Some(75.07),
        },
        ThesisRow {
            variant: "crill-srn",
            label: "SRN",
            completed_pct: Some(100.0),
            mean: Some(3378.83),
            sd: Some(108.82),
        },
        ThesisRow {
            variant: "crill-slp-fb",
            label: "SLP with output feedback",
            completed_pct: Some(100.0),
            mean: Some(5800.16),
            sd: Some(265.86),
        },
        ThesisRow {
            variant: "crill-slp",
            label: "SLP",
            completed_pct: Some(75.0),
            mean: Some(13042.44),
            sd: Some(3773.70),
        },
        ThesisRow {
            variant: "crill-modal",
            label: "modality-limited modules (text: \"proved disastrous\", usually failed beyond light 2)",
            completed_pct: None,
            mean: None,
            sd: None,
        },
    ]
}

/// The experiment.
pub fn experiment() -> Experiment {
    Experiment {
        name: "crill",
        title: "Crill module variants on the light sequence (thesis table 2)",
        default_world: "crill-lights",
        variants: variants(),
        goal: Goal::FinalLight,
        stop_on_success: true,
        curve_bucket: 250,
        default_tick_limit: None,
        thesis_table: Some("Table 2"),
        thesis: thesis(),
    }
}
