//! The delayed-response task: which world, where its instruction stimulus is, which
//! way the robot must turn; the observer that says when the stimulus is seen and when
//! it is lost; the judge that decides which way a run turned.
//!
//! # The stimulus and "lost" (decided; the thesis: "starting when the instruction
//! stimulus was no longer being detected (in the judgement of the observer)")
//! A task names the stimulus as an axis-aligned box around the recess (the notch or
//! concavity). The stimulus is **visible** on a tick when at least one range beam ends
//! inside that box (beams are cast from the robot's pose exactly as the range finders
//! are, [`Sim::range_beams`]). It is **lost** on the first tick at which it has been
//! visible before, is not visible now, and the box's centre lies behind the robot
//! (its offset from the robot has a negative component along the heading). The last
//! condition keeps the short gap between two sensors' views of the notch (the 45°
//! beam leaves it a few ticks before the 75° beam reaches it) from counting as a loss.
//!
//! # Judging a turn (decided)
//! The relative robot turns in 45° steps. The judge sums the turn commands a run
//! executes (left +1, right −1). The run's **verdict** is the direction of the first
//! time that sum reaches ±[`TurnJudge::steps`] (default 4 = 180°, a U-turn). A run
//! that never gets there within its tick limit has no verdict ("no turn"), which counts
//! as not correct.

use crate::world::{Pose, Sim, V2, World};

/// A turn direction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TurnDir {
    /// Counter-clockwise (the relative robot's `01` command).
    Left,
    /// Clockwise (the relative robot's `10` command).
    Right,
}

impl TurnDir {
    /// The other direction.
    pub fn opposite(self) -> TurnDir {
        match self {
            TurnDir::Left => TurnDir::Right,
            TurnDir::Right => TurnDir::Left,
        }
    }

    /// The relative robot's motor code for one 45° turn this way.
    pub fn motor(self) -> u8 {
        match self {
            TurnDir::Left => crate::world::robot::TURN_LEFT,
            TurnDir::Right => crate::world::robot::TURN_RIGHT,
        }
    }

    /// `"left"` / `"right"`.
    pub fn name(self) -> &'static str {
        match self {
            TurnDir::Left => "left",
            TurnDir::Right => "right",
        }
    }
}

impl std::fmt::Display for TurnDir {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The turn a relative-robot motor code makes: `Some(Left)` for `01`, `Some(Right)` for
/// `10`, `None` for straight and reverse.
pub fn turn_of(motor: u8) -> Option<TurnDir> {
    match motor & 0b11 {
        crate::world::robot::TURN_LEFT => Some(TurnDir::Left),
        crate::world::robot::TURN_RIGHT => Some(TurnDir::Right),
        _ => None,
    }
}

/// The instruction stimulus: an axis-aligned box around the recess.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Stimulus {
    /// Lower-left corner.
    pub min: V2,
    /// Upper-right corner.
    pub max: V2,
}

impl Stimulus {
    /// Whether `p` lies in the box (edges included, with a 1e-6 tolerance).
    pub fn contains(&self, p: V2) -> bool {
        const EPS: f64 = 1e-6;
        p.x >= self.min.x - EPS
            && p.x <= self.max.x + EPS
            && p.y >= self.min.y - EPS
            && p.y <= self.max.y + EPS
    }

    /// The box's centre.
    pub fn centre(&self) -> V2 {
        V2::new(
            0.5 * (self.min.x + self.max.x),
            0.5 * (self.min.y + self.max.y),
        )
    }
}

/// Which study a task belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Study {
    /// Study 1: mirror-image worlds, no go-signal, the turn a fixed delay after loss.
    One,
    /// Study 2: shape-differentiated worlds, turn on the go-signal.
    Two,
}

/// One world of a delayed-response study with its stimulus and required turn.
#[derive(Clone, Debug)]
pub struct DelayedTask {
    /// The world.
    pub world: World,
    /// Where the instruction stimulus is.
    pub stimulus: Stimulus,
    /// Which way the robot must U-turn after it.
    pub turn: TurnDir,
    /// The study.
    pub study: Study,
}

/// The notch / concavity of every built-in delayed world: x 35..50 (left wall) or
/// 110..125 (right wall), y 90..110.
const LEFT_RECESS: Stimulus = Stimulus {
    min: V2::new(35.0, 90.0),
    max: V2::new(50.0, 110.0),
};
const RIGHT_RECESS: Stimulus = Stimulus {
    min: V2::new(110.0, 90.0),
    max: V2::new(125.0, 110.0),
};

