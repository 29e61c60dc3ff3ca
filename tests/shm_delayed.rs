//! The delayed-response studies with the firmware as its own process: `host-sim
//! experiment delayed-2 --transport shm` gives the same points as in-process, bit for
//! bit, loads every test's trained weights over the link into one firmware process per
//! job (not one per test), and leaves no process or shared-memory resource behind.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use integration_tests::{
    assert_firmwares_gone_and_clean, children_named, firmware_bin, host_sim_bin,
};

/// A small study 2: the four nets (one gain), one seed, two go steps, two starts.
const ARGS: [&str; 16] = [
    "experiment",
    "delayed-2",
    "--quiet",
    "--delays",
    "4,6",
    "--seeds",
    "1",
    "--laterals=-4,0",
    "--gains",
    "0.3",
    "--epochs1",
    "60",
    "--epochs2",
    "60",
    "--jobs",
    "2",
];
/// Its jobs: one per net and seed.
const JOBS: usize = 4;

fn points(json: &[u8]) -> serde_json::Value {
    let v: serde_json::Value = serde_json::from_slice(json).expect("JSON report");
    assert_eq!(v["experiment"], "delayed-2");
    v["points"].clone()
}

#[test]
fn delayed_study_over_shm_equals_inproc_with_one_firmware_process_per_job() {
    let inproc = Command::new(host_sim_bin())
        .args(ARGS)
        .args(["--json", "-"])
        .output()
        .expect("run host-sim inproc");
    assert!(
        inproc.status.success(),
        "inproc: {}",
        String::from_utf8_lossy(&inproc.stderr)
    );

    let mut host = Command::new(host_sim_bin())
        .arg("--firmware")
        .arg(firmware_bin())
        .args(ARGS)
        .args(["--transport", "shm", "--json", "-"])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn host-sim shm");
    // Every firmware process it starts, watched until it exits (capped).
    let start = Instant::now();
    let mut seen: Vec<(u32, Vec<String>)> = Vec::new();
    while host.try_wait().expect("try_wait").is_none() {
        for f in children_named(host.id(), "firmware") {
            if !seen.iter().any(|(p, _)| *p == f.0) {
                seen.push(f);
            }
        }
        if start.elapsed() > Duration::from_secs(300) {
            let _ = host.kill();
            panic!("host-sim over shm did not finish within 300 s");
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let shm = host.wait_with_output().expect("host-sim output");
    assert!(
        shm.status.success(),
        "shm: {}",
        String::from_utf8_lossy(&shm.stderr)
    );

    let (a, b) = (points(&inproc.stdout), points(&shm.stdout));
    let n = a.as_array().map_or(0, Vec::len);
    assert_eq!(n, 8, "4 nets × 2 go steps");
    assert_eq!(a, b, "points over shm differ from in-process");
    let tests: u64 = b
        .as_array()
        .into_iter()
        .flatten()
        .map(|p| p["tests"].as_u64().unwrap_or(0))
        .sum();
    assert_eq!(tests, 32, "2 go steps × 2 starts × 2 worlds per net");

    // 32 tests and 8 phase-1 checks went through at most one process per job, plus
    // the one the CLI opens first to fail fast when the transport is unusable (one
    // per test would be 41).
    assert!(!seen.is_empty(), "no firmware process was seen");
    assert!(
        seen.len() <= JOBS + 1,
        "{} firmware processes for {JOBS} jobs: the link is not kept across tests",
        seen.len()
    );
    assert_firmwares_gone_and_clean(&seen);
}
