//! One run in a world: the mutable state (pose, tick, lights, go-signal, noise RNG,
//! sensor switches), sensing and stepping.
//!
//! Tick semantics: a run starts at tick 0. [`Sim::sense`] reads the world as it is at
//! the current tick; [`Sim::step`] applies one motor command and advances the tick by
//! one. So the lockstep driver does, per tick, `sense` → controller → `step`.
//!
//! Blocked moves: a translation that would make the robot touch a solid moves it as far
//! as possible along the step — it stops at contact (a skin of 1e-6 units short of it) —
//! and reports `bumped`. The robot never overlaps any solid: the swept-circle test
//! covers the whole step, so there is no tunnelling through thin walls at any heading,
//! and a final exact distance check backs the move off if rounding ever disagrees.
//! Turning in place never collides (the body is a circle).

use std::borrow::Borrow;

use super::geometry::V2;
use super::lights::touches;
use super::models;
use super::robot::{Action, RobotKind};
use super::sensors::{Beam, Readings, SensorKind};
use super::{Pose, Task, World};

/// How far short of contact a blocked move stops (world units).
pub const SKIN: f64 = 1e-6;

/// What one step did.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct StepOutcome {
    /// The pose changed (translated by any distance, or turned).
    pub moved: bool,
    /// The translation was cut short by a solid (the robot now touches it).
    pub bumped: bool,
    /// Index (0-based, sequence order) of the light extinguished by this step.
    pub extinguished: Option<usize>,
    /// The run is over: every light of the sequence is out, or `max_ticks` reached.
    /// Stepping a finished run does nothing.
    pub done: bool,
}

/// The whole state of a run, as plain data (for checkpoints; see [`Sim::state`] and
/// [`Sim::restore`]). The world itself is not included: restore into a `Sim` of the
/// same world.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub struct SimState {
    /// Robot centre x, as `f64::to_bits`.
    pub x_bits: u64,
    /// Robot centre y, as `f64::to_bits`.
    pub y_bits: u64,
    /// Heading index `k` (heading = start heading + 45°·k), 0..8.
    pub heading: u8,
    /// Ticks stepped so far.
    pub tick: u64,
    /// Bit `i` set = light `i` is on.
    pub lights_on: u64,
    /// Lights of the sequence extinguished so far.
    pub extinguished: u32,
    /// Tick of the go-signal flash, if scheduled.
    pub go_tick: Option<u64>,
    /// Noise RNG state (the Gaussian noise's stream).
    pub rng: u64,
    /// The key of the other sensor models' counter-based stream (derived from the sim
    /// seed; see [`super::models`]). Absent in older states: 0.
    #[serde(default)]
    pub model_key: u64,
    /// Enabled-sensor masks per kind `[bump, range, light]`, bit `i` = sensor `i`.
    pub enabled: [u16; 3],
    /// Whether the run is over.
    pub done: bool,
}

/// Why a pose cannot be set.
#[derive(Clone, Debug, PartialEq)]
pub enum PoseError {
    /// A coordinate or the heading is not finite.
    NotFinite(super::Pose),
    /// The robot would overlap the arena's enclosure.
    OutsideArena(super::Pose),
    /// The robot would overlap a solid object (its world-file line; 0 = enclosure).
    Overlaps {
        /// The pose asked for.
        pose: super::Pose,
        /// World-file line of the object.
        line: usize,
    },
    /// The heading is not one this robot can have (relative: start heading + k·45°;
    /// track: the start heading).
    BadHeading(super::Pose),
}

impl std::fmt::Display for PoseError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PoseError::NotFinite(p) => write!(f, "pose {p:?} is not finite"),
            PoseError::OutsideArena(p) => {
                write!(f, "pose ({}, {}) overlaps the enclosure", p.x, p.y)
            }
            PoseError::Overlaps { pose, line } => write!(
                f,
                "pose ({}, {}) overlaps the object on line {line}",
                pose.x, pose.y
            ),
            PoseError::BadHeading(p) => write!(
                f,
                "heading {}° is not reachable by this robot (start heading + k·45°; track: start heading only)",
                p.heading_deg
            ),
        }
    }
}

