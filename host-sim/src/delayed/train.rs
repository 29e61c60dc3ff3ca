//! Supervised training of the delayed-response nets on demonstrations, with the
//! firmware's own net types and learning code (no second implementation on the host).
//!
//! # Procedure (thesis 9.3.5)
//! - Every sample is one frame: the net input is built by the firmware's
//!   [`Inputs::net_inputs`] from the frame's readings (so training sees exactly what the
//!   controller will see on the board: `[light…, range…]`, the go-signal channel is
//!   not a net input — the photoreceptors see the flash), the target is the frame's
//!   motor bits as `hi` / `lo` (default 0.9 / 0.1).
//! - Online backprop with momentum, one step in time
//!   ([`firmware::learning::backprop::train_step_momentum`]): the recurrent state is
//!   carried through each sequence and reset (`Net::reset_state`) before the next.
//!   All parameters are trained; no bias (the nets' default); weights start uniform in
//!   `±init_weight` (0.1).
//! - **Phase 1** (per environment): the net is trained on each environment's set
//!   alone, lr 0.3, momentum 0.9, and checked in that environment — the thesis'
//!   sub-task check ("to confirm that the appropriate behaviour had been learned in
//!   response to each distinct stimulus").
//! - **Phase 2** (both sets concatenated, environment A's sequences then B's, every
//!   epoch): lr 0.07, momentum 0.15.
//! - How the phases connect is not in the thesis; [`Phase2Start`] names the readings.
//!   Default [`Phase2Start::Sequential`]: one controller throughout — phase 1 on A,
//!   then on B, then phase 2 on both (the thesis "trained initially" the controllers
//!   per environment and then "initiated" phase 2; its much smaller phase-2 rates fit
//!   fine-tuning a trained net). [`Phase2Start::Fresh`]: one copy per environment in
//!   phase 1, phase 2 from the initial weights; [`Phase2Start::FromPhase1`]: phase 2
//!   from environment A's phase-1 net.
//! - A phase runs `epochs` passes over its set, or stops early once every motor bit of
//!   the set is reproduced (teacher-forced, outputs thresholded at 0.5) and the motor
//!   error is below `stop_error`, checked every `check_every` epochs.
//!
//! # How the error reaches the weights ([`Training`], `--training`; decided)
//! - [`Training::Elman`] is the thesis' reading: online backprop one step in time, the
//!   context (delay lines, input state) treated as an input, one update per frame.
//!   It cannot assign the error at the decision tick to the frames where the stimulus
//!   was seen (docs/DELAYED.md, "Diagnosis"), and measured, it does not learn either
//!   study. It stays the default because the alternative, measured closed-loop, does
//!   not score better either (docs/DELAYED.md).
//! - [`Training::Bptt`]: truncated backprop through time with the
//!   firmware's [`firmware::learning::Bptt`] (history of [`BPTT_WINDOW`] frames): the
//!   frames of a sequence are recorded as they are run, and every
//!   [`TrainConfig::bptt_every`] frames (and at the end of the sequence) the error of
//!   the frames since the last update is propagated back through up to
//!   [`BPTT_WINDOW`] frames and applied with momentum, at the phase's rate. The hybrid
//!   net has no BPTT ([`Trainable::UNROLLS`] is false) and trains one step in time
//!   either way; the report records that.
//! - The decision frame (the first turn command of a demonstration;
//!   [`decision_frames`]) can be weighted ([`TrainConfig::decision_weight`],
//!   `--decision-weight`): its error term is multiplied by the weight. 1 = the
//!   thesis' plain squared error.

use firmware::controllers::delayed::{DelayedNet, HIDDEN, MOTOR, NARX_DELAYS};
use firmware::controllers::{Inputs, SensorShape};
use firmware::learning::backprop::{output_delta, sq_error, train_step_momentum};
use firmware::learning::{Bptt, Momentum, Unroll};
use firmware::nets::{Esrn, Hybrid, Narx, Net, Sdm};

use super::dataset::{Dataset, Layout};

/// One training phase's settings.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Phase {
    /// Learning rate.
    pub lr: f32,
    /// Momentum coefficient.
    pub momentum: f32,
    /// Most passes over the set.
    pub epochs: u32,
}

