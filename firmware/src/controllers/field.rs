//! The light-field estimate of [`CriticMode::Field`](protocol::CriticMode::Field)
//! (docs/CONTROLLERS.md §3b): a Kalman filter of the mean light reading at the robot
//! (`a`) and of its gradient (`g`, per unit of travel), carried along the robot's own
//! moves and corrected by every new reading.
//!
//! Per tick, with the executed move `Δ` (a unit vector from the motor code's compass
//! octant, [`protocol::FieldCritic::moves`]; zero when the robot touches something,
//! since a blocked move does not translate) and the new mean reading `z`:
//! 1. the noise scale `m`: a running mean of `|z_t − z_{t−1}|` (white noise of
//!    deviation σ has `E|Δz| = 2σ/√π`, so the reading's variance is `R = (π/4)·m²`);
//! 2. predict: `a ← a + g·Δ`, `P ← T P Tᵀ / λ` (`T` the same shift, `λ = 1 − forget`;
//!    the forgetting stops once the gradient's variance reaches `gradient_prior`);
//! 3. a field change (a light went out and the next came on): if the innovation
//!    `(z − a)² > change_k² · (P_aa + R)`, the estimate restarts at `z` — no verdict;
//! 4. update with the scalar measurement `z` of `a`;
//! 5. the verdict on the move: if the raw change `(z_t − z_{t−1})² > raw_k² · 2R`, its
//!    sign (near a light one move is visible above the noise); else the predicted
//!    change `d = g·Δ` against its variance `v = Δᵀ P_g Δ`: reward if `d² > k² v` and
//!    `d > 0`, punish if `d < 0`, else neutral. A move that did not translate is
//!    neutral.
//!
//! All comparisons are squared (no square root on the board). The state is finite for
//! finite readings: if anything ever became non-finite the estimate restarts.

use protocol::{FieldCritic, NO_MOVE};

/// Compass octant → unit displacement `(east, north)`.
const OCTANTS: [(f32, f32); 8] = {
    const D: f32 = core::f32::consts::FRAC_1_SQRT_2;
    [
        (1.0, 0.0),
        (D, D),
        (0.0, 1.0),
        (-D, D),
        (-1.0, 0.0),
        (-D, -D),
        (0.0, -1.0),
        (D, -D),
    ]
};

/// The unit displacement of motor code `code` under `moves`, or `None` for
/// [`NO_MOVE`] (and any code beyond the table).
pub fn displacement(moves: &[u8; 8], code: u8) -> Option<(f32, f32)> {
    let octant = *moves.get(usize::from(code))?;
    if octant >= NO_MOVE {
        return None;
    }
    OCTANTS.get(usize::from(octant)).copied()
}

/// The estimate (part of the critic's memory and checkpoint).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldTrack {
    /// `[a, g_east, g_north]`.
    pub theta: [f32; 3],
    /// The covariance, upper triangle: `[P_aa, P_ae, P_an, P_ee, P_en, P_nn]`.
    pub p: [f32; 6],
    /// Running mean of `|z_t − z_{t−1}|`.
    pub noise: f32,
    /// The previous reading `z_{t−1}`.
    pub prev: f32,
    /// Changes seen (saturating): the noise estimate is their plain mean until
    /// `1/noise_rate`.
    pub samples: u16,
    /// Whether the estimate has a first reading.
    pub started: bool,
}

impl FieldTrack {
    /// No reading yet.
    pub const ZERO: FieldTrack = FieldTrack {
        theta: [0.0; 3],
        p: [0.0; 6],
        noise: 0.0,
        prev: 0.0,
        samples: 0,
        started: false,
    };

    /// Starts (or restarts) at reading `z` with no knowledge of the gradient; the noise
    /// estimate is kept unless `forget_noise`.
    fn restart(&mut self, z: f32, cfg: &FieldCritic, var_a: f32, forget_noise: bool) {
        self.theta = [z, 0.0, 0.0];
        self.p = [var_a, 0.0, 0.0, cfg.gradient_prior, 0.0, cfg.gradient_prior];
        self.prev = z;
        self.started = true;
        if forget_noise {
            self.noise = 0.0;
            self.samples = 0;
        }
    }