impl std::error::Error for PoseError {}

/// Why a [`SimState`] cannot be restored.
#[derive(Clone, Debug, PartialEq)]
pub enum RestoreError {
    /// The heading index is not in 0..8 (or not 0 for a robot without heading).
    Heading(SimState),
    /// The light mask or count does not fit this world.
    Lights(SimState),
    /// The pose is invalid in this world.
    Pose(SimState, PoseError),
    /// An enabled mask names sensors the robot does not have.
    Sensors(SimState),
}

impl std::fmt::Display for RestoreError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RestoreError::Heading(s) => {
                write!(f, "heading index {} invalid for this robot", s.heading)
            }
            RestoreError::Lights(s) => write!(
                f,
                "light state (mask {:#x}, {} extinguished) does not fit this world",
                s.lights_on, s.extinguished
            ),
            RestoreError::Pose(_, e) => write!(f, "{e}"),
            RestoreError::Sensors(s) => {
                write!(f, "sensor masks {:?} name missing sensors", s.enabled)
            }
        }
    }
}

impl std::error::Error for RestoreError {}

/// `Sim::set_go_signal_at` on a world without a `go_signal` channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NoGoSignal;

impl std::fmt::Display for NoGoSignal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "this world has no go-signal channel (add `go_signal` to the world file)"
        )
    }
}

impl std::error::Error for NoGoSignal {}

/// Asked to switch a sensor the robot does not have.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NoSuchSensor {
    /// Kind asked for.
    pub kind: SensorKind,
    /// Index asked for.
    pub index: usize,
}

impl std::fmt::Display for NoSuchSensor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the robot has no {} sensor {}",
            self.kind.keyword(),
            self.index
        )
    }
}

impl std::error::Error for NoSuchSensor {}

/// One run in a world. `Clone` is a full snapshot.
#[derive(Clone, Debug)]
pub struct Sim {
    world: World,
    pos: V2,
    heading: u8,
    tick: u64,
    lights_on: u64,
    extinguished: u32,
    go_tick: Option<u64>,
    rng: u64,
    model_key: u64,
    enabled: [u16; 3],
    done: bool,
}

fn all_lights(n: usize) -> u64 {
    if n >= 64 { u64::MAX } else { (1u64 << n) - 1 }
}

/// Move the robot centre `p` by `m` in `world`: returns the new centre and the free
/// fraction `t` of the move (1 = not blocked). Shared by the simulator and the optimum
/// search so both see exactly the same motion.
pub(crate) fn try_move(world: &World, p: V2, m: V2) -> (V2, f64) {
    let d = world.derived();
    let r = world.robot.radius;
    let (t, end_clear) = d.solid.sweep_circle_checked(p, m, r);
    if t >= 1.0 && end_clear {
        return (p + m, 1.0);
    }
    let t = t.min(1.0);
    let len = m.len();
    if len == 0.0 {
        return (p, 1.0);
    }
    let mut tt = (t - SKIN / len).max(0.0);
    for _ in 0..60 {
        let q = p + m * tt;
        if !d.solid.any_closer_than(q, r) {
            return (q, t.min(1.0 - f64::EPSILON));
        }
        tt *= 0.5;
        if tt < 1e-12 {
            break;
        }
    }
    (p, 0.0)
}

