//! The reference optimum: the shortest collision-free run, in ticks, that extinguishes
//! every light of the sequence in order, under the robot's own motion model.
//!
//! A* over the robot's discrete moves from the start pose (absolute: the 8 compass
//! moves; relative: straight / reverse / turn left / turn right; track: forward /
//! backward). Only full, unblocked moves are used (a bumping move never shortens a
//! path). The state is (position, heading, next light). Positions reached by different
//! move orders differ by rounding — and, with unit diagonals, form a dense lattice — so
//! states are merged on a grid of `quantum` units (default 0.5): the first (cheapest)
//! arrival in a cell stands for it. Each found path is a real sequence of moves, built
//! with the simulator's own motion code, so replaying it in a [`super::Sim`] extinguishes
//! the last light on exactly tick `ticks` (tested): it is an upper bound on the true
//! optimum and, by the merging, within a few ticks of it. The heuristic (straight-line
//! distance to the next light minus the touch distance, plus the light-to-light gaps
//! still to go, divided by the longest move) is admissible and consistent.

use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};
use std::hash::{BuildHasherDefault, Hasher};

use super::geometry::{SegGrid, V2};
use super::lights::touches;
use super::robot::{Action, Diagonal, RobotKind, decode};
use super::sim::try_move;
use super::{Pose, Task, World};

/// Search options.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Options {
    /// Side of the cells states are merged on (world units).
    pub quantum: f64,
    /// Give up ([`NoPath::Budget`]) after this many expansions (bounds time and
    /// memory: crill-lights needs about 0.5 M).
    pub max_expansions: usize,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            quantum: 0.5,
            max_expansions: 4_000_000,
        }
    }
}

/// A shortest run found by [`solve`].
#[derive(Clone, Debug, PartialEq)]
pub struct OptimalPath {
    /// Ticks from the start until the last light is extinguished.
    pub ticks: u32,
    /// The motor command of every tick.
    pub moves: Vec<u8>,
    /// The tick (1-based: after that many steps) at which each light went out.
    pub light_ticks: Vec<u32>,
    /// States expanded by the search (a cost figure).
    pub expansions: usize,
}

/// Lower bound (ticks, real-valued) through the lights in order from straight-line
/// distances, ignoring obstacles; 0 for an open-lights world.
pub fn straight_line_bound(world: &World) -> f64 {
    if world.task != Task::Sequence || world.lights.is_empty() {
        return 0.0;
    }
    let touch = world.touch_distance();
    let step = max_step(world);
    let mut p = world.robot.start.pos();
    let mut total = 0.0;
    for (i, l) in world.lights.iter().enumerate() {
        let slack = if i == 0 { touch } else { 2.0 * touch };
        total += ((l.pos - p).len() - slack).max(0.0);
        p = l.pos;
    }
    total / step
}

fn max_step(world: &World) -> f64 {
    match (world.robot.kind, world.constants.diagonal) {
        (RobotKind::Absolute, Diagonal::Pixel) => std::f64::consts::SQRT_2,
        _ => 1.0,
    }
}

#[derive(Clone, Copy, Debug)]
struct Node {
    pos: V2,
    heading: u8,
    leg: u8,
    g: u32,
    parent: u64,
    mv: u8,
    closed: bool,
}

#[derive(PartialEq)]
struct Entry {
    f: f64,
    g: u32,
    key: u64,
}
impl Eq for Entry {}
impl PartialOrd for Entry {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Entry {
    fn cmp(&self, o: &Self) -> Ordering {
        // min-heap on f, ties broken towards deeper nodes, then by key (determinism)
        o.f.total_cmp(&self.f)
            .then(self.g.cmp(&o.g))
            .then(o.key.cmp(&self.key))
    }
}

const NO_PARENT: u64 = u64::MAX;

/// A fast multiplicative hasher for the packed `u64` state keys (iteration order is
/// never used, so the result stays deterministic).
#[derive(Default)]
struct KeyHasher(u64);

impl Hasher for KeyHasher {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }
    fn write_u64(&mut self, i: u64) {
        self.0 = (self.0.rotate_left(5) ^ i).wrapping_mul(0x517c_c1b7_2722_0a95);
    }
    fn finish(&self) -> u64 {
        self.0 ^ (self.0 >> 29)
    }
}

type Map = HashMap<u64, Node, BuildHasherDefault<KeyHasher>>;

