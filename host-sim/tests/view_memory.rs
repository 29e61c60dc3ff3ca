//! The viewer runs for many thousands of ticks and frames with every buffer bounded:
//! the chart rings and the weight copies keep their size, the chart histories are
//! capped, and the recorder stops at its cap.

use host_sim::view::app::MAX_RECORD_FRAMES;
use host_sim::view::ring::HISTORY;
use host_sim::view::{Budget, Key, ViewApp, ViewOptions, render_to_buffer};

#[test]
fn many_thousand_ticks_and_frames_keep_every_buffer_bounded() {
    let dir = tempfile::tempdir().expect("tmp dir");
    let mut a = ViewApp::new(ViewOptions {
        controller: Some("merge-v1".into()),
        auto_next: true,
        record_dir: dir.path().to_path_buf(),
        ..ViewOptions::default()
    })
    .unwrap();
    let frames = 3_000u32;
    let per_frame = 40u32;
    let mut at_100 = None;
    let mut ticks = 0u64;
    for f in 0..frames {
        ticks += u64::from(a.advance(Budget::ticks(per_frame)));
        if f % 10 == 0 {
            render_to_buffer(&a, 120, 40).unwrap();
        }
        let m = a.memory_footprint();
        assert!(
            m.chart_points <= 3 * HISTORY,
            "frame {f}: {} chart points",
            m.chart_points
        );
        if f == 100 {
            at_100 = Some(m);
        }
    }
    assert_eq!(
        ticks,
        u64::from(frames * per_frame),
        "the controller ran every tick"
    );
    let (first, last) = (at_100.unwrap(), a.memory_footprint());
    assert_eq!(first.chart_bytes, last.chart_bytes, "chart rings grew");
    assert_eq!(first.weight_bytes, last.weight_bytes, "weight copies grew");
    assert_eq!(last.recorded_frames, 0);
    assert!(a.frames() >= u64::from(frames));
    // 120,000 ticks of merge-v1: several runs completed and the next started (--loop)
    assert!(a.run_index() >= 3, "only {} runs completed", a.run_index());
}

#[test]
fn the_recorder_stops_and_saves_at_its_cap() {
    let dir = tempfile::tempdir().expect("tmp dir");
    let mut a = ViewApp::new(ViewOptions {
        controller: Some("crill-slp".into()),
        world: Some("crill-lights-trap".into()),
        record_dir: dir.path().to_path_buf(),
        auto_next: true,
        speed: 0,
        ..ViewOptions::default()
    })
    .unwrap();
    // start recording off the runs' 10,000-tick grid, so the cap falls inside a run
    assert_eq!(a.advance(Budget::ticks(37)), 37);
    a.handle_key(Key::Char('r'));
    let mut guard = 0;
    while a.recording() {
        guard += 1;
        assert!(guard < 10_000, "the recorder never stopped");
        a.advance(Budget::ticks(1_000));
        assert!(a.memory_footprint().recorded_frames <= MAX_RECORD_FRAMES);
        // a completed run closes the sequence: start the next one
        if !a.recording() && a.memory_footprint().recorded_frames < MAX_RECORD_FRAMES {
            a.handle_key(Key::Char('r'));
        }
    }
    assert_eq!(a.memory_footprint().recorded_frames, MAX_RECORD_FRAMES);
    let path = a.record_path().expect("saved").to_path_buf();
    let ds = host_sim::delayed::dataset::Dataset::load_for(&path, a.world()).unwrap();
    assert_eq!(
        ds.frames(),
        MAX_RECORD_FRAMES,
        "the file holds every frame kept"
    );
    a.handle_key(Key::Char('r'));
    assert!(!a.recording(), "a full recorder does not start again");
    assert!(a.message().contains("recording full"), "{}", a.message());
}