/// How the phases connect (the thesis does not say; see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Phase2Start {
    /// Phase 1 trains one copy of the initial net per environment; phase 2 starts
    /// again from the initial weights.
    Fresh,
    /// Phase 1 as `Fresh`; phase 2 continues from environment A's phase-1 net.
    FromPhase1,
    /// One net throughout (default): phase 1 on A, then on B, then phase 2 on both
    /// (the phase-1 check in A uses the net as it was after A).
    Sequential,
}

/// How the error reaches the weights (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Training {
    /// Online backprop one step in time, one update per frame (the thesis' reading).
    Elman,
    /// Truncated backprop through time (default).
    Bptt,
}

impl Training {
    /// `elman`, `bptt`.
    pub fn name(self) -> &'static str {
        match self {
            Training::Elman => "elman",
            Training::Bptt => "bptt",
        }
    }

    /// The mode called `s`.
    pub fn from_name(s: &str) -> Option<Training> {
        [Training::Elman, Training::Bptt]
            .into_iter()
            .find(|t| t.name() == s)
    }
}

/// Frames of history [`Training::Bptt`] propagates the error back through (decided:
/// covers the longest study-1 delay, 20, plus the stimulus' last frames and an update
/// interval of [`TrainConfig::bptt_every`] frames).
pub const BPTT_WINDOW: usize = 48;

/// The decision frame's weight of [`TrainConfig::bptt`] (docs/DELAYED.md: the only
/// setting measured to let any net carry the stimulus to the decision frame).
pub const BPTT_DECISION_WEIGHT: f32 = 5.0;

/// The whole training procedure's settings.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrainConfig {
    /// How the error reaches the weights.
    pub training: Training,
    /// [`Training::Bptt`]: update every this many frames (and at the end of each
    /// sequence); 0 = once per sequence (at most every [`BPTT_WINDOW`] frames).
    pub bptt_every: u32,
    /// Weight of the decision frame's error ([`decision_frames`]); 1 = plain.
    pub decision_weight: f32,
    /// Phase 1 (thesis: lr 0.3, momentum 0.9).
    pub phase1: Phase,
    /// Phase 2 (thesis: lr 0.07, momentum 0.15).
    pub phase2: Phase,
    /// Where phase 2 starts.
    pub phase2_start: Phase2Start,
    /// Initial weights uniform in `±init_weight` (thesis 0.1).
    pub init_weight: f32,
    /// Target of a motor bit that is 0.
    pub lo: f32,
    /// Target of a motor bit that is 1.
    pub hi: f32,
    /// Stop a phase early when every bit is right and the mean motor error per frame
    /// (`½‖t − y‖²`) is below this.
    pub stop_error: f32,
    /// Check the early-stop criterion every this many epochs (0 = never stop early).
    pub check_every: u32,
}

impl Default for TrainConfig {
    /// The thesis' rates; 500 / 2500 epochs at most; targets 0.1 / 0.9; early stop
    /// at all bits right and mean error < 0.01, checked every 10 epochs; one step in
    /// time ([`Training::Elman`], the thesis' reading), plain squared error. (Measured,
    /// [`TrainConfig::bptt`] does not score better closed-loop; docs/DELAYED.md.)
    fn default() -> Self {
        TrainConfig {
            training: Training::Elman,
            bptt_every: 16,
            decision_weight: 1.0,
            phase1: Phase {
                lr: 0.3,
                momentum: 0.9,
                epochs: 500,
            },
            phase2: Phase {
                lr: 0.07,
                momentum: 0.15,
                epochs: 2500,
            },
            phase2_start: Phase2Start::Sequential,
            init_weight: 0.1,
            lo: 0.1,
            hi: 0.9,
            stop_error: 0.01,
            check_every: 10,
        }
    }
}

/// A named set of training settings (`--recipe`; docs/DELAYED.md, "Recipes").
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Recipe {
    /// The thesis' settings as printed ([`TrainConfig::default`]); the studies' default.
    Thesis,
    /// The settings under which the enhanced SRN was measured to remember from the
    /// aisle centre ([`TrainConfig::memory`]).
    Memory,
}

impl Recipe {
    /// Every recipe.
    pub const ALL: [Recipe; 2] = [Recipe::Thesis, Recipe::Memory];

