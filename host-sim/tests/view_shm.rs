//! The viewer over shared memory (the firmware as its own process) steps the same run as
//! in-process, bit for bit, and its Hinton diagrams (downloaded with `StateRead`) show
//! the same weights.

use std::process::Command;

use host_sim::link::TransportKind;
use host_sim::link::shm::{FIRMWARE_ENV, find_firmware};
use host_sim::view::{Budget, Key, ViewApp, ViewOptions};

fn firmware() -> std::path::PathBuf {
    if let Ok(p) = find_firmware(None) {
        return p;
    }
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let ok = Command::new(cargo)
        .args(["build", "-p", "firmware", "--bin", "firmware"])
        .status()
        .expect("cannot run cargo to build the firmware runner")
        .success();
    assert!(ok, "building the firmware runner failed");
    find_firmware(None).expect("the firmware runner is missing after building it")
}

fn run(transport: TransportKind) -> (Vec<u64>, Vec<u32>, String) {
    let mut a = ViewApp::new(ViewOptions {
        controller: Some("merge-v1".into()),
        transport: transport.clone(),
        weights_every: 3,
        ..ViewOptions::default()
    })
    .expect("viewer starts");
    let mut poses = Vec::new();
    for _ in 0..60 {
        a.advance(Budget::ticks(10));
        let p = a.sim().pose();
        poses.extend([p.x.to_bits(), p.y.to_bits()]);
    }
    // a few steps by hand and back to the controller
    a.handle_key(Key::Up);
    a.handle_key(Key::Left);
    a.handle_key(Key::Char('m'));
    a.advance(Budget::ticks(50));
    a.advance(Budget::ticks(0));
    a.advance(Budget::ticks(0));
    a.advance(Budget::ticks(0));
    assert!(a.error().is_none(), "{transport}: {:?}", a.error());
    assert_eq!(a.sim().tick(), 652);
    let w = a
        .weights()
        .blocks()
        .iter()
        .flat_map(|b| b.values.iter().map(|v| v.to_bits()))
        .collect();
    (poses, w, a.transport_name().to_string())
}

#[test]
fn the_viewer_over_shm_equals_the_viewer_in_process() {
    let bin = firmware();
    // SAFETY: the only test of this binary; set before any thread reads the variable.
    unsafe { std::env::set_var(FIRMWARE_ENV, &bin) };
    let (pa, wa, na) = run(TransportKind::InProc);
    let (pb, wb, nb) = run(TransportKind::Shm);
    assert_eq!((na.as_str(), nb.as_str()), ("inproc", "shm"));
    assert_eq!(pa, pb, "trajectories differ");
    assert!(!wa.is_empty());
    assert_eq!(wa, wb, "weights differ");
}
