//! Issue 14: the field critic (`--set critic=field`, docs/CONTROLLERS.md §3b) on the
//! issue's board model — `crill-lights` with light and range σ, a 10-bit ADC on both
//! banks and ±10 % gain miscalibration — against the thesis critic, in the real
//! experiment (`host-sim experiment merge`, 12 runs per variant).
//!
//! What holds and is guarded here: on σ 0.02 the field critic completes many runs
//! where the thesis critic completes none; its exploration while the light is out of
//! sight lifts merge-v1's completions; with quiet but miscalibrated sensors the
//! pair-gain states lift both variants; the noisy board's learner settings
//! (`--set profile=board`: the field critic with η_r 1, η_p 0.2, weights ±0.5) lift
//! both variants under noise; rewarding only moves that head for the light and
//! exploring along an obstacle the light is behind (`heading_cos`, set by the profile)
//! lifts both again; with `profile=board` the σ 0.02 seed 1 target (≥ 11/12 each), the
//! seeds 2–6 target (≥ 54/60 each) and the σ 0.05 target (≥ 9/12 each) are met; a run
//! with the field critic restored from checkpoints equals the unfaulted run bit for bit;
//! a robot whose motor codes are not compass moves is refused with the world named.

// Test code may panic and cast freely (protocol/README.md "Panic contract").
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::ops::RangeInclusive;
use std::path::PathBuf;

use host_sim::experiments::{self, ConfigOverrides, Settings};
use host_sim::report::Report;
use host_sim::world::World;
use protocol::{ControllerConfig, ControllerKind, CriticMode, GateRule};

#[path = "common/flaky.rs"]
mod flaky;
#[path = "common/restore.rs"]
mod restore;
#[path = "common/worlds.rs"]
mod worlds;

/// `crill-lights` with the board model at σ: Gaussian noise σ, 10-bit ADC and
/// ±10 % gain on light and range.
fn board_world(sigma: f64) -> PathBuf {
    worlds::crill_lights_with(
        &format!("issue-14-crill-lights-board-{sigma}"),
        &format!(
            "noise light {sigma}\nnoise range {sigma}\nadc light 10\nadc range 10\n\
             gain light 0.1\ngain range 0.1"
        ),
    )
}

fn run_merge(world: PathBuf, seed: u64, critic: &str) -> Report {
    run_variants(
        world,
        seed,
        &["crill-mlp", "merge-v1"],
        &[&format!("critic={critic}")],
    )
}

/// `experiment merge` of crill-mlp and merge-v1 with the noisy board's configuration
/// (`--set profile=board`, [`ControllerConfig::noisy_board`]).
fn run_board(world: PathBuf, seed: u64) -> Report {
    run_variants(world, seed, &["crill-mlp", "merge-v1"], &["profile=board"])
}

/// `experiment merge` of `variants` with `--set` pairs `sets`.
fn run_variants(world: PathBuf, seed: u64, variants: &[&str], sets: &[&str]) -> Report {
    let exp = experiments::experiment("merge").expect("merge experiment");
    let sets: Vec<String> = sets.iter().map(|s| (*s).to_string()).collect();
    let settings = Settings {
        seed,
        world: Some(world.display().to_string()),
        variants: Some(variants.iter().map(|v| (*v).to_string()).collect()),
        overrides: ConfigOverrides::parse(&sets).expect("--set"),
        progress: false,
        ..Settings::default()
    };
    experiments::run(&exp, &settings).expect("experiment runs")
}

fn successes(r: &Report) -> Vec<u32> {
    r.variants.iter().map(|v| v.successes).collect()
}

/// Completed runs of crill-mlp and merge-v1, each summed over `seeds`, in `world` with
/// `--set` pairs `sets`.
fn totals(world: PathBuf, seeds: RangeInclusive<u64>, sets: &[&str]) -> [u32; 2] {
    let mut total = [0, 0];
    for seed in seeds {
        let r = run_variants(world.clone(), seed, &["crill-mlp", "merge-v1"], sets);
        for (t, s) in total.iter_mut().zip(successes(&r)) {
            *t += s;
        }
    }
    total
}