    /// `thesis`, `memory`.
    pub fn name(self) -> &'static str {
        match self {
            Recipe::Thesis => "thesis",
            Recipe::Memory => "memory",
        }
    }

    /// The recipe called `s`.
    pub fn from_name(s: &str) -> Option<Recipe> {
        Recipe::ALL.into_iter().find(|r| r.name() == s)
    }

    /// Its settings.
    pub fn config(self) -> TrainConfig {
        match self {
            Recipe::Thesis => TrainConfig::default(),
            Recipe::Memory => TrainConfig::memory(),
        }
    }
}

/// [`TrainConfig::memory`]'s phase-2 learning rate.
pub const MEMORY_LR2: f32 = 0.015;
/// [`TrainConfig::memory`]'s phase-2 momentum (phase 1's, the thesis').
pub const MEMORY_MOMENTUM2: f32 = 0.9;
/// [`TrainConfig::memory`]'s phase-2 epochs.
pub const MEMORY_EPOCHS2: u32 = 8_000;
/// [`TrainConfig::memory`]'s decision-frame weight.
pub const MEMORY_DECISION_WEIGHT: f32 = 10.0;

impl TrainConfig {
    /// The `memory` recipe (docs/DELAYED.md): phase 1 as the thesis; phase 2 from the
    /// initial weights ([`Phase2Start::Fresh`]) at lr [`MEMORY_LR2`] with momentum
    /// [`MEMORY_MOMENTUM2`] for at most [`MEMORY_EPOCHS2`] epochs, the decision frame's
    /// error × [`MEMORY_DECISION_WEIGHT`]; one step in time, weights ±0.1, no bias.
    /// Its effective phase-2 step `lr / (1 − momentum)` = 0.15 is of the thesis' order
    /// (0.07 / 0.85 = 0.08); the momentum averages the one decision frame per sequence
    /// over many epochs instead of letting the straight frames around it win.
    pub fn memory() -> Self {
        let d = TrainConfig::default();
        TrainConfig {
            decision_weight: MEMORY_DECISION_WEIGHT,
            phase2: Phase {
                lr: MEMORY_LR2,
                momentum: MEMORY_MOMENTUM2,
                epochs: MEMORY_EPOCHS2,
            },
            phase2_start: Phase2Start::Fresh,
            ..d
        }
    }

    /// The alternative of docs/DELAYED.md: [`Training::Bptt`] updating every 16
    /// frames, decision frame weighted [`BPTT_DECISION_WEIGHT`], otherwise as the
    /// default (`--training bptt --decision-weight 5`).
    pub fn bptt() -> Self {
        TrainConfig {
            training: Training::Bptt,
            decision_weight: BPTT_DECISION_WEIGHT,
            ..TrainConfig::default()
        }
    }
}

/// One training sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample<const I: usize> {
    /// Net input.
    pub x: [f32; I],
    /// Motor targets.
    pub t: [f32; 2],
    /// The motor bits.
    pub motor: u8,
    /// Whether this is the decision frame ([`decision_frames`]).
    pub decision: bool,
}

/// The decision frame of a sequence of motor codes: the first turn command (left or
/// right; the tick the teacher turned). It is the frame where, in the studies, only
/// memory (and, in study 1, timing) decides the target: its input is the same in both
/// worlds and the same as on the frames before it.
pub fn decision_frames(motors: &[u8]) -> Vec<bool> {
    let first = motors.iter().position(|m| matches!(m & 0b11, 1 | 2));
    (0..motors.len()).map(|k| Some(k) == first).collect()
}

/// Training sequences: one `Vec` of samples per recorded sequence.
pub type Sequences<const I: usize> = Vec<Vec<Sample<I>>>;

/// A dataset that cannot be used for a net of this size.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TrainError {
    /// The robot's sensors do not give the net's number of inputs.
    Inputs {
        /// Net inputs the dataset's robot gives (`light + range + bump`).
        dataset: usize,
        /// The net's.
        net: usize,
    },
    /// The robot does not have 2 motor bits.
    MotorBits(u32),
    /// The two environments' robots differ.
    LayoutsDiffer,
    /// A set has no frames.
    Empty,
}

impl std::fmt::Display for TrainError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TrainError::Inputs { dataset, net } => write!(
                f,
                "the dataset's robot gives {dataset} net inputs, the net has {net}"
            ),
            TrainError::MotorBits(b) => {
                write!(f, "the delayed nets drive 2 motor bits, the robot has {b}")
            }
            TrainError::LayoutsDiffer => write!(f, "the two training sets' robots differ"),
            TrainError::Empty => write!(f, "a training set has no frames"),
        }
    }
}

