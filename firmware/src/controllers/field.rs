//! The light-field estimate of [`CriticMode::Field`](protocol::CriticMode::Field)
//! (docs/CONTROLLERS.md §3b): a Kalman filter of the mean light reading at the robot
//! (`a`) and of its gradient (`g`, per unit of travel), carried along the robot's own
//! moves and corrected by every new reading — the mean of the light sensors and, with
//! `baseline` > 0, the differences of the opposite pairs (east − west, north − south),
//! which measure the gradient directly.
//!
//! Per tick, with the executed move `Δ` (a unit vector from the motor code's compass
//! octant, [`protocol::FieldCritic::moves`]; zero when the robot touches something,
//! since a blocked move does not translate) and the new mean reading `z`:
//! 1. the noise scale `m`: a running mean of `|z_t − z_{t−1}|` (white noise of
//!    deviation σ has `E|Δz| = 2σ/√π`, so the reading's variance is `R = (π/4)·m²`);
//! 2. predict: `a ← a + g·Δ`, `P ← T P Tᵀ / λ` (`T` the same shift, `λ = 1 − forget`;
//!    the forgetting stops once the gradient's variance reaches `gradient_prior`);
//! 3. a field change (a light went out and the next came on): if the innovation
//!    `(z − a)² > change_k² · (P_aa + R)`, `a` and `g` restart at `z` — no verdict
//!    (the pairs' gain mismatches `b`, the sensors' own, are kept);
//! 4. update with the mean reading `z` (a measurement of `a`), then with each pair
//!    difference `z_e − z_w = baseline·g_east + b_east·z̄_ew` (variance `8R`; `z̄_ew`
//!    the pair's mean; `b` stays 0 unless `gain_prior` > 0), skipping a pair with a
//!    saturated sensor;
//! 5. the verdict on the move: if the raw change `(z_t − z_{t−1})² > raw_k² · 2R`, its
//!    sign (near a light one move is visible above the noise); else the predicted
//!    change `d = g·Δ` against its variance `v = Δᵀ P_g Δ`: reward if `d² > k² v` and
//!    `d > 0`, punish if `d < 0`, else neutral. A move that did not translate is
//!    neutral.
//! 6. exploration while the light is out of sight (`explore` > 0): the robot's place
//!    relative to an anchor that follows it at rate `explore` is kept from the same
//!    moves. A move step 5 calls neutral while the gradient is not known
//!    (`gᵀ P_g⁻¹ g < blind_k²`) and no light sensor is saturated is rewarded if it took
//!    the robot further from the anchor and punished if it took it back: far from a
//!    light, where no critic can see the gradient through the noise, the robot is
//!    taught to cover ground instead of drifting on with what the last light taught
//!    it. Near a light (saturated sensors) the gradient is unobservable too, but the
//!    light is close: those moves stay neutral.
//! 7. moves that head for the light (`heading_cos` > 0): a direction `u` heads for
//!    it when it lies in the cone of cosine `heading_cos` around the gradient,
//!    `g·u > 0` and `(g·u)² > heading_cos²·|g|²·|u|²`. Step 5 rewards only a move that
//!    heads for the light (one that merely gains a little is neutral), and step 6's
//!    judgement applies too while the light is behind an obstacle: while a near range
//!    beam — one of the four filtered beams within the range zone
//!    ([`RangeTrack::near`]) — heads for it. A light shining through a wall makes a
//!    local maximum of the reading at the wall, where the moves that head for the light
//!    are blocked and the moves along the wall gain little or nothing; judged by
//!    leaving the recent place, the robot is taught to go along the obstacle, away from
//!    where it has been, until it can go round.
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

/// Number of estimated quantities: `a`, `g_east`, `g_north`, and the gain mismatches
/// of the east–west and north–south pairs, `b_east`, `b_north`.
pub const STATES: usize = 5;

/// A light sensor reading at least this is taken as saturated (a light clamps at 1):
/// a pair with one is not used for the gradient.
pub const SATURATED: f32 = 0.95;

/// The estimate (part of the critic's memory and checkpoint).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldTrack {
    /// `[a, g_east, g_north]`: the mean reading at the robot and its gradient per unit
    /// of travel.
    pub theta: [f32; STATES],
    /// The covariance (symmetric).
    pub p: [[f32; STATES]; STATES],
    /// Running mean of `|z_t − z_{t−1}|` of the mean reading.
    pub noise: f32,
    /// The previous mean reading `z_{t−1}`.
    pub prev: f32,
    /// Changes seen (saturating): the noise estimate is their plain mean until
    /// `1/noise_rate`.
    pub samples: u16,
    /// Whether the estimate has a first reading.
    pub started: bool,
    /// Where the robot is relative to its recent place (the odometry anchor that
    /// follows it at rate `explore`): bounded by `1/explore` units.
    pub home: [f32; 2],
}

