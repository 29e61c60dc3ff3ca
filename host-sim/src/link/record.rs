//! What the driver keeps of a run while it runs ([`Recorder`]): running summaries
//! whose size does not grow with the tick count (ticks, bumps, ticks per module,
//! punishments per critic policy, the reward / punishment curves per bucket of
//! [`super::RunOptions::curve_bucket`] ticks, when each light went out), plus the
//! per-tick records only a caller asks for ([`super::RunOptions::record_ticks`],
//! `record_motor`, `record_trajectory`).
//!
//! A checkpoint keeps a [`RecMark`]; [`Recorder::rollback`] restores the record to
//! it exactly, so a recovered run's record equals an undisturbed one's.
//!
//! The trajectory keeps at most [`MAX_TRAJECTORY_POINTS`] points: when it is full,
//! every other point is dropped and only every second tick of the new stride is kept
//! from then on (the start and the final pose are always kept), so a run of any length
//! is drawn whole at bounded memory; runs shorter than the cap keep every point.

use super::{Lap, TrajPoint};

/// Most trajectory points a run keeps (32 bytes each: 32 MiB); see the module docs.
pub const MAX_TRAJECTORY_POINTS: usize = 1 << 20;

/// The per-tick vectors of [`super::RunOptions::record_ticks`].
#[derive(Clone, Debug, Default)]
pub(crate) struct PerTick {
    pub signals: Vec<i8>,
    pub modules: Vec<u8>,
    pub verdicts: Vec<[i8; 3]>,
}

/// The driver's per-run record.
#[derive(Clone, Debug, Default)]
pub(crate) struct Recorder {
    /// Ticks recorded (stepped, after roll-backs).
    pub ticks: u32,
    /// Bumping steps.
    pub bumps: u32,
    /// Ticks each module (by index) drove; grows to the highest index reported.
    pub module_ticks: Vec<u32>,
    /// Ticks on which each critic policy (touch, range, light) punished.
    pub punished_by: [u32; 3],
    /// Ticks per curve bucket (≥ 1).
    pub bucket: u32,
    /// Rewards per bucket.
    pub reward: Vec<u32>,
    /// Punishments per bucket.
    pub punish: Vec<u32>,
    /// Per-tick records, when asked for.
    pub per_tick: Option<PerTick>,
    /// Per-tick motor bits, when asked for.
    pub motor: Option<Vec<u8>>,
    /// Trajectory points, when asked for.
    pub trajectory: Option<Vec<TrajPoint>>,
    /// Ticks between kept trajectory points (1 until the cap is first reached).
    pub traj_stride: u32,
    /// The tick each light went out.
    pub light_ticks: Vec<u32>,
    /// Consecutive ticks near the dwell light.
    pub dwell: u32,
    /// When the goal was met.
    pub success_tick: Option<u32>,
    /// Laps begun (light-sequence goals; at most `--laps`); the first is pushed at the
    /// start.
    pub laps: Vec<Lap>,
}

/// The record at a checkpoint (restored by [`Recorder::rollback`]).
#[derive(Clone, Debug)]
pub(crate) struct RecMark {
    ticks: u32,
    bumps: u32,
    module_ticks: Vec<u32>,
    punished_by: [u32; 3],
    curve_len: usize,
    curve_last: (u32, u32),
    lights: usize,
    dwell: u32,
    success_tick: Option<u32>,
    /// Laps begun, and the end tick of the last of them (`None`: in progress).
    laps: usize,
    last_lap_end: Option<u32>,
}

impl RecMark {
    /// The mark of a fresh run (tick 0).
    pub fn start() -> RecMark {
        RecMark {
            ticks: 0,
            bumps: 0,
            module_ticks: Vec::new(),
            punished_by: [0; 3],
            curve_len: 0,
            curve_last: (0, 0),
            lights: 0,
            dwell: 0,
            success_tick: None,
            laps: 1,
            last_lap_end: None,
        }
    }
}

/// What one tick adds to the record.
pub(crate) struct TickRecord {
    pub signal: i8,
    pub module: u8,
    pub verdicts: [i8; 3],
    pub motor: u8,
    pub bumped: bool,
}

impl Recorder {
    /// An empty record keeping what the options ask for.
    pub fn new(bucket: u32, ticks: bool, motor: bool, trajectory: bool) -> Recorder {
        Recorder {
            bucket: bucket.max(1),
            per_tick: ticks.then(PerTick::default),
            motor: motor.then(Vec::new),
            trajectory: trajectory.then(Vec::new),
            traj_stride: 1,
            ..Recorder::default()
        }
    }

    /// Adds one tick.
    pub fn push(&mut self, t: &TickRecord) {
        let b = usize::try_from(self.ticks / self.bucket).unwrap_or(usize::MAX);
        if b >= self.reward.len() {
            self.reward.push(0);
            self.punish.push(0);
        }
        match t.signal {
            1 => bump_last(&mut self.reward),
            -1 => bump_last(&mut self.punish),
            _ => {}
        }
        if t.module != u8::MAX {
            let m = usize::from(t.module);
            if self.module_ticks.len() <= m {
                self.module_ticks.resize(m + 1, 0);
            }
            if let Some(c) = self.module_ticks.get_mut(m) {
                *c = c.saturating_add(1);
            }
        }
        for (c, v) in self.punished_by.iter_mut().zip(t.verdicts) {
            if v < 0 {
                *c = c.saturating_add(1);
            }
        }
        if t.bumped {
            self.bumps = self.bumps.saturating_add(1);
        }
        if let Some(p) = &mut self.per_tick {
            p.signals.push(t.signal);
            p.modules.push(t.module);
            p.verdicts.push(t.verdicts);
        }
        if let Some(m) = &mut self.motor {
            m.push(t.motor);
        }
        self.ticks = self.ticks.saturating_add(1);
    }