/// Asserts that each of crill-mlp and merge-v1 completes at least `gain` more of its
/// `of` runs with the setting named first than with the one named second.
fn assert_lifts(with: (&str, [u32; 2]), without: (&str, [u32; 2]), gain: u32, of: u32) {
    for (i, name) in ["crill-mlp", "merge-v1"].iter().enumerate() {
        let (a, b) = (with.1[i], without.1[i]);
        assert!(
            a >= b + gain,
            "{name}: {} {a}, {} {b} of {of}",
            with.0,
            without.0
        );
    }
}

#[test]
fn field_critic_completes_runs_where_the_thesis_critic_completes_none() {
    // Measured (seed 1): thesis 0/12, 0/12; field 9/12 crill-mlp, 9/12 merge-v1.
    let thesis = run_merge(board_world(0.02), 1, "thesis");
    let field = run_merge(board_world(0.02), 1, "field");
    let (t, f) = (successes(&thesis), successes(&field));
    eprintln!("σ 0.02 board model, seed 1: thesis {t:?}, field {f:?} (crill-mlp, merge-v1)");
    assert!(t.iter().sum::<u32>() <= 1, "thesis critic: {t:?}");
    assert!(f.iter().all(|s| *s >= 8), "field critic: {f:?} of 12 each");
}

/// Measured: 12/12 (crill-mlp), 12/12 (merge-v1); before `heading_cos` 10/12, 10/12
/// (seeds 1–40: 477/480, 478/480 against 446, 444).
#[test]
fn board_profile_completes_11_of_12_at_sigma_002_seed_1() {
    let r = run_board(board_world(0.02), 1);
    for v in &r.variants {
        assert!(v.successes >= 11, "{}: {} of 12", v.name, v.successes);
    }
}

/// Measured: 60/60 (crill-mlp), 58/60 (merge-v1); before `heading_cos` 57/60, 56/60; the
/// field critic with the thesis' learner settings 52/60, 47/60.
#[test]
fn board_profile_completes_54_of_60_at_sigma_002_seeds_2_to_6() {
    let total = totals(board_world(0.02), 2..=6, &["profile=board"]);
    assert!(
        total.iter().all(|t| *t >= 54),
        "crill-mlp, merge-v1: {total:?} of 60"
    );
}

/// Measured: 12/12 (crill-mlp), 12/12 (merge-v1); before `heading_cos` 12/12, 11/12; the
/// field critic with the thesis' learner settings 10/12, 9/12.
#[test]
fn board_profile_completes_9_of_12_at_sigma_005_seed_1() {
    let r = run_board(board_world(0.05), 1);
    for v in &r.variants {
        assert!(v.successes >= 9, "{}: {} of 12", v.name, v.successes);
    }
}

/// The noisy board's learner settings (`profile=board` without its `heading_cos`,
/// docs/CONTROLLERS.md §3b "The learner's settings") against the thesis' with the same
/// field critic. Measured at
/// σ 0.05, seeds 7–11 (60 runs per variant): crill-mlp 58 against 44, merge-v1 54
/// against 35 (seeds 1–40 at σ 0.05: +114, +160 of 480). The test asks for half the
/// smaller gain.
#[test]
fn board_learner_settings_lift_completions_under_noise() {
    let sets = ["profile=board", "critic_field_heading_cos=0"];
    let board = totals(board_world(0.05), 7..=11, &sets);
    let field = totals(board_world(0.05), 7..=11, &["critic=field"]);
    eprintln!(
        "σ 0.05, seeds 7–11, crill-mlp / merge-v1: board learner {board:?}, critic=field {field:?} of 60"
    );
    assert_lifts(
        ("the board's learner", board),
        ("critic=field", field),
        7,
        60,
    );
}

/// Moves that head for the light (`heading_cos`, docs/CONTROLLERS.md §3b): what lets
/// the robot leave the local maxima a light behind a wall makes. `profile=board` against
/// the same with `heading_cos` 0, σ 0.02 and σ 0.05, seeds 7–16 (240 runs per variant).
/// Measured: crill-mlp 239 against 228, merge-v1 238 against 217 (seeds 1–40 at σ 0.02:
/// +31, +34 of 480). The test asks for about half the smaller gain.
#[test]
fn heading_for_the_light_lifts_completions_under_noise() {
    let sum = |sets: &[&str]| {
        let (a, b) = (
            totals(board_world(0.02), 7..=16, sets),
            totals(board_world(0.05), 7..=16, sets),
        );
        [a[0] + b[0], a[1] + b[1]]
    };
    let with = sum(&["profile=board"]);
    let without = sum(&["profile=board", "critic_field_heading_cos=0"]);
    eprintln!(
        "σ 0.02 + σ 0.05, seeds 7–16, crill-mlp / merge-v1: heading_cos 0.71 {with:?}, 0 {without:?} of 240"
    );
    assert_lifts(
        ("heading_cos 0.71", with),
        ("heading_cos 0", without),
        6,
        240,
    );
}