/// Why there is no reference optimum.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NoPath {
    /// The world has no light sequence (`task open`, or no lights).
    NoSequence,
    /// Light `index` (0-based, sequence order) cannot be reached after the ones
    /// before it: no collision-free path.
    Unreachable {
        /// The light's index.
        index: usize,
    },
    /// The search gave up after this many expansions.
    Budget(usize),
}

impl std::fmt::Display for NoPath {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NoPath::NoSequence => write!(f, "the world has no light sequence"),
            NoPath::Unreachable { index } => write!(
                f,
                "light {} cannot be reached (no collision-free path after the lights before it)",
                index + 1
            ),
            NoPath::Budget(n) => write!(f, "the optimum search gave up after {n} expansions"),
        }
    }
}

impl std::error::Error for NoPath {}

/// Run the search from the world's start pose.
pub fn solve(world: &World, opts: &Options) -> Result<OptimalPath, NoPath> {
    solve_at(world, world.robot.start.pos(), 0, opts)
}

/// Run the search from another pose with light 1 lit (lap `k ≥ 2` of `--laps` starts
/// where lap `k − 1` ended): the shortest run through every light in order from
/// `start`. The heading is taken as the simulator takes it — relative robots: the
/// start heading plus a multiple of 45° (rounded to the nearest); absolute and track
/// robots have one heading. The pose is not validated (a pose the simulator reached
/// is clear of every solid). `solve_from(w, w.robot.start, o)` equals `solve(w, o)`.
pub fn solve_from(world: &World, start: Pose, opts: &Options) -> Result<OptimalPath, NoPath> {
    let heading = match world.robot.kind {
        RobotKind::Relative => {
            let steps = ((start.heading_deg - world.robot.start.heading_deg) / 45.0).round();
            if steps.is_finite() {
                (steps as i64).rem_euclid(8) as u8
            } else {
                0
            }
        }
        _ => 0,
    };
    solve_at(world, start.pos(), heading, opts)
}

fn solve_at(world: &World, start: V2, heading: u8, opts: &Options) -> Result<OptimalPath, NoPath> {
    if world.task != Task::Sequence || world.lights.is_empty() {
        return Err(NoPath::NoSequence);
    }
    let mut s = Search::new(world, opts);
    s.push_start(start, heading);
    let mut expansions = 0usize;
    let mut max_leg = 0usize;
    while let Some(Entry { g, key: k, .. }) = s.open.pop() {
        let Some(node) = s.nodes.get(&k).copied() else {
            continue;
        };
        if node.closed || node.g != g {
            continue; // stale entry
        }
        if node.leg as usize >= s.n {
            return Ok(reconstruct(&s.nodes, k, s.n, expansions));
        }
        max_leg = max_leg.max(node.leg as usize);
        if let Some(nm) = s.nodes.get_mut(&k) {
            nm.closed = true;
        }
        expansions += 1;
        if expansions > opts.max_expansions {
            return Err(NoPath::Budget(opts.max_expansions));
        }
        s.expand(k, &node);
    }
    Err(NoPath::Unreachable { index: max_leg })
}

/// The search's state: what it needs of the world, and the states found so far.
///
/// Its per-state methods are `#[inline(always)]`: at the dev profile's opt-level 1 they
/// were not inlined and the crill-lights search took 3× as long (1.4 s against 0.5 s).
struct Search<'w> {
    world: &'w World,
    /// Lights in the sequence.
    n: usize,
    touch: f64,
    /// The longest move.
    step: f64,
    /// Side of the merging cells.
    q: f64,
    /// Remaining light-to-light gaps after leg `i`.
    rest: Vec<f64>,
    kind: RobotKind,
    diag: Diagonal,
    dirs: [V2; 8],
    codes: u8,
    solid: &'w SegGrid,
    radius: f64,
    nodes: Map,
    open: BinaryHeap<Entry>,
}

impl<'w> Search<'w> {
    fn new(world: &'w World, opts: &Options) -> Self {
        let n = world.lights.len();
        let touch = world.touch_distance();
        let q = if opts.quantum > 0.0 && opts.quantum.is_finite() {
            opts.quantum
        } else {
            0.5
        };
        let mut rest = vec![0.0f64; n + 1];
        for i in (0..n.saturating_sub(1)).rev() {
            let gap =
                ((world.lights[i + 1].pos - world.lights[i].pos).len() - 2.0 * touch).max(0.0);
            rest[i] = rest[i + 1] + gap;
        }
        let derived = world.derived();
        Search {
            world,
            n,
            touch,
            step: max_step(world),
            q,
            rest,
            kind: world.robot.kind,
            diag: world.constants.diagonal,
            dirs: derived.heading_dirs,
            codes: world.robot.kind.motor_codes(),
            solid: &derived.solid,
            radius: world.robot.radius,
            nodes: Map::default(),
            open: BinaryHeap::new(),
        }
    }