    /// One tick: the move `delta` (`None`: the robot did not translate) and the new
    /// mean reading `z`. Returns the verdict on the move as a sign (see the module docs):
    /// +1 reward, −1 punish, 0 neutral.
    pub fn step(&mut self, cfg: &FieldCritic, delta: Option<(f32, f32)>, z: f32) -> i32 {
        if !self.started {
            self.restart(z, cfg, 1.0, true);
            return 0;
        }
        let raw = z - self.prev;
        self.samples = self.samples.saturating_add(1);
        let rate = cfg.noise_rate.max(1.0 / f32::from(self.samples));
        self.noise += rate * (raw.abs() - self.noise);
        self.prev = z;
        let r = (core::f32::consts::PI / 4.0 * self.noise * self.noise).max(MIN_VARIANCE);
        let (dx, dy) = delta.unwrap_or((0.0, 0.0));
        self.predict(cfg, dx, dy);
        let innovation = z - self.theta[0];
        let s = self.p[0] + r;
        if cfg.change_k > 0.0
            && self.samples > WARM_UP
            && innovation * innovation > cfg.change_k * cfg.change_k * s
        {
            self.restart(z, cfg, r, false);
            return 0;
        }
        self.correct(innovation, s);
        if !(self.theta.iter().all(|x| x.is_finite()) && self.p.iter().all(|x| x.is_finite())) {
            self.restart(z, cfg, r, true);
            return 0;
        }
        if delta.is_none() {
            return 0;
        }
        if cfg.raw_k > 0.0 && raw * raw > cfg.raw_k * cfg.raw_k * 2.0 * r {
            return i32::from(raw > 0.0) - i32::from(raw < 0.0);
        }
        let [_, ge, gn] = self.theta;
        let [_, _, _, pee, pen, pnn] = self.p;
        let d = ge * dx + gn * dy;
        let v = dx * dx * pee + 2.0 * dx * dy * pen + dy * dy * pnn;
        if d * d > cfg.k * cfg.k * v {
            i32::from(d > 0.0) - i32::from(d < 0.0)
        } else {
            0
        }
    }

    /// Step 2: shift the estimate by the move and forget.
    fn predict(&mut self, cfg: &FieldCritic, dx: f32, dy: f32) {
        let [a, ge, gn] = self.theta;
        let [paa, pae, pan, pee, pen, pnn] = self.p;
        self.theta[0] = a + ge * dx + gn * dy;
        let mut q = [
            paa + 2.0 * dx * pae
                + 2.0 * dy * pan
                + dx * dx * pee
                + 2.0 * dx * dy * pen
                + dy * dy * pnn,
            pae + dx * pee + dy * pen,
            pan + dx * pen + dy * pnn,
            pee,
            pen,
            pnn,
        ];
        if pee + pnn < 2.0 * cfg.gradient_prior {
            // `forget` < 1 (validated), so `1 − forget` > 0.
            let keep = 1.0 - cfg.forget;
            q.iter_mut().for_each(|v| *v /= keep);
        }
        self.p = q;
    }

    /// Step 4: the Kalman update with innovation `e` and its variance `s` (> 0).
    fn correct(&mut self, e: f32, s: f32) {
        let [paa, pae, pan, pee, pen, pnn] = self.p;
        let k = [paa / s, pae / s, pan / s];
        for (t, k) in self.theta.iter_mut().zip(k) {
            *t += k * e;
        }
        self.p = [
            paa - k[0] * paa,
            pae - k[0] * pae,
            pan - k[0] * pan,
            pee - k[1] * pae,
            pen - k[1] * pan,
            pnn - k[2] * pan,
        ];
    }
}

/// Ticks after a start before a field change is looked for (the noise estimate is
/// still settling).
pub const WARM_UP: u16 = 8;

/// The smallest reading variance used (a noise-free reading would otherwise make the
/// filter trust a single tick absolutely).
pub const MIN_VARIANCE: f32 = 1e-10;

#[cfg(test)]
#[allow(clippy::cast_precision_loss)]
mod tests {
    extern crate std;
    use super::*;
    use crate::rng::Rng;

    /// A light of strength 400 at `(lx, ly)`, read by a robot at `(x, y)` as `400/d²`
    /// clamped to 1, plus Gaussian noise σ.
    fn reading(x: f32, y: f32, lx: f32, ly: f32, sigma: f32, rng: &mut Rng) -> f32 {
        let d2 = (x - lx).powi(2) + (y - ly).powi(2);
        let clean = (400.0 / d2.max(1.0)).min(1.0);
        // Box–Muller from two uniforms.
        let u1 = rng.uniform_f32(1e-7, 1.0);
        let u2 = rng.uniform_f32(0.0, 1.0);
        let n = (-2.0 * u1.ln()).sqrt() * (core::f32::consts::TAU * u2).cos();
        (clean + sigma * n).clamp(0.0, 1.0)
    }