impl std::error::Error for TrainError {}

/// The firmware's sensor shape of a dataset layout.
pub fn shape_of(layout: &Layout) -> SensorShape {
    let c = |n: usize| u8::try_from(n).unwrap_or(u8::MAX);
    SensorShape {
        bump: c(layout.bump.len()),
        range: c(layout.range.len()),
        light: c(layout.light.len()),
        extra: c(layout.extra),
    }
}

/// Net inputs the robot of `layout` gives a delayed net: light + range + bump (the
/// extra channels are not inputs).
pub fn net_inputs_of(layout: &Layout) -> usize {
    layout.light.len() + layout.range.len() + layout.bump.len()
}

/// Turns a dataset into training sequences for an `I`-input net.
///
/// # Errors
/// [`TrainError`] if the robot does not fit the net.
pub fn samples<const I: usize>(ds: &Dataset, lo: f32, hi: f32) -> Result<Sequences<I>, TrainError> {
    let layout = &ds.header.robot;
    let n = net_inputs_of(layout);
    if n != I {
        return Err(TrainError::Inputs { dataset: n, net: I });
    }
    if layout.motor_bits() != 2 {
        return Err(TrainError::MotorBits(layout.motor_bits()));
    }
    let shape = shape_of(layout);
    let mut out = Vec::with_capacity(ds.sequences.len());
    for s in &ds.sequences {
        let mut seq = Vec::with_capacity(s.frames.len());
        let motors: Vec<u8> = s.frames.iter().map(|f| f.motor).collect();
        let decision = decision_frames(&motors);
        for (f, dec) in s.frames.iter().zip(decision) {
            let r = &f.readings;
            // The dataset's frames were checked against its layout on load / record.
            let (inputs, _) = Inputs::new(shape, &r.bump, &r.range, &r.light, &r.extra)
                .map_err(|_| TrainError::LayoutsDiffer)?;
            let bit = |k: u8| if f.motor >> k & 1 == 1 { hi } else { lo };
            seq.push(Sample {
                x: inputs.net_inputs::<I>(),
                t: [bit(0), bit(1)],
                motor: f.motor & 0b11,
                decision: dec,
            });
        }
        out.push(seq);
    }
    Ok(out)
}

/// Error figures over a set.
#[derive(Clone, Copy, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct SetStats {
    /// Frames.
    pub frames: usize,
    /// Mean `½‖t − y‖²` of the motor outputs per frame.
    pub mean_error: f32,
    /// Frames whose thresholded motor bits differ from the target.
    pub wrong_frames: usize,
}

/// Motor bits of outputs `y` (bit k = `y_k > 0.5`).
#[inline]
pub fn bits_of(y: &[f32; 2]) -> u8 {
    u8::from(y[0] > 0.5) | (u8::from(y[1] > 0.5) << 1)
}

/// The error term of sample `s` for outputs `y` under `cfg` (decision frames
/// weighted).
fn delta_of<const I: usize, N: DelayedNet<I>>(
    y: &[f32; MOTOR],
    s: &Sample<I>,
    cfg: &TrainConfig,
) -> [f32; MOTOR] {
    let mut d = output_delta::<I, MOTOR, N>(y, &s.t);
    if s.decision && cfg.decision_weight != 1.0 {
        d.iter_mut().for_each(|v| *v *= cfg.decision_weight);
    }
    d
}

/// One pass of training over `set` (state reset before every sequence), as `cfg`
/// says ([`Training`]; nets without BPTT train one step in time).
pub fn train_epoch<const I: usize, N: Trainable<I>>(
    net: &mut N,
    m: &mut Momentum<<N as Net<I, MOTOR>>::Params>,
    set: &[&[Sample<I>]],
    lr: f32,
    cfg: &TrainConfig,
) -> SetStats {
    if cfg.training == Training::Bptt && N::UNROLLS {
        N::bptt_epoch(net, m, set, lr, cfg)
    } else {
        elman_epoch(net, m, set, lr, cfg)
    }
}

/// Running totals of an epoch.
#[derive(Default)]
struct Tally {
    st: SetStats,
    err: f64,
}

