//! The one experiment runner every study uses ([`crate::experiments`] and
//! [`crate::delayed`]): seeds, sharding, the worker count and the parallel map with its
//! progress bar. It knows nothing of controllers, worlds or reports.
//!
//! - **Seeds.** [`run_seed`] derives a run's seed from (master seed, a name, an index)
//!   only, so a run's result depends on nothing else: not on `--jobs`, not on the shard
//!   split, not on what else was selected.
//! - **Sharding.** Runs are numbered globally ([`shard_runs`]); `--shard i/n` takes the
//!   runs whose global index `% n == i` ([`Shard::takes`]).
//! - **Parallelism.** [`par_map`] runs a closure on every item on a local rayon pool of
//!   `--jobs` threads, one item per task (so a long item does not hold back others), and
//!   returns the results in item order: the output is the same whatever the
//!   interleaving.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, Ordering};

use rayon::prelude::*;

/// All cores.
pub fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn fnv1a64(s: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in s.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// The seed of run `index` of `name` (a variant, or a delayed study's job key) under
/// master seed `seed`.
pub fn run_seed(seed: u64, name: &str, index: u32) -> u64 {
    splitmix(splitmix(seed ^ fnv1a64(name)).wrapping_add(u64::from(index)))
}

/// The simulator's seed of a run (sensor noise), derived from its run seed.
pub fn sim_seed(run_seed: u64) -> u64 {
    splitmix(run_seed ^ 0x5EED_0F51_u64)
}

/// `--shard i/n`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Shard {
    /// `i`, `0..count`.
    pub index: u32,
    /// `n ≥ 1`.
    pub count: u32,
}

impl Shard {
    /// The whole experiment (`0/1`).
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// Whether global run `g` belongs to this shard.
    pub fn takes(&self, g: u64) -> bool {
        g % u64::from(self.count.max(1)) == u64::from(self.index)
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Shard, String> {
        let bad = || format!("--shard {s}: expected i/n with 0 <= i < n, e.g. 0/4");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let index: u32 = i.trim().parse().map_err(|_| bad())?;
        let count: u32 = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// The runs of `shard` when each of `groups` groups (variants) has `runs` runs, as
/// (group position, run index), in global order: run `r` of group `g` has global
/// index `g · runs + r`.
pub fn shard_runs(groups: usize, runs: u32, shard: Shard) -> Vec<(usize, u32)> {
    let mut out = Vec::new();
    for g in 0..groups {
        for r in 0..runs {
            let global = g as u64 * u64::from(runs) + u64::from(r);
            if shard.takes(global) {
                out.push((g, r));
            }
        }
    }
    out
}

/// The progress bar of a [`par_map`]: drawn only when `enabled` and stderr is a
/// terminal.
#[derive(Clone, Copy, Debug)]
pub struct Progress<'a> {
    /// Whether to draw it at all (`--quiet` turns it off).
    pub enabled: bool,
    /// The study's name, before the bar.
    pub prefix: &'a str,
    /// What an item is, after the count (`runs`, `nets trained and tested`).
    pub unit: &'a str,
}

impl Progress<'_> {
    fn bar(&self, len: u64) -> indicatif::ProgressBar {
        if !self.enabled || !std::io::stderr().is_terminal() {
            return indicatif::ProgressBar::hidden();
        }
        let bar = indicatif::ProgressBar::with_draw_target(
            Some(len),
            indicatif::ProgressDrawTarget::stderr(),
        );
        let template = format!(
            "{{prefix}} [{{bar:40}}] {{pos}}/{{len}} {}, {{elapsed}} elapsed, eta {{eta}}",
            self.unit
        );
        if let Ok(style) = indicatif::ProgressStyle::with_template(&template) {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_prefix(self.prefix.to_string());
        bar
    }
}

/// The worker pool could not be started.
#[derive(Debug)]
pub struct PoolError(String);

impl std::fmt::Display for PoolError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "cannot start the worker threads: {}", self.0)
    }
}

impl std::error::Error for PoolError {}

