//! Sensors and their normalised readings.
//!
//! Every sensor sits on the robot's periphery at an angle (degrees, counter-clockwise =
//! to the left) from the robot's heading — for the absolute robot, from north.
//!
//! - **bump**: a tactile strip on the periphery centred on its angle, `half_width`
//!   degrees either side (default `180 / n_bump`, so the strips tile the whole
//!   periphery and every contact fires at least one). It reads `true` when a solid
//!   (bump-flagged) object is within the contact distance of the robot and the
//!   direction to its nearest point lies within the strip.
//! - **range**: a ray from the robot centre through the sensor's position; reading =
//!   (distance from the periphery to the first range-opaque object) / `range_max`,
//!   clamped to `[0, 1]`; 1 = nothing within `range_max`.
//! - **light**: `min(Σ K/d², clamp) / clamp` over the lights that are on, `d` the
//!   straight-line distance from the sensor's position on the periphery to the light's
//!   centre; a light is skipped when a light-opaque object lies between them. The
//!   go-signal flash, when it has `photo`, saturates every light sensor (reads 1) on
//!   its tick.
//! - **extra** channel 0 (if the world has a go-signal): 1.0 on the go tick, else 0.
//!
//! The sensor models of a real board (Gaussian noise, quantisation, miscalibration,
//! drift, ambient light, stuck / dead sensors, bump errors) are in `world::models`,
//! all seeded by the run's seed. A switched-off sensor keeps its
//! slot and reads the neutral value (bump `false`, range 1, light 0) with no model.

use super::geometry::V2;

/// The three sensor kinds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum SensorKind {
    /// Tactile strip on the periphery.
    Bump,
    /// Range finder (ray from the centre).
    Range,
    /// Light sensor (inverse-square intensity).
    Light,
}

impl SensorKind {
    /// World-file keyword.
    pub fn keyword(self) -> &'static str {
        match self {
            SensorKind::Bump => "bump",
            SensorKind::Range => "range",
            SensorKind::Light => "light",
        }
    }
    /// Parse a world-file keyword.
    pub fn from_keyword(s: &str) -> Option<SensorKind> {
        match s {
            "bump" => Some(SensorKind::Bump),
            "range" => Some(SensorKind::Range),
            "light" => Some(SensorKind::Light),
            _ => None,
        }
    }
    /// Protocol capacity for this kind.
    pub fn capacity(self) -> usize {
        match self {
            SensorKind::Bump => super::MAX_BUMP,
            SensorKind::Range => super::MAX_RANGE,
            SensorKind::Light => super::MAX_LIGHT,
        }
    }
    /// Index into per-kind arrays (`[bump, range, light]`).
    pub fn index(self) -> usize {
        match self {
            SensorKind::Bump => 0,
            SensorKind::Range => 1,
            SensorKind::Light => 2,
        }
    }
}

/// One sensor on the robot.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SensorSpec {
    /// Its kind.
    pub kind: SensorKind,
    /// Angle on the periphery from the heading (absolute robot: from north), degrees,
    /// counter-clockwise (left) positive.
    pub angle_deg: f64,
    /// Bump strips: half the angular width (degrees). Unused by other kinds.
    pub half_width_deg: f64,
    /// Whether it is switched on at the start of a run.
    pub enabled: bool,
    /// World-file line (0 if built in code).
    pub line: usize,
}

/// One tick's normalised sensor readings, in each kind's file order. Fixed capacity
/// (the protocol's): building one never allocates.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Readings {
    /// Bump sensors.
    pub bump: heapless::Vec<bool, { super::MAX_BUMP }>,
    /// Range finders, `distance / range_max` in `[0, 1]`.
    pub range: heapless::Vec<f32, { super::MAX_RANGE }>,
    /// Light sensors in `[0, 1]`.
    pub light: heapless::Vec<f32, { super::MAX_LIGHT }>,
    /// Extra channels (0: go-signal).
    pub extra: heapless::Vec<f32, { super::MAX_EXTRA }>,
}

impl Readings {
    /// Whether any bump sensor fires.
    pub fn any_bump(&self) -> bool {
        self.bump.iter().any(|&b| b)
    }

    /// The protocol frame for tick `tick` carrying these readings.
    pub fn into_frame(self, tick: u32) -> protocol::SensorFrame {
        protocol::SensorFrame {
            tick,
            bump: self.bump,
            range: self.range,
            light: self.light,
            extra: self.extra,
        }
    }
}

/// A drawn sensor beam: from the sensor (on the periphery) to where it ends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Beam {
    /// Start (the sensor's position on the periphery).
    pub from: V2,
    /// End: the hit point (range) or the light (light ray).
    pub to: V2,
    /// Whether it ends on an object (range) / reaches a lit light unoccluded (light).
    pub hit: bool,
}
