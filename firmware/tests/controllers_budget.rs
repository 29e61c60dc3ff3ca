//! Every ch. 6/7 controller fits the 2,048-byte state budget (`size_of`, everything a
//! board holds in RAM for it), and the footprint table agrees with the types.

// Test code may panic and cast freely: the panic contract (`[workspace.lints]`,
// protocol/README.md "Panic contract") is for library code.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing,
    clippy::cast_possible_truncation,
    clippy::cast_sign_loss,
    clippy::cast_possible_wrap,
    clippy::cast_precision_loss,
    clippy::cast_lossless
)]

use firmware::controllers::{
    AnyController, BUDGET_BYTES, Controller, CrillMlp, CrillModal, CrillSlp, CrillSlpFb, CrillSrn,
    Me, Meeden, MergeV1, MergeV2,
};
use protocol::{ControllerConfig, ControllerKind};

#[test]
fn every_chapter_6_and_7_controller_fits_2048_bytes() {
    let sizes = [
        ("crill-mlp", size_of::<CrillMlp>()),
        ("crill-srn", size_of::<CrillSrn>()),
        ("crill-slp-fb", size_of::<CrillSlpFb>()),
        ("crill-slp", size_of::<CrillSlp>()),
        ("crill-modal", size_of::<CrillModal>()),
        ("me", size_of::<Me>()),
        ("merge-v1", size_of::<MergeV1>()),
        ("merge-v2", size_of::<MergeV2>()),
    ];
    for (name, bytes) in sizes {
        println!("{name}: {bytes} bytes");
        assert!(
            bytes <= BUDGET_BYTES,
            "{name} holds {bytes} bytes > {BUDGET_BYTES}"
        );
    }
    println!("meeden: {} bytes", size_of::<Meeden>());
    println!("AnyController: {} bytes", size_of::<AnyController>());
}

#[test]
fn footprint_table_matches_the_types_and_budgets() {
    let cfg = ControllerConfig::default();
    for f in AnyController::FOOTPRINT {
        let c = AnyController::new(f.kind, &cfg, 7).expect("offered kind builds");
        assert_eq!(c.state_bytes(), f.state_bytes, "{}", f.kind);
        assert_eq!(c.state_words(), f.state_words, "{}", f.kind);
        if CH67.contains(&f.kind) {
            assert_eq!(f.budget_bytes, Some(BUDGET_BYTES), "{}", f.kind);
        }
        if let Some(b) = f.budget_bytes {
            assert!(f.state_bytes <= b, "{} over budget", f.kind);
        }
    }
    for kind in CH67.iter().chain([ControllerKind::Meeden].iter()) {
        assert!(AnyController::is_available(*kind), "{kind} not offered");
    }
}

/// The chapter 6/7 controllers, held to the budget.
const CH67: [ControllerKind; 8] = [
    ControllerKind::CrillMlp,
    ControllerKind::CrillSrn,
    ControllerKind::CrillSlpFb,
    ControllerKind::CrillSlp,
    ControllerKind::CrillModal,
    ControllerKind::Me,
    ControllerKind::MergeV1,
    ControllerKind::MergeV2,
];