impl Tally {
    fn add<const I: usize>(&mut self, y: &[f32; MOTOR], s: &Sample<I>) {
        self.err += f64::from(sq_error(y, &s.t));
        self.st.frames += 1;
        if bits_of(y) != s.motor {
            self.st.wrong_frames += 1;
        }
    }

    fn done(mut self) -> SetStats {
        self.st.mean_error = (self.err / self.st.frames.max(1) as f64) as f32;
        self.st
    }
}

/// One pass of [`Training::Elman`]: online backprop one step in time, momentum.
pub fn elman_epoch<const I: usize, N: DelayedNet<I>>(
    net: &mut N,
    m: &mut Momentum<<N as Net<I, MOTOR>>::Params>,
    set: &[&[Sample<I>]],
    lr: f32,
    cfg: &TrainConfig,
) -> SetStats {
    let mut tally = Tally::default();
    for seq in set {
        net.reset_state();
        for s in seq.iter() {
            let y = if s.decision && cfg.decision_weight != 1.0 {
                let y = net.forward(&s.x);
                let d = delta_of::<I, N>(&y, s, cfg);
                m.step(net, &d, lr);
                y
            } else {
                train_step_momentum(net, m, &s.x, &s.t, lr).0
            };
            tally.add(&y, s);
        }
    }
    tally.done()
}

/// One pass of [`Training::Bptt`] (module docs): the history is cleared with the net's
/// state before every sequence.
pub fn bptt_epoch<const I: usize, N: DelayedNet<I> + Unroll<I, MOTOR>>(
    net: &mut N,
    m: &mut Momentum<<N as Net<I, MOTOR>>::Params>,
    set: &[&[Sample<I>]],
    lr: f32,
    cfg: &TrainConfig,
) -> SetStats {
    let mut tally = Tally::default();
    let mut b: Box<Bptt<N, I, MOTOR, BPTT_WINDOW>> = Box::default();
    let every = cfg.bptt_every as usize;
    for seq in set {
        net.reset_state();
        b.clear();
        let mut since = 0usize;
        for (k, s) in seq.iter().enumerate() {
            let y = net.forward(&s.x);
            b.push(net, Some(delta_of::<I, N>(&y, s, cfg)));
            tally.add(&y, s);
            since += 1;
            if since == every || since == BPTT_WINDOW || k + 1 == seq.len() {
                b.apply(net, m, lr);
                since = 0;
            }
        }
    }
    tally.done()
}

/// A delayed net the trainer can train: BPTT where the firmware has it.
pub trait Trainable<const I: usize>: DelayedNet<I> {
    /// Whether [`Training::Bptt`] applies (false: trained one step in time always).
    const UNROLLS: bool;

    /// One [`Training::Bptt`] epoch ([`bptt_epoch`]; [`elman_epoch`] without BPTT).
    fn bptt_epoch(
        net: &mut Self,
        m: &mut Momentum<<Self as Net<I, MOTOR>>::Params>,
        set: &[&[Sample<I>]],
        lr: f32,
        cfg: &TrainConfig,
    ) -> SetStats;
}

macro_rules! unrolling {
    ($($ty:ty => [$($c:tt)*]),* $(,)?) => {$(
        impl<$($c)*> Trainable<I> for $ty {
            const UNROLLS: bool = true;
            fn bptt_epoch(
                net: &mut Self,
                m: &mut Momentum<<Self as Net<I, MOTOR>>::Params>,
                set: &[&[Sample<I>]],
                lr: f32,
                cfg: &TrainConfig,
            ) -> SetStats {
                bptt_epoch(net, m, set, lr, cfg)
            }
        }
    )*};
}

unrolling!(
    Esrn<I, H, MOTOR, P> => [const I: usize, const H: usize, const P: usize],
    Narx<I, NARX_DELAYS, HIDDEN, MOTOR> => [const I: usize],
    Sdm<I, MOTOR> => [const I: usize],
);

/// The hybrid net has no BPTT in the firmware: one step in time.
impl<const I: usize> Trainable<I> for Hybrid<I, HIDDEN, MOTOR> {
    const UNROLLS: bool = false;
    fn bptt_epoch(
        net: &mut Self,
        m: &mut Momentum<<Self as Net<I, MOTOR>>::Params>,
        set: &[&[Sample<I>]],
        lr: f32,
        cfg: &TrainConfig,
    ) -> SetStats {
        elman_epoch(net, m, set, lr, cfg)
    }
}

