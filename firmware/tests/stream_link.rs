//! `StreamLink` over an in-memory byte stream: frames come back byte-exact whatever the
//! read sizes, corrupted frames, COBS garbage and floods are dropped and counted (and the
//! next frame still arrives), the end of the stream is `Closed`; and `ControlLoop::run`
//! over a `StreamLink` serves a lossy, duplicating byte stream exactly once.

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

mod controllers_common;

use std::collections::VecDeque;
use std::convert::Infallible;

use controllers_common::Stream;
use firmware::control_loop::{ControlLoop, Exit};
use firmware::controllers::{AnyController, SensorShape};
use firmware::link::{Link, StreamError, StreamLink, StreamStats};
use protocol::{
    ControllerConfig, ControllerKind, DefaultFrameReader, FaultCode, Hello, MAX_COBS_FRAME,
    MAX_FRAME, Message, encode, encode_cobs, encode_payload,
};

/// An in-memory byte stream: `read` hands out what `input` holds (at most `chunk` bytes
/// per call; 0, the end of the stream, once it is empty), `write` appends to `output`.
struct Pipe {
    input: VecDeque<u8>,
    output: Vec<u8>,
    chunk: usize,
    reads: usize,
    flushes: usize,
}

impl Pipe {
    fn new(input: &[u8], chunk: usize) -> Self {
        Pipe {
            input: input.iter().copied().collect(),
            output: Vec::new(),
            chunk,
            reads: 0,
            flushes: 0,
        }
    }
}

impl embedded_io::ErrorType for Pipe {
    type Error = Infallible;
}

impl embedded_io::Read for Pipe {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Self::Error> {
        self.reads += 1;
        let n = buf.len().min(self.chunk).min(self.input.len());
        for (d, b) in buf.iter_mut().zip(self.input.drain(..n)) {
            *d = b;
        }
        Ok(n)
    }
}

impl embedded_io::Write for Pipe {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Self::Error> {
        // Accept at most 7 bytes per call, so that `send` has to loop (`write_all`).
        let n = buf.len().min(7);
        self.output.extend(&buf[..n]);
        Ok(n)
    }

    fn flush(&mut self) -> Result<(), Self::Error> {
        self.flushes += 1;
        Ok(())
    }
}

fn postcard(m: &Message) -> Vec<u8> {
    let mut buf = [0u8; MAX_FRAME];
    let n = encode(m, &mut buf).unwrap();
    buf[..n].to_vec()
}

fn frame(m: &Message) -> Vec<u8> {
    let mut buf = [0u8; MAX_COBS_FRAME];
    let n = encode_cobs(m, &mut buf).unwrap();
    buf[..n].to_vec()
}

fn recv(link: &mut StreamLink<Pipe>) -> Result<Option<Vec<u8>>, StreamError<Infallible>> {
    let mut buf = [0u8; MAX_FRAME];
    link.recv(&mut buf)
        .map(|got| got.map(|n| buf[..n].to_vec()))
}

fn hello(kind: ControllerKind, seed: u64) -> Message {
    Message::Hello(Hello::new(7, kind, ControllerConfig::default(), seed))
}

fn sensor_messages(n: u32) -> Vec<Message> {
    let mut s = Stream::new(SensorShape::CRILL, 9);
    (0..n).map(|t| Message::Sensor(s.next_frame(t))).collect()
}