    /// Adds a trajectory point (if a trajectory is kept), thinning it at the cap.
    pub fn push_point(&mut self, p: TrajPoint) {
        let Some(tr) = &mut self.trajectory else {
            return;
        };
        if !p.tick.is_multiple_of(self.traj_stride) {
            return;
        }
        if tr.len() >= MAX_TRAJECTORY_POINTS {
            self.traj_stride = self.traj_stride.saturating_mul(2);
            let s = self.traj_stride;
            tr.retain(|q| q.tick.is_multiple_of(s));
            if !p.tick.is_multiple_of(s) {
                return;
            }
        }
        tr.push(p);
    }

    /// Keeps the final pose on a thinned trajectory.
    pub fn finish_trajectory(&mut self, last: TrajPoint) {
        if let Some(tr) = &mut self.trajectory
            && tr.last().is_none_or(|q| q.tick != last.tick)
        {
            tr.push(last);
        }
    }

    /// The mark to roll back to.
    pub fn mark(&self) -> RecMark {
        RecMark {
            ticks: self.ticks,
            bumps: self.bumps,
            module_ticks: self.module_ticks.clone(),
            punished_by: self.punished_by,
            curve_len: self.reward.len(),
            curve_last: (
                self.reward.last().copied().unwrap_or(0),
                self.punish.last().copied().unwrap_or(0),
            ),
            lights: self.light_ticks.len(),
            dwell: self.dwell,
            success_tick: self.success_tick,
            laps: self.laps.len(),
            last_lap_end: self.laps.last().and_then(|l| l.end_tick),
        }
    }

    /// Ticks stepped when the lap in progress began.
    pub fn lap_start(&self) -> u32 {
        self.laps.last().map_or(0, |l| l.start_tick)
    }

    /// Back to `m` (a mark of this record): what was recorded after it is undone.
    pub fn rollback(&mut self, m: &RecMark) {
        self.ticks = m.ticks;
        self.bumps = m.bumps;
        self.module_ticks.clone_from(&m.module_ticks);
        self.punished_by = m.punished_by;
        self.reward.truncate(m.curve_len);
        self.punish.truncate(m.curve_len);
        if let (Some(r), Some(p)) = (self.reward.last_mut(), self.punish.last_mut()) {
            (*r, *p) = m.curve_last;
        }
        let n = usize::try_from(m.ticks).unwrap_or(usize::MAX);
        if let Some(pt) = &mut self.per_tick {
            pt.signals.truncate(n);
            pt.modules.truncate(n);
            pt.verdicts.truncate(n);
        }
        if let Some(mo) = &mut self.motor {
            mo.truncate(n);
        }
        if let Some(tr) = &mut self.trajectory {
            let keep = tr.partition_point(|q| q.tick <= m.ticks);
            tr.truncate(keep);
        }
        self.light_ticks.truncate(m.lights);
        self.dwell = m.dwell;
        self.success_tick = m.success_tick;
        self.laps.truncate(m.laps);
        if let Some(l) = self.laps.last_mut() {
            l.end_tick = m.last_lap_end;
        }
    }
}

fn bump_last(v: &mut [u32]) {
    if let Some(x) = v.last_mut() {
        *x = x.saturating_add(1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tick(signal: i8, module: u8, bumped: bool) -> TickRecord {
        TickRecord {
            signal,
            module,
            verdicts: [signal.min(0), 0, 0],
            motor: 1,
            bumped,
        }
    }

    #[test]
    fn rollback_restores_the_summaries_exactly() {
        let mut a = Recorder::new(4, true, true, true);
        let mut b = a.clone();
        let pattern = |i: u32| {
            tick(
                [1, -1, 0][(i % 3) as usize],
                (i % 4) as u8,
                i.is_multiple_of(5),
            )
        };
        for _ in 0..10 {
            a.push(&tick(1, 0, false));
            b.push(&tick(1, 0, false));
        }
        let m = a.mark();
        for i in 0..7 {
            a.push(&pattern(i + 100));
        }
        a.rollback(&m);
        for i in 0..9 {
            a.push(&pattern(i));
            b.push(&pattern(i));
        }
        assert_eq!(a.reward, b.reward);
        assert_eq!(a.punish, b.punish);
        assert_eq!(a.module_ticks, b.module_ticks);
        assert_eq!(a.punished_by, b.punished_by);
        assert_eq!(a.bumps, b.bumps);
        assert_eq!(a.ticks, b.ticks);
        assert_eq!(
            a.per_tick.as_ref().map(|p| p.signals.clone()),
            b.per_tick.as_ref().map(|p| p.signals.clone())
        );
    }

    #[test]
    fn the_trajectory_is_thinned_at_the_cap_and_keeps_the_end() {
        let mut r = Recorder::new(1, false, false, true);
        let n = u32::try_from(MAX_TRAJECTORY_POINTS).unwrap() * 3;
        for t in 0..=n {
            r.push_point(TrajPoint {
                tick: t,
                x: 0.0,
                y: 0.0,
                heading: 0.0,
            });
        }
        r.finish_trajectory(TrajPoint {
            tick: n + 1,
            x: 1.0,
            y: 1.0,
            heading: 0.0,
        });
        let tr = r.trajectory.unwrap();
        assert!(tr.len() <= MAX_TRAJECTORY_POINTS + 1, "{}", tr.len());
        assert_eq!(tr.first().map(|p| p.tick), Some(0));
        assert_eq!(tr.last().map(|p| p.tick), Some(n + 1));
        assert_eq!(r.traj_stride, 4);
    }
}
