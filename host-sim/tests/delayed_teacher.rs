//! The scripted teacher: its own demonstrations, replayed open-loop, make the correct
//! U-turn in every delayed world; its timing is what it was asked for; bad requests are
//! refused with a reason.

use host_sim::delayed::closed_loop::{TestSpec, replay};
use host_sim::delayed::task::{BUILTIN_TASKS, DelayedTask, Study, TurnDir};
use host_sim::delayed::teacher::{Cue, TeacherConfig, TeacherError, demonstrate};

fn cue_of(t: &DelayedTask) -> Cue {
    match t.study {
        Study::One => Cue::Delay,
        Study::Two => Cue::GoSignal,
    }
}

#[test]
fn teacher_demonstrations_replayed_open_loop_turn_correctly_in_every_world() {
    for name in BUILTIN_TASKS {
        let task = DelayedTask::builtin(name).expect("built-in task");
        for delay in [1u32, 5, 12, 20] {
            for lateral in [-8.0, 0.0, 8.0] {
                let cfg = TeacherConfig {
                    lateral,
                    ..TeacherConfig::with(cue_of(&task), delay)
                };
                let d = demonstrate(&task, &cfg).unwrap_or_else(|e| panic!("{name}: {e}"));
                assert_eq!(d.turn, task.turn);
                assert_eq!(d.turn_at - d.lost_at, u64::from(delay), "{name} d={delay}");
                assert!(d.seen_at < d.lost_at, "{name}: seen before lost");
                let spec = TestSpec {
                    lateral,
                    go_delay: (task.study == Study::Two).then_some(delay),
                    ..TestSpec::default()
                };
                let o = replay(&task, &d.motors(), &spec).unwrap();
                assert_eq!(
                    o.verdict,
                    Some(task.turn),
                    "{name} delay {delay} lateral {lateral}: replay turned {:?}",
                    o.verdict
                );
                assert_eq!(o.lost_at, Some(d.lost_at), "{name}: observer agrees");
                assert_eq!(o.first_turn, Some(d.turn_at), "{name}: first turn");
                assert_eq!(o.bumps, 0, "{name}: the demonstration never bumps");
                if task.study == Study::Two {
                    assert_eq!(o.go_at, d.go_at, "{name}: go-signal replayed");
                    // the flash is in the frames exactly at the turn
                    let (r, m) = &d.frames[d.turn_at as usize];
                    assert_eq!(r.extra.as_slice(), &[1.0]);
                    assert!(r.light.iter().all(|l| *l == 1.0));
                    assert_eq!(*m, task.turn.motor());
                }
            }
        }
    }
}

#[test]
fn mirror_worlds_give_mirror_image_readings() {
    let [a, b] = DelayedTask::pair(Study::One);
    let da = demonstrate(&a, &TeacherConfig::default()).unwrap();
    let db = demonstrate(&b, &TeacherConfig::default()).unwrap();
    assert_eq!(da.lost_at, db.lost_at);
    for ((ra, _), (rb, _)) in da.frames.iter().zip(&db.frames).take(da.turn_at as usize) {
        let mut rev: Vec<f32> = rb.range.iter().copied().collect();
        rev.reverse();
        for (x, y) in ra.range.iter().zip(&rev) {
            assert!((x - y).abs() < 1e-5, "{:?} vs {:?}", ra.range, rb.range);
        }
    }
    assert_eq!((a.turn, b.turn), (TurnDir::Right, TurnDir::Left));
}

#[test]
fn impossible_demonstrations_are_refused_with_a_reason() {
    let [a, _] = DelayedTask::pair(Study::One);
    let e = demonstrate(
        &a,
        &TeacherConfig {
            lateral: 40.0,
            ..TeacherConfig::default()
        },
    )
    .unwrap_err();
    assert!(matches!(e, TeacherError::Start(_)), "{e}");
    let e = demonstrate(&a, &TeacherConfig::with(Cue::GoSignal, 5)).unwrap_err();
    assert_eq!(e, TeacherError::NoGoSignal("delayed-mirror-left".into()));
    let e = demonstrate(
        &a,
        &TeacherConfig {
            max_ticks: 30,
            ..TeacherConfig::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("never seen"), "{e}");
}

#[test]
fn a_recentring_teacher_steers_back_to_the_aisle_centre_before_the_stimulus() {
    use host_sim::world::robot::{STRAIGHT, TURN_LEFT, TURN_RIGHT};
    // Left-right asymmetry of the range finders (they are symmetric about the axis).
    let asymmetry = |r: &host_sim::world::Readings| {
        let n = r.range.len();
        (0..n / 2)
            .map(|i| (r.range[i] - r.range[n - 1 - i]).abs())
            .fold(0.0f32, f32::max)
    };
    for task in DelayedTask::pair(Study::One) {
        for (lateral, towards, back) in
            [(4.0, TURN_LEFT, TURN_RIGHT), (-8.0, TURN_RIGHT, TURN_LEFT)]
        {
            let base = TeacherConfig {
                lateral,
                ..TeacherConfig::default()
            };
            let d = demonstrate(
                &task,
                &TeacherConfig {
                    recentre: true,
                    ..base
                },
            )
            .unwrap();
            let across = (f64::abs(lateral) * std::f64::consts::SQRT_2).round() as usize;
            let mut approach = vec![towards];
            approach.extend(std::iter::repeat_n(STRAIGHT, across));
            approach.push(back);
            assert_eq!(
                &d.motors()[..across + 2],
                approach.as_slice(),
                "lateral {lateral}"
            );
            assert!(
                d.motors()[across + 2..d.turn_at as usize]
                    .iter()
                    .all(|m| *m == STRAIGHT)
            );
            // Back on the centre line (within 0.35 units) the aisle looks the same on
            // both sides until the notch comes into view; driving straight on, it
            // does not.
            let straight = demonstrate(&task, &base).unwrap();
            for t in across + 2..d.seen_at as usize {
                let a = asymmetry(&d.frames[t].0);
                assert!(
                    a < 0.02,
                    "{} lateral {lateral} tick {t}: asymmetry {a}",
                    task.name()
                );
                assert!(
                    asymmetry(&straight.frames[t].0) > 0.1,
                    "tick {t}: straight on"
                );
            }
            let o = replay(
                &task,
                &d.motors(),
                &TestSpec {
                    lateral,
                    ..TestSpec::default()
                },
            )
            .unwrap();
            assert_eq!(o.verdict, Some(task.turn), "lateral {lateral}: replay");
            assert_eq!(o.bumps, 0);
        }
    }
}