impl FieldTrack {
    /// No reading yet.
    pub const ZERO: FieldTrack = FieldTrack {
        theta: [0.0; STATES],
        p: [[0.0; STATES]; STATES],
        noise: 0.0,
        prev: 0.0,
        samples: 0,
        started: false,
        home: [0.0; 2],
    };

    /// Starts at reading `z` with no knowledge of the gradient, and the pairs' gain
    /// mismatches at 0 with variance `gain_prior`.
    fn start(&mut self, z: f32, cfg: &FieldCritic) {
        *self = FieldTrack::ZERO;
        let q = cfg.gain_prior;
        self.p[3][3] = q;
        self.p[4][4] = q;
        self.restart(z, cfg, 1.0);
        self.started = true;
    }

    /// Restarts the field at reading `z` (a light changed): `a` and `g` forget, the
    /// noise scale and the pairs' gain mismatches (the sensors', not the light's) are
    /// kept.
    fn restart(&mut self, z: f32, cfg: &FieldCritic, var_a: f32) {
        let g = cfg.gradient_prior;
        let [_, _, _, be, bn] = self.theta;
        let [_, _, _, [_, _, _, bee, ben], [_, _, _, bne, bnn]] = self.p;
        self.theta = [z, 0.0, 0.0, be, bn];
        self.p = [
            [var_a, 0.0, 0.0, 0.0, 0.0],
            [0.0, g, 0.0, 0.0, 0.0],
            [0.0, 0.0, g, 0.0, 0.0],
            [0.0, 0.0, 0.0, bee, ben],
            [0.0, 0.0, 0.0, bne, bnn],
        ];
        self.prev = z;
    }

