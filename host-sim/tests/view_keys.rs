//! The viewer's keys, driven with synthetic key events: manual driving of each robot
//! kind, recording with `r` and reloading the file with the delayed-response dataset
//! loader, pause / step / speed / reset / quit, and determinism of what the controller
//! does whatever the frame budget.

use std::path::PathBuf;
use std::time::Duration;

use host_sim::delayed::dataset::Dataset;
use host_sim::view::app::{SPEEDS, manual_code};
use host_sim::view::{Budget, Key, KeyResult, Mode, ViewApp, ViewOptions, WeightSource};
use host_sim::world::{RobotKind, robot};

/// A fresh temporary directory for the recorder, removed when dropped.
fn temp_dir(tag: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("crill-view-{tag}-"))
        .tempdir()
        .expect("tmp dir")
}

fn app(controller: &str, world: Option<&str>, dir: PathBuf) -> ViewApp {
    ViewApp::new(ViewOptions {
        controller: Some(controller.into()),
        world: world.map(str::to_string),
        record_dir: dir,
        paused: true,
        ..ViewOptions::default()
    })
    .expect("viewer starts")
}

fn saved_path(a: &ViewApp) -> PathBuf {
    let p = a.record_path().expect("a recording path").to_path_buf();
    assert!(
        a.message().contains(&p.display().to_string()),
        "the status does not show the path: {}",
        a.message()
    );
    assert!(p.exists(), "{} not written", p.display());
    p
}

#[test]
fn arrow_keys_drive_the_absolute_robot_and_r_records_a_dataset_that_reloads() {
    let dir = temp_dir("abs");
    let mut a = app("crill-mlp", None, dir.path().to_path_buf());
    let start = a.sim().pose();
    let expected_first = a.sim().clone().sense();
    let keys = [
        Key::Up,
        Key::Up,
        Key::Up,
        Key::Right,
        Key::Right,
        Key::PageUp,
        Key::Home,
        Key::Down,
        Key::Left,
        Key::End,
        Key::PageDown,
        Key::Up,
    ];
    assert_eq!(a.handle_key(Key::Char('r')), KeyResult::Continue);
    assert!(a.recording());
    for k in keys {
        a.handle_key(k);
    }
    assert_eq!(a.mode(), Mode::Manual, "arrows take over");
    assert_eq!(a.sim().tick(), keys.len() as u64, "one tick per key");
    let p = a.sim().pose();
    assert!(p.y > start.y + 2.0, "went north: {start:?} → {p:?}");
    a.handle_key(Key::Char('r'));
    assert!(!a.recording());
    let path = saved_path(&a);
    assert!(path.starts_with(&dir));

    let ds = Dataset::load_for(&path, a.world()).expect("the recording loads as a dataset");
    assert_eq!(ds.sequences.len(), 1);
    let seq = &ds.sequences[0];
    assert_eq!(seq.frames.len(), keys.len(), "one frame per key");
    let want: Vec<u8> = keys
        .iter()
        .map(|&k| manual_code(RobotKind::Absolute, k).unwrap())
        .collect();
    let got: Vec<u8> = seq.frames.iter().map(|f| f.motor).collect();
    assert_eq!(got, want, "motor bits = the keys pressed");
    assert_eq!(want[0], robot::NORTH);
    assert_eq!(want[5], robot::NORTH_EAST);
    assert_eq!(
        seq.frames[0].readings, expected_first,
        "frame 0 = the start readings"
    );
    assert!(
        seq.label
            .contains("run 0 from tick 0 (driven by controller crill-mlp"),
        "{}",
        seq.label
    );
}

