//! `host-sim experiment merge`: thesis table 6 — Crill (MLP) against the mixtures of
//! experts: MERGe v1 (3 × 12-input MLP experts, SRN gate), MERGe v2 (3 × 4-input
//! experts, each on its own modality, SRN gate) and ME (feed-forward gate).
//!
//! 12 runs each by default on `crill-lights`, tick limit 10,000 (ch. 7: a run without
//! progress by 10,000 ticks is unsuccessful). `crill-mlp` here is the same variant with
//! the same seeds as in [`super::crill`], so its row equals table 2's.

use protocol::{ControllerConfig, ControllerKind};

use super::{Experiment, ThesisRow, Variant};
use crate::link::Goal;

/// The table 6 variants (report order).
pub fn variants() -> Vec<Variant> {
    use ControllerKind as K;
    let v = |name, kind, summary| Variant {
        name,
        kind,
        config: ControllerConfig::default(),
        summary,
    };
    vec![
        v("crill-mlp", K::CrillMlp, "Crill, 3 × MLP 12-4-3 modules"),
        v(
            "merge-v1",
            K::MergeV1,
            "MERGe v1: 3 × MLP 12-4-3 experts, SRN gate 12+4 → 4 → 3 softmax",
        ),
        v(
            "merge-v2",
            K::MergeV2,
            "MERGe v2: 3 × MLP 4-4-3 experts (own modality), SRN gate 12+4 → 4 → 3 softmax",
        ),
        v(
            "me",
            K::Me,
            "ME: 3 × MLP 12-4-3 experts, feed-forward gate 12-4-3 softmax",
        ),
    ]
}

/// Table 6.
pub fn thesis() -> Vec<ThesisRow> {
    vec![
        ThesisRow {
            variant: "crill-mlp",
            label: "Crill (MLP)",
            completed_pct: Some(100.0),
            mean: Some(1745.0),
            sd: None,
        },
        ThesisRow {
            variant: "merge-v1",
            label: "MERGe v1 (3 × 12 inputs)",
            completed_pct: Some(100.0),
            mean: Some(1835.41),
            sd: Some(108.10),
        },
        ThesisRow {
            variant: "merge-v2",
            label: "MERGe v2 (3 × 4 inputs)",
            completed_pct: Some(50.0),
            mean: Some(1267.16),
            sd: Some(125.69),
        },
        ThesisRow {
            variant: "me",
            label: "ME (3 × 12, feedforward gate)",
            completed_pct: Some(0.0),
            mean: None,
            sd: None,
        },
    ]
}

/// The experiment.
pub fn experiment() -> Experiment {
    Experiment {
        name: "merge",
        title: "Crill against mixtures of experts on the light sequence (thesis table 6)",
        default_world: "crill-lights",
        variants: variants(),
        goal: Goal::FinalLight,
        stop_on_success: true,
        curve_bucket: 250,
        default_tick_limit: None,
        thesis_table: Some("Table 6"),
        thesis: thesis(),
    }
}
