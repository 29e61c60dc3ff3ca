//! The simulated world: continuous 2-D geometry, the three robot kinds and their motor
//! schemes, bump / range / light sensors, lights (sequence, go-signal), world files, the
//! simulator ([`Sim`]) and the reference optimum.
//!
//! - [`World`] is an immutable, validated world description (cheap to clone: it is an
//!   `Arc`). Load it from a file ([`World::load`]), from text ([`World::parse`]) or by
//!   name ([`World::builtin`], [`builtin_names`]). The file format is documented in
//!   `docs/WORLD-FORMAT.md`.
//! - [`Sim`] is one run in a world: [`Sim::sense`] gives the normalised readings,
//!   [`Sim::step`] applies motor bits. It is `Clone` (a snapshot) and exposes its whole
//!   state as a serialisable [`SimState`]. Same world + seed ⇒ same run, bit for bit.
//! - [`World::optimal_ticks`] is the shortest tick count through the lights in order
//!   under the robot's own motion model ([`optimum`]).
//!
//! Validation happens once, in [`World::parse`] / [`World::from_desc`]; after it, nothing
//! in the simulator panics on any motor input.

pub mod builtin;
pub mod cli;
pub mod format;
pub mod geometry;
pub mod lights;
pub mod models;
pub mod optimum;
pub mod robot;
pub mod sensors;
pub mod sim;
pub mod trace;

use std::ops::Deref;
use std::path::Path;
use std::sync::{Arc, OnceLock};

pub use builtin::{builtin_description, builtin_names};
pub use format::{WorldError, WorldFileError};
pub use geometry::{Seg, V2};
pub use lights::{GoSignal, Light, Task};
pub use models::{BankModel, BumpModel, Fault, FaultMode, SensorModels};
pub use optimum::{NoPath, OptimalPath};
pub use robot::{Diagonal, RobotKind};
pub use sensors::{Beam, Readings, SensorKind, SensorSpec};
pub use sim::{PoseError, RestoreError, Sim, SimState, StepOutcome};
pub use trace::{Trace, TraceError, TracePoint};

use geometry::{Aabb, SegGrid, point_in_polygon, unit_deg};

/// Most bump sensors a robot may have (the protocol's capacity).
pub const MAX_BUMP: usize = protocol::MAX_BUMP;
/// Most range finders a robot may have (the protocol's capacity).
pub const MAX_RANGE: usize = protocol::MAX_RANGE;
/// Most light sensors a robot may have (the protocol's capacity).
pub const MAX_LIGHT: usize = protocol::MAX_LIGHT;
/// Most extra channels (the protocol's capacity); channel 0 is the go-signal.
pub const MAX_EXTRA: usize = protocol::MAX_EXTRA;
/// Most lights a world may have (the light on/off state is a 64-bit mask).
pub const MAX_LIGHTS: usize = 64;

// sensor on/off switches are 16-bit masks per kind
const _: () = assert!(MAX_BUMP <= 16 && MAX_RANGE <= 16 && MAX_LIGHT <= 16);

/// What a world object is sensed by / blocks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct Flags {
    /// Solid: blocks the robot and is detected by bump sensors (`b`).
    pub bump: bool,
    /// Opaque to range-finder beams (`r`).
    pub range: bool,
    /// Opaque to light: occludes lights from light sensors (`l`).
    pub light: bool,
}

impl Flags {
    /// Bump + range: walls and the building.
    pub const WALL: Flags = Flags {
        bump: true,
        range: true,
        light: false,
    };
    /// Bump only: low obstacles that range beams pass over.
    pub const LOW: Flags = Flags {
        bump: true,
        range: false,
        light: false,
    };

    /// The world-file spelling (`b`, `r`, `l` letters, e.g. `br`).
    pub fn letters(self) -> String {
        let mut s = String::new();
        if self.bump {
            s.push('b');
        }
        if self.range {
            s.push('r');
        }
        if self.light {
            s.push('l');
        }
        s
    }
}

/// The shape of a world object.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Shape {
    /// A thin wall (zero thickness) from `a` to `b`.
    Wall {
        /// First end.
        a: V2,
        /// Second end.
        b: V2,
    },
    /// A closed simple polygon (its interior is solid when it has the bump flag).
    Polygon(Vec<V2>),
    /// An axis-aligned rectangle (a low obstacle by default).
    Rect {
        /// Lower-left corner.
        min: V2,
        /// Upper-right corner.
        max: V2,
    },
}