#[test]
fn a_frame_sent_comes_back_byte_exact() {
    let msgs = [
        Message::Shutdown,
        hello(ControllerKind::MergeV1, 42),
        sensor_messages(1).remove(0),
    ];
    let mut link = StreamLink::new(Pipe::new(&[], 64));
    for m in &msgs {
        let p = postcard(m);
        link.send(&p).unwrap();
        // On the wire: exactly the protocol's frame (COBS of postcard ‖ CRC, 0x00).
        let wire = std::mem::take(&mut link.uart_mut().output);
        assert_eq!(wire, frame(m), "{}", m.name());
        link.uart_mut().input.extend(&wire);
        assert_eq!(recv(&mut link), Ok(Some(p)), "{}", m.name());
    }
    // Shutdown's frame as printed in docs/PROTOCOL.md §7.
    link.send(&[0x08]).unwrap();
    assert_eq!(
        link.uart().output,
        [0x06, 0x08, 0xbf, 0x67, 0xd9, 0xdc, 0x00]
    );
    assert_eq!(link.uart().flushes, 4, "every frame is flushed");
    assert_eq!(
        *link.stats(),
        StreamStats {
            frames_in: 3,
            frames_out: 4,
            bytes_in: msgs.iter().map(|m| frame(m).len() as u32).sum(),
            ..StreamStats::default()
        }
    );
}

#[test]
fn frames_split_across_one_byte_reads_arrive() {
    let msgs = sensor_messages(5);
    let stream: Vec<u8> = msgs.iter().flat_map(frame).collect();
    let mut link = StreamLink::new(Pipe::new(&stream, 1));
    for m in &msgs {
        assert_eq!(recv(&mut link), Ok(Some(postcard(m))));
    }
    assert_eq!(link.uart().reads, stream.len(), "one byte per read");
    assert_eq!(link.stats().frames_in, 5);
    assert_eq!(link.stats().bytes_in as usize, stream.len());
    assert_eq!(link.stats().dropped(), 0);
    assert_eq!(recv(&mut link), Err(StreamError::Closed));
}

#[test]
fn a_corrupted_frame_is_dropped_counted_and_the_next_frame_arrives() {
    let msgs = sensor_messages(3);
    let mut bad = frame(&msgs[0]);
    // Byte 1 is the tag (a data byte: the code byte before it counts it): 02 → 03.
    bad[1] ^= 0x01;
    let mut short = frame(&msgs[1]);
    short.remove(short.len() / 2); // a byte lost on the way
    let mut stream = bad;
    stream.extend(short);
    stream.extend(frame(&msgs[2]));
    for chunk in [1, 5, 64] {
        let mut link = StreamLink::new(Pipe::new(&stream, chunk));
        assert_eq!(
            recv(&mut link),
            Ok(Some(postcard(&msgs[2]))),
            "chunk {chunk}"
        );
        let s = *link.stats();
        assert_eq!(s.frames_in, 1);
        assert_eq!(s.dropped(), 2, "{s:?}");
        assert!(s.crc_drops >= 1, "{s:?}");
        assert_eq!(s.overlong_drops, 0);
        assert_eq!(recv(&mut link), Err(StreamError::Closed));
    }
    // A bit flip in the CRC itself: dropped as a CRC failure.
    let mut f = frame(&Message::Shutdown);
    f[5] ^= 0x10;
    f.extend(frame(&Message::Shutdown));
    let mut link = StreamLink::new(Pipe::new(&f, 64));
    assert_eq!(recv(&mut link), Ok(Some(vec![0x08])));
    assert_eq!(link.stats().crc_drops, 1);
    // Invalid COBS (the code byte promises more bytes than the frame has).
    let mut g = vec![0x13, 0x37, 0x00];
    g.extend(frame(&Message::Shutdown));
    let mut link = StreamLink::new(Pipe::new(&g, 64));
    assert_eq!(recv(&mut link), Ok(Some(vec![0x08])));
    assert_eq!((link.stats().cobs_drops, link.stats().crc_drops), (1, 0));
}

