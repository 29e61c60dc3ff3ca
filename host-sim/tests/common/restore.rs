//! One check shared by the critic tests: a run whose link fails twice and is restored
//! from checkpoints equals the unfaulted run bit for bit.

use host_sim::link::{self, InProc, RunOptions, RunSpec};
use host_sim::world::World;
use protocol::{ControllerConfig, ControllerKind};

use super::flaky::Flaky;

/// Runs `kind` with `config` on `world` for 900 ticks, once clean and once with the link
/// failing at exchanges 333 and 777 (checkpoints every 100 ticks), and asserts both
/// restores happened and the motor bits, signals and trajectory are equal.
pub fn assert_restored_run_equals_unfaulted(
    world: &World,
    kind: ControllerKind,
    config: ControllerConfig,
) {
    let spec = RunSpec {
        world: world.clone(),
        controller: kind,
        config,
        controller_seed: 11,
        sim_seed: 12,
        run_id: 13,
    };
    let opts = RunOptions {
        tick_limit: 900,
        record_trajectory: true,
        record_motor: true,
        ..RunOptions::default()
    };
    let clean = link::run(&mut InProc::new(), &spec, &opts).expect("clean run");
    let mut faulted = opts;
    faulted.checkpoint_every = Some(100);
    let mut t = Flaky {
        inner: InProc::new(),
        exchanges: 0,
        fail_at: vec![333, 777],
    };
    let r = link::run(&mut t, &spec, &faulted).expect("recovered run");
    assert_eq!(r.faults.len(), 2, "{kind}: {:?}", r.faults);
    assert!(r.faults.iter().all(|f| f.restored_to > 0), "{:?}", r.faults);
    assert_eq!(r.motor, clean.motor, "{kind}: motor bits");
    assert_eq!(r.signals, clean.signals, "{kind}: signals");
    assert_eq!(r.trajectory, clean.trajectory, "{kind}: trajectory");
    assert_eq!(r.ticks, clean.ticks, "{kind}");
}