impl Sim {
    /// A run at the world's start pose. `seed` drives the sensor noise and the other
    /// sensor models (if any).
    pub fn new(world: impl Borrow<World>, seed: u64) -> Sim {
        let world: World = world.borrow().clone();
        let n = world.lights.len();
        let lights_on = match world.task {
            Task::Sequence if n > 0 => 1,
            Task::Sequence => 0,
            Task::Open => all_lights(n),
        };
        let mut enabled = [0u16; 3];
        for kind in [SensorKind::Bump, SensorKind::Range, SensorKind::Light] {
            for (i, s) in world.robot.sensors_of(kind).enumerate() {
                if s.enabled {
                    enabled[kind.index()] |= 1 << i;
                }
            }
        }
        let start = world.robot.start;
        Sim {
            pos: start.pos(),
            heading: 0,
            tick: 0,
            lights_on,
            extinguished: 0,
            go_tick: world.go_signal.and_then(|g| g.tick),
            rng: seed,
            model_key: models::model_key(seed),
            enabled,
            done: false,
            world,
        }
    }

    /// The world.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// Ticks stepped so far.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// The current pose.
    pub fn pose(&self) -> Pose {
        let h = (self.world.robot.start.heading_deg + 45.0 * self.heading as f64).rem_euclid(360.0);
        Pose {
            x: self.pos.x,
            y: self.pos.y,
            heading_deg: h,
        }
    }

    /// The lit light of the sequence (index in order), if any.
    pub fn current_light(&self) -> Option<usize> {
        match self.world.task {
            Task::Sequence => {
                let i = self.extinguished as usize;
                (i < self.world.lights.len()).then_some(i)
            }
            Task::Open => None,
        }
    }

    /// Whether light `i` is on.
    pub fn light_on(&self, i: usize) -> bool {
        i < 64 && self.lights_on & (1 << i) != 0
    }

    /// Lights of the sequence extinguished so far.
    pub fn lights_extinguished(&self) -> usize {
        self.extinguished as usize
    }

    /// Number of lights in the world.
    pub fn light_count(&self) -> usize {
        self.world.lights.len()
    }

    /// Whether the run is over.
    pub fn is_done(&self) -> bool {
        self.done
    }

    /// Starts the light sequence again (`--laps`): when every light of a `task
    /// sequence` world is out, light 1 comes on again and the run goes on from the
    /// robot's current pose, tick, noise state and sensor switches. Returns whether it
    /// did (false — and nothing changes — on an open-lights world, a world without
    /// lights, while a light is still lit, or once a world's own `max_ticks` ended
    /// the run).
    pub fn relight_sequence(&mut self) -> bool {
        let n = self.world.lights.len();
        let all_out = self.extinguished as usize >= n;
        let by_max_ticks = self.world.max_ticks.is_some_and(|m| self.tick >= m);
        if self.world.task != Task::Sequence || n == 0 || !all_out || by_max_ticks {
            return false;
        }
        self.extinguished = 0;
        self.lights_on = 1;
        self.done = false;
        true
    }

    /// Schedule the go-signal flash at `tick` (`None` = never). Fails on a world
    /// without a go-signal channel.
    pub fn set_go_signal_at(&mut self, tick: impl Into<Option<u64>>) -> Result<(), NoGoSignal> {
        if self.world.go_signal.is_none() {
            return Err(NoGoSignal);
        }
        self.go_tick = tick.into();
        Ok(())
    }

    /// The scheduled go-signal tick.
    pub fn go_signal_at(&self) -> Option<u64> {
        self.go_tick
    }

    /// Switch one sensor (index within its kind) on or off.
    pub fn set_sensor_enabled(
        &mut self,
        kind: SensorKind,
        index: usize,
        on: bool,
    ) -> Result<(), NoSuchSensor> {
        if index >= self.world.robot.count(kind) {
            return Err(NoSuchSensor { kind, index });
        }
        let m = &mut self.enabled[kind.index()];
        if on {
            *m |= 1 << index;
        } else {
            *m &= !(1 << index);
        }
        Ok(())
    }

    /// Switch a whole bank (every sensor of a kind) on or off.
    pub fn set_bank_enabled(&mut self, kind: SensorKind, on: bool) {
        let n = self.world.robot.count(kind);
        self.enabled[kind.index()] = if on { ((1u32 << n) - 1) as u16 } else { 0 };
    }

    /// Whether a sensor is switched on.
    pub fn sensor_enabled(&self, kind: SensorKind, index: usize) -> bool {
        index < 16 && self.enabled[kind.index()] & (1 << index) != 0
    }

