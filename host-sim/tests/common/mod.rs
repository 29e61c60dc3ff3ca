//! Settings shared by the delayed-study tests: the smallest studies 1 and 2 that still
//! exercise every stage (teach, train, closed-loop tests), in seconds.

use host_sim::delayed::experiment::{NetName, NetSpec, Settings};

/// Study 1: one net (ESRN, gain 0.5), delays 1 and 4, two lateral starts, `seeds`
/// seeds (`seeds` · 2 jobs).
pub fn tiny1(seeds: u32) -> Settings {
    let mut s = Settings::study1();
    s.nets = vec![NetSpec {
        net: NetName::Esrn,
        gain: Some(0.5),
    }];
    s.delays = vec![1, 4];
    s.seeds = seeds;
    s.laterals = vec![-4.0, 4.0];
    s.train.phase1.epochs = 20;
    s.train.phase2.epochs = 20;
    s.tick_limit = 160;
    s.progress = false;
    s.jobs = 1;
    s
}

/// Study 2: ESRN (gain 0.3) and NARX, delays 2 and 5, one lateral start, `seeds` seeds
/// (`seeds` · 2 jobs).
pub fn tiny2(seeds: u32) -> Settings {
    let mut s = Settings::study2();
    s.nets = vec![
        NetSpec {
            net: NetName::Esrn,
            gain: Some(0.3),
        },
        NetSpec {
            net: NetName::Narx,
            gain: None,
        },
    ];
    s.delays = vec![2, 5];
    s.seeds = seeds;
    s.laterals = vec![0.0];
    s.train.phase1.epochs = 10;
    s.train.phase2.epochs = 10;
    s.tick_limit = 160;
    s.progress = false;
    s.jobs = 1;
    s
}