#[test]
fn overlong_garbage_is_dropped_and_the_next_frame_arrives() {
    let msgs = sensor_messages(3);
    // 1000 × 0x55 and a delimiter (a sender flushing), then a frame.
    let mut stream = vec![0x55u8; 1000];
    stream.push(0x00);
    stream.extend(frame(&msgs[0]));
    // Garbage right in front of a frame (no delimiter between): that frame is part of
    // the garbage and lost, the reader resynchronises at its delimiter.
    stream.extend(vec![0x55u8; 1000]);
    stream.extend(frame(&msgs[1]));
    stream.extend(frame(&msgs[2]));
    for chunk in [1, 13, 64] {
        let mut link = StreamLink::new(Pipe::new(&stream, chunk));
        assert_eq!(
            recv(&mut link),
            Ok(Some(postcard(&msgs[0]))),
            "chunk {chunk}"
        );
        assert_eq!(link.stats().overlong_drops, 1);
        assert_eq!(
            recv(&mut link),
            Ok(Some(postcard(&msgs[2]))),
            "chunk {chunk}"
        );
        assert_eq!(link.stats().overlong_drops, 2);
        assert_eq!(link.stats().dropped(), 2);
        assert_eq!(link.stats().bytes_in as usize, stream.len());
    }
}

#[test]
fn a_frame_longer_than_the_receive_buffer_is_dropped_as_overlong() {
    let m = hello(ControllerKind::CrillMlp, 1);
    let mut stream = frame(&m);
    stream.extend(frame(&Message::Shutdown));
    let mut link = StreamLink::new(Pipe::new(&stream, 64));
    let mut small = [0u8; 8];
    assert_eq!(link.recv(&mut small), Ok(Some(1)));
    assert_eq!(small[0], 0x08);
    assert_eq!(link.stats().overlong_drops, 1);
}

#[test]
fn a_frame_over_max_frame_is_not_sent() {
    let mut link = StreamLink::new(Pipe::new(&[], 64));
    assert_eq!(
        link.send(&[0x55; MAX_FRAME + 1]),
        Err(StreamError::FrameTooLarge { len: MAX_FRAME + 1 })
    );
    assert!(link.uart().output.is_empty());
    assert_eq!(link.stats().frames_out, 0);
    link.send(&[0x55; MAX_FRAME]).unwrap();
    assert_eq!(link.uart().output.len(), MAX_COBS_FRAME);
}

#[test]
fn the_end_of_the_stream_is_closed() {
    let mut link = StreamLink::new(Pipe::new(&[], 64));
    assert_eq!(recv(&mut link), Err(StreamError::Closed));
    // A partial frame before the end: still closed, nothing surfaced.
    let f = frame(&Message::Shutdown);
    let mut link = StreamLink::new(Pipe::new(&f[..f.len() - 1], 2));
    assert_eq!(recv(&mut link), Err(StreamError::Closed));
    assert_eq!(link.stats().frames_in, 0);
    // After the peer wrote more, the partial frame completes (the reader kept it).
    link.uart_mut().input.push_back(0x00);
    assert_eq!(recv(&mut link), Ok(Some(vec![0x08])));
    // `clear` forgets a partial frame.
    link.uart_mut().input.extend(&f[..3]);
    assert_eq!(recv(&mut link), Err(StreamError::Closed));
    link.clear();
    link.uart_mut().input.extend(&f[3..]);
    link.uart_mut().input.extend(&f);
    assert_eq!(recv(&mut link), Ok(Some(vec![0x08])));
    assert_eq!(link.stats().dropped(), 1, "the tail alone is refused");
}

/// Splits a byte stream into its frames (delimiters included).
fn split_frames(bytes: &[u8]) -> Vec<Vec<u8>> {
    bytes
        .split_inclusive(|&b| b == 0)
        .map(<[u8]>::to_vec)
        .collect()
}

fn decode_frames(bytes: &[u8]) -> Vec<Message> {
    let mut reader = DefaultFrameReader::new();
    let got: Vec<_> = reader.feed(bytes).collect();
    assert_eq!(
        reader.pending(),
        0,
        "the board's replies end with a delimiter"
    );
    got.into_iter()
        .map(|r| r.expect("every reply frame of the board reads back"))
        .collect()
}