/// One object of the world.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Object {
    /// Its shape.
    pub shape: Shape,
    /// What it blocks / is sensed by.
    pub flags: Flags,
    /// The world-file line it came from (0 if built in code or implicit).
    pub line: usize,
}

impl Object {
    /// Its edges as segments.
    pub fn edges(&self) -> Vec<Seg> {
        match &self.shape {
            Shape::Wall { a, b } => vec![Seg::new(*a, *b)],
            Shape::Polygon(pts) => (0..pts.len())
                .map(|i| Seg::new(pts[i], pts[(i + 1) % pts.len()]))
                .collect(),
            Shape::Rect { min, max } => {
                let c = rect_corners(*min, *max);
                (0..4).map(|i| Seg::new(c[i], c[(i + 1) % 4])).collect()
            }
        }
    }

    /// Its outline as a closed polygon (`None` for a wall).
    pub fn outline(&self) -> Option<Vec<V2>> {
        match &self.shape {
            Shape::Wall { .. } => None,
            Shape::Polygon(p) => Some(p.clone()),
            Shape::Rect { min, max } => Some(rect_corners(*min, *max).to_vec()),
        }
    }

    /// Whether `p` is strictly inside its interior (always false for a wall).
    pub fn contains(&self, p: V2) -> bool {
        match &self.shape {
            Shape::Wall { .. } => false,
            Shape::Polygon(pts) => point_in_polygon(p, pts),
            Shape::Rect { min, max } => p.x > min.x && p.x < max.x && p.y > min.y && p.y < max.y,
        }
    }
}

fn rect_corners(min: V2, max: V2) -> [V2; 4] {
    [min, V2::new(max.x, min.y), max, V2::new(min.x, max.y)]
}

/// A robot pose. `heading_deg` is counter-clockwise from east (90 = north); for the
/// absolute robot it is always 90 (its sensor frame is fixed to north).
#[derive(Clone, Copy, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Pose {
    /// East coordinate of the centre.
    pub x: f64,
    /// North coordinate of the centre.
    pub y: f64,
    /// Heading in degrees, counter-clockwise from east.
    pub heading_deg: f64,
}

impl Pose {
    /// The centre as a vector.
    pub fn pos(&self) -> V2 {
        V2::new(self.x, self.y)
    }
}

/// The robot: kind, size, start pose and sensors.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RobotSpec {
    /// Motor scheme.
    pub kind: RobotKind,
    /// Radius of the (circular) body.
    pub radius: f64,
    /// Start pose.
    pub start: Pose,
    /// Sensors in file order; each kind's readings are in this order.
    pub sensors: Vec<SensorSpec>,
}

impl RobotSpec {
    /// The sensors of one kind, in reading order.
    pub fn sensors_of(&self, kind: SensorKind) -> impl Iterator<Item = &SensorSpec> {
        self.sensors.iter().filter(move |s| s.kind == kind)
    }
    /// How many sensors of one kind.
    pub fn count(&self, kind: SensorKind) -> usize {
        self.sensors_of(kind).count()
    }
}

/// Numeric constants of a world.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Constants {
    /// Range finders see this far beyond the robot's periphery; reading = distance /
    /// `range_max`, 1 = nothing within range.
    pub range_max: f64,
    /// Light intensity constant: a light at distance `d` from a sensor gives `K / d²`.
    pub light_k: f64,
    /// Intensity that saturates a light sensor; reading = `min(ΣK/d², clamp) / clamp`.
    pub light_clamp: f64,
    /// Radius of a light (for touching and drawing).
    pub light_radius: f64,
    /// Contact distance: bump sensors fire and lights are touched within this gap.
    pub contact: f64,
    /// Length of a diagonal absolute move.
    pub diagonal: Diagonal,
}

impl Default for Constants {
    fn default() -> Self {
        Constants {
            range_max: 50.0,
            light_k: 100.0,
            light_clamp: 1.0,
            light_radius: 3.0,
            contact: 0.25,
            diagonal: Diagonal::Unit,
        }
    }
}

