//! Robot kinds and their motor schemes.
//!
//! | kind | motor bits | codes |
//! |---|---|---|
//! | `track` | 1 | `1` forward along the fixed heading, `0` backward |
//! | `absolute` | 3 | 8 compass moves; the bitwise complement of a code is the opposite direction |
//! | `relative` | 2 | `00` straight, `11` reverse, `01` turn left 45°, `10` turn right 45° |
//!
//! Absolute codes (thesis: north = 101, south = 010; the rest chosen so complements pair
//! opposites): N = 101, S = 010, E = 100, W = 011, NE = 111, SW = 000, SE = 110,
//! NW = 001. Bits above the kind's width are ignored.
//!
//! Every translation is one length unit per control tick. A diagonal absolute move is
//! one unit *along the diagonal* by default (`diagonal unit`, the continuous reading of
//! "one unit per translation"); `diagonal pixel` makes it (±1, ±1), i.e. √2 units, as a
//! one-pixel diagonal step on a raster would be.

use super::geometry::{V2, unit_deg};

/// Which motor scheme (and so which robot) a world uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum RobotKind {
    /// 1-D: forward / backward along the start heading (1 motor bit; Meeden 1993).
    Track,
    /// 8 absolute compass moves (3 motor bits; thesis ch. 6–7). No heading: sensor
    /// angles are relative to north.
    Absolute,
    /// Straight, reverse, turn left / right 45° in place (2 motor bits; thesis ch. 9).
    Relative,
}

impl RobotKind {
    /// The keyword used in world files.
    pub fn keyword(self) -> &'static str {
        match self {
            RobotKind::Track => "track",
            RobotKind::Absolute => "absolute",
            RobotKind::Relative => "relative",
        }
    }

    /// Parse a world-file keyword.
    pub fn from_keyword(s: &str) -> Option<RobotKind> {
        match s {
            "track" => Some(RobotKind::Track),
            "absolute" => Some(RobotKind::Absolute),
            "relative" => Some(RobotKind::Relative),
            _ => None,
        }
    }

    /// Number of motor bits the scheme uses.
    pub fn motor_bits(self) -> u32 {
        match self {
            RobotKind::Track => 1,
            RobotKind::Absolute => 3,
            RobotKind::Relative => 2,
        }
    }

    /// Number of distinct motor codes (`2^motor_bits`).
    pub fn motor_codes(self) -> u8 {
        1 << self.motor_bits()
    }
}

/// Absolute code for north (thesis: 101).
pub const NORTH: u8 = 0b101;
/// Absolute code for south (thesis: 010).
pub const SOUTH: u8 = 0b010;
/// Absolute code for east.
pub const EAST: u8 = 0b100;
/// Absolute code for west.
pub const WEST: u8 = 0b011;
/// Absolute code for north-east.
pub const NORTH_EAST: u8 = 0b111;
/// Absolute code for south-west.
pub const SOUTH_WEST: u8 = 0b000;
/// Absolute code for south-east.
pub const SOUTH_EAST: u8 = 0b110;
/// Absolute code for north-west.
pub const NORTH_WEST: u8 = 0b001;

/// Relative code: straight ahead.
pub const STRAIGHT: u8 = 0b00;
/// Relative code: reverse (move backwards, heading kept).
pub const REVERSE: u8 = 0b11;
/// Relative code: turn left 45° in place.
pub const TURN_LEFT: u8 = 0b01;
/// Relative code: turn right 45° in place.
pub const TURN_RIGHT: u8 = 0b10;

/// Track code: forward.
pub const FORWARD: u8 = 1;
/// Track code: backward.
pub const BACKWARD: u8 = 0;

/// The compass direction (degrees counter-clockwise from east) of an absolute code
/// (only the low 3 bits are used).
pub fn absolute_direction_deg(code: u8) -> f64 {
    match code & 0b111 {
        NORTH => 90.0,
        SOUTH => 270.0,
        EAST => 0.0,
        WEST => 180.0,
        NORTH_EAST => 45.0,
        SOUTH_WEST => 225.0,
        SOUTH_EAST => 315.0,
        _ => 135.0, // NORTH_WEST
    }
}

/// How a diagonal absolute move is measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Diagonal {
    /// One unit along the diagonal (default).
    Unit,
    /// (±1, ±1): √2 units, like a one-pixel diagonal step on a raster.
    Pixel,
}

/// The displacement of an absolute move.
pub fn absolute_move(code: u8, diagonal: Diagonal) -> V2 {
    let u = unit_deg(absolute_direction_deg(code));
    let diag = !(u.x == 0.0 || u.y == 0.0);
    match (diagonal, diag) {
        (Diagonal::Pixel, true) => V2::new(u.x.signum(), u.y.signum()),
        _ => u,
    }
}

/// What one motor command does to the pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Action {
    /// Translate by this vector (length 1, or √2 for a pixel diagonal).
    Translate(V2),
    /// Turn in place by this many 45° steps (+1 = left/counter-clockwise).
    Turn(i8),
}

/// Decode a motor command for a robot of `kind` whose heading points along `dir`
/// (the unit vector of the current heading; ignored for absolute robots).
pub fn decode(kind: RobotKind, bits: u8, dir: V2, diagonal: Diagonal) -> Action {
    match kind {
        RobotKind::Track => {
            if bits & 1 == FORWARD {
                Action::Translate(dir)
            } else {
                Action::Translate(-dir)
            }
        }
        RobotKind::Absolute => Action::Translate(absolute_move(bits, diagonal)),
        RobotKind::Relative => match bits & 0b11 {
            STRAIGHT => Action::Translate(dir),
            REVERSE => Action::Translate(-dir),
            TURN_LEFT => Action::Turn(1),
            _ => Action::Turn(-1),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn absolute_complement_is_opposite_for_all_eight() {
        for code in 0u8..8 {
            let a = absolute_direction_deg(code);
            let b = absolute_direction_deg(!code & 0b111);
            let diff = (a - b).rem_euclid(360.0);
            assert_eq!(diff, 180.0, "code {code:03b} and complement");
        }
        assert_eq!(absolute_direction_deg(0b101), 90.0, "north = 101");
        assert_eq!(absolute_direction_deg(0b010), 270.0, "south = 010");
    }

    #[test]
    fn all_eight_absolute_directions_distinct() {
        let mut seen: Vec<i64> = (0u8..8).map(|c| absolute_direction_deg(c) as i64).collect();
        seen.sort();
        assert_eq!(seen, vec![0, 45, 90, 135, 180, 225, 270, 315]);
    }
}
