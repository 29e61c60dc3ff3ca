//! Forward, backward and one full CRBP step (forward + sample + learn) per net type at
//! controller sizes (12 sensors, 4 hidden, 3 motor outputs); forward and backward of the
//! delayed-response nets (thesis ch. 9) at the study sizes (2 motor outputs).

// Test code may panic and cast freely: the panic contract (`[workspace.lints]`,
// protocol/README.md "Panic contract") is for library code.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing,
    clippy::cast_possible_truncation,
    clippy::cast_sign_loss,
    clippy::cast_possible_wrap,
    clippy::cast_precision_loss,
    clippy::cast_lossless
)]

use criterion::{Criterion, criterion_group, criterion_main};
use firmware::learning::{Crbp, crbp};
use firmware::nets::{
    Esrn, GateMlp, GateSrn, Hybrid, Jordan, Mlp, Narx, Net, Sdm, Slp, SlpFeedback, Srn, THESIS_INIT,
};
use firmware::rng::Rng;
use std::hint::black_box;

fn bench_net<N: Net<12, 3>>(c: &mut Criterion, name: &str, make: impl Fn(&mut Rng) -> N) {
    let mut rng = Rng::new(1);
    let x: [f32; 12] = core::array::from_fn(|i| (i as f32 + 0.5) / 12.0);
    let delta = [0.01f32, -0.02, 0.005];
    let mut group = c.benchmark_group(name);

    let mut net = make(&mut rng);
    group.bench_function("forward", |b| b.iter(|| net.forward(black_box(&x))));

    let mut net = make(&mut rng);
    net.forward(&x);
    group.bench_function("backward", |b| {
        b.iter(|| net.backward(black_box(&delta), black_box(0.3)))
    });

    let mut net = make(&mut rng);
    let learner = Crbp::THESIS;
    let mut reward = false;
    group.bench_function("crbp_step", |b| {
        b.iter(|| {
            let o = crbp::act(&mut net, black_box(&x), &mut rng);
            reward = !reward;
            learner.learn(&mut net, &o, reward);
            crbp::motor_bits(&o)
        })
    });
    group.finish();
}

/// Forward and backward (one step in time, after a few forwards so recurrent state is
/// non-trivial) of a supervised sequence net.
fn bench_seq_net<const I: usize, const O: usize, N: Net<I, O>>(
    c: &mut Criterion,
    name: &str,
    make: impl Fn(&mut Rng) -> N,
) {
    let mut rng = Rng::new(1);
    let x: [f32; I] = core::array::from_fn(|i| (i as f32 + 0.5) / I as f32);
    let delta: [f32; O] = core::array::from_fn(|k| if k % 2 == 0 { 0.01 } else { -0.02 });
    let mut group = c.benchmark_group(name);

    let mut net = make(&mut rng);
    group.bench_function("forward", |b| b.iter(|| net.forward(black_box(&x))));

    let mut net = make(&mut rng);
    for _ in 0..3 {
        net.forward(&x);
    }
    group.bench_function("backward", |b| {
        b.iter(|| net.backward(black_box(&delta), black_box(0.07)))
    });
    group.finish();
}

fn delayed_nets(c: &mut Criterion) {
    bench_seq_net(c, "esrn_8+4_4_2+8", |r| {
        Esrn::<8, 4, 2, 8>::new(r, THESIS_INIT)
    });
    bench_seq_net(c, "esrn_12+4_4_2+12", |r| {
        Esrn::<12, 4, 2, 12>::new(r, THESIS_INIT)
    });
    bench_seq_net(c, "narx_12+3x2_4_2", |r| {
        Narx::<12, 3, 4, 2>::new(r, THESIS_INIT)
    });
    bench_seq_net(c, "sdm_12_2", |r| Sdm::<12, 2>::new(r, THESIS_INIT));
    bench_seq_net(c, "hybrid_12_4_2", |r| {
        Hybrid::<12, 4, 2>::new(r, THESIS_INIT)
    });
    bench_seq_net(c, "jordan_12+2_4_2", |r| {
        Jordan::<12, 4, 2>::new(r, THESIS_INIT)
    });
}

fn nets(c: &mut Criterion) {
    bench_net(c, "slp_12_3", |r| Slp::<12, 3>::new(r, THESIS_INIT));
    bench_net(c, "slp_feedback_12+3_3", |r| {
        SlpFeedback::<12, 3>::new(r, THESIS_INIT)
    });
    bench_net(c, "mlp_12_4_3", |r| Mlp::<12, 4, 3>::new(r, THESIS_INIT));
    bench_net(c, "srn_12+4_4_3", |r| Srn::<12, 4, 3>::new(r, THESIS_INIT));
    bench_net(c, "gate_mlp_12_4_3", |r| {
        GateMlp::<12, 4, 3>::new(r, THESIS_INIT)
    });
    bench_net(c, "gate_srn_12+4_4_3", |r| {
        GateSrn::<12, 4, 3>::new(r, THESIS_INIT)
    });
}

criterion_group!(benches, nets, delayed_nets);
criterion_main!(benches);