/// A parsed world description (what a world file says), before derived data is built.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WorldDesc {
    /// Short name (`name`).
    pub name: String,
    /// One-line description (`description`).
    pub description: String,
    /// Where it came from (file path or `builtin:NAME`).
    pub origin: String,
    /// Arena width and height; the arena `[0, W] × [0, H]` is always walled (bump + range).
    pub size: V2,
    /// Objects in file order (the implicit enclosure is not listed).
    pub objects: Vec<Object>,
    /// Lights sorted by order (light `i` of the sequence is `lights[i]`).
    pub lights: Vec<Light>,
    /// The robot.
    pub robot: RobotSpec,
    /// Constants.
    pub constants: Constants,
    /// Light sequence or open (static) lights.
    pub task: Task,
    /// The go-signal channel, if the world has one.
    pub go_signal: Option<GoSignal>,
    /// The sensor models (Gaussian noise, quantisation, miscalibration, drift,
    /// ambient light, faults, bump errors); all off by default.
    #[serde(default)]
    pub sensor_models: SensorModels,
    /// A world-level tick budget after which a run is done (`None` = no limit).
    pub max_ticks: Option<u64>,
    /// The line of each single-use keyword (`size`, `start`, `radius`, …) in the file,
    /// for messages; empty for a description built in code.
    pub keyword_lines: std::collections::BTreeMap<String, usize>,
}

impl WorldDesc {
    /// The four enclosure walls of the arena.
    pub fn enclosure(&self) -> [Seg; 4] {
        let (w, h) = (self.size.x, self.size.y);
        let c = [
            V2::new(0.0, 0.0),
            V2::new(w, 0.0),
            V2::new(w, h),
            V2::new(0.0, h),
        ];
        [
            Seg::new(c[0], c[1]),
            Seg::new(c[1], c[2]),
            Seg::new(c[2], c[3]),
            Seg::new(c[3], c[0]),
        ]
    }

    /// Distance from the robot centre to a light's centre at which it touches it.
    pub fn touch_distance(&self) -> f64 {
        self.robot.radius + self.constants.light_radius + self.constants.contact
    }

    /// Whether `p` is inside the interior of any solid (bump) object.
    pub fn inside_solid(&self, p: V2) -> Option<&Object> {
        self.objects.iter().find(|o| o.flags.bump && o.contains(p))
    }
}

/// Derived, precomputed data for fast sensing and stepping.
#[derive(Debug)]
pub(crate) struct Derived {
    pub solid: SegGrid,
    pub range: SegGrid,
    pub opaque: SegGrid,
    /// Unit vectors of the 8 headings `h0 + 45°·k`.
    pub heading_dirs: [V2; 8],
    /// `actions[k][bits]`: what motor bits `bits` (0..8; the schemes read at most 3)
    /// do at heading `k`, as [`robot::decode`] says (decoded once here, not per step).
    pub actions: [[robot::Action; 8]; 8],
    /// Per sensor (file order): its direction for each of the 8 headings.
    pub sensor_dirs: Vec<[V2; 8]>,
    /// Per sensor: the component-wise inverse of each direction (for ray casts).
    pub sensor_inv: Vec<[V2; 8]>,
    /// `1 / range_max`, `1 / light_clamp`.
    pub inv_range_max: f64,
    pub inv_clamp: f64,
    /// Indices into `robot.sensors` of each kind, in reading order.
    pub bump_idx: Vec<usize>,
    pub range_idx: Vec<usize>,
    pub light_idx: Vec<usize>,
    /// `cos(half width)` of each bump sensor (reading order).
    pub bump_cos: Vec<f64>,
}

struct Inner {
    desc: WorldDesc,
    derived: Derived,
    optimum: OnceLock<Result<OptimalPath, optimum::NoPath>>,
}

/// An immutable, validated world. Cheap to clone (shared). Dereferences to its
/// [`WorldDesc`].
#[derive(Clone)]
pub struct World(Arc<Inner>);

impl std::fmt::Debug for World {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("World")
            .field("name", &self.0.desc.name)
            .field("origin", &self.0.desc.origin)
            .finish_non_exhaustive()
    }
}

impl Deref for World {
    type Target = WorldDesc;
    fn deref(&self) -> &WorldDesc {
        &self.0.desc
    }
}

impl World {
    /// Parse and validate a world file's text. `origin_name` names it in messages and
    /// is the default `name`. Every problem found is reported, each with line and field.
    pub fn parse(text: &str, origin_name: &str) -> Result<World, Vec<WorldError>> {
        let desc = format::parse_and_validate(text, origin_name)?;
        World::from_desc(desc)
    }

    /// Read and validate a world file.
    pub fn load(path: impl AsRef<Path>) -> Result<World, WorldFileError> {
        let path = path.as_ref();
        let cap = crate::limits::MAX_WORLD_FILE_BYTES;
        let text = crate::limits::read_capped(path, cap, "world file").map_err(|message| {
            WorldFileError::Io {
                path: path.to_path_buf(),
                message,
            }
        })?;
        let origin = path.display().to_string();
        World::parse(&text, &origin).map_err(|errors| WorldFileError::Invalid { origin, errors })
    }

