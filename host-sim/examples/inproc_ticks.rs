//! The in-process closed loop of `host-sim bench` on its own (crill-mlp of the merge
//! experiment on its default world, crill-lights; the same run spec and options), for
//! repeatable instruction counts under `valgrind --tool=callgrind` or `perf stat`.
//!
//! ```text
//! cargo build --release -p host-sim --example inproc_ticks
//! valgrind --tool=callgrind target/release/examples/inproc_ticks 20000
//! ```
//!
//! Prints the ticks run, the wall time and a digest of the run's record (signals,
//! modules, verdicts, bumps, lights) so a change can be checked to leave the run as it
//! was, bit for bit.

use std::time::Instant;

use host_sim::experiments;
use host_sim::link::{self, InProc};

fn main() -> Result<(), String> {
    let ticks: u32 = match std::env::args().nth(1) {
        Some(s) => s.parse().map_err(|e| format!("ticks `{s}`: {e}"))?,
        None => 20_000,
    };
    let e = experiments::experiment("merge").ok_or("no merge experiment")?;
    let (world, _) = experiments::resolve_world(&e, None, None).map_err(|e| e.to_string())?;
    let v = e.variant("crill-mlp").ok_or("no crill-mlp")?;
    let spec = experiments::run_spec(&world, v, 1, 0);
    let mut opts = experiments::run_options(&e, ticks, None);
    opts.stop_on_success = false;
    let t = Instant::now();
    let r = link::run(&mut InProc::new(), &spec, &opts).map_err(|e| e.to_string())?;
    let dt = t.elapsed().as_secs_f64();
    // FNV-1a over everything the run recorded.
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |b: u8| {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    };
    for s in &r.signals {
        eat(s.to_le_bytes()[0]);
    }
    for m in &r.modules {
        eat(*m);
    }
    for v in r.verdicts.iter().flatten() {
        eat(v.to_le_bytes()[0]);
    }
    for t in &r.light_ticks {
        t.to_le_bytes().into_iter().for_each(&mut eat);
    }
    r.bumps.to_le_bytes().into_iter().for_each(&mut eat);
    let n = r.signals.len();
    println!(
        "ticks {n}  {:.0} ticks/s  lights {}  bumps {}  digest {h:016x}",
        n as f64 / dt.max(1e-9),
        r.furthest_light,
        r.bumps
    );
    Ok(())
}