    /// Place the robot (e.g. by hand). The pose must be clear of every solid; the
    /// heading must be one the robot can have (absolute: ignored).
    pub fn set_pose(&mut self, pose: Pose) -> Result<(), PoseError> {
        let k = self.check_pose(pose)?;
        self.pos = pose.pos();
        self.heading = k;
        Ok(())
    }

    fn check_pose(&self, pose: Pose) -> Result<u8, PoseError> {
        let w = &self.world;
        if !(pose.x.is_finite() && pose.y.is_finite() && pose.heading_deg.is_finite()) {
            return Err(PoseError::NotFinite(pose));
        }
        let r = w.robot.radius;
        if pose.x < r || pose.y < r || pose.x > w.size.x - r || pose.y > w.size.y - r {
            return Err(PoseError::OutsideArena(pose));
        }
        let p = pose.pos();
        for o in w.objects.iter().filter(|o| o.flags.bump) {
            if o.contains(p) || o.edges().iter().any(|s| s.dist2(p) < r * r) {
                return Err(PoseError::Overlaps { pose, line: o.line });
            }
        }
        let k = match w.robot.kind {
            RobotKind::Absolute => 0,
            kind => {
                let steps = (pose.heading_deg - w.robot.start.heading_deg) / 45.0;
                let k = steps.round();
                if (steps - k).abs() > 1e-9 {
                    return Err(PoseError::BadHeading(pose));
                }
                let k = (k as i64).rem_euclid(8) as u8;
                if kind == RobotKind::Track && k != 0 {
                    return Err(PoseError::BadHeading(pose));
                }
                k
            }
        };
        Ok(k)
    }

    /// The whole run state as plain data.
    pub fn state(&self) -> SimState {
        SimState {
            x_bits: self.pos.x.to_bits(),
            y_bits: self.pos.y.to_bits(),
            heading: self.heading,
            tick: self.tick,
            lights_on: self.lights_on,
            extinguished: self.extinguished,
            go_tick: self.go_tick,
            rng: self.rng,
            model_key: self.model_key,
            enabled: self.enabled,
            done: self.done,
        }
    }

    /// Restore a state taken with [`Sim::state`] (from a run of the same world).
    /// Validated: a state that does not fit this world is refused and nothing changes.
    pub fn restore(&mut self, s: SimState) -> Result<(), RestoreError> {
        let w = &self.world;
        let n = w.lights.len();
        if s.heading >= 8 || (w.robot.kind != RobotKind::Relative && s.heading != 0) {
            return Err(RestoreError::Heading(s));
        }
        if s.lights_on & !all_lights(n) != 0 || s.extinguished as usize > n {
            return Err(RestoreError::Lights(s));
        }
        for kind in [SensorKind::Bump, SensorKind::Range, SensorKind::Light] {
            let cnt = w.robot.count(kind);
            if (s.enabled[kind.index()] as u32) >> cnt != 0 {
                return Err(RestoreError::Sensors(s));
            }
        }
        let pose = Pose {
            x: f64::from_bits(s.x_bits),
            y: f64::from_bits(s.y_bits),
            heading_deg: w.robot.start.heading_deg + 45.0 * s.heading as f64,
        };
        // position check only (heading index already validated)
        let mut probe = pose;
        probe.heading_deg = w.robot.start.heading_deg;
        if w.robot.kind == RobotKind::Relative {
            probe.heading_deg = pose.heading_deg;
        }
        self.check_pose(probe)
            .map_err(|e| RestoreError::Pose(s, e))?;
        self.pos = pose.pos();
        self.heading = s.heading;
        self.tick = s.tick;
        self.lights_on = s.lights_on;
        self.extinguished = s.extinguished;
        self.go_tick = s.go_tick;
        self.rng = s.rng;
        self.model_key = s.model_key;
        self.enabled = s.enabled;
        self.done = s.done;
        Ok(())
    }