#[test]
fn the_relative_robot_turns_and_reverses_and_a_second_recording_appends_a_sequence() {
    let dir = temp_dir("rel");
    let mut a = app(
        "manual",
        Some("delayed-mirror-left"),
        dir.path().to_path_buf(),
    );
    assert_eq!(a.world().robot.kind, RobotKind::Relative);
    let h0 = a.sim().pose().heading_deg;
    a.handle_key(Key::Char('r'));
    assert!(a.recording());
    for k in [
        Key::Up,
        Key::Up,
        Key::Left,
        Key::Left,
        Key::Right,
        Key::Down,
    ] {
        a.handle_key(k);
    }
    assert_eq!(a.sim().pose().heading_deg, (h0 + 45.0).rem_euclid(360.0));
    a.handle_key(Key::Char('r'));
    let path = saved_path(&a);
    a.handle_key(Key::Char('r'));
    for _ in 0..4 {
        a.handle_key(Key::Up);
    }
    a.handle_key(Key::Char('r'));
    assert_eq!(saved_path(&a), path, "one file per session");
    assert!(a.message().contains("2 sequences"), "{}", a.message());

    let ds = Dataset::load_for(&path, a.world()).unwrap();
    assert_eq!(ds.sequences.len(), 2);
    let m0: Vec<u8> = ds.sequences[0].frames.iter().map(|f| f.motor).collect();
    assert_eq!(
        m0,
        vec![
            robot::STRAIGHT,
            robot::STRAIGHT,
            robot::TURN_LEFT,
            robot::TURN_LEFT,
            robot::TURN_RIGHT,
            robot::REVERSE
        ]
    );
    assert_eq!(ds.sequences[1].frames.len(), 4);
    // the absolute robot's diagonal keys do not steer the relative robot
    let t = a.sim().tick();
    a.handle_key(Key::PageUp);
    assert_eq!(a.sim().tick(), t);
    assert!(a.message().contains("does not steer"), "{}", a.message());
}

#[test]
fn recording_while_the_controller_drives_keeps_its_motor_bits() {
    let dir = temp_dir("ctl");
    let mut a = app("crill-mlp", None, dir.path().to_path_buf());
    a.handle_key(Key::Char('r'));
    let mut executed = Vec::new();
    for _ in 0..50 {
        a.handle_key(Key::Char('.'));
        executed.push(a.last_motor().expect("a motor command"));
    }
    assert_eq!(a.sim().tick(), 50, "one tick per step key");
    a.handle_key(Key::Char('r'));
    let ds = Dataset::load_for(saved_path(&a), a.world()).unwrap();
    let got: Vec<u8> = ds.sequences[0].frames.iter().map(|f| f.motor).collect();
    assert_eq!(got, executed);
    assert!(
        ds.sequences[0]
            .label
            .contains("driven by controller crill-mlp")
    );
}

#[test]
fn quitting_while_recording_saves_the_recording() {
    let dir = temp_dir("quit");
    let mut a = app("crill-mlp", None, dir.path().to_path_buf());
    a.handle_key(Key::Char('r'));
    a.handle_key(Key::Up);
    a.handle_key(Key::Up);
    assert_eq!(a.handle_key(Key::CtrlC), KeyResult::Quit);
    assert!(a.quit_requested());
    let ds = Dataset::load_for(saved_path(&a), a.world()).unwrap();
    assert_eq!(ds.frames(), 2);
}

#[test]
fn q_escape_and_ctrl_c_quit() {
    for k in [Key::Char('q'), Key::Esc, Key::CtrlC] {
        let dir = temp_dir("q");
        let mut a = app("crill-mlp", None, dir.path().to_path_buf());
        assert_eq!(a.handle_key(k), KeyResult::Quit, "{k:?}");
    }
}

#[test]
fn space_pauses_dot_steps_plus_minus_change_speed() {
    let dir = temp_dir("keys");
    let mut a = app("crill-mlp", None, dir.path().to_path_buf());
    assert!(a.paused());
    assert_eq!(a.advance(Budget::ticks(100)), 0, "paused: nothing runs");
    a.handle_key(Key::Char(' '));
    assert!(!a.paused());
    assert_eq!(a.advance(Budget::ticks(100)), 100);
    a.handle_key(Key::Char(' '));
    a.handle_key(Key::Char('.'));
    a.handle_key(Key::Char('s'));
    assert_eq!(a.sim().tick(), 102, "two single steps");
    assert!(a.paused());

    let s0 = a.speed();
    a.handle_key(Key::Char('+'));
    assert!(a.speed().unwrap_or(u32::MAX) > s0.unwrap());
    for _ in 0..30 {
        a.handle_key(Key::Char('+'));
    }
    assert_eq!(a.speed(), None, "the top step is max");
    a.handle_key(Key::Char(' '));
    assert_eq!(a.ticks_due(Duration::from_millis(33)), u32::MAX);
    for _ in 0..30 {
        a.handle_key(Key::Char('-'));
    }
    assert_eq!(a.speed(), Some(SPEEDS[0]));
}

