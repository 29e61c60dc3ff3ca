//! Issue 4's must-show, guarded: with every default (seed 1, 12 runs, 10,000 ticks,
//! the default critic — `Min` range reading at 0.25, `Selector` merge), Crill-MLP and
//! MERGe v1 each complete at least 11 of 12 runs of `crill-lights`; and the range
//! critic is not silenced on the way (it punishes on ≥ 5 % of the mixtures' ticks, as
//! it does for Crill), so the result is not bought by switching obstacle avoidance off.

use host_sim::experiments::{self, Settings};
use host_sim::report::VariantReport;

fn range_punished_share(v: &VariantReport) -> f64 {
    let punished: u64 = v.punished_by.iter().map(|p| u64::from(p[1])).sum();
    let ticks: u64 = v.ticks_run.iter().map(|t| u64::from(*t)).sum();
    punished as f64 / ticks.max(1) as f64
}

#[test]
fn crill_mlp_and_merge_v1_complete_11_of_12_with_the_default_critic() {
    let exp = experiments::experiment("merge").expect("merge experiment");
    let settings = Settings {
        variants: Some(vec!["crill-mlp".into(), "merge-v1".into()]),
        progress: false,
        ..Settings::default()
    };
    let report = experiments::run(&exp, &settings).expect("experiment runs");
    assert_eq!(report.tick_limit, 10_000);
    assert_eq!(report.variants.len(), 2);
    for v in &report.variants {
        assert_eq!(v.runs, 12, "{}", v.name);
        assert!(
            v.successes >= 11,
            "{}: {} of 12 completed (furthest lights {:?})",
            v.name,
            v.successes,
            v.furthest_light
        );
        let share = range_punished_share(v);
        assert!(
            share >= 0.05,
            "{}: the range critic punished on only {:.1} % of ticks",
            v.name,
            share * 100.0
        );
    }
}