    /// The readings at the current tick.
    pub fn sense(&mut self) -> Readings {
        let mut r = Readings::default();
        self.sense_into(&mut r);
        r
    }

    /// The readings at the current tick, written into `out` (cleared first): what the
    /// board measures, every sensor model of the world applied.
    pub fn sense_into(&mut self, out: &mut Readings) {
        self.rng = self.sense_with(out, true);
    }

    /// The true readings at the current tick: what a perfect board would read, without
    /// any sensor model (noise, quantisation, miscalibration, faults, bump errors).
    /// Draws nothing: the run goes on exactly as without this call. For the viewer.
    pub fn true_readings(&self) -> Readings {
        let mut r = Readings::default();
        let _ = self.sense_with(&mut r, false);
        r
    }

    /// Sensor `index` of an analogue bank's gain and offset for this run (1 and 0
    /// without miscalibration); `None` for bump or a missing sensor.
    pub fn calibration(&self, kind: SensorKind, index: usize) -> Option<(f64, f64)> {
        let m = self.world.sensor_models.bank(kind)?;
        (index < self.world.robot.count(kind))
            .then(|| models::calibration(self.model_key, m, kind, index))
    }

    /// Sense into `out`, with or without the sensor models; returns the noise RNG
    /// state after it.
    fn sense_with(&self, out: &mut Readings, with_models: bool) -> u64 {
        out.bump.clear();
        out.range.clear();
        out.light.clear();
        out.extra.clear();
        let mut rng = self.rng;
        self.sense_bump(out, with_models);
        self.sense_range(out, with_models.then_some(&mut rng));
        self.sense_light(out, with_models.then_some(&mut rng));
        if self.world.go_signal.is_some() {
            let _ = out.extra.push(if self.flash() { 1.0 } else { 0.0 });
        }
        rng
    }

    /// Whether the go-signal flashes at the current tick.
    fn flash(&self) -> bool {
        self.go_tick.is_some() && self.go_tick == Some(self.tick)
    }

    /// Bump strips (with misses, false positives and faults when `with_models`).
    fn sense_bump(&self, out: &mut Readings, with_models: bool) {
        let world = &self.world;
        let d = world.derived();
        if d.bump_idx.is_empty() {
            return;
        }
        let k = self.heading as usize & 7;
        let mut fired = [false; super::MAX_BUMP];
        let reach = world.robot.radius + world.constants.contact;
        d.solid.contacts(self.pos, reach, |v| {
            let l2 = v.len2();
            for (j, &si) in d.bump_idx.iter().enumerate().take(super::MAX_BUMP) {
                let s = d.sensor_dirs[si][k];
                let cw = d.bump_cos[j];
                let dot = v.dot(s);
                let inside = if l2 == 0.0 {
                    true
                } else if cw >= 0.0 {
                    dot >= 0.0 && dot * dot >= l2 * cw * cw
                } else {
                    dot >= 0.0 || dot * dot <= l2 * cw * cw
                };
                if inside {
                    fired[j] = true;
                }
            }
        });
        let m = &world.sensor_models;
        for (j, f) in fired.iter().enumerate().take(d.bump_idx.len()) {
            let on = self.enabled[0] & (1 << j) != 0;
            let mut b = *f && on;
            if on && with_models {
                b = models::bump_reading(self.model_key, &m.bump, j, self.tick, b);
                if let Some(x) = self.fault_value(SensorKind::Bump, j) {
                    b = x >= 0.5;
                }
            }
            let _ = out.bump.push(b);
        }
    }