    /// One tick: the move `delta` (`None`: the robot did not translate) and the light
    /// readings `sensors` (north, east, south, west when `baseline` > 0; any number
    /// otherwise: only their mean is used). Returns the verdict on the move as a sign
    /// (see the module docs): +1 reward, −1 punish, 0 neutral.
    ///
    /// `near`: which of the north, east, south and west range beams are within the
    /// range zone (step 7; [`RangeTrack::near`], all `false` without them).
    pub fn step(
        &mut self,
        cfg: &FieldCritic,
        delta: Option<(f32, f32)>,
        sensors: &[f32],
        near: [bool; 4],
    ) -> i32 {
        let Some(z) = mean(sensors) else {
            return 0;
        };
        if !self.started {
            self.start(z, cfg);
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
        let paa = self.p[0][0];
        let a = self.theta[0];
        let innovation = z - a;
        let s = paa + r;
        if cfg.change_k > 0.0
            && self.samples > WARM_UP
            && innovation * innovation > cfg.change_k * cfg.change_k * s
        {
            self.restart(z, cfg, r);
            return 0;
        }
        self.update(active(cfg), [1.0, 0.0, 0.0, 0.0, 0.0], z, r);
        self.update_pairs(cfg, sensors, r);
        if !(self.theta.iter().all(|x| x.is_finite())
            && self.p.iter().flatten().all(|x| x.is_finite()))
        {
            self.start(z, cfg);
            return 0;
        }
        if delta.is_none() {
            return 0;
        }
        let away = self.leave_home(cfg.explore, dx, dy);
        if cfg.raw_k > 0.0 && raw * raw > cfg.raw_k * cfg.raw_k * 2.0 * r {
            return i32::from(raw > 0.0) - i32::from(raw < 0.0);
        }
        // `away` is 0 with exploration off (`leave_home` keeps no state then).
        match self.verdict(cfg.k, cfg.heading_cos, dx, dy) {
            0 if away != 0
                && sensors.iter().all(|&x| x < SATURATED)
                && (self.gradient_unknown(cfg.blind_k)
                    || self.behind_obstacle(cfg.heading_cos, near)) =>
            {
                away
            }
            v => v,
        }
    }

    /// Step 6's bookkeeping: moves the robot by `(dx, dy)` relative to its recent
    /// place, which then follows it at `rate`; returns +1 if the move took it further
    /// from that place, −1 if closer, 0 if neither (or `rate` is 0: the state stays 0).
    fn leave_home(&mut self, rate: f32, dx: f32, dy: f32) -> i32 {
        if rate <= 0.0 {
            return 0;
        }
        let [hx, hy] = self.home;
        let before = hx * hx + hy * hy;
        let (nx, ny) = (hx + dx, hy + dy);
        let after = nx * nx + ny * ny;
        // `rate` in (0, 1) (validated): |home| stays below 1/rate for unit moves.
        self.home = [nx - rate * nx, ny - rate * ny];
        i32::from(after > before) - i32::from(after < before)
    }

    /// Whether the gradient estimate is within `blind_k` standard deviations of zero:
    /// `gᵀ P_g⁻¹ g < blind_k²`, as `gᵀ adj(P_g) g < blind_k² det(P_g)` (no division).
    /// A degenerate covariance (a gradient known exactly) is not blind.
    fn gradient_unknown(&self, blind_k: f32) -> bool {
        let [_, ge, gn, _, _] = self.theta;
        let [_, [_, pee, pen, _, _], [_, _, pnn, _, _], _, _] = self.p;
        let det = pee * pnn - pen * pen;
        let m = gn * gn * pee - 2.0 * ge * gn * pen + ge * ge * pnn;
        det > 0.0 && m < blind_k * blind_k * det
    }

    /// Step 7: whether one of the `near` beams heads for the light (0: never).
    fn behind_obstacle(&self, heading_cos: f32, near: [bool; 4]) -> bool {
        let [_, ge, gn, _, _] = self.theta;
        heading_cos > 0.0
            && near
                .iter()
                .zip(BEAMS.iter())
                .any(|(&n, &u)| n && heads((ge, gn), u, heading_cos))
    }

    /// Step 5's model verdict on a move `(dx, dy)`: the predicted change against its
    /// deviation; with `heading_cos` > 0 a move is rewarded only if it heads for the
    /// light (step 7).
    fn verdict(&self, k: f32, heading_cos: f32, dx: f32, dy: f32) -> i32 {
        let [_, ge, gn, _, _] = self.theta;
        let [_, [_, pee, pen, _, _], [_, _, pnn, _, _], _, _] = self.p;
        let d = ge * dx + gn * dy;
        let v = dx * dx * pee + 2.0 * dx * dy * pen + dy * dy * pnn;
        if d * d <= k * k * v {
            0
        } else if d > 0.0 {
            i32::from(heading_cos <= 0.0 || heads((ge, gn), (dx, dy), heading_cos))
        } else {
            -i32::from(d < 0.0)
        }
    }

    /// The opposite pairs' differences as measurements of the gradient:
    /// `z_e − z_w = baseline·g_east + b_east·z̄` (and north–south), each of variance
    /// `8R` (two sensors, each of four times the mean's variance). `b` is the pair's
    /// gain mismatch (`γ_e − γ_w` for gains `1 + γ`), which offsets the difference by
    /// that share of the pair's mean reading `z̄`; it stays 0 with `gain_prior` 0.
    fn update_pairs(&mut self, cfg: &FieldCritic, sensors: &[f32], r: f32) {
        let [n, e, s, w] = match sensors {
            [n, e, s, w] if cfg.baseline > 0.0 => [*n, *e, *s, *w],
            _ => return,
        };
        if e < SATURATED && w < SATURATED {
            let level = (e + w) / 2.0;
            self.update(
                active(cfg),
                [0.0, cfg.baseline, 0.0, level, 0.0],
                e - w,
                8.0 * r,
            );
        }
        if n < SATURATED && s < SATURATED {
            let level = (n + s) / 2.0;
            self.update(
                active(cfg),
                [0.0, 0.0, cfg.baseline, 0.0, level],
                n - s,
                8.0 * r,
            );
        }
    }

    /// Step 2: shift the estimate by the move and forget.
    fn predict(&mut self, cfg: &FieldCritic, dx: f32, dy: f32) {
        let [a, ge, gn, be, bn] = self.theta;
        self.theta = [a + ge * dx + gn * dy, ge, gn, be, bn];
        // P ← T P Tᵀ with T = I + (row 0: dx at column 1, dy at column 2): row and
        // column 0 become `row0`, its own element `row0·(1, dx, dy, 0, 0)`.
        let n = active(cfg);
        let [p0, p1, p2, _, _] = self.p;
        let mut row0 = [0.0f32; STATES];
        for (((r, a), b), c) in row0.iter_mut().zip(&p0).zip(&p1).zip(&p2).take(n) {
            *r = a + dx * b + dy * c;
        }
        let mut p = self.p;
        for (row, r0) in p.iter_mut().zip(row0.iter()).take(n) {
            row[0] = *r0;
        }
        for (v, r0) in p[0].iter_mut().zip(row0.iter()).take(n) {
            *v = *r0;
        }
        p[0][0] = row0[0] + dx * row0[1] + dy * row0[2];
        let [_, [_, pee, ..], [_, _, pnn, ..], ..] = p;
        if pee + pnn < 2.0 * cfg.gradient_prior {
            // `forget` < 1 (validated): the factor is finite and > 1. Only the field's
            // block (a, g) forgets — the gains are constant — and `P + (f − 1)·P_field`
            // is a sum of positive semi-definite matrices, so P stays one.
            let f = 1.0 / (1.0 - cfg.forget);
            for row in p.iter_mut().take(FIELD_STATES) {
                row.iter_mut().take(FIELD_STATES).for_each(|v| *v *= f);
            }
        }
        self.p = p;
    }

    /// A scalar Kalman update: measurement `y = h·θ + noise` of variance `r`.
    /// Over the first `n` states only ([`active`]).
    fn update(&mut self, n: usize, h: [f32; STATES], y: f32, r: f32) {
        let mut ph = [0.0f32; STATES];
        for (v, row) in ph.iter_mut().zip(&self.p).take(n) {
            *v = dot(n, row, &h);
        }
        let s = dot(n, &h, &ph) + r;
        if !(s > 0.0 && s.is_finite()) {
            return;
        }
        let e = y - dot(n, &h, &self.theta);
        for (t, k) in self.theta.iter_mut().zip(ph.iter()).take(n) {
            *t += k / s * e;
        }
        for (row, ki) in self.p.iter_mut().zip(ph.iter()).take(n) {
            for (v, kj) in row.iter_mut().zip(ph.iter()).take(n) {
                *v -= ki * kj / s;
            }
        }
    }
}

/// Whether the direction `u` heads for the light along the gradient `g`: within the
/// cone of cosine `c` around it, `g·u > 0` and `(g·u)² > c²·|g|²·|u|²` (no square
/// root).
fn heads(g: (f32, f32), u: (f32, f32), c: f32) -> bool {
    let d = g.0 * u.0 + g.1 * u.1;
    d > 0.0 && d * d > c * c * (g.0 * g.0 + g.1 * g.1) * (u.0 * u.0 + u.1 * u.1)
}

/// The states the filter runs: the field's three (`a`, `g`), and the pairs' gain
/// mismatches only with `gain_prior` > 0. Without it their rows of `P` stay 0 and
/// leaving them out changes no result, only the work (a third of a tick's filter).
fn active(cfg: &FieldCritic) -> usize {
    if cfg.gain_prior > 0.0 {
        STATES
    } else {
        FIELD_STATES
    }
}

/// `a`, `g_east`, `g_north`: the states that are the light field's.
const FIELD_STATES: usize = 3;

/// `a · b` over the first `n` elements.
fn dot(n: usize, a: &[f32; STATES], b: &[f32; STATES]) -> f32 {
    a.iter().zip(b.iter()).take(n).map(|(x, y)| x * y).sum()
}

/// The mean of `xs` (`None` when empty).
fn mean(xs: &[f32]) -> Option<f32> {
    if xs.is_empty() {
        return None;
    }
    // At most `protocol::MAX_LIGHT` readings: the cast is exact.
    #[allow(clippy::cast_precision_loss)]
    let n = xs.len() as f32;
    Some(xs.iter().sum::<f32>() / n)
}

/// Ticks after a start before a field change is looked for (the noise estimate is
/// still settling).
pub const WARM_UP: u16 = 8;

/// The smallest reading variance used (a noise-free reading would otherwise make the
/// filter trust a single tick absolutely).
pub const MIN_VARIANCE: f32 = 1e-10;

/// No range beam within the zone (the tests of the light part alone).
#[cfg(test)]
const OPEN: [bool; 4] = [false; 4];

#[cfg(test)]
#[allow(clippy::cast_precision_loss)]
mod tests {
    extern crate std;
    use super::*;
    use crate::rng::Rng;