#[test]
fn ticks_due_spreads_the_speed_over_frames_without_drift() {
    let dir = temp_dir("due");
    let mut a = app("crill-mlp", None, dir.path().to_path_buf());
    a.handle_key(Key::Char(' '));
    assert_eq!(a.speed(), Some(200));
    let total: u32 = (0..300)
        .map(|_| a.ticks_due(Duration::from_secs_f64(1.0 / 30.0)))
        .sum();
    assert!(
        (1999..=2000).contains(&total),
        "{total} ticks in 10 s at 200/s"
    );
    a.handle_key(Key::Char('m'));
    assert_eq!(a.ticks_due(Duration::from_secs(1)), 0, "manual: none due");
}

#[test]
fn m_toggles_manual_and_the_controller_does_not_run_in_manual() {
    let dir = temp_dir("m");
    let mut a = app("crill-mlp", None, dir.path().to_path_buf());
    a.handle_key(Key::Char(' '));
    a.handle_key(Key::Char('m'));
    assert_eq!(a.mode(), Mode::Manual);
    assert_eq!(a.advance(Budget::ticks(50)), 0);
    a.handle_key(Key::Right);
    assert_eq!(a.sim().tick(), 1);
    a.handle_key(Key::Char('m'));
    assert_eq!(a.mode(), Mode::Controller);
    assert_eq!(
        a.advance(Budget::ticks(50)),
        50,
        "the controller takes over again"
    );
    assert_eq!(a.sim().tick(), 51);
}

fn pose_bits(a: &ViewApp) -> (u64, u64, u64) {
    let p = a.sim().pose();
    (p.x.to_bits(), p.y.to_bits(), p.heading_deg.to_bits())
}

fn weight_bits(a: &ViewApp) -> Vec<u32> {
    a.weights()
        .blocks()
        .iter()
        .flat_map(|b| b.values.iter().map(|v| v.to_bits()))
        .collect()
}

#[test]
fn the_run_does_not_depend_on_how_ticks_are_split_into_frames() {
    let run = |split: u32| {
        let dir = temp_dir("split");
        let mut a = app("merge-v1", None, dir.path().to_path_buf());
        a.handle_key(Key::Char(' '));
        let mut left = 1200u32;
        let mut guard = 0;
        while left > 0 {
            guard += 1;
            assert!(guard < 10_000, "advance made no progress");
            left -= a.advance(Budget::ticks(split.min(left)));
        }
        a.advance(Budget::ticks(0));
        (pose_bits(&a), weight_bits(&a), a.sim().tick())
    };
    let one = run(1200);
    assert_eq!(one.2, 1200);
    assert_eq!(one, run(7), "frames of 7 ticks");
    assert_eq!(one, run(100), "frames of 100 ticks");
}

#[test]
fn zero_replays_the_same_run_and_n_starts_another() {
    let dir = temp_dir("reset");
    let mut a = app("crill-mlp", None, dir.path().to_path_buf());
    a.handle_key(Key::Char(' '));
    a.advance(Budget::ticks(300));
    let first = pose_bits(&a);
    a.handle_key(Key::Char('0'));
    assert_eq!(a.sim().tick(), 0);
    a.advance(Budget::ticks(300));
    assert_eq!(pose_bits(&a), first, "0: the same run again, bit for bit");
    a.handle_key(Key::Char('n'));
    a.advance(Budget::ticks(300));
    assert_ne!(pose_bits(&a), first, "n: another run (new seeds)");
}