/// Names of the built-in delayed-response worlds, study 1 then study 2.
pub const BUILTIN_TASKS: [&str; 4] = [
    "delayed-mirror-left",
    "delayed-mirror-right",
    "delayed-shapes-a",
    "delayed-shapes-b",
];

impl DelayedTask {
    /// The task of a built-in delayed world (see [`BUILTIN_TASKS`]):
    /// - `delayed-mirror-left`: notch on the left → turn **right** (thesis);
    /// - `delayed-mirror-right`: notch on the right → turn **left** (thesis);
    /// - `delayed-shapes-a`: rectangular concavity on the left → turn **right**;
    /// - `delayed-shapes-b`: V-shaped concavity on the left → turn **left**
    ///   (the thesis does not say which shape meant which turn; decided).
    pub fn builtin(name: &str) -> Option<DelayedTask> {
        let (stimulus, turn, study) = match name {
            "delayed-mirror-left" => (LEFT_RECESS, TurnDir::Right, Study::One),
            "delayed-mirror-right" => (RIGHT_RECESS, TurnDir::Left, Study::One),
            "delayed-shapes-a" => (LEFT_RECESS, TurnDir::Right, Study::Two),
            "delayed-shapes-b" => (LEFT_RECESS, TurnDir::Left, Study::Two),
            _ => return None,
        };
        let world = World::builtin(name)?;
        Some(DelayedTask {
            world,
            stimulus,
            turn,
            study,
        })
    }

    /// The two worlds of a study, in the order the training sets are concatenated.
    pub fn pair(study: Study) -> [DelayedTask; 2] {
        let names = match study {
            Study::One => [BUILTIN_TASKS[0], BUILTIN_TASKS[1]],
            Study::Two => [BUILTIN_TASKS[2], BUILTIN_TASKS[3]],
        };
        // The built-in worlds are validated by the world's own tests.
        names.map(|n| DelayedTask::builtin(n).expect("built-in delayed world"))
    }

    /// The world's name.
    pub fn name(&self) -> &str {
        &self.world.name
    }

    /// The start pose moved `lateral` units to the right of the start heading.
    pub fn start_pose(&self, lateral: f64) -> Pose {
        let s = self.world.robot.start;
        let h = s.heading_deg.to_radians();
        Pose {
            x: s.x + lateral * h.sin(),
            y: s.y - lateral * h.cos(),
            heading_deg: s.heading_deg,
        }
    }

    /// Whether a start `lateral` units to the right of the start pose lies towards the
    /// wall with the stimulus (the stimulus box's centre is on that side of the start
    /// heading); `false` for the centre (`lateral` 0). The thesis found success
    /// repeated from lateral starts "with the exception of starting points very close
    /// to the wall containing the stimulus object".
    pub fn towards_stimulus(&self, lateral: f64) -> bool {
        let s = self.world.robot.start;
        let h = s.heading_deg.to_radians();
        let c = self.stimulus.centre();
        // The start heading's right-hand unit vector is (sin h, −cos h).
        let right = (c.x - s.x) * h.sin() - (c.y - s.y) * h.cos();
        lateral * right > 0.0
    }

    /// Whether the stimulus is visible from `sim`'s current pose (module docs).
    pub fn visible(&self, sim: &Sim) -> bool {
        sim.range_beams()
            .iter()
            .any(|b| b.hit && self.stimulus.contains(b.to))
    }

    /// Whether the stimulus box's centre lies behind the robot.
    pub fn behind(&self, sim: &Sim) -> bool {
        let p = sim.pose();
        let h = crate::world::geometry::unit_deg(p.heading_deg);
        (self.stimulus.centre() - p.pos()).dot(h) < 0.0
    }
}

/// What the observer saw on one tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Sighting {
    /// The stimulus is visible now.
    pub visible: bool,
    /// This is the tick the stimulus was lost (at most once per run).
    pub lost_now: bool,
}

/// Follows the stimulus through a run (module docs: visible / lost).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Observer {
    first_seen: Option<u64>,
    lost_at: Option<u64>,
}

impl Observer {
    /// A fresh observer.
    pub fn new() -> Observer {
        Observer::default()
    }