    /// The four light sensors (north, east, south, west, 6 units out) of a robot at
    /// `(x, y)` reading a light of strength 400 at `(lx, ly)`: `400/d²` clamped to 1,
    /// plus Gaussian noise σ.
    fn reading(x: f32, y: f32, lx: f32, ly: f32, sigma: f32, rng: &mut Rng) -> [f32; 4] {
        gained_reading(x, y, (lx, ly), sigma, [1.0; 4], rng)
    }

    /// [`reading`] with per-sensor gains (north, east, south, west) on the clean value.
    fn gained_reading(
        x: f32,
        y: f32,
        (lx, ly): (f32, f32),
        sigma: f32,
        gains: [f32; 4],
        rng: &mut Rng,
    ) -> [f32; 4] {
        let [gn, ge, gs, gw] = gains;
        let sensors = [
            (0.0, 6.0, gn),
            (6.0, 0.0, ge),
            (0.0, -6.0, gs),
            (-6.0, 0.0, gw),
        ];
        sensors.map(|(ox, oy, gain)| {
            let d2 = (x + ox - lx).powi(2) + (y + oy - ly).powi(2);
            let clean = (400.0 / d2.max(1.0)).min(1.0) * gain;
            // Box–Muller from two uniforms.
            let u1 = rng.uniform_f32(1e-7, 1.0);
            let u2 = rng.uniform_f32(0.0, 1.0);
            let n = (-2.0 * u1.ln()).sqrt() * (core::f32::consts::TAU * u2).cos();
            (clean + sigma * n).clamp(0.0, 1.0)
        })
    }