    /// The admissible estimate of the ticks still to go from `p` on leg `leg`.
    #[inline(always)]
    fn h(&self, p: V2, leg: usize) -> f64 {
        if leg >= self.n {
            return 0.0;
        }
        (((self.world.lights[leg].pos - p).len() - self.touch).max(0.0) + self.rest[leg])
            / self.step
    }

    /// The merging cell of a state, packed.
    #[inline(always)]
    fn key(&self, p: V2, heading: u8, leg: u8) -> u64 {
        // positions are inside the arena (≥ 0): truncation is floor
        let cx = ((p.x / self.q).max(0.0) as u64).min((1 << 24) - 1);
        let cy = ((p.y / self.q).max(0.0) as u64).min((1 << 24) - 1);
        (cx << 40) | (cy << 16) | ((heading as u64) << 8) | leg as u64
    }

    fn push_start(&mut self, start: V2, heading: u8) {
        let k0 = self.key(start, heading, 0);
        self.nodes.insert(
            k0,
            Node {
                pos: start,
                heading,
                leg: 0,
                g: 0,
                parent: NO_PARENT,
                mv: 0,
                closed: false,
            },
        );
        self.open.push(Entry {
            f: self.h(start, 0),
            g: 0,
            key: k0,
        });
    }

    /// Every full move from the closed state `node` (key `k`): record the better ones.
    #[inline(always)]
    fn expand(&mut self, k: u64, node: &Node) {
        // nothing solid within reach of any move: every translation is free and ends
        // at exactly `pos + m`, as `try_move` would compute
        let reach = self.radius + self.step + 1e-6;
        let open_space = self.solid.nearest_within(node.pos, reach) == f64::INFINITY;
        for code in 0..self.codes {
            let Some((pos, heading)) = self.successor(node, code, open_space) else {
                continue;
            };
            let mut leg = node.leg;
            if let Some(l) = self.world.lights.get(leg as usize)
                && touches(pos, l.pos, self.touch)
            {
                leg += 1;
            }
            let g2 = node.g + 1;
            let k2 = self.key(pos, heading, leg);
            match self.nodes.get(&k2) {
                Some(o) if o.closed || o.g <= g2 => continue,
                _ => {}
            }
            self.nodes.insert(
                k2,
                Node {
                    pos,
                    heading,
                    leg,
                    g: g2,
                    parent: k,
                    mv: code,
                    closed: false,
                },
            );
            self.open.push(Entry {
                f: g2 as f64 + self.h(pos, leg as usize),
                g: g2,
                key: k2,
            });
        }
    }

    /// Where motor command `code` takes the robot from `node` (position, heading), if
    /// the move is full (unblocked).
    #[inline(always)]
    fn successor(&self, node: &Node, code: u8, open_space: bool) -> Option<(V2, u8)> {
        let dir = self.dirs[node.heading as usize & 7];
        match decode(self.kind, code, dir, self.diag) {
            Action::Translate(m) if open_space => Some((node.pos + m, node.heading)),
            Action::Translate(m) => {
                let (p2, t) = try_move(self.world, node.pos, m);
                if t < 1.0 {
                    None
                } else {
                    Some((p2, node.heading))
                }
            }
            Action::Turn(dk) => Some((node.pos, ((node.heading as i8 + dk).rem_euclid(8)) as u8)),
        }
    }
}

fn reconstruct(nodes: &Map, goal: u64, n: usize, expansions: usize) -> OptimalPath {
    let mut moves = Vec::new();
    let mut legs = Vec::new();
    let mut k = goal;
    while let Some(node) = nodes.get(&k) {
        if node.parent == NO_PARENT {
            break;
        }
        moves.push(node.mv);
        legs.push(node.leg);
        k = node.parent;
    }
    moves.reverse();
    legs.reverse();
    let mut light_ticks = Vec::with_capacity(n);
    let mut prev = 0u8;
    for (i, &l) in legs.iter().enumerate() {
        if l != prev {
            light_ticks.push(i as u32 + 1);
            prev = l;
        }
    }
    OptimalPath {
        ticks: moves.len() as u32,
        moves,
        light_ticks,
        expansions,
    }
}
