//! [`FaultInjector`]: a seeded, deterministic fault injector around a byte-level
//! transport (in the spirit of smoltcp's `phy::FaultInjector`), for testing that
//! neither side crashes on a bad link and that the driver either completes the run
//! (recovering from its last checkpoint) or ends it with a clear error.
//!
//! Per request, after [`FaultConfig::after`] clean exchanges (the handshake), one draw
//! of a SplitMix64 generator seeded with [`FaultConfig::seed`] picks at most one fault
//! (rates in per mille, checked in this order):
//!
//! | fault | what the injector does | what the board sees | what the driver sees |
//! |---|---|---|---|
//! | `drop` | does not send the request; returns [`LinkError::Timeout`] at once (a real link would wait for its reply deadline) | nothing | a silent board: restart, restore the checkpoint, replay |
//! | `delay` | sleeps up to [`FaultConfig::max_delay`], then sends | the request, late | the reply, late |
//! | `truncate` | sends a strict prefix (1 … len−1 bytes) | an undecodable frame (counted, answered `Fault{BadFrame}`) | the board's refusal |
//! | `corrupt` | flips 1–3 random bits | usually an undecodable or a different frame (counted and refused, or answered) | a refusal, a mismatch, or a plausible reply |
//! | `garbage` | sends 1–64 random bytes first, then the request | an extra frame (counted and refused, rarely a valid message) | the reply to the garbage first: the link is one reply out of step from then on |
//! | `duplicate` | sends the request twice | the same frame twice (the second out of sequence: counted, refused) | the first reply; the second is delivered for the next request (reordering) |
//! | `corrupt_reply` | flips 1–3 bits of the reply | — | a reply that does not decode ([`LinkError::Decode`]) or a wrong one |
//!
//! Replies that are "in the link" (from duplicates and garbage) are queued in order, as
//! a FIFO link would deliver them; [`Transport::restart`] clears the queue (a new
//! board, a new link). Nothing here panics on any reply. [`FaultStats`] counts what
//! was injected, so tests can compare with what the board counted.
//!
//! What the driver does with each consequence is its own business (`link::run`):
//! timeouts are recovered from by restart + checkpoint; a refusal, a tick mismatch, an
//! unexpected or undecodable reply ends the run with a [`super::DriverError`] that says
//! what happened. A real hardware-in-the-loop link behaves the same way, which is the
//! point of injecting faults below the driver rather than in it.

use std::collections::VecDeque;
use std::time::Duration;

use protocol::{MAX_FRAME, Message};

use super::{InProc, LinkError, ShmTransport, Transport};

/// A transport that can carry raw bytes (so faults can damage them).
pub trait FrameTransport: Transport {
    /// Sends one raw frame and returns the board's raw reply; `Ok(None)` when the board
    /// answers nothing.
    ///
    /// # Errors
    /// As [`Transport::exchange`] (timeouts, a lost board, …).
    fn exchange_frame(&mut self, frame: &[u8]) -> Result<Option<Vec<u8>>, LinkError>;
}

impl FrameTransport for InProc {
    fn exchange_frame(&mut self, frame: &[u8]) -> Result<Option<Vec<u8>>, LinkError> {
        Ok(self.exchange_bytes(frame))
    }
}

impl FrameTransport for ShmTransport {
    fn exchange_frame(&mut self, frame: &[u8]) -> Result<Option<Vec<u8>>, LinkError> {
        self.exchange_bytes(frame).map(Some)
    }
}

/// Which faults, how often (per mille per request), from which seed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct FaultConfig {
    /// Seed of the fault generator: the same seed gives the same faults.
    pub seed: u64,
    /// Exchanges passed through untouched first (e.g. 1: the handshake).
    pub after: u64,
    /// At most this many request faults in all (`None`: no limit; `corrupt_reply` is
    /// not limited).
    pub limit: Option<u64>,
    /// Request not sent (the board never sees it).
    pub drop: u16,
    /// Request sent late.
    pub delay: u16,
    /// Request cut short.
    pub truncate: u16,
    /// Bits of the request flipped.
    pub corrupt: u16,
    /// Random bytes sent before the request.
    pub garbage: u16,
    /// Request sent twice.
    pub duplicate: u16,
    /// Bits of the reply flipped.
    pub corrupt_reply: u16,
    /// Longest delay of a delayed request.
    pub max_delay: Duration,
}