/// Teacher-forced evaluation over `set` (no learning; the net's state is reset before
/// every sequence and left as the last sequence ended).
pub fn evaluate<const I: usize, N: DelayedNet<I>>(net: &mut N, set: &[&[Sample<I>]]) -> SetStats {
    let mut st = SetStats::default();
    let mut err = 0.0f64;
    for seq in set {
        net.reset_state();
        for s in seq.iter() {
            let y = net.forward(&s.x);
            err += f64::from(sq_error(&y, &s.t));
            st.frames += 1;
            if bits_of(&y) != s.motor {
                st.wrong_frames += 1;
            }
        }
    }
    st.mean_error = (err / st.frames.max(1) as f64) as f32;
    st
}

/// What one phase did.
#[derive(Clone, Copy, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct PhaseReport {
    /// Epochs run.
    pub epochs: u32,
    /// Whether it stopped early (criterion met).
    pub converged: bool,
    /// Teacher-forced figures at the end.
    pub end: SetStats,
    /// Updates refused by the non-finite guard.
    pub skipped: u32,
}

/// Runs one phase on `net`.
pub fn run_phase<const I: usize, N: Trainable<I>>(
    net: &mut N,
    set: &[&[Sample<I>]],
    phase: &Phase,
    cfg: &TrainConfig,
) -> PhaseReport {
    let mut m: Momentum<<N as Net<I, MOTOR>>::Params> = Momentum::new(phase.momentum);
    let mut rep = PhaseReport::default();
    for e in 0..phase.epochs {
        train_epoch(net, &mut m, set, phase.lr, cfg);
        rep.epochs = e + 1;
        if cfg.check_every > 0 && (e + 1) % cfg.check_every == 0 {
            let st = evaluate(net, set);
            if st.wrong_frames == 0 && st.mean_error < cfg.stop_error {
                rep.converged = true;
                break;
            }
        }
    }
    rep.end = evaluate(net, set);
    net.reset_state();
    rep.skipped = m.skipped();
    rep
}

/// The nets the procedure produces.
#[derive(Clone, Debug)]
pub struct Trained<N> {
    /// Phase-1 nets, one per environment (A, B).
    pub phase1: [N; 2],
    /// The phase-2 net (trained on both sets).
    pub phase2: N,
    /// What phase 1 did per environment.
    pub phase1_report: [PhaseReport; 2],
    /// What phase 2 did.
    pub phase2_report: PhaseReport,
}

/// The whole procedure (module docs) from the initial net `init` on the training sets of
/// environments A and B.
///
/// # Errors
/// [`TrainError::Empty`] if a set has no frames.
pub fn train<const I: usize, N: Trainable<I>>(
    init: &N,
    a: &Sequences<I>,
    b: &Sequences<I>,
    cfg: &TrainConfig,
) -> Result<Trained<N>, TrainError> {
    if a.iter().all(Vec::is_empty) || b.iter().all(Vec::is_empty) {
        return Err(TrainError::Empty);
    }
    let sa: Vec<&[Sample<I>]> = a.iter().map(Vec::as_slice).collect();
    let sb: Vec<&[Sample<I>]> = b.iter().map(Vec::as_slice).collect();
    let mut na = init.clone();
    let ra = run_phase(&mut na, &sa, &cfg.phase1, cfg);
    // Sequential: the same net goes on to environment B.
    let mut nb = match cfg.phase2_start {
        Phase2Start::Sequential => na.clone(),
        _ => init.clone(),
    };
    let rb = run_phase(&mut nb, &sb, &cfg.phase1, cfg);
    let mut n2 = match cfg.phase2_start {
        Phase2Start::Fresh => init.clone(),
        Phase2Start::FromPhase1 => na.clone(),
        Phase2Start::Sequential => nb.clone(),
    };
    let both: Vec<&[Sample<I>]> = sa.iter().chain(sb.iter()).copied().collect();
    let r2 = run_phase(&mut n2, &both, &cfg.phase2, cfg);
    Ok(Trained {
        phase1: [na, nb],
        phase2: n2,
        phase1_report: [ra, rb],
        phase2_report: r2,
    })
}
