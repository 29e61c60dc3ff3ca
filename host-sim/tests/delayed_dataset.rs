//! Datasets: save → load is exact; broken or mismatched files are refused with the line
//! and field at fault; the recorder the live viewer uses.

use host_sim::delayed::dataset::{Dataset, DatasetError, RecordError, Recorder};
use host_sim::delayed::task::{DelayedTask, Study};
use host_sim::delayed::teacher::{Cue, TeacherConfig, teach};
use host_sim::world::{Sim, World};

fn sample() -> Dataset {
    let [a, _] = DelayedTask::pair(Study::Two);
    teach(
        &a,
        &[
            TeacherConfig::with(Cue::GoSignal, 5),
            TeacherConfig {
                lateral: 4.0,
                ..TeacherConfig::with(Cue::GoSignal, 2)
            },
        ],
    )
    .unwrap()
}

fn err_of(text: &str) -> (usize, String, String) {
    match Dataset::parse(text, "t.jsonl").unwrap_err() {
        DatasetError::Invalid {
            line,
            field,
            message,
            ..
        } => (line, field, message),
        e => panic!("{e}"),
    }
}

#[test]
fn save_then_load_is_bit_exact() {
    let ds = sample();
    let tmp = tempfile::tempdir().expect("tmp dir");
    let dir = tmp.path();
    let p = dir.join("a.jsonl");
    ds.save(&p).unwrap();
    let back = Dataset::load(&p).unwrap();
    assert_eq!(back.sequences.len(), 2);
    for (x, y) in ds.sequences.iter().zip(&back.sequences) {
        assert_eq!(x.frames.len(), y.frames.len());
        assert_eq!((x.turn, x.lost_at, x.go_at), (y.turn, y.lost_at, y.go_at));
        for (f, g) in x.frames.iter().zip(&y.frames) {
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&f.readings.range), bits(&g.readings.range));
            assert_eq!(bits(&f.readings.light), bits(&g.readings.light));
            assert_eq!(bits(&f.readings.extra), bits(&g.readings.extra));
            assert_eq!(f.motor, g.motor);
        }
    }
    assert_eq!(back, ds);
    let w = World::builtin("delayed-shapes-a").unwrap();
    assert!(Dataset::load_for(&p, &w).is_ok());
}

#[test]
fn broken_files_name_line_and_field() {
    let text = sample().to_text();
    let lines: Vec<&str> = text.lines().collect();
    // truncated: the last frame line missing
    let cut = lines[..lines.len() - 1].join("\n");
    let (line, field, msg) = err_of(&cut);
    assert_eq!(field, "frames");
    assert!(msg.contains("short"), "{msg}");
    assert!(line > 1);
    // a reading out of range on line 3 (the first frame)
    let bad = text.replacen("\"range\":[", "\"range\":[1.7,", 1);
    let (line, field, _) = err_of(&bad);
    assert_eq!((line, field.as_str()), (3, "range"));
    let mut v: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
    let mut f: serde_json::Value = serde_json::from_str(&v[2]).unwrap();
    f["range"][3] = serde_json::json!(1.7);
    v[2] = f.to_string();
    let (line, field, msg) = err_of(&v.join("\n"));
    assert_eq!((line, field.as_str()), (3, "range[3]"));
    assert!(msg.contains("outside [0, 1]"), "{msg}");
    // a motor code the relative robot does not have
    let mut f: serde_json::Value = serde_json::from_str(lines[3]).unwrap();
    f["motor"] = serde_json::json!(7);
    let mut w: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
    w[3] = f.to_string();
    let (line, field, _) = err_of(&w.join("\n"));
    assert_eq!((line, field.as_str()), (4, "motor"));
    // not JSON
    let mut w: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
    w[5] = "{not json".into();
    let (line, _, msg) = err_of(&w.join("\n"));
    assert_eq!(line, 6);
    assert!(msg.contains("not valid JSON"), "{msg}");
    // a missing tick
    let mut w: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
    w.remove(4);
    let (line, field, _) = err_of(&w.join("\n"));
    assert_eq!((line, field.as_str()), (5, "t"));
    // not a dataset at all
    let (line, field, _) = err_of("{\"hello\":1}");
    assert_eq!((line, field.as_str()), (1, "format"));
    let (line, _, _) = err_of("");
    assert_eq!(line, 0);
    // the message says where
    let e = Dataset::parse(&cut, "demo.jsonl").unwrap_err().to_string();
    assert!(
        e.contains("demo.jsonl") && e.contains("line") && e.contains("`frames`"),
        "{e}"
    );
}

#[test]
fn a_dataset_of_another_world_or_robot_is_refused() {
    let ds = sample();
    let other = World::builtin("delayed-mirror-left").unwrap();
    match ds.check_world(&other, "x").unwrap_err() {
        DatasetError::Invalid { line, field, .. } => {
            assert_eq!((line, field.as_str()), (1, "world"))
        }
        e => panic!("{e}"),
    }
    let b = World::builtin("delayed-shapes-b").unwrap();
    let mut ds2 = ds.clone();
    ds2.header.world = b.name.clone();
    assert!(ds2.check_world(&b, "x").is_ok());
    let layout = host_sim::delayed::dataset::Layout::of(&other);
    match ds.check_layout(&layout, "x").unwrap_err() {
        DatasetError::Invalid { field, message, .. } => {
            assert_eq!(field, "robot.range");
            assert!(message.contains("expected"), "{message}");
        }
        e => panic!("{e}"),
    }
}

#[test]
fn recorder_records_hand_driven_runs_and_refuses_bad_frames() {
    let world = World::builtin("delayed-mirror-left").unwrap();
    let mut sim = Sim::new(&world, 0);
    let mut rec = Recorder::new(&world);
    let r = sim.sense();
    assert_eq!(rec.record(&r, 0), Err(RecordError::NotRecording));
    rec.start("hand 1");
    for m in [0u8, 0, 2, 2, 0] {
        let r = sim.sense();
        rec.record(&r, m).unwrap();
        sim.step(m);
    }
    // a frame of the study-2 robot does not fit
    let w2 = World::builtin("delayed-shapes-a").unwrap();
    let r2 = Sim::new(&w2, 0).sense();
    assert!(matches!(rec.record(&r2, 0), Err(RecordError::Mismatch(_))));
    assert!(matches!(
        rec.record(&sim.sense(), 9),
        Err(RecordError::Mismatch(_))
    ));
    assert_eq!(rec.open_frames(), 5);
    let tmp = tempfile::tempdir().expect("tmp dir");
    let dir = tmp.path();
    let p = dir.join("hand.jsonl");
    rec.save(&p).unwrap(); // saves the open sequence too
    assert_eq!(Dataset::load_for(&p, &world).unwrap().frames(), 5);
    assert_eq!(rec.stop(), Some(5));
    rec.start("empty");
    assert_eq!(rec.stop(), Some(0));
    let ds = rec.finish();
    assert_eq!(ds.sequences.len(), 1, "empty sequences are dropped");
    assert_eq!(ds.sequences[0].label, "hand 1");
}