/// What a [`FaultInjector`] did so far.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct FaultStats {
    /// Requests asked for.
    pub exchanges: u64,
    /// Requests not sent.
    pub dropped: u64,
    /// Requests sent late.
    pub delayed: u64,
    /// Requests cut short.
    pub truncated: u64,
    /// Requests with flipped bits.
    pub corrupted: u64,
    /// Garbage frames sent.
    pub garbage: u64,
    /// Requests sent twice.
    pub duplicated: u64,
    /// Replies with flipped bits.
    pub corrupted_replies: u64,
    /// Replies delivered for a later request than the one they answer.
    pub stale_replies: u64,
    /// Replies that did not decode (handed to the driver as [`LinkError::Decode`]).
    pub undecodable_replies: u64,
    /// Restarts passed through to the inner transport.
    pub restarts: u32,
}

impl FaultStats {
    /// Faults injected in all.
    pub fn injected(&self) -> u64 {
        self.dropped
            + self.delayed
            + self.truncated
            + self.corrupted
            + self.garbage
            + self.duplicated
            + self.corrupted_replies
    }
}

/// The fault drawn for one request.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Fault {
    None,
    Drop,
    Delay,
    Truncate,
    Corrupt,
    Garbage,
    Duplicate,
}

/// SplitMix64: tiny, seedable, good enough to pick faults.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SplitMix(pub(crate) u64);

impl SplitMix {
    pub(crate) fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in `0..n` (`n > 0`; 0 for `n == 0`).
    pub(crate) fn below(&mut self, n: u64) -> u64 {
        if n == 0 { 0 } else { self.next() % n }
    }
    /// Whether an event of probability `p` happens (uniform in `[0, 1)` below `p`).
    pub(crate) fn chance(&mut self, p: f64) -> bool {
        p > 0.0 && ((self.next() >> 11) as f64 / (1u64 << 53) as f64) < p
    }
}

/// Wraps a [`FrameTransport`] and damages its traffic per a [`FaultConfig`] (module
/// docs). Implements [`Transport`], so [`super::run`] drives it like any other link.
#[derive(Debug)]
pub struct FaultInjector<T: FrameTransport> {
    inner: T,
    cfg: FaultConfig,
    rng: SplitMix,
    stats: FaultStats,
    /// Replies in the link not yet delivered (oldest first).
    queued: VecDeque<Option<Vec<u8>>>,
    name: String,
}

impl<T: FrameTransport> FaultInjector<T> {
    /// Wraps `inner`.
    pub fn new(inner: T, cfg: FaultConfig) -> FaultInjector<T> {
        let name = format!("{}+faults", inner.name());
        FaultInjector {
            inner,
            cfg,
            rng: SplitMix(cfg.seed),
            stats: FaultStats::default(),
            queued: VecDeque::new(),
            name,
        }
    }

    /// What was injected so far.
    pub fn stats(&self) -> FaultStats {
        self.stats
    }

    /// The wrapped transport.
    pub fn inner(&self) -> &T {
        &self.inner
    }

    /// The wrapped transport, mutably (e.g. to send a clean `Shutdown` after a test).
    pub fn inner_mut(&mut self) -> &mut T {
        &mut self.inner
    }

    /// Unwraps.
    pub fn into_inner(self) -> T {
        self.inner
    }

    fn draw(&mut self) -> Fault {
        let c = self.cfg;
        if self.stats.exchanges <= c.after
            || c.limit
                .is_some_and(|l| self.stats.injected() - self.stats.corrupted_replies >= l)
        {
            return Fault::None;
        }
        let mut roll = self.rng.below(1000);
        for (rate, fault) in [
            (c.drop, Fault::Drop),
            (c.delay, Fault::Delay),
            (c.truncate, Fault::Truncate),
            (c.corrupt, Fault::Corrupt),
            (c.garbage, Fault::Garbage),
            (c.duplicate, Fault::Duplicate),
        ] {
            let rate = u64::from(rate);
            if roll < rate {
                return fault;
            }
            roll -= rate;
        }
        Fault::None
    }

    fn flip_bits(&mut self, bytes: &mut [u8]) {
        if bytes.is_empty() {
            return;
        }
        let flips = 1 + self.rng.below(3);
        for _ in 0..flips {
            let len = bytes.len() as u64;
            let i = usize::try_from(self.rng.below(len)).unwrap_or(0);
            let bit = self.rng.below(8) as u32;
            if let Some(b) = bytes.get_mut(i) {
                *b ^= 1u8 << bit;
            }
        }
    }