    /// Drives a robot along `path` codes from `(x, y)`; returns (correct, wrong) verdicts
    /// against the true change of distance to the light.
    fn score(sigma: f32, start: (f32, f32), light: (f32, f32), ticks: usize) -> (u32, u32) {
        // The gradient's verdicts alone: step 6 (exploration) judges by another truth.
        let cfg = FieldCritic {
            explore: 0.0,
            ..FieldCritic::default()
        };
        score_with(&cfg, sigma, [1.0; 4], start, light, ticks).0
    }

    /// [`score`] with a configuration and sensor gains; also returns the estimate.
    fn score_with(
        cfg: &FieldCritic,
        sigma: f32,
        gains: [f32; 4],
        start: (f32, f32),
        light: (f32, f32),
        ticks: usize,
    ) -> ((u32, u32), FieldTrack) {
        let cfg = *cfg;
        let reading =
            |x, y, lx, ly, sigma, rng: &mut Rng| gained_reading(x, y, (lx, ly), sigma, gains, rng);
        let mut rng = Rng::new(7);
        let mut t = FieldTrack::ZERO;
        let (mut x, mut y) = start;
        let (mut ok, mut bad) = (0, 0);
        t.step(
            &cfg,
            None,
            &reading(x, y, light.0, light.1, sigma, &mut rng),
            OPEN,
        );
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
            match t.step(&cfg, delta, &z, OPEN) {
                1 if after < before => ok += 1,
                -1 if after > before => ok += 1,
                0 => {}
                _ => bad += 1,
            }
        }
        ((ok, bad), t)
    }

