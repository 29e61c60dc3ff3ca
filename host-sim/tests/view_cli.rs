//! `host-sim view` on the command line: bad arguments fail with exit code 2 and a
//! message before the terminal is touched; `--screenshot` writes a PNG; `--headless`
//! reports frame time, ticks/s and memory.

use std::process::Command;

fn host_sim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_host-sim"))
}

#[test]
fn unknown_controller_and_missing_world_exit_2_with_a_message() {
    for (args, needle) in [
        (
            vec!["view", "--controller", "nope"],
            "unknown controller `nope`",
        ),
        (
            vec!["view", "--world", "/no/such/file.world"],
            "/no/such/file.world",
        ),
        (
            vec![
                "view",
                "--world",
                "delayed-mirror-left",
                "--controller",
                "merge-v1",
            ],
            "does not fit",
        ),
        (vec!["view", "--speed", "fast"], "--speed fast"),
    ] {
        let out = host_sim().args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
        // nothing was written to the terminal (no alternate screen, no raw mode)
        assert!(
            !String::from_utf8_lossy(&out.stdout).contains("\u{1b}[?1049h"),
            "{args:?}"
        );
    }
}

#[test]
fn screenshot_writes_a_png_of_the_requested_size() {
    let dir = tempfile::tempdir().expect("tmp dir");
    let path = dir.path().join("viewer.png");
    let out = host_sim()
        .args(["view", "--screenshot"])
        .arg(&path)
        .args(["--ticks", "300", "--size", "100x30"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
    let w = u32::from_be_bytes([bytes[16], bytes[17], bytes[18], bytes[19]]);
    let h = u32::from_be_bytes([bytes[20], bytes[21], bytes[22], bytes[23]]);
    assert_eq!((w, h), (100 * 12, 30 * 24));
}

#[test]
fn headless_reports_frame_time_ticks_and_buffers() {
    let out = host_sim()
        .args(["view", "--headless", "--frames", "20", "--speed", "1000"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s = String::from_utf8_lossy(&out.stdout);
    for needle in ["ticks/s", "draw mean", "buffers: charts", "20 frames"] {
        assert!(s.contains(needle), "no `{needle}` in:\n{s}");
    }
}