    /// A built-in world by name (see [`builtin_names`]).
    pub fn builtin(name: &str) -> Option<World> {
        let text = builtin::text(name)?;
        World::parse(text, &format!("builtin:{name}")).ok()
    }

    /// A built-in name, or else a path to a world file.
    pub fn resolve(name_or_path: &str) -> Result<World, WorldFileError> {
        if let Some(text) = builtin::text(name_or_path) {
            let origin = format!("builtin:{name_or_path}");
            return World::parse(text, &origin)
                .map_err(|errors| WorldFileError::Invalid { origin, errors });
        }
        let p = Path::new(name_or_path);
        if !p.exists() {
            return Err(WorldFileError::Io {
                path: p.to_path_buf(),
                message: format!(
                    "no such file, and not a built-in world (built-ins: {})",
                    builtin_names().join(", ")
                ),
            });
        }
        World::load(p)
    }

    /// Validate a description built in code and precompute what the simulator needs.
    pub fn from_desc(mut desc: WorldDesc) -> Result<World, Vec<WorldError>> {
        format::normalise(&mut desc);
        let errors = format::validate(&desc);
        if !errors.is_empty() {
            return Err(errors);
        }
        let derived = derive(&desc);
        Ok(World(Arc::new(Inner {
            desc,
            derived,
            optimum: OnceLock::new(),
        })))
    }

    /// The same world with another start pose (validated like a file's `start`).
    pub fn with_start(&self, start: Pose) -> Result<World, Vec<WorldError>> {
        let mut d = self.0.desc.clone();
        d.robot.start = start;
        World::from_desc(d)
    }

    /// The same world with other sensor models (validated like a file's model lines:
    /// e.g. a fault naming a sensor the robot does not have is refused). The study's
    /// way to make a noisy copy of any world, e.g. with [`SensorModels::board`].
    pub fn with_sensor_models(&self, models: SensorModels) -> Result<World, Vec<WorldError>> {
        let mut d = self.0.desc.clone();
        d.sensor_models = models;
        World::from_desc(d)
    }

    /// The sensor models.
    pub fn sensor_models(&self) -> &SensorModels {
        &self.0.desc.sensor_models
    }

    /// The description.
    pub fn desc(&self) -> &WorldDesc {
        &self.0.desc
    }

    /// A hash of what the world is, not where it came from: the description (as
    /// JSON) without its origin, name, description text and line numbers, hashed with
    /// 128-bit FNV-1a; written `fnv1a128:` + 32 hex digits. The same world file given
    /// by any path, with other comments or layout, has the same hash; any change to
    /// what is simulated gives another (reports' `world_hash`).
    pub fn content_hash(&self) -> String {
        fn strip(v: &mut serde_json::Value) {
            match v {
                serde_json::Value::Object(m) => {
                    for k in ["origin", "name", "description", "keyword_lines", "line"] {
                        m.remove(k);
                    }
                    m.values_mut().for_each(strip);
                }
                serde_json::Value::Array(a) => a.iter_mut().for_each(strip),
                _ => {}
            }
        }
        let mut v = serde_json::to_value(&self.0.desc).unwrap_or_default();
        strip(&mut v);
        let text = v.to_string();
        let mut h: u128 = 0x6c62_272e_07bb_0142_62b8_2175_6295_c58d;
        for b in text.bytes() {
            h ^= u128::from(b);
            h = h.wrapping_mul(0x0000_0000_0100_0000_0000_0000_0000_013b);
        }
        format!("fnv1a128:{h:032x}")
    }

    pub(crate) fn derived(&self) -> &Derived {
        &self.0.derived
    }

    /// Number of lights.
    pub fn light_count(&self) -> usize {
        self.0.desc.lights.len()
    }

    /// The reference optimum (computed on first use, then cached): the shortest path in
    /// ticks through the lights in order under the robot's motion model. `None` for an
    /// open-lights world or when some light cannot be reached.
    pub fn optimal_path(&self) -> Option<&OptimalPath> {
        self.optimum().ok()
    }

    /// [`World::optimal_path`], or why there is none.
    pub fn optimum(&self) -> Result<&OptimalPath, optimum::NoPath> {
        self.0
            .optimum
            .get_or_init(|| optimum::solve(self, &optimum::Options::default()))
            .as_ref()
            .map_err(|e| *e)
    }

