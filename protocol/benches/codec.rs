//! Encode / decode throughput of the per-tick messages (the lockstep hot path).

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

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use protocol::{
    DefaultFrameReader, MAX_COBS_FRAME, MAX_FRAME, MAX_RANGE, Message, MotorCommand, SensorFrame,
    Telemetry, decode, encode, encode_cobs,
};

fn hv<T, const N: usize>(items: impl IntoIterator<Item = T>) -> heapless::Vec<T, N> {
    let mut v = heapless::Vec::new();
    for x in items {
        v.push(x).ok().expect("bench instance within capacity");
    }
    v
}

/// A Crill robot's frame: 4 bump, 4 range, 4 light (the thesis' 12 inputs), plus a
/// full range bank variant below.
fn sensor(range: usize) -> Message {
    Message::Sensor(SensorFrame {
        tick: 123_456,
        bump: hv([false, true, false, false]),
        range: hv((0..range).map(|i| 0.1 + i as f32 * 0.07)),
        light: hv([0.31, 0.02, 0.77, 0.5]),
        extra: hv([0.0]),
    })
}

fn motor() -> Message {
    Message::Motor(MotorCommand {
        tick: 123_456,
        motor: 0b101,
        telemetry: Telemetry {
            search: hv([0.81, 0.12, 0.64]),
            reinforcement: hv([0, -1, 1]),
            signal: -1,
            module: Some(1),
            gate: hv([0.2, 0.5, 0.3]),
        },
    })
}

fn bench_codec(c: &mut Criterion) {
    let cases = [
        ("sensor_12_inputs", sensor(4)),
        ("sensor_full_range", sensor(MAX_RANGE)),
        ("motor", motor()),
    ];
    for (name, msg) in &cases {
        let mut buf = [0u8; MAX_FRAME];
        let n = encode(msg, &mut buf).expect("fits");
        let bytes = buf[..n].to_vec();
        c.bench_function(&format!("encode/{name}"), |b| {
            let mut out = [0u8; MAX_FRAME];
            b.iter(|| encode(black_box(msg), black_box(&mut out)).expect("fits"))
        });
        c.bench_function(&format!("decode/{name}"), |b| {
            b.iter(|| decode(black_box(&bytes)).expect("valid"))
        });
        let mut cbuf = [0u8; MAX_COBS_FRAME];
        let cn = encode_cobs(msg, &mut cbuf).expect("fits");
        let cobs = cbuf[..cn].to_vec();
        c.bench_function(&format!("cobs_encode/{name}"), |b| {
            let mut out = [0u8; MAX_COBS_FRAME];
            b.iter(|| encode_cobs(black_box(msg), black_box(&mut out)).expect("fits"))
        });
        c.bench_function(&format!("cobs_read/{name}"), |b| {
            let mut reader = DefaultFrameReader::new();
            b.iter(|| {
                reader
                    .feed(black_box(&cobs))
                    .next()
                    .expect("one frame")
                    .expect("valid")
            })
        });
    }
}

criterion_group!(benches, bench_codec);
criterion_main!(benches);