/// Exploration while the light is out of sight (docs/CONTROLLERS.md §3b) is what lifts
/// merge-v1 under noise. Measured at σ 0.02, seeds 16–25 (120 runs): 92 completed with it,
/// 78 without (seeds 7–16: 94 against 82). The test asks for half that gain.
#[test]
fn exploration_lifts_merge_v1_completions_under_noise() {
    let count = |sets: &[&str]| -> u32 {
        (16..=25)
            .map(|seed| {
                run_variants(board_world(0.02), seed, &["merge-v1"], sets).variants[0].successes
            })
            .sum()
    };
    let on = count(&["critic=field"]);
    let off = count(&["critic=field", "critic_field_explore=0"]);
    eprintln!("merge-v1, σ 0.02, seeds 16–25: exploration on {on}, off {off} of 120");
    assert!(on >= off + 7, "exploration on {on}, off {off} of 120");
}

/// `crill-lights` with ±10 % gain on light and range and nothing else: quiet sensors
/// that were never calibrated.
fn gain_world() -> PathBuf {
    worlds::crill_lights_with(
        "issue-14-crill-lights-gain",
        "gain light 0.1\ngain range 0.1",
    )
}

/// The pair-gain states (`gain_prior`, docs/CONTROLLERS.md §3b) are what a quiet but
/// miscalibrated board needs. Measured on seeds 1–10 (120 runs per variant): crill-mlp
/// 107 with them against 92 without, merge-v1 95 against 73 (seeds 1–40: +84, +82 of
/// 480). The test asks for about half the smaller gain.
#[test]
fn gain_states_lift_completions_with_miscalibrated_quiet_sensors() {
    let on = totals(
        gain_world(),
        1..=10,
        &["critic=field", "critic_field_gain_prior=1e-5"],
    );
    let off = totals(gain_world(), 1..=10, &["critic=field"]);
    eprintln!(
        "gain only, seeds 1–10, crill-mlp / merge-v1: gain states {on:?}, without {off:?} of 120"
    );
    assert_lifts(("gain states", on), ("without", off), 7, 120);
}

#[test]
fn field_critic_run_restored_from_checkpoints_equals_the_unfaulted_run() {
    let world = World::load(board_world(0.02)).expect("board world");
    for kind in [ControllerKind::CrillMlp, ControllerKind::MergeV1] {
        let mut config = ControllerConfig::default();
        config.critic.mode = CriticMode::Field;
        host_sim::link::layout::fit_odometry(&world, &mut config).expect("absolute robot");
        restore::assert_restored_run_equals_unfaulted(&world, kind, config);
    }
}

#[test]
fn field_critic_reads_the_light_pairs_of_the_nesw_robot_only() {
    let world = World::load(board_world(0.02)).expect("board world");
    let mut config = ControllerConfig::default();
    config.critic.mode = CriticMode::Field;
    config.critic.field.baseline = 0.0;
    host_sim::link::layout::fit_odometry(&world, &mut config).expect("absolute robot");
    assert_eq!(config.critic.field.baseline, 12.0, "2 × radius 6");
    // Light sensors in another order: the pairs are not used.
    let text = std::fs::read_to_string(board_world(0.02)).expect("world text");
    let swapped = text
        .replace("sensor light   0", "sensor light 999")
        .replace("sensor light 180", "sensor light   0")
        .replace("sensor light 999", "sensor light 180");
    let path = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("issue-14-swapped-lights.world");
    std::fs::write(&path, swapped).expect("write");
    let world = World::load(&path).expect("swapped world");
    host_sim::link::layout::fit_odometry(&world, &mut config).expect("absolute robot");
    assert_eq!(config.critic.field.baseline, 0.0);
}

