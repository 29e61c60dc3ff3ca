//! Supervised training throughput of the delayed-response nets (thesis ch. 9), in
//! training sequences per second: one element = one demonstration (about 100 frames)
//! passed through the net with backprop + momentum (phase-2 rates), state reset
//! before it. Every net is the firmware's own type, exactly as `host-sim experiment
//! delayed-1|2` trains it, in both training modes (`--training elman|bptt`; the hybrid
//! net has no BPTT and is measured in the one-step mode only).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use firmware::controllers::delayed::{
    DelayedKind, Esrn16Kind, EsrnKind, HybridKind, NarxKind, NetConfig, SdmKind,
};
use firmware::learning::Momentum;
use firmware::nets::Net;
use firmware::rng::Rng;
use host_sim::delayed::task::{DelayedTask, Study};
use host_sim::delayed::train::{Sample, Sequences, TrainConfig, Trainable, Training, train_epoch};
use host_sim::delayed::{study1, study2};
use std::hint::black_box;

fn bench_net<const I: usize, N: Trainable<I>>(
    c: &mut Criterion,
    name: &str,
    sets: &[Sequences<I>; 2],
) {
    let nc = NetConfig {
        init_weight: 0.1,
        bias: false,
        gamma: 0.3,
    };
    let set: Vec<&[Sample<I>]> = sets[0]
        .iter()
        .chain(sets[1].iter())
        .map(Vec::as_slice)
        .collect();
    let frames: usize = set.iter().map(|s| s.len()).sum();
    let modes: &[Training] = if N::UNROLLS {
        &[Training::Elman, Training::Bptt]
    } else {
        &[Training::Elman]
    };
    let mut g = c.benchmark_group("training");
    g.throughput(Throughput::Elements(set.len() as u64));
    for &mode in modes {
        let cfg = TrainConfig {
            training: mode,
            ..TrainConfig::default()
        };
        g.bench_function(
            format!(
                "{name} {} ({} frames / sequence)",
                mode.name(),
                frames / set.len().max(1)
            ),
            |b| {
                let mut net = N::create(&mut Rng::new(1), &nc);
                let mut m: Momentum<<N as Net<I, 2>>::Params> = Momentum::new(0.15);
                b.iter(|| black_box(train_epoch(&mut net, &mut m, &set, 0.07, &cfg)))
            },
        );
    }
    g.finish();
}

fn training(c: &mut Criterion) {
    let t1 = DelayedTask::pair(Study::One);
    let s1 = study1::training_sets(&t1, 5, &[0.0], 0.1, 0.9).expect("study-1 sets");
    let t2 = DelayedTask::pair(Study::Two);
    let s2 = study2::training_sets(&t2, 5, &[0.0], 0.1, 0.9).expect("study-2 sets");
    bench_net::<8, <EsrnKind as DelayedKind>::Study1>(c, "esrn study 1 (8+4 -> 4 -> 2+8)", &s1);
    bench_net::<12, <EsrnKind as DelayedKind>::Study2>(c, "esrn study 2 (12+4 -> 4 -> 2+12)", &s2);
    bench_net::<12, <HybridKind as DelayedKind>::Study2>(c, "hybrid study 2", &s2);
    bench_net::<12, <SdmKind as DelayedKind>::Study2>(c, "sdm study 2", &s2);
    bench_net::<12, <NarxKind as DelayedKind>::Study2>(c, "narx study 2", &s2);
    bench_net::<8, <Esrn16Kind as DelayedKind>::Study1>(
        c,
        "esrn-16 study 1 (8+16 -> 16 -> 2+8)",
        &s1,
    );
}

criterion_group!(benches, training);
criterion_main!(benches);