#[test]
fn weights_read_over_the_link_equal_the_controllers_own() {
    let dir = temp_dir("w");
    let mk = |source| {
        ViewApp::new(ViewOptions {
            controller: Some("merge-v2".into()),
            weights: source,
            weights_every: 1,
            record_dir: dir.path().to_path_buf(),
            ..ViewOptions::default()
        })
        .unwrap()
    };
    let (mut a, mut b) = (mk(WeightSource::Direct), mk(WeightSource::State));
    for _ in 0..5 {
        a.advance(Budget::ticks(97));
        b.advance(Budget::ticks(97));
    }
    assert!(!weight_bits(&a).is_empty());
    assert_eq!(
        weight_bits(&a),
        weight_bits(&b),
        "state download = direct read"
    );
    assert_eq!(a.weights().blocks().len(), b.weights().blocks().len());
}

#[test]
fn the_track_robot_goes_forward_and_back() {
    let dir = temp_dir("track");
    let mut a = app("meeden", None, dir.path().to_path_buf());
    assert_eq!(a.world().robot.kind, RobotKind::Track);
    let x0 = a.sim().pose();
    a.handle_key(Key::Up);
    a.handle_key(Key::Up);
    a.handle_key(Key::Down);
    let x1 = a.sim().pose();
    let moved = ((x1.x - x0.x).powi(2) + (x1.y - x0.y).powi(2)).sqrt();
    assert!((moved - 1.0).abs() < 1e-9, "net one step: {moved}");
    assert_eq!(a.last_motor(), Some(robot::BACKWARD));
}

#[test]
fn driving_by_hand_into_a_wall_is_judged_by_the_critic() {
    let dir = temp_dir("critic");
    let mut a = app("crill-mlp", None, dir.path().to_path_buf());
    // the robot starts at (25, 25) with radius 6: south into the enclosure wall
    for _ in 0..30 {
        a.handle_key(Key::Down);
    }
    let p = a.sim().pose();
    assert!(p.y < 6.01, "against the south wall: {p:?}");
    let w = &a.charts().window;
    assert_eq!(w.len(), 30, "one verdict per hand step");
    assert!(w.punish_rate() > 0.0, "bumping was never punished");
    // the range critic rewards moving away from the wall
    for _ in 0..5 {
        a.handle_key(Key::Up);
    }
    assert!(a.charts().window.reward_rate() > 0.0);
}

#[test]
fn t_trains_the_delayed_net_on_the_recording_and_its_error_falls_in_the_chart() {
    let dir = temp_dir("train");
    let mut a = app(
        "manual",
        Some("delayed-mirror-left"),
        dir.path().to_path_buf(),
    );
    // Nothing recorded yet: a message, no session.
    a.handle_key(Key::Char('t'));
    assert!(a.trainer().is_none());
    assert!(a.message().contains("record with r"), "{}", a.message());
    // Drive up the aisle and turn: 40 frames of forward, then a U-turn to the right.
    a.handle_key(Key::Char('r'));
    for _ in 0..40 {
        a.handle_key(Key::Up);
    }
    for _ in 0..4 {
        a.handle_key(Key::Right);
    }
    a.handle_key(Key::Char('r'));
    saved_path(&a);
    a.handle_key(Key::Char('t'));
    let t = a
        .trainer()
        .unwrap_or_else(|| panic!("no session: {}", a.message()));
    assert_eq!(t.frames(), 44);
    assert!(a.message().contains("training esrn 8"), "{}", a.message());
    // One epoch per frame; the error goes to the strip chart and falls.
    for _ in 0..300 {
        a.advance(Budget::ticks(0));
    }
    let errs: Vec<f32> = a.charts().error.iter().map(|p| p.1).collect();
    assert_eq!(a.trainer().map(|t| t.epochs()), Some(300));
    assert_eq!(errs.len(), 300.min(a.charts().error.capacity()));
    assert!(errs.iter().all(|e| e.is_finite()));
    let (first, last) = (errs[0], errs[errs.len() - 1]);
    assert!(
        last < first,
        "training error did not fall: {first} → {last}"
    );
    // t again stops it.
    a.handle_key(Key::Char('t'));
    assert!(a.trainer().is_none());
    assert!(
        a.message().contains("stopped after 300 epochs"),
        "{}",
        a.message()
    );
}