/// A host's retries and the link's damage, end to end: Hello, ticks 0..=4 with tick 2
/// sent twice (its reply "lost"), garbage, a COBS-invalid frame, a corrupted Sensor, an
/// undecodable frame with a good CRC, then Shutdown (and a Sensor after it, never read).
#[test]
fn run_over_a_stream_link_serves_a_lossy_stream_exactly_once() {
    let kind = ControllerKind::MergeV1;
    let sensors = sensor_messages(6);
    let mut input = Vec::new();
    input.push(0x00); // a flush first, as a host does after opening the port
    input.extend(frame(&hello(kind, 4)));
    for m in &sensors[..3] {
        input.extend(frame(m));
    }
    input.extend(frame(&sensors[2])); // the host's retry of tick 2: the same bytes
    input.extend(vec![0x55u8; 700]); // line noise: over-long, dropped at the next 0x00
    input.push(0x00);
    input.extend([0x13, 0x37, 0x00]); // not COBS
    let mut corrupted = frame(&sensors[3]);
    corrupted[1] ^= 0x01; // Sensor{3} with a flipped bit: dropped, not answered
    input.extend(corrupted);
    for m in &sensors[3..5] {
        input.extend(frame(m));
    }
    let mut undecodable = [0u8; MAX_COBS_FRAME];
    let n = encode_payload(&[0x0f], &mut undecodable).unwrap();
    input.extend(&undecodable[..n]); // a good CRC over tag 15: answered BadFrame
    input.extend(frame(&Message::Shutdown));
    let after = frame(&sensors[5]);
    input.extend(&after);

    let mut link = StreamLink::new(Pipe::new(&input, 16));
    let mut cl = ControlLoop::<AnyController>::new();
    assert_eq!(cl.run(&mut link), Exit::Shutdown);

    let sent = split_frames(&link.uart().output);
    let replies = decode_frames(&link.uart().output);
    assert_eq!(replies.len(), 1 + 3 + 1 + 2 + 1 + 1, "{replies:#?}");
    assert!(matches!(&replies[0], Message::HelloAck(a) if a.controller == kind));
    let ticks: Vec<u32> = replies[1..7]
        .iter()
        .map(|r| match r {
            Message::Motor(m) => m.tick,
            other => panic!("expected Motor, got {other:?}"),
        })
        .collect();
    assert_eq!(ticks, [0, 1, 2, 2, 3, 4]);
    assert_eq!(sent[3], sent[4], "the repeat got the identical reply frame");
    assert!(matches!(
        &replies[7],
        Message::Fault(f) if f.code == FaultCode::BadFrame && f.detail == 3
    ));
    assert_eq!(replies[8], Message::Shutdown);

    let c = cl.counters();
    assert_eq!(c.ticks, 5, "tick 2 stepped once");
    assert_eq!(c.repeats, 1);
    assert_eq!(c.out_of_sequence, 0);
    assert_eq!(c.rejected_frames, 1);
    let s = *link.stats();
    assert_eq!(s.crc_drops, 1, "{s:?}");
    assert_eq!(s.cobs_drops, 1, "{s:?}");
    assert_eq!(s.overlong_drops, 1, "{s:?}");
    assert_eq!(s.frames_out, 9);
    assert_eq!(s.frames_in, 1 + 4 + 2 + 1 + 1);
    assert_eq!(
        link.uart().input.len() + (s.bytes_in as usize),
        input.len(),
        "run stopped reading at the shutdown"
    );
    assert!(
        !link.uart().input.is_empty(),
        "the Sensor after the shutdown was not read"
    );
    assert_eq!(cl.expected_tick(), None);

    // The same ticks on a board that saw no retry and no damage: the same replies.
    let mut clean = ControlLoop::<AnyController>::new();
    clean.handle(&hello(kind, 4));
    let want: Vec<Message> = sensors[..5]
        .iter()
        .map(|m| clean.handle(m).unwrap())
        .collect();
    let got: Vec<&Message> = replies[1..7]
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != 3)
        .map(|(_, r)| r)
        .collect();
    assert_eq!(got, want.iter().collect::<Vec<_>>());
}