    /// Looks at `sim`'s current tick (call once per tick, before sensing).
    pub fn observe(&mut self, task: &DelayedTask, sim: &Sim) -> Sighting {
        let visible = task.visible(sim);
        if visible && self.first_seen.is_none() {
            self.first_seen = Some(sim.tick());
        }
        let mut lost_now = false;
        if self.first_seen.is_some() && self.lost_at.is_none() && !visible && task.behind(sim) {
            self.lost_at = Some(sim.tick());
            lost_now = true;
        }
        Sighting { visible, lost_now }
    }

    /// The tick the stimulus was first visible.
    pub fn first_seen(&self) -> Option<u64> {
        self.first_seen
    }

    /// The tick the stimulus was lost.
    pub fn lost_at(&self) -> Option<u64> {
        self.lost_at
    }
}

/// Decides which way a run turned (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TurnJudge {
    steps: i32,
    sum: i32,
    first_turn: Option<u64>,
    verdict: Option<(TurnDir, u64)>,
}

impl Default for TurnJudge {
    fn default() -> Self {
        TurnJudge::new(4)
    }
}

impl TurnJudge {
    /// A judge whose verdict needs `steps` net 45° steps (at least 1).
    pub fn new(steps: u32) -> TurnJudge {
        TurnJudge {
            steps: steps.clamp(1, 64) as i32,
            sum: 0,
            first_turn: None,
            verdict: None,
        }
    }

    /// Net 45° steps needed for a verdict.
    pub fn steps(&self) -> u32 {
        self.steps as u32
    }

    /// Records the motor command executed at `tick`; returns the verdict once reached.
    pub fn record(&mut self, tick: u64, motor: u8) -> Option<TurnDir> {
        if self.verdict.is_none()
            && let Some(d) = turn_of(motor)
        {
            if self.first_turn.is_none() {
                self.first_turn = Some(tick);
            }
            self.sum += match d {
                TurnDir::Left => 1,
                TurnDir::Right => -1,
            };
            if self.sum >= self.steps {
                self.verdict = Some((TurnDir::Left, tick));
            } else if self.sum <= -self.steps {
                self.verdict = Some((TurnDir::Right, tick));
            }
        }
        self.verdict.map(|v| v.0)
    }

    /// The verdict and the tick it was reached.
    pub fn verdict(&self) -> Option<(TurnDir, u64)> {
        self.verdict
    }

    /// The tick of the first turn command of the run.
    pub fn first_turn(&self) -> Option<u64> {
        self.first_turn
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn judge_needs_net_steps_in_one_direction() {
        let mut j = TurnJudge::new(4);
        let r = crate::world::robot::TURN_RIGHT;
        let l = crate::world::robot::TURN_LEFT;
        assert_eq!(j.record(0, 0), None);
        assert_eq!(j.record(1, r), None);
        assert_eq!(j.record(2, l), None);
        assert_eq!(j.first_turn(), Some(1));
        for t in 3..6 {
            assert_eq!(j.record(t, r), None);
        }
        assert_eq!(j.record(6, r), Some(TurnDir::Right));
        assert_eq!(j.verdict(), Some((TurnDir::Right, 6)));
        // later commands do not change it
        for t in 7..20 {
            j.record(t, l);
        }
        assert_eq!(j.verdict(), Some((TurnDir::Right, 6)));
    }

    #[test]
    fn builtin_tasks_have_their_rules() {
        let [a, b] = DelayedTask::pair(Study::One);
        assert_eq!((a.turn, b.turn), (TurnDir::Right, TurnDir::Left));
        let [c, d] = DelayedTask::pair(Study::Two);
        assert_eq!((c.turn, d.turn), (TurnDir::Right, TurnDir::Left));
        assert!(c.world.go_signal.is_some() && a.world.go_signal.is_none());
        assert!(DelayedTask::builtin("crill-lights").is_none());
    }

    #[test]
    fn starts_towards_the_stimulus_wall_are_on_its_side() {
        let [left, right] = DelayedTask::pair(Study::One);
        // Notch on the left wall: starts to the left (negative) are towards it.
        assert!(left.towards_stimulus(-4.0) && !left.towards_stimulus(4.0));
        assert!(right.towards_stimulus(8.0) && !right.towards_stimulus(-8.0));
        assert!(!left.towards_stimulus(0.0) && !right.towards_stimulus(0.0));
        // Study 2: both shapes are on the left wall.
        for t in DelayedTask::pair(Study::Two) {
            assert!(t.towards_stimulus(-4.0) && !t.towards_stimulus(4.0));
        }
    }
}