    /// The reference optimum from another pose, light 1 lit (not cached; see
    /// [`optimum::solve_from`]): the optimum of a lap that starts where the previous
    /// one ended.
    pub fn optimum_from(&self, start: Pose) -> Result<OptimalPath, optimum::NoPath> {
        optimum::solve_from(self, start, &optimum::Options::default())
    }

    /// [`World::optimal_path`]'s tick count.
    pub fn optimal_ticks(&self) -> Option<u32> {
        self.optimal_path().map(|p| p.ticks)
    }

    /// Lower bound in ticks through the lights in order from straight-line distances
    /// (ignores every obstacle): what no path can beat.
    pub fn straight_line_bound(&self) -> f64 {
        optimum::straight_line_bound(self)
    }
}

fn derive(desc: &WorldDesc) -> Derived {
    let bounds = Aabb {
        min: V2::new(0.0, 0.0),
        max: desc.size,
    };
    let mut solid = Vec::new();
    let mut range = Vec::new();
    let mut opaque = Vec::new();
    for s in desc.enclosure() {
        solid.push(s);
        range.push(s);
    }
    for o in &desc.objects {
        let e = o.edges();
        if o.flags.bump {
            solid.extend_from_slice(&e);
        }
        if o.flags.range {
            range.extend_from_slice(&e);
        }
        if o.flags.light {
            opaque.extend_from_slice(&e);
        }
    }
    let r = desc.robot.radius;
    // cells a few robot diameters wide: a step's query box spans 1–4 cells
    let cell = (4.0 * r + 2.0).max(4.0);
    let h0 = desc.robot.start.heading_deg;
    let mut heading_dirs = [V2::default(); 8];
    for (k, d) in heading_dirs.iter_mut().enumerate() {
        *d = unit_deg(h0 + 45.0 * k as f64);
    }
    let actions = heading_dirs.map(|dir| {
        let mut a = [robot::Action::Turn(0); 8];
        for (bits, act) in (0u8..).zip(a.iter_mut()) {
            *act = robot::decode(desc.robot.kind, bits, dir, desc.constants.diagonal);
        }
        a
    });
    let sensor_dirs: Vec<[V2; 8]> = desc
        .robot
        .sensors
        .iter()
        .map(|s| {
            let mut a = [V2::default(); 8];
            for (k, d) in a.iter_mut().enumerate() {
                *d = unit_deg(h0 + 45.0 * k as f64 + s.angle_deg);
            }
            a
        })
        .collect();
    let sensor_inv = sensor_dirs
        .iter()
        .map(|a: &[V2; 8]| a.map(geometry::inverse_dir))
        .collect();
    let idx = |k: SensorKind| -> Vec<usize> {
        desc.robot
            .sensors
            .iter()
            .enumerate()
            .filter(|(_, s)| s.kind == k)
            .map(|(i, _)| i)
            .collect()
    };
    let bump_idx = idx(SensorKind::Bump);
    let bump_cos = bump_idx
        .iter()
        .map(|&i| desc.robot.sensors[i].half_width_deg.to_radians().cos())
        .collect();
    Derived {
        solid: SegGrid::build(&solid, bounds, cell),
        range: SegGrid::build(&range, bounds, cell.max(desc.constants.range_max * 0.5)),
        opaque: SegGrid::build(&opaque, bounds, cell),
        heading_dirs,
        actions,
        sensor_dirs,
        sensor_inv,
        inv_range_max: 1.0 / desc.constants.range_max,
        inv_clamp: 1.0 / desc.constants.light_clamp,
        bump_idx,
        range_idx: idx(SensorKind::Range),
        light_idx: idx(SensorKind::Light),
        bump_cos,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decoded_actions_are_what_decode_says_for_every_byte() {
        for name in builtin_names() {
            let w = World::builtin(name).expect("built-in world");
            let d = w.derived();
            for diagonal in [Diagonal::Unit, Diagonal::Pixel] {
                let mut desc = w.desc().clone();
                desc.constants.diagonal = diagonal;
                let w = World::from_desc(desc).expect("valid");
                let d2 = w.derived();
                for (k, dir) in d2.heading_dirs.iter().enumerate() {
                    for bits in 0..=u8::MAX {
                        let want = robot::decode(w.robot.kind, bits, *dir, diagonal);
                        assert_eq!(
                            d2.actions[k][usize::from(bits & 7)],
                            want,
                            "{name} {k} {bits}"
                        );
                    }
                }
            }
            assert_eq!(d.heading_dirs.len(), d.actions.len());
        }
    }
}