/// Runs `f` on every item on `jobs` threads (at most one per item) with a progress
/// bar; the results in item order. After an error no further item is started.
///
/// # Errors
/// The first error in item order among the items that ran, or the pool could not be
/// started.
pub fn par_map<T, R, E>(
    items: &[T],
    jobs: usize,
    progress: Progress<'_>,
    f: impl Fn(&T) -> Result<R, E> + Sync,
) -> Result<Vec<R>, E>
where
    T: Sync,
    R: Send,
    E: Send + From<PoolError>,
{
    let threads = jobs.clamp(1, items.len().max(1));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("runner-{i}"))
        .build()
        .map_err(|e| PoolError(e.to_string()))?;
    let bar = progress.bar(items.len() as u64);
    let abort = AtomicBool::new(false);
    let slots: Vec<Option<Result<R, E>>> = pool.install(|| {
        items
            .par_iter()
            .with_max_len(1)
            .map(|item| {
                if abort.load(Ordering::Relaxed) {
                    return None;
                }
                let r = f(item);
                if r.is_err() {
                    abort.store(true, Ordering::Relaxed);
                }
                bar.inc(1);
                Some(r)
            })
            .collect()
    });
    bar.finish_and_clear();
    // An item is skipped only after some item failed, so `flatten` drops nothing
    // when every item succeeded.
    slots.into_iter().flatten().collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, PartialEq)]
    enum E {
        Item(u32),
        Pool,
    }

    impl From<PoolError> for E {
        fn from(_: PoolError) -> E {
            E::Pool
        }
    }

    fn quiet() -> Progress<'static> {
        Progress {
            enabled: false,
            prefix: "test",
            unit: "items",
        }
    }

    #[test]
    fn par_map_keeps_item_order_for_any_job_count() {
        let items: Vec<u32> = (0..57).collect();
        let want: Vec<u64> = items.iter().map(|&i| run_seed(7, "x", i)).collect();
        for jobs in [1, 2, 3, 8, 100] {
            let got = par_map(&items, jobs, quiet(), |&i| {
                // uneven work so the finishing order differs from the item order
                std::thread::sleep(std::time::Duration::from_micros(u64::from(i % 5) * 50));
                Ok::<_, E>(run_seed(7, "x", i))
            })
            .unwrap();
            assert_eq!(got, want, "jobs {jobs}");
        }
    }

    #[test]
    fn par_map_returns_the_first_error_in_item_order() {
        let items: Vec<u32> = (0..40).collect();
        for jobs in [1, 4] {
            let e = par_map(&items, jobs, quiet(), |&i| {
                if i >= 30 { Err(E::Item(i)) } else { Ok(i) }
            })
            .unwrap_err();
            // items 0..30 all run before any error on one thread; with more, an
            // earlier failing item may be skipped but the error is a real one
            match e {
                E::Item(i) => assert!(i >= 30, "jobs {jobs}: {i}"),
                E::Pool => panic!("pool error"),
            }
        }
        let e = par_map(&items, 1, quiet(), |&i| {
            if i >= 30 { Err(E::Item(i)) } else { Ok(i) }
        })
        .unwrap_err();
        assert_eq!(e, E::Item(30));
    }

    #[test]
    fn par_map_of_nothing_is_empty() {
        let got = par_map(&[] as &[u32], 4, quiet(), |&i| Ok::<_, E>(i)).unwrap();
        assert!(got.is_empty());
    }

    #[test]
    fn shards_partition_the_runs_in_global_order() {
        let all = shard_runs(3, 5, Shard::WHOLE);
        assert_eq!(all.len(), 15);
        assert_eq!(all[0], (0, 0));
        assert_eq!(all[5], (1, 0));
        let mut joined: Vec<(usize, u32)> = (0..4)
            .flat_map(|i| shard_runs(3, 5, Shard { index: i, count: 4 }))
            .collect();
        joined.sort_unstable();
        assert_eq!(joined, all);
        assert_eq!(
            shard_runs(3, 5, Shard { index: 1, count: 4 }),
            vec![(0, 1), (1, 0), (1, 4), (2, 3)]
        );
    }

    #[test]
    fn shard_parses_and_refuses() {
        assert_eq!("1/4".parse::<Shard>(), Ok(Shard { index: 1, count: 4 }));
        assert!("4/4".parse::<Shard>().is_err());
        assert!("0/0".parse::<Shard>().is_err());
        assert!("x".parse::<Shard>().is_err());
        assert_eq!(Shard { index: 2, count: 3 }.to_string(), "2/3");
    }
}
