//! The same run over shared memory (the firmware as its own process) and in-process
//! gives identical results and per-tick trajectories, bit for bit: no frame is lost,
//! duplicated or reordered.

use host_sim::link::{self, InProc, ShmTransport};
use integration_tests::{assert_same_run, shm_options, spec};

fn compare(exp: &str, variant: &str, ticks: u32) {
    let (spec, opts) = spec(exp, variant, 0, ticks);
    let a = link::run(&mut InProc::new(), &spec, &opts).expect("inproc run");
    let mut t = ShmTransport::spawn(&shm_options()).expect("firmware process");
    let cfg = t.link_config().clone();
    let b = link::run(&mut t, &spec, &opts).expect("shm run");
    drop(t);
    assert_eq!(a.transport, "inproc");
    assert_eq!(b.transport, "shm");
    assert!(
        b.clean_shutdown,
        "{variant}: the firmware did not answer Shutdown"
    );
    assert_same_run(&a, &b, variant);
    assert!(b.faults.is_empty(), "{variant}: {:?}", b.faults);
    let left = protocol_shm::run_resources(&cfg);
    assert!(left.is_empty(), "shm resources left behind: {left:?}");
}

#[test]
fn shm_equals_inproc_crill_mlp() {
    compare("merge", "crill-mlp", 1500);
}

#[test]
fn shm_equals_inproc_merge_v2() {
    compare("merge", "merge-v2", 1500);
}

#[test]
fn shm_equals_inproc_me() {
    compare("merge", "me", 1500);
}