    #[test]
    fn a_pair_gain_mismatch_is_learned_with_gain_prior() {
        // East and north read 10 % high, west and south 10 % low: each pair's
        // difference is offset by a fifth of its level, which the calibrated model
        // reads as a gradient towards north-east.
        let gains = [1.1, 1.1, 0.9, 0.9];
        let plain = FieldCritic {
            explore: 0.0,
            ..FieldCritic::default()
        };
        let gained = FieldCritic {
            gain_prior: 1e-5,
            ..plain
        };
        let light = (-70.0, -20.0);
        let ((ok0, bad0), _) = score_with(&plain, 0.002, gains, (0.0, 0.0), light, 1500);
        let ((ok1, bad1), mut t) = score_with(&gained, 0.002, gains, (0.0, 0.0), light, 1500);
        assert!(
            bad1 * 2 < bad0 && ok1 > ok0,
            "calibrated model right {ok0}, wrong {bad0}; with gains right {ok1}, wrong {bad1}"
        );
        let [_, _, _, be, bn] = t.theta;
        // Measured: 0.10 and 0.18 after 1,500 ticks (from 0, prior deviation 0.003).
        assert!(
            (0.05..0.3).contains(&be) && (0.05..0.3).contains(&bn),
            "learned mismatches ({be}, {bn}), true (0.2, 0.2)"
        );
        // A new light restarts the field, not the sensors' gains.
        assert_eq!(t.step(&gained, None, &[0.001; 4], OPEN), 0);
        assert_eq!(t.theta, [0.001, 0.0, 0.0, be, bn], "restarted, gains kept");
        // With calibrated sensors the mismatch states stay near 0 and cost little.
        let ((ok2, bad2), t) = score_with(&gained, 0.002, [1.0; 4], (0.0, 0.0), light, 1500);
        let ((ok3, bad3), _) = score_with(&plain, 0.002, [1.0; 4], (0.0, 0.0), light, 1500);
        // Approaching a light, the pair differences grow with the level: some of that
        // is taken for a mismatch (measured −0.07 and 0.02), at no cost in verdicts here.
        let [_, _, _, be, bn] = t.theta;
        assert!(
            be.abs() < 0.1 && bn.abs() < 0.1,
            "calibrated, learned ({be}, {bn})"
        );
        assert!(
            ok2 * 10 > ok3 * 9 && bad2 <= bad3 + 10,
            "calibrated sensors: with gains right {ok2}, wrong {bad2}; without {ok3}, {bad3}"
        );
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
            t.step(&cfg, displacement(&cfg.moves, 4), &[z], OPEN);
        }
        assert_eq!(t.step(&cfg, displacement(&cfg.moves, 4), &[0.01], OPEN), 0);
        assert_eq!(
            t.theta[..3],
            [0.01, 0.0, 0.0],
            "restarted at the new reading"
        );
    }

    #[test]
    fn a_move_that_does_not_translate_is_neutral_and_everything_stays_finite() {
        let cfg = FieldCritic::default();
        let mut t = FieldTrack::ZERO;
        for z in [0.0, 1.0, 0.0, 1.0, f32::MAX, 0.0, 1.0] {
            assert_eq!(t.step(&cfg, None, &[z.min(1.0); 4], OPEN), 0);
        }
        for i in 0..10_000u32 {
            let z = if i % 2 == 0 { 0.0 } else { 1.0 };
            let sensors = [z, 1.0 - z, z, 0.5];
            t.step(
                &cfg,
                displacement(&cfg.moves, u8::try_from(i % 8).unwrap()),
                &sensors,
                OPEN,
            );
            assert!(
                t.theta
                    .iter()
                    .chain(t.p.iter().flatten())
                    .all(|v| v.is_finite())
            );
        }
    }

    #[test]
    fn opposite_sensors_give_the_gradient_without_moving() {
        // A light 50 units east: with the robot standing still, only the sensor pairs
        // can tell where it is; the estimate's gradient must point east.
        let cfg = FieldCritic::default();
        let mut t = FieldTrack::ZERO;
        let mut rng = Rng::new(5);
        for _ in 0..100 {
            t.step(
                &cfg,
                None,
                &reading(0.0, 0.0, 50.0, 0.0, 0.02, &mut rng),
                OPEN,
            );
        }
        let [_, ge, gn, _, _] = t.theta;
        assert!(ge > 0.0 && ge > 4.0 * gn.abs(), "gradient ({ge}, {gn})");
        // Without the pairs (baseline 0) nothing is learned about the gradient.
        let flat = FieldCritic {
            baseline: 0.0,
            ..cfg
        };
        let mut u = FieldTrack::ZERO;
        for _ in 0..100 {
            u.step(
                &flat,
                None,
                &reading(0.0, 0.0, 50.0, 0.0, 0.02, &mut rng),
                OPEN,
            );
        }
        assert_eq!(u.theta[1..3], [0.0, 0.0]);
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

/// Directions of range finders 0–3 (north, east, south, west) as `(east, north)`.
const BEAMS: [(f32, f32); 4] = [(0.0, 1.0), (1.0, 0.0), (0.0, -1.0), (-1.0, 0.0)];

/// The range policy of [`CriticMode::Field`](protocol::CriticMode::Field) with
/// `range_alpha` > 0: each of the four range finders (north, east, south, west)
/// through an exponential filter (weight `range_alpha` on the newest reading; a change
/// larger than `range_jump` — a beam that now hits another object — restarts the beam at
/// its reading), and the move judged against the nearest filtered beam: in the zone
/// (`range_threshold`, before or after), punish a move towards it, reward one away,
/// neutral for one across it or no translation. The thesis' own range policy asks the
/// same question — did the move bring the nearest obstacle closer — of two raw readings,
/// which noise of the size of one move's change (1/`range_max` a tick) makes a coin
/// toss.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RangeTrack {
    /// The filtered readings of the north, east, south and west beams.
    pub beams: [f32; 4],
    /// Whether the beams have a first reading.
    pub started: bool,
}

impl RangeTrack {
    /// No reading yet.
    pub const ZERO: RangeTrack = RangeTrack {
        beams: [0.0; 4],
        started: false,
    };

    /// Which of the filtered north, east, south and west beams are within the range
    /// zone (below `threshold`); all `false` before a first reading (and so whenever
    /// this policy does not apply).
    pub fn near(&self, threshold: f32) -> [bool; 4] {
        if !self.started {
            return [false; 4];
        }
        self.beams.map(|b| b < threshold)
    }