    /// Sends one frame and queues its reply.
    fn send(&mut self, frame: &[u8]) -> Result<(), LinkError> {
        let reply = self.inner.exchange_frame(frame)?;
        self.queued.push_back(reply);
        Ok(())
    }
}

impl<T: FrameTransport> Transport for FaultInjector<T> {
    fn exchange(&mut self, request: &Message) -> Result<Message, LinkError> {
        self.stats.exchanges += 1;
        let mut buf = [0u8; MAX_FRAME];
        let n =
            protocol::encode(request, &mut buf).map_err(|e| LinkError::Encode(e.to_string()))?;
        let frame = buf.get(..n).unwrap_or(&buf);
        match self.draw() {
            Fault::None => self.send(frame)?,
            Fault::Drop => {
                self.stats.dropped += 1;
                return Err(LinkError::Timeout {
                    waited: Duration::ZERO,
                });
            }
            Fault::Delay => {
                self.stats.delayed += 1;
                let max = u64::try_from(self.cfg.max_delay.as_micros()).unwrap_or(u64::MAX);
                std::thread::sleep(Duration::from_micros(self.rng.below(max.saturating_add(1))));
                self.send(frame)?;
            }
            Fault::Truncate if frame.len() > 1 => {
                self.stats.truncated += 1;
                let keep = 1 + usize::try_from(self.rng.below(frame.len() as u64 - 1)).unwrap_or(0);
                self.send(frame.get(..keep).unwrap_or(frame))?;
            }
            // A one-byte frame has no strict prefix but the empty one: corrupt instead.
            Fault::Truncate | Fault::Corrupt => {
                self.stats.corrupted += 1;
                let mut bad = frame.to_vec();
                self.flip_bits(&mut bad);
                self.send(&bad)?;
            }
            Fault::Garbage => {
                self.stats.garbage += 1;
                let len = 1 + self.rng.below(64) as usize;
                let junk: Vec<u8> = (0..len).map(|_| self.rng.next() as u8).collect();
                self.send(&junk)?;
                self.send(frame)?;
            }
            Fault::Duplicate => {
                self.stats.duplicated += 1;
                self.send(frame)?;
                self.send(frame)?;
            }
        }
        // The oldest reply in the link answers this request (FIFO), whichever it was for.
        if self.queued.len() > 1 {
            self.stats.stale_replies += 1;
        }
        let reply = self.queued.pop_front().flatten();
        let Some(mut bytes) = reply else {
            return Err(LinkError::NoReply {
                request: request.name(),
            });
        };
        if self.cfg.corrupt_reply > 0 && self.rng.below(1000) < u64::from(self.cfg.corrupt_reply) {
            self.stats.corrupted_replies += 1;
            self.flip_bits(&mut bytes);
        }
        protocol::decode(&bytes).map_err(|e| {
            self.stats.undecodable_replies += 1;
            LinkError::Decode(e.to_string())
        })
    }

    fn name(&self) -> &str {
        &self.name
    }