    /// Range finders (`rng`: apply the models, drawing the noise from it).
    fn sense_range(&self, out: &mut Readings, mut rng: Option<&mut u64>) {
        let world = &self.world;
        let d = world.derived();
        let rad = world.robot.radius;
        let k = self.heading as usize & 7;
        let tmax = rad + world.constants.range_max;
        for (j, &si) in d.range_idx.iter().enumerate() {
            let v = if self.enabled[1] & (1 << j) != 0 {
                let u = d.sensor_dirs[si][k];
                let t = d.range.raycast_inv(self.pos, u, d.sensor_inv[si][k], tmax);
                let v = ((t - rad) * d.inv_range_max).clamp(0.0, 1.0);
                match rng.as_deref_mut() {
                    Some(r) => self.measure(SensorKind::Range, j, v, r),
                    None => v,
                }
            } else {
                1.0
            };
            let _ = out.range.push(v as f32);
        }
    }

    /// Light sensors (`rng`: apply the models, drawing the noise from it).
    fn sense_light(&self, out: &mut Readings, mut rng: Option<&mut u64>) {
        let world = &self.world;
        let d = world.derived();
        let rad = world.robot.radius;
        let k = self.heading as usize & 7;
        let photo_flash = self.flash() && world.go_signal.is_some_and(|g| g.photo);
        for (j, &si) in d.light_idx.iter().enumerate() {
            let v = if self.enabled[2] & (1 << j) != 0 {
                if photo_flash {
                    // saturated: the ADC's full scale; only a fault changes it
                    match (rng.is_some(), self.fault_value(SensorKind::Light, j)) {
                        (true, Some(x)) => x,
                        _ => 1.0,
                    }
                } else {
                    let v = self.true_light(self.pos + d.sensor_dirs[si][k] * rad);
                    match rng.as_deref_mut() {
                        Some(r) => self.measure(SensorKind::Light, j, v, r),
                        None => v,
                    }
                }
            } else {
                0.0
            };
            let _ = out.light.push(v as f32);
        }
    }

    /// The true light reading of a sensor at `q`: `min(Σ K/d², C) / C` over the lit,
    /// unoccluded lights.
    fn true_light(&self, q: V2) -> f64 {
        let world = &self.world;
        let d = world.derived();
        let c = &world.constants;
        let mut sum = 0.0f64;
        let mut mask = self.lights_on;
        while mask != 0 {
            let i = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            let Some(l) = world.lights.get(i) else { break };
            let dv = l.pos - q;
            let d2 = dv.len2();
            if !d.opaque.is_empty() && d2 > 0.0 {
                let dist = d2.sqrt();
                if d.opaque.raycast(q, dv * (1.0 / dist), dist) < dist {
                    continue; // occluded
                }
            }
            sum += if d2 > 0.0 {
                c.light_k / d2
            } else {
                f64::INFINITY
            };
        }
        sum.min(c.light_clamp) * d.inv_clamp
    }

    /// The measured value of analogue sensor `j` of `kind` whose true value is `v`:
    /// the models in their documented order ([`models`]). With Gaussian noise only,
    /// exactly the simulator's historical arithmetic (one deviate from `rng`).
    fn measure(&self, kind: SensorKind, j: usize, v: f64, rng: &mut u64) -> f64 {
        let models = &self.world.sensor_models;
        let Some(m) = models.bank(kind) else { return v };
        let ambient = if kind == SensorKind::Light {
            models.ambient
        } else {
            0.0
        };
        let mut v = v;
        if m.has_calibration() || ambient > 0.0 {
            v = models::miscalibrate(self.model_key, m, ambient, kind, j, self.tick, v);
            if m.sigma > 0.0 {
                v += m.sigma * gauss(rng);
            }
            v = v.clamp(0.0, 1.0);
            if let Some(bits) = m.bits {
                v = models::quantise(v, bits);
            }
        } else if m.sigma > 0.0 {
            v = (v + m.sigma * gauss(rng)).clamp(0.0, 1.0);
        }
        self.fault_value(kind, j).unwrap_or(v)
    }

    /// The value a stuck or dead sensor reads at the current tick, if it is faulty now.
    fn fault_value(&self, kind: SensorKind, j: usize) -> Option<f64> {
        let faults = &self.world.sensor_models.faults;
        if faults.is_empty() {
            return None;
        }
        faults
            .iter()
            .find(|f| f.kind == kind && f.index == j)
            .and_then(|f| f.value_at(self.tick))
    }