    /// One tick: the move `delta` (`None`: no translation) and the range readings.
    /// Returns the verdict sign, or `None` when this policy does not apply
    /// (`range_alpha` 0, or not exactly four range finders): the thesis' policy then
    /// judges.
    pub fn step(
        &mut self,
        cfg: &FieldCritic,
        delta: Option<(f32, f32)>,
        readings: &[f32],
        threshold: f32,
    ) -> Option<i32> {
        let z = match readings {
            [n, e, s, w] if cfg.range_alpha > 0.0 => [*n, *e, *s, *w],
            _ => return None,
        };
        if !self.started {
            self.beams = z;
            self.started = true;
            return Some(0);
        }
        let before = self.beams.iter().fold(1.0f32, |a, b| a.min(*b));
        for (b, zi) in self.beams.iter_mut().zip(z.iter()) {
            let e = zi - *b;
            *b = if e.abs() > cfg.range_jump {
                *zi
            } else {
                *b + cfg.range_alpha * e
            };
        }
        let (nearest, now) =
            self.beams
                .iter()
                .zip(BEAMS.iter())
                .fold(((0.0, 0.0), 2.0f32), |(u, m), (b, dir)| {
                    if *b < m { (*dir, *b) } else { (u, m) }
                });
        let Some((dx, dy)) = delta else {
            return Some(0);
        };
        if before >= threshold && now >= threshold {
            return Some(0);
        }
        // Moving along the beam's direction brings its obstacle closer.
        let towards = dx * nearest.0 + dy * nearest.1;
        Some(i32::from(towards < -ACROSS) - i32::from(towards > ACROSS))
    }
}

/// A move whose component along the nearest beam is at most this is across it
/// (neutral).
pub const ACROSS: f32 = 1e-3;

#[cfg(test)]
mod range_tests {
    use super::*;

    #[test]
    fn range_beams_punish_a_move_towards_the_nearest_obstacle_under_noise() {
        // A wall 6 units north (0.1 of a 60-unit range), nothing elsewhere; readings
        // with ±0.02 alternating noise. Moving north is punished, south rewarded, east
        // (across the beam) neutral — whatever the noise of the last reading.
        let cfg = FieldCritic::default();
        let north = displacement(&cfg.moves, 0b101);
        let south = displacement(&cfg.moves, 0b010);
        let east = displacement(&cfg.moves, 0b100);
        let mut t = RangeTrack::ZERO;
        for i in 0..40 {
            let n = if i % 2 == 0 { 0.12 } else { 0.08 };
            let r = [n, 1.0, 1.0, 1.0];
            let got = t.step(&cfg, north, &r, 0.25);
            if i > 0 {
                assert_eq!(got, Some(-1), "tick {i}");
            }
            assert_eq!(t.step(&cfg, south, &r, 0.25), Some(1));
            assert_eq!(t.step(&cfg, east, &r, 0.25), Some(0));
            assert_eq!(t.step(&cfg, None, &r, 0.25), Some(0));
        }
        // Outside the zone: neutral.
        let far = [0.9, 1.0, 1.0, 1.0];
        let mut u = RangeTrack::ZERO;
        for _ in 0..5 {
            assert_eq!(u.step(&cfg, north, &far, 0.25), Some(0));
        }
        // A jump (a new object) restarts the beam at its reading.
        u.step(&cfg, north, &[0.1, 1.0, 1.0, 1.0], 0.25);
        assert_eq!(u.beams[0], 0.1);
        // Off (alpha 0) or another number of beams: the thesis' policy judges.
        let off = FieldCritic {
            range_alpha: 0.0,
            ..cfg
        };
        let mut v = RangeTrack::ZERO;
        assert_eq!(v.step(&off, north, &far, 0.25), None);
        assert_eq!(v.step(&cfg, north, &[0.5; 3], 0.25), None);
    }

    /// Steps `t` `n` times with move code `code` on readings of noise σ 0.02 around
    /// `level` on all four sensors; returns (rewards, punishments).
    fn blind_run(
        t: &mut FieldTrack,
        cfg: &FieldCritic,
        code: u8,
        n: usize,
        level: f32,
    ) -> (u32, u32) {
        let mut rng = crate::rng::Rng::new(11);
        let (mut plus, mut minus) = (0, 0);
        for _ in 0..n {
            let z = [0; 4].map(|_| (level + 0.02 * rng.uniform_f32(-1.7, 1.7)).clamp(0.0, 1.0));
            match t.step(cfg, displacement(&cfg.moves, code), &z, OPEN) {
                1 => plus += 1,
                -1 => minus += 1,
                _ => {}
            }
        }
        (plus, minus)
    }

    #[test]
    fn blind_moves_are_judged_by_leaving_the_recent_place() {
        // No light in sight: readings are noise. Code 4 moves east, code 3 west.
        let cfg = FieldCritic::default();
        let mut t = FieldTrack::ZERO;
        t.step(&cfg, None, &[0.0; 4], OPEN);
        let (plus, minus) = blind_run(&mut t, &cfg, 4, 200, 0.01);
        assert!(plus > 150 && minus < 20, "going on east: +{plus} −{minus}");
        // Turning back: the first moves return towards where the robot has been.
        let (plus, minus) = blind_run(&mut t, &cfg, 3, 20, 0.01);
        assert!(minus > 15, "turning back west: +{plus} −{minus}");
        // Off: turning back is judged by the (noise-made) gradient estimate alone.
        let off = FieldCritic {
            explore: 0.0,
            ..cfg
        };
        let mut u = FieldTrack::ZERO;
        u.step(&off, None, &[0.0; 4], OPEN);
        blind_run(&mut u, &off, 4, 200, 0.01);
        let (plus, minus) = blind_run(&mut u, &off, 3, 20, 0.01);
        assert!(minus < 10, "explore off, turning back: +{plus} −{minus}");
        assert_eq!(u.home, [0.0; 2]);
    }

