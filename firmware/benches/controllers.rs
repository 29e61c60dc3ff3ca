//! One control tick per controller kind: `Controller::step` on validated inputs, and the
//! whole board path `ControlLoop::handle_frame` (decode, validate, step, encode).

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

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use std::hint::black_box;

use firmware::control_loop::ControlLoop;
use firmware::controllers::field::{FieldTrack, displacement};
use firmware::controllers::{AnyController, Controller, Inputs, SensorShape};
use firmware::rng::Rng;
use protocol::{
    ControllerConfig, CriticMode, FieldCritic, Hello, MAX_FRAME, Message, SensorFrame, encode,
};

const FRAMES: usize = 1024;

/// Bump, range, light and extra readings of one frame.
type Frame = (Vec<bool>, Vec<f32>, Vec<f32>, Vec<f32>);

/// Readings that drift like a moving robot's, so the critic fires and learning runs
/// (the extra channel, which the delayed-response controllers read, stays at 0).
fn readings(shape: SensorShape, seed: u64) -> Vec<Frame> {
    let mut rng = Rng::new(seed);
    let mut range = vec![0.5f32; shape.range as usize];
    let mut light = vec![0.3f32; shape.light as usize];
    let mut bump = vec![false; shape.bump as usize];
    let extra = vec![0.0f32; shape.extra as usize];
    (0..FRAMES)
        .map(|_| {
            range
                .iter_mut()
                .for_each(|v| *v = (*v + rng.uniform_f32(-0.05, 0.05)).clamp(0.0, 1.0));
            light
                .iter_mut()
                .for_each(|v| *v = (*v + rng.uniform_f32(-0.03, 0.03)).clamp(0.0, 1.0));
            bump.iter_mut().for_each(|b| *b = rng.next_f32() < 0.05);
            (bump.clone(), range.clone(), light.clone(), extra.clone())
        })
        .collect()
}

fn bench_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("step");
    for f in AnyController::FOOTPRINT {
        let mut ctrl = AnyController::new(f.kind, &ControllerConfig::default(), 1).unwrap();
        let shape = ctrl.sensor_shape();
        let inputs: Vec<Inputs> = readings(shape, 2)
            .iter()
            .map(|(b, r, l, x)| Inputs::new(shape, b, r, l, x).unwrap().0)
            .collect();
        let mut i = 0usize;
        g.bench_function(f.kind.name(), |b| {
            b.iter(|| {
                i = (i + 1) % FRAMES;
                black_box(ctrl.step(black_box(&inputs[i])))
            })
        });
    }
    g.finish();
}

fn bench_handle_frame(c: &mut Criterion) {
    let mut g = c.benchmark_group("handle_frame");
    for f in AnyController::FOOTPRINT {
        let mut cl = ControlLoop::<AnyController>::new();
        cl.handle(&Message::Hello(Hello::new(
            1,
            f.kind,
            ControllerConfig::default(),
            1,
        )));
        let shape = cl.controller().unwrap().sensor_shape();
        let frames = readings(shape, 3);
        let mut tick = 0u32;
        let mut reply = [0u8; MAX_FRAME];
        g.bench_function(f.kind.name(), |b| {
            b.iter_batched(
                || {
                    let (bump, range, light, extra) = &frames[tick as usize % FRAMES];
                    let mut s = SensorFrame {
                        tick,
                        ..SensorFrame::default()
                    };
                    bump.iter().for_each(|x| s.bump.push(*x).unwrap());
                    range.iter().for_each(|x| s.range.push(*x).unwrap());
                    light.iter().for_each(|x| s.light.push(*x).unwrap());
                    extra.iter().for_each(|x| s.extra.push(*x).unwrap());
                    let mut buf = [0u8; MAX_FRAME];
                    let n = encode(&Message::Sensor(s), &mut buf).unwrap();
                    tick += 1;
                    (buf, n)
                },
                |(buf, n)| black_box(cl.handle_frame(black_box(&buf[..n]), &mut reply).unwrap()),
                BatchSize::SmallInput,
            )
        });
    }
    g.finish();
}

/// The field critic's light estimate alone (`FieldTrack::step`, one tick; by default and
/// with the pairs' gain states, `gain_prior` > 0, and with `heading_cos`) and a whole
/// crill-mlp tick with `critic=field` and with `profile=board`'s configuration, on the
/// same drifting readings: what `field` mode adds to a tick.
fn bench_field(c: &mut Criterion) {
    let mut g = c.benchmark_group("field");
    let cfg = FieldCritic::default();
    let lights: Vec<[f32; 4]> = readings(SensorShape::CRILL, 4)
        .iter()
        .map(|(_, _, l, _)| [l[0], l[1], l[2], l[3]])
        .collect();
    let mut t = FieldTrack::ZERO;
    let mut i = 0usize;
    g.bench_function("track_step", |b| {
        b.iter(|| {
            i = (i + 1) % FRAMES;
            let delta = displacement(&cfg.moves, (i % 8) as u8);
            black_box(t.step(&cfg, delta, black_box(&lights[i]), [false; 4]))
        })
    });
    let gains = FieldCritic {
        gain_prior: 1e-5,
        ..cfg
    };
    let mut t = FieldTrack::ZERO;
    g.bench_function("track_step_gain_states", |b| {
        b.iter(|| {
            i = (i + 1) % FRAMES;
            let delta = displacement(&gains.moves, (i % 8) as u8);
            black_box(t.step(&gains, delta, black_box(&lights[i]), [false; 4]))
        })
    });
    // `heading_cos` (profile=board's 0.71) with a near beam every other tick: the cone on
    // the verdict and the near-beam test.
    let heading = FieldCritic {
        heading_cos: 0.71,
        ..cfg
    };
    let mut t = FieldTrack::ZERO;
    g.bench_function("track_step_heading", |b| {
        b.iter(|| {
            i = (i + 1) % FRAMES;
            let delta = displacement(&heading.moves, (i % 8) as u8);
            let near = [false, i.is_multiple_of(2), false, i % 4 == 1];
            black_box(t.step(&heading, delta, black_box(&lights[i]), near))
        })
    });
    let mut field = ControllerConfig::default();
    field.critic.mode = CriticMode::Field;
    for (name, config) in [("", field), ("/board", ControllerConfig::noisy_board())] {
        let kind = AnyController::FOOTPRINT[0].kind;
        let mut ctrl = AnyController::new(kind, &config, 1).unwrap();
        let shape = ctrl.sensor_shape();
        let inputs: Vec<Inputs> = readings(shape, 2)
            .iter()
            .map(|(b, r, l, x)| Inputs::new(shape, b, r, l, x).unwrap().0)
            .collect();
        g.bench_function(format!("step/{}{name}", kind.name()), |b| {
            b.iter(|| {
                i = (i + 1) % FRAMES;
                black_box(ctrl.step(black_box(&inputs[i])))
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench_step, bench_handle_frame, bench_field);
criterion_main!(benches);