#[test]
fn field_critic_refuses_a_robot_whose_codes_are_not_compass_moves() {
    let exp = experiments::experiment("meeden").expect("meeden experiment");
    let settings = Settings {
        overrides: ConfigOverrides::parse(&["critic=field".into()]).expect("--set critic"),
        progress: false,
        runs: 1,
        ..Settings::default()
    };
    let e = experiments::run(&exp, &settings).unwrap_err().to_string();
    assert!(e.contains("critic=field") && e.contains("absolute"), "{e}");
}

#[test]
fn field_keys_are_validated_with_their_range() {
    let mut cfg = ControllerConfig::default();
    ConfigOverrides::parse(&["critic=field".into(), "critic_field_k=1.5".into()])
        .expect("valid keys")
        .apply(&mut cfg);
    assert_eq!(cfg.critic.mode, CriticMode::Field);
    assert_eq!(cfg.critic.field.k, 1.5);
    let e = ConfigOverrides::parse(&["critic_field_forget=1".into()]).unwrap_err();
    assert!(e.contains("forget") && e.contains("(0, 1)"), "{e}");
    let e = ConfigOverrides::parse(&["critic_field_range_alpha=2".into()]).unwrap_err();
    assert!(e.contains("range_alpha") && e.contains("[0, 1]"), "{e}");
    let e = ConfigOverrides::parse(&["critic_field_raw_k=-1".into()]).unwrap_err();
    assert!(e.contains("raw_k") && e.contains("[0, 100]"), "{e}");
    let e = ConfigOverrides::parse(&["critic_field_explore=1".into()]).unwrap_err();
    assert!(e.contains("explore") && e.contains("[0, 1)"), "{e}");
    let e = ConfigOverrides::parse(&["critic_field_blind_k=101".into()]).unwrap_err();
    assert!(e.contains("blind_k") && e.contains("[0, 100]"), "{e}");
    let e = ConfigOverrides::parse(&["critic_field_gain_prior=1.5".into()]).unwrap_err();
    assert!(e.contains("gain_prior") && e.contains("[0, 1]"), "{e}");
    let e = ConfigOverrides::parse(&["critic_field_heading_cos=-0.1".into()]).unwrap_err();
    assert!(e.contains("heading_cos") && e.contains("[0, 1]"), "{e}");
    ConfigOverrides::parse(&[
        "critic_field_explore=0".into(),
        "critic_field_blind_k=0".into(),
        "critic_field_gain_prior=0".into(),
        "critic_field_heading_cos=0".into(),
    ])
    .expect("0 turns exploration, the gain states and the heading cone off");
}

#[test]
fn the_board_profile_sets_the_field_critic_and_its_rates_and_later_keys_override_it() {
    let mut cfg = ControllerConfig::default();
    ConfigOverrides::parse(&["profile=board".into()])
        .expect("profile=board")
        .apply(&mut cfg);
    assert_eq!(cfg, ControllerConfig::noisy_board());
    assert_eq!(cfg.critic.mode, CriticMode::Field);
    assert_eq!(
        (
            cfg.eta_reward,
            cfg.eta_punish,
            cfg.init_weight,
            cfg.critic.field.heading_cos
        ),
        (1.0, 0.2, 0.5, 0.71)
    );
    // Only the critic mode and the learner's settings: a variant's own settings stay.
    let mut cfg = ControllerConfig {
        gate_rule: GateRule::Share,
        ..ControllerConfig::default()
    };
    ConfigOverrides::parse(&["profile=board".into(), "eta_punish=0.05".into()])
        .expect("profile, then a rate")
        .apply(&mut cfg);
    assert_eq!(
        (
            cfg.critic.mode,
            cfg.eta_reward,
            cfg.eta_punish,
            cfg.gate_rule
        ),
        (CriticMode::Field, 1.0, 0.05, GateRule::Share)
    );
    ConfigOverrides::parse(&["profile=thesis".into()])
        .expect("profile=thesis")
        .apply(&mut cfg);
    assert_eq!(
        (
            cfg.critic.mode,
            cfg.eta_reward,
            cfg.eta_punish,
            cfg.init_weight,
            cfg.critic.field.heading_cos
        ),
        (CriticMode::Thesis, 0.3, 0.1, 0.1, 0.0)
    );
    let e = ConfigOverrides::parse(&["profile=lab".into()]).unwrap_err();
    assert!(
        e.contains("profile=lab") && e.contains("thesis, board"),
        "{e}"
    );
}