    /// A robot at a wall with the light east, behind it: the reading 0.25, the
    /// gradient 0.013 per unit east and 0 north, well known (variances 10⁻⁷), noise
    /// scale 0.01. `read(dz)`: the four sensors (north, east, south, west) after a
    /// move that changed the mean by `dz`, consistent with that estimate (the pairs
    /// differ by `baseline · g`): a verdict from the model alone, no raw change
    /// above `raw_k` and no field change.
    fn at_the_wall() -> FieldTrack {
        let mut p = [[0.0; STATES]; STATES];
        p[0][0] = 1e-6;
        p[1][1] = 1e-7;
        p[2][2] = 1e-7;
        FieldTrack {
            theta: [0.25, 0.013, 0.0, 0.0, 0.0],
            p,
            noise: 0.01,
            prev: 0.25,
            samples: 300,
            started: true,
            home: [0.0; 2],
        }
    }

    fn read(dz: f32) -> [f32; 4] {
        let (z, half) = (0.25 + dz, 6.0 * 0.013);
        [z, z + half, z, z - half]
    }

    #[test]
    fn a_light_behind_a_near_wall_judges_moves_along_it_by_the_recent_place() {
        let board = FieldCritic {
            heading_cos: 0.71,
            ..FieldCritic::default()
        };
        let off = FieldCritic::default(); // heading_cos 0
        let east_wall = [false, true, false, false];
        let north = displacement(&board.moves, 0b101);
        let north_east = displacement(&board.moves, 0b111);
        let east = displacement(&board.moves, 0b100);
        let d = core::f32::consts::FRAC_1_SQRT_2 * 0.013;
        let step = |cfg: &FieldCritic, m, dz, near| at_the_wall().step(cfg, m, &read(dz), near);
        // Along the wall (north, across the gradient): neutral with no beam near; with
        // the east beam near — the light behind the wall — judged by leaving the recent
        // place (a first move leaves it).
        assert_eq!(step(&board, north, 0.0, OPEN), 0);
        assert_eq!(
            step(&board, north, 0.0, east_wall),
            1,
            "away from the recent place"
        );
        // A near wall the gradient does not head for (north) changes nothing; nor does
        // the east wall with the rule off.
        assert_eq!(step(&board, north, 0.0, [true, false, false, false]), 0);
        assert_eq!(step(&off, north, 0.0, east_wall), 0);
        // North-east gains (cosine 0.707 with the gradient) but does not head for the
        // light at 0.71: neutral (with the wall near: exploration); rewarded with the
        // rule off. East heads for it: rewarded by both.
        assert_eq!(step(&board, north_east, d, OPEN), 0);
        assert_eq!(step(&off, north_east, d, OPEN), 1);
        assert_eq!(step(&board, east, 0.013, OPEN), 1);
        assert_eq!(step(&off, east, 0.013, OPEN), 1);
        // A move away from the light is punished whatever the wall.
        let west = displacement(&board.moves, 0b011);
        assert_eq!(step(&board, west, -0.013, east_wall), -1);
    }

    #[test]
    fn saturated_sensors_keep_blind_moves_neutral() {
        // At a light every sensor reads 1: the gradient is unobservable, but the light
        // is here; exploration must not push the robot away.
        let cfg = FieldCritic::default();
        let mut t = FieldTrack::ZERO;
        t.step(&cfg, None, &[1.0; 4], OPEN);
        for i in 0..200 {
            assert_eq!(
                t.step(&cfg, displacement(&cfg.moves, 4), &[1.0; 4], OPEN),
                0,
                "tick {i}"
            );
        }
    }

    #[test]
    fn the_recent_place_stays_within_one_over_explore() {
        let cfg = FieldCritic::default();
        let mut t = FieldTrack::ZERO;
        t.step(&cfg, None, &[0.0; 4], OPEN);
        blind_run(&mut t, &cfg, 4, 100_000, 0.0);
        let [hx, hy] = t.home;
        let d = (hx * hx + hy * hy).sqrt();
        assert!(d.is_finite() && d < 1.0 / cfg.explore, "{d}");
        assert!(
            d > 0.9 * (1.0 - cfg.explore) / cfg.explore,
            "a straight run settles at (1 − e)/e: {d}"
        );
    }
}
