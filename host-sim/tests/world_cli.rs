//! The `worlds`, `world check` and `render` subcommands, run as the real binary.

use std::process::Command;

fn host_sim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_host-sim"))
}

#[test]
fn worlds_lists_every_builtin_with_a_description() {
    let out = host_sim().arg("worlds").output().expect("runs");
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for name in host_sim::world::builtin_names() {
        let line = text
            .lines()
            .find(|l| l.starts_with(name))
            .unwrap_or_else(|| panic!("{name} listed"));
        assert!(
            line.len() > name.len() + 10,
            "{name} has a description: `{line}`"
        );
    }
}

#[test]
fn world_check_passes_builtins_and_fails_broken_files_naming_lines() {
    let dir = tempfile::tempdir().expect("tmp dir");
    for name in host_sim::world::builtin_names() {
        let out = host_sim()
            .args(["world", "check", name])
            .output()
            .expect("runs");
        assert!(
            out.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let bad = dir.path().join("bad.world");
    std::fs::write(
        &bad,
        "size 100 100\nrobot absolute\nstart 20 20\nlight 80 80\nbox 1 2 x 4\nwibble\n",
    )
    .expect("write");
    let out = host_sim()
        .args(["world", "check"])
        .arg(&bad)
        .output()
        .expect("runs");
    assert!(!out.status.success(), "broken world must fail");
    let err = String::from_utf8_lossy(&out.stderr);
    let shown = bad.display().to_string();
    assert!(
        err.contains(&format!("{shown}:5: w: `x` is not a number")),
        "{err}"
    );
    assert!(
        err.contains(&format!("{shown}:6: keyword: unknown keyword `wibble`")),
        "{err}"
    );
    let out = host_sim()
        .args(["world", "check", "/no/such/file.world"])
        .output()
        .expect("runs");
    assert!(!out.status.success());
}

#[test]
fn render_writes_png_and_svg_of_crill_lights() {
    let dir = tempfile::tempdir().expect("tmp dir");
    let png = dir.path().join("crill.png");
    let svg = dir.path().join("crill.svg");
    for p in [&png, &svg] {
        let out = host_sim()
            .args(["render", "--world", "crill-lights", "--out"])
            .arg(p)
            .output()
            .expect("runs");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let bytes = std::fs::read(&png).expect("png written");
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    assert!(
        std::fs::read_to_string(&svg)
            .expect("svg written")
            .starts_with("<svg")
    );
    // with a trace
    let trace = dir.path().join("t.csv");
    std::fs::write(
        &trace,
        "tick,x,y,heading\n0,25,25,90\n1,26,25,90\n2,27,26,90\n",
    )
    .expect("write");
    let out = host_sim()
        .args(["render", "--world", "crill-lights", "--trace"])
        .arg(&trace)
        .arg("--out")
        .arg(dir.path().join("t.svg"))
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // a bad output extension fails cleanly
    let out = host_sim()
        .args(["render", "--world", "crill-lights", "--out", "x.gif"])
        .output()
        .expect("runs");
    assert!(!out.status.success());
}