    fn restart(&mut self) -> Result<(), LinkError> {
        self.queued.clear();
        self.stats.restarts += 1;
        self.inner.restart()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiments;
    use crate::link::{self, DriverError, RunOptions, RunSpec};

    fn spec(ticks: u32) -> (RunSpec, RunOptions) {
        let e = experiments::experiment("merge").expect("merge");
        let (world, limit) = experiments::resolve_world(&e, None, None).expect("world");
        let v = e.variant("merge-v2").expect("variant");
        let spec = experiments::run_spec(&world, v, 1, 0);
        let mut opts = experiments::run_options(&e, limit.min(ticks), None);
        opts.stop_on_success = false;
        opts.record_motor = true;
        opts.record_ticks = true;
        (spec, opts)
    }

    #[test]
    fn without_faults_the_injector_is_transparent() {
        let (spec, opts) = spec(400);
        let clean = link::run(&mut InProc::new(), &spec, &opts).expect("clean");
        let mut t = FaultInjector::new(InProc::new(), FaultConfig::default());
        let r = link::run(&mut t, &spec, &opts).expect("through the injector");
        assert_eq!(r.signals, clean.signals);
        assert_eq!(r.motor, clean.motor);
        assert_eq!(t.stats().injected(), 0);
        assert_eq!(
            t.stats().exchanges,
            u64::from(r.ticks) + 2,
            "hello + ticks + shutdown"
        );
    }

    #[test]
    fn dropped_requests_are_recovered_from_the_checkpoint_bit_identically() {
        let (spec, mut opts) = spec(1000);
        opts.checkpoint_every = Some(100);
        opts.max_restarts = 10;
        let clean = link::run(&mut InProc::new(), &spec, &opts).expect("clean");
        let cfg = FaultConfig {
            seed: 11,
            after: 1,
            limit: Some(3),
            drop: 5,
            ..FaultConfig::default()
        };
        let mut t = FaultInjector::new(InProc::new(), cfg);
        let r = link::run(&mut t, &spec, &opts).expect("the run completes");
        let s = t.stats();
        assert_eq!(s.dropped, 3, "{s:?}");
        assert_eq!(r.faults.len(), 3, "{:?}", r.faults);
        assert_eq!(s.restarts, 3);
        for f in &r.faults {
            assert!(
                f.replayed <= 100 + 1,
                "lost more than a checkpoint interval: {f:?}"
            );
        }
        assert_eq!(r.signals, clean.signals, "learning differs after recovery");
        assert_eq!(r.motor, clean.motor);
        assert_eq!(r.ticks, clean.ticks);
    }

    #[test]
    fn the_same_seed_injects_the_same_faults() {
        let (spec, opts) = spec(300);
        let cfg = FaultConfig {
            seed: 5,
            after: 1,
            truncate: 3,
            corrupt: 3,
            garbage: 3,
            duplicate: 3,
            corrupt_reply: 3,
            ..FaultConfig::default()
        };
        let mut a = FaultInjector::new(InProc::new(), cfg);
        let mut b = FaultInjector::new(InProc::new(), cfg);
        let ra = link::run(&mut a, &spec, &opts);
        let rb = link::run(&mut b, &spec, &opts);
        assert_eq!(ra, rb);
        assert_eq!(a.stats(), b.stats());
    }

    #[test]
    fn garbage_truncation_corruption_and_reordering_never_crash_and_end_clearly() {
        let (spec, mut opts) = spec(600);
        opts.checkpoint_every = Some(100);
        let mut completed = 0;
        let mut refused = 0;
        let mut seen_board_rejects = 0u32;
        for seed in 0..60u64 {
            let cfg = FaultConfig {
                seed,
                after: 1,
                truncate: 2,
                corrupt: 2,
                garbage: 2,
                duplicate: 2,
                corrupt_reply: 2,
                ..FaultConfig::default()
            };
            let mut t = FaultInjector::new(InProc::new(), cfg);
            let r = link::run(&mut t, &spec, &opts);
            let s = t.stats();
            let c = *t.inner().board().counters();
            // Every truncated request and every garbage frame reached the board as a
            // frame it counted; a truncated frame never decodes.
            assert!(
                c.frames as u64 >= s.exchanges - s.dropped,
                "seed {seed}: {c:?} {s:?}"
            );
            assert!(
                u64::from(c.rejected_frames) >= s.truncated,
                "seed {seed}: board rejected {} of {} truncated",
                c.rejected_frames,
                s.truncated
            );
            seen_board_rejects += c.rejected_frames + c.out_of_sequence;
            match r {
                Ok(res) => {
                    completed += 1;
                    assert_eq!(res.ticks, 600, "seed {seed}");
                }
                Err(e) => {
                    refused += 1;
                    assert!(
                        s.injected() > 0,
                        "seed {seed}: an error without a fault: {e}"
                    );
                    let text = e.to_string();
                    assert!(text.len() > 10, "seed {seed}: unclear error {text:?}");
                    assert!(
                        matches!(
                            e,
                            DriverError::Refused { .. }
                                | DriverError::TickMismatch { .. }
                                | DriverError::Unexpected { .. }
                                | DriverError::Link { .. }
                                | DriverError::Checkpoint(_)
                                | DriverError::Handshake(_)
                                | DriverError::TooManyRestarts { .. }
                        ),
                        "seed {seed}: {e:?}"
                    );
                }
            }
        }
        assert!(refused > 0, "no seed hit a fault");
        assert!(completed + refused == 60);
        assert!(
            seen_board_rejects > 0,
            "the board never counted a bad frame"
        );
    }
}