    /// Apply one motor command (bits above the robot's motor width are ignored) and
    /// advance one tick.
    pub fn step(&mut self, motor_bits: u8) -> StepOutcome {
        if self.done {
            return StepOutcome {
                done: true,
                ..StepOutcome::default()
            };
        }
        let world = &self.world;
        let d = world.derived();
        let k = self.heading as usize & 7;
        let mut out = StepOutcome::default();
        // Bits above the scheme's width are ignored (every scheme reads at most 3).
        let action = d.actions[k][usize::from(motor_bits & 0b111)];
        match action {
            Action::Translate(m) => {
                let (q, t) = try_move(world, self.pos, m);
                out.moved = q != self.pos;
                out.bumped = t < 1.0;
                self.pos = q;
            }
            Action::Turn(dk) => {
                self.heading = ((self.heading as i8 + dk).rem_euclid(8)) as u8;
                out.moved = true;
            }
        }
        self.tick += 1;
        if world.task == Task::Sequence {
            let i = self.extinguished as usize;
            if let Some(l) = world.lights.get(i)
                && touches(self.pos, l.pos, world.touch_distance())
            {
                self.lights_on &= !(1u64 << (i & 63));
                self.extinguished += 1;
                if i + 1 < world.lights.len() {
                    self.lights_on |= 1u64 << ((i + 1) & 63);
                }
                out.extinguished = Some(i);
            }
            if self.extinguished as usize >= world.lights.len() {
                self.done = true;
            }
        }
        if world.max_ticks.is_some_and(|m| self.tick >= m) {
            self.done = true;
        }
        out.done = self.done;
        out
    }

    /// Where each range beam ends (for drawing), in reading order.
    pub fn range_beams(&self) -> Vec<Beam> {
        let d = self.world.derived();
        let rad = self.world.robot.radius;
        let k = self.heading as usize & 7;
        let tmax = rad + self.world.constants.range_max;
        d.range_idx
            .iter()
            .map(|&si| {
                let u = d.sensor_dirs[si][k];
                let t = d.range.raycast(self.pos, u, tmax);
                Beam {
                    from: self.pos + u * rad,
                    to: self.pos + u * t,
                    hit: t < tmax,
                }
            })
            .collect()
    }

    /// Rays from each light sensor to each light that is on (for drawing); `hit` =
    /// not occluded.
    pub fn light_rays(&self) -> Vec<Beam> {
        let d = self.world.derived();
        let rad = self.world.robot.radius;
        let k = self.heading as usize & 7;
        let mut out = Vec::new();
        for &si in &d.light_idx {
            let q = self.pos + d.sensor_dirs[si][k] * rad;
            for (i, l) in self.world.lights.iter().enumerate() {
                if !self.light_on(i) {
                    continue;
                }
                let dv = l.pos - q;
                let dist = dv.len();
                let clear = d.opaque.is_empty()
                    || dist == 0.0
                    || d.opaque.raycast(q, dv * (1.0 / dist), dist) >= dist;
                out.push(Beam {
                    from: q,
                    to: l.pos,
                    hit: clear,
                });
            }
        }
        out
    }

    /// Each sensor's position on the periphery and its kind, in file order.
    pub fn sensor_points(&self) -> Vec<(SensorKind, V2)> {
        let d = self.world.derived();
        let rad = self.world.robot.radius;
        let k = self.heading as usize & 7;
        self.world
            .robot
            .sensors
            .iter()
            .zip(&d.sensor_dirs)
            .map(|(s, dirs)| (s.kind, self.pos + dirs[k] * rad))
            .collect()
    }
}

/// SplitMix64 step.
fn next_u64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A standard normal deviate (Box–Muller, one per call).
fn gauss(state: &mut u64) -> f64 {
    let u1 = ((next_u64(state) >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64);
    let u2 = ((next_u64(state) >> 11) as f64) * (1.0 / (1u64 << 53) as f64);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}
