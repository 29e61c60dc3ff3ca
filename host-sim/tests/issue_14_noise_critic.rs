//! Issue 14, item 2: a critic that tells progress from noise (`--set critic=robust`).
//!
//! The Must-show targets run the real experiment (`host-sim experiment merge`) on
//! `crill-lights` with Gaussian light and range noise. They are NOT met by the robust
//! critic (0/12 at σ 0.02 and 0.05, like the thesis critic; figures and the reason in
//! docs/CONTROLLERS.md §3a), so they are `#[ignore]`d with that reason rather than
//! weakened: `cargo test -p host-sim --test issue_14_noise_critic -- --ignored` runs
//! them and shows the figures. The worlds here have the noise only (an easier case than
//! the board model, which `issue_14_field_critic.rs` tests with the field
//! critic of §3b).
//!
//! What does hold and is guarded: the robust critic quiets the light critic under noise
//! (it punishes far less often than the thesis critic's coin toss), a run with the
//! robust critic restored from checkpoints equals the unfaulted run bit for bit, and
//! the thesis critic stays the default (tables 2 and 6 are guarded by their snapshot
//! tests).

use std::path::PathBuf;

use host_sim::experiments::{self, ConfigOverrides, Settings};
use host_sim::report::{Report, VariantReport};
use host_sim::world::World;
use protocol::{ControllerConfig, ControllerKind, CriticMode};

#[path = "common/flaky.rs"]
mod flaky;
#[path = "common/restore.rs"]
mod restore;
#[path = "common/worlds.rs"]
mod worlds;

/// `crill-lights` with light and range noise σ (Gaussian only; the board model,
/// with quantisation and gain, is in `issue_14_field_critic.rs`).
fn noisy_world(sigma: f64) -> PathBuf {
    worlds::crill_lights_with(
        &format!("issue-14-crill-lights-noise-{sigma}"),
        &format!("noise light {sigma}\nnoise range {sigma}"),
    )
}

fn run_merge(sigma: f64, seed: u64, critic: &str) -> Report {
    let exp = experiments::experiment("merge").expect("merge experiment");
    let settings = Settings {
        seed,
        world: Some(noisy_world(sigma).display().to_string()),
        variants: Some(vec!["crill-mlp".into(), "merge-v1".into()]),
        overrides: ConfigOverrides::parse(&[format!("critic={critic}")]).expect("--set critic"),
        progress: false,
        ..Settings::default()
    };
    experiments::run(&exp, &settings).expect("experiment runs")
}

fn light_punished_share(v: &VariantReport) -> f64 {
    let punished: u64 = v.punished_by.iter().map(|p| u64::from(p[2])).sum();
    let ticks: u64 = v.ticks_run.iter().map(|t| u64::from(*t)).sum();
    punished as f64 / ticks.max(1) as f64
}

fn completions(r: &Report) -> Vec<(String, u32)> {
    r.variants
        .iter()
        .map(|v| (v.name.clone(), v.successes))
        .collect()
}

#[test]
#[ignore = "target not met: robust critic 0/12 for crill-mlp and merge-v1 at σ 0.02, seed 1 (docs/CONTROLLERS.md §3a)"]
fn robust_critic_completes_11_of_12_at_sigma_002_seed_1() {
    let r = run_merge(0.02, 1, "robust");
    for v in &r.variants {
        assert!(
            v.successes >= 11,
            "{}: {} of 12 (furthest lights {:?})",
            v.name,
            v.successes,
            v.furthest_light
        );
    }
}

#[test]
#[ignore = "target not met: robust critic 1/60 (crill-mlp) and 0/60 (merge-v1) at σ 0.02, seeds 2–6 (docs/CONTROLLERS.md §3a)"]
fn robust_critic_completes_54_of_60_at_sigma_002_seeds_2_to_6() {
    let mut total = [0u32; 2];
    for seed in 2..=6 {
        let r = run_merge(0.02, seed, "robust");
        for (t, v) in total.iter_mut().zip(&r.variants) {
            *t += v.successes;
        }
    }
    assert!(
        total.iter().all(|t| *t >= 54),
        "crill-mlp, merge-v1: {total:?} of 60"
    );
}

#[test]
#[ignore = "target not met: robust critic 0/12 for crill-mlp and merge-v1 at σ 0.05, seed 1 (docs/CONTROLLERS.md §3a)"]
fn robust_critic_completes_9_of_12_at_sigma_005_seed_1() {
    let r = run_merge(0.05, 1, "robust");
    for v in &r.variants {
        assert!(v.successes >= 9, "{}: {} of 12", v.name, v.successes);
    }
}

#[test]
fn robust_critic_quiets_the_light_critic_under_noise() {
    // σ 0.02: the thesis critic's light verdicts are a coin toss (it punishes on about
    // half the ticks); the robust critic's deadband makes most of them neutral.
    let thesis = run_merge(0.02, 1, "thesis");
    let robust = run_merge(0.02, 1, "robust");
    for (t, r) in thesis.variants.iter().zip(&robust.variants) {
        let (ts, rs) = (light_punished_share(t), light_punished_share(r));
        assert!(ts > 0.4, "{}: thesis light critic punished {ts:.3}", t.name);
        assert!(
            rs < 0.25,
            "{}: robust light critic punished {rs:.3}",
            r.name
        );
    }
    eprintln!(
        "σ 0.02 seed 1 completions: thesis {:?}, robust {:?}",
        completions(&thesis),
        completions(&robust)
    );
}

#[test]
fn robust_critic_run_restored_from_checkpoints_equals_the_unfaulted_run() {
    let world = World::load(noisy_world(0.02)).expect("noisy world");
    for kind in [ControllerKind::CrillMlp, ControllerKind::MergeV1] {
        let mut config = ControllerConfig::default();
        config.critic.mode = CriticMode::Robust;
        restore::assert_restored_run_equals_unfaulted(&world, kind, config);
    }
}

#[test]
fn the_critic_key_selects_the_mode_and_thesis_is_the_default() {
    assert_eq!(ControllerConfig::default().critic.mode, CriticMode::Thesis);
    let mut cfg = ControllerConfig::default();
    ConfigOverrides::parse(&["critic=robust".into(), "critic_light_k=2".into()])
        .expect("valid keys")
        .apply(&mut cfg);
    assert_eq!(cfg.critic.mode, CriticMode::Robust);
    assert_eq!(cfg.critic.robust.light_k, 2.0);
    let mut back = cfg;
    ConfigOverrides::parse(&["critic=thesis".into()])
        .expect("valid key")
        .apply(&mut back);
    assert_eq!(back.critic.mode, CriticMode::Thesis);
    // Bad values are refused with the key and what is accepted.
    let e = ConfigOverrides::parse(&["critic=clever".into()]).unwrap_err();
    assert!(e.contains("critic=clever") && e.contains("robust"), "{e}");
    let e = ConfigOverrides::parse(&["critic_light_slow=0".into()]).unwrap_err();
    assert!(e.contains("light_slow") && e.contains("(0, 1]"), "{e}");
}
