//! `--laps N` on the light-sequence studies: the goal ([`goal`]), the check that a
//! study has a light sequence ([`check`]) and each lap's reference optimum from its own
//! start pose ([`LapOptima`], [`lap_fields`]).
//!
//! A lap is one pass through the light sequence. When the last light goes out, light 1
//! comes on again and the next lap starts from the robot's place and heading with the
//! controller exactly as it is — its weights and every other state word; the board is
//! not told (no message, no new handshake), so a lap run is the same over every
//! transport. The tick limit is per lap (docs/EXPERIMENTS.md, "Laps").
//!
//! Lap 1 starts at the world's start pose, so its optimum is the world's
//! ([`World::optimal_ticks`]). Lap `k ≥ 2` starts where lap `k − 1` ended — touching
//! the last light — so its optimum is searched from there ([`World::optimum_from`]).
//! Unbumped positions of the absolute robot lie on the unit lattice, so lap ends
//! repeat across runs; [`LapOptima`] remembers each start pose's optimum (keyed by the
//! exact bits of the pose, so the cache changes the time taken, never a result).

use std::collections::HashMap;
use std::sync::Mutex;

use crate::link::{Goal, Lap, RunResult};
use crate::study::Experiment;
use crate::world::World;

use super::ExperimentError;

/// Most laps a run may ask for.
pub const MAX_LAPS: u32 = 1_000;

/// Refuses `--laps` on a study without a light sequence, and `--laps 0`.
///
/// # Errors
/// [`ExperimentError::Usage`] saying why.
pub fn check(exp: &Experiment, laps: u32) -> Result<(), ExperimentError> {
    if laps == 0 || laps > MAX_LAPS {
        return Err(ExperimentError::Usage(format!(
            "--laps {laps}: expected 1 to {MAX_LAPS}"
        )));
    }
    if laps > 1 && exp.goal != Goal::FinalLight {
        return Err(ExperimentError::Usage(format!(
            "--laps {laps}: experiment `{}` has no light sequence to repeat (its goal is not \
             the final light; laps apply to crill and merge)",
            exp.name
        )));
    }
    Ok(())
}

/// The goal of a run of `laps` laps: the study's own for one lap (the thesis' runs,
/// unchanged), [`Goal::Laps`] for more.
pub fn goal(exp: &Experiment, laps: u32) -> Goal {
    if laps > 1 && exp.goal == Goal::FinalLight {
        Goal::Laps { laps }
    } else {
        exp.goal
    }
}

/// Each lap start pose's reference optimum, shared by the runs of an experiment.
#[derive(Debug)]
pub struct LapOptima {
    world: World,
    cache: Mutex<HashMap<[u64; 3], Option<u32>>>,
}

impl LapOptima {
    /// For runs on `world`.
    pub fn new(world: &World) -> LapOptima {
        LapOptima {
            world: world.clone(),
            cache: Mutex::new(HashMap::new()),
        }
    }

    /// The optimum of `lap` in ticks: from the world's start for the first lap, else
    /// from the lap's start pose; `None` when no path is found.
    pub fn of(&self, lap: &Lap) -> Option<u32> {
        let st = self.world.robot.start;
        if lap.start_tick == 0 || lap.start == st {
            return self.world.optimal_ticks();
        }
        let key = [
            lap.start.x.to_bits(),
            lap.start.y.to_bits(),
            lap.start.heading_deg.to_bits(),
        ];
        if let Some(v) = self.cache.lock().ok().and_then(|c| c.get(&key).copied()) {
            return v;
        }
        // searched outside the lock: two runs may search the same pose at once, and
        // find the same optimum (the search is deterministic)
        let v = self.world.optimum_from(lap.start).ok().map(|p| p.ticks);
        if let Ok(mut c) = self.cache.lock() {
            c.insert(key, v);
        }
        v
    }
}

/// A run's completed laps: the ticks each took and each one's optimum.
pub fn lap_fields(r: &RunResult, optima: &LapOptima) -> (Vec<u32>, Vec<Option<u32>>) {
    r.laps
        .iter()
        .filter_map(|l| l.ticks().map(|t| (t, optima.of(l))))
        .unzip()
}