    /// Drives a robot along `path` codes from `(x, y)`; returns (correct, wrong) verdicts
    /// against the true change of distance to the light.
    fn score(sigma: f32, start: (f32, f32), light: (f32, f32), ticks: usize) -> (u32, u32) {
        let cfg = FieldCritic::default();
        let mut rng = Rng::new(7);
        let mut t = FieldTrack::ZERO;
        let (mut x, mut y) = start;
        let (mut ok, mut bad) = (0, 0);
        t.step(&cfg, None, reading(x, y, light.0, light.1, sigma, &mut rng));
        for i in 0..ticks {
            // A wandering robot: runs of 20 ticks in one of the 8 codes.
            let code = u8::try_from((i / 20 * 5) % 8).unwrap();
            let delta = displacement(&cfg.moves, code);
            let (dx, dy) = delta.unwrap();
            let before = ((x - light.0).powi(2) + (y - light.1).powi(2)).sqrt();
            x += dx;
            y += dy;
            let after = ((x - light.0).powi(2) + (y - light.1).powi(2)).sqrt();
            let z = reading(x, y, light.0, light.1, sigma, &mut rng);
            match t.step(&cfg, delta, z) {
                1 if after < before => ok += 1,
                -1 if after > before => ok += 1,
                0 => {}
                _ => bad += 1,
            }
        }
        (ok, bad)
    }

    #[test]
    fn field_verdicts_are_mostly_right_100_units_out_under_noise() {
        // σ 0.02: a tick-to-tick comparison is right about half the time here.
        let (ok, bad) = score(0.02, (0.0, 0.0), (100.0, 0.0), 400);
        assert!(ok > 3 * bad, "right {ok}, wrong {bad}");
        assert!(ok > 40, "too few verdicts: right {ok}, wrong {bad}");
    }

    #[test]
    fn field_verdicts_are_right_without_noise() {
        let (ok, bad) = score(0.0, (0.0, 0.0), (60.0, 10.0), 300);
        assert!(ok > 10 * bad.max(1), "right {ok}, wrong {bad}");
    }

    #[test]
    fn a_new_light_restarts_the_estimate() {
        let cfg = FieldCritic::default();
        let mut t = FieldTrack::ZERO;
        let mut rng = Rng::new(3);
        for _ in 0..50 {
            let z = 0.5 + 0.001 * rng.uniform_f32(-1.0, 1.0);
            t.step(&cfg, displacement(&cfg.moves, 4), z);
        }
        assert_eq!(t.step(&cfg, displacement(&cfg.moves, 4), 0.01), 0);
        assert_eq!(t.theta, [0.01, 0.0, 0.0], "restarted at the new reading");
    }

    #[test]
    fn a_move_that_does_not_translate_is_neutral_and_everything_stays_finite() {
        let cfg = FieldCritic::default();
        let mut t = FieldTrack::ZERO;
        for z in [0.0, 1.0, 0.0, 1.0, f32::MAX, 0.0, 1.0] {
            assert_eq!(t.step(&cfg, None, z.min(1.0)), 0);
        }
        for i in 0..10_000u32 {
            let z = if i % 2 == 0 { 0.0 } else { 1.0 };
            t.step(
                &cfg,
                displacement(&cfg.moves, u8::try_from(i % 8).unwrap()),
                z,
            );
            assert!(t.theta.iter().chain(t.p.iter()).all(|v| v.is_finite()));
        }
    }

    #[test]
    fn every_code_of_the_default_table_is_a_unit_move() {
        let cfg = FieldCritic::default();
        for code in 0..8 {
            let (dx, dy) = displacement(&cfg.moves, code).unwrap();
            assert!(((dx * dx + dy * dy) - 1.0).abs() < 1e-6);
        }
        assert_eq!(displacement(&cfg.moves, 8), None);
        assert_eq!(displacement(&[NO_MOVE; 8], 0), None);
        // 101 = north, 010 = south, 100 = east, 011 = west (the thesis' codes).
        assert_eq!(displacement(&cfg.moves, 0b101), Some((0.0, 1.0)));
        assert_eq!(displacement(&cfg.moves, 0b010), Some((0.0, -1.0)));
        assert_eq!(displacement(&cfg.moves, 0b100), Some((1.0, 0.0)));
        assert_eq!(displacement(&cfg.moves, 0b011), Some((-1.0, 0.0)));
    }
}
