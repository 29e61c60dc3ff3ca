//! The schema text and its hash.

/// Every message, field and type of the wire format, in wire order, one type per line.
///
/// [`SCHEMA_ID`] is its FNV-1a-32 hash; both sides exchange it in the handshake.
/// A test (`tests/schema.rs`) derives this text from the Rust types through serde and
/// fails if any line differs, so a change of any type must change this text (and with it
/// `SCHEMA_ID`, which `tests/golden.rs` pins).
///
/// Line format: `Name = struct { field: Type, … }` or
/// `Name = enum { index Variant, index Variant(Type), index Variant { field: Type } }`;
/// `Vec<T, N>` is a list of at most `N` elements, `Option<T>` an optional value.
///
/// Why the text is written here and checked, not derived: the derive of the
/// `postcard-schema` crate (the one well-kept candidate) describes `heapless::Vec<T, N>`
/// as `Seq(T)` named `"heapless::Vec<T, N>"` — the capacity `N` is not in its schema
/// (its `heapless-v0_9` impl, read in the postcard repository), while the capacities are part of this wire
/// contract (a longer list is refused at decode). A schema and hash derived with it
/// would therefore not notice a capacity change, and could not reproduce this text, so
/// `SCHEMA_ID` (pinned by `tests/golden.rs`) would change. The worst-case sizes, which
/// do depend on `N`, are derived (postcard's `MaxSize`, `size.rs`).
pub const SCHEMA: &str = concat!(
    "crill-protocol schema\n",
    "Message = enum { 0 Hello(Hello), 1 HelloAck(HelloAck), 2 Sensor(SensorFrame), ",
    "3 Motor(MotorCommand), 4 StateRead { index: u16 }, 5 StateChunk(StateChunk), ",
    "6 StateAck { index: u16, total: u16 }, 7 Reset { seed: u64 }, 8 Shutdown, ",
    "9 Fault(Fault) }\n",
    "Hello = struct { version: u16, schema: u32, run_id: u64, controller: ControllerKind, ",
    "config: ControllerConfig, seed: u64 }\n",
    "HelloAck = struct { version: u16, schema: u32, controller: ControllerKind, ",
    "state_words: u32, state_chunks: u16 }\n",
    "ControllerKind = enum { 0 CrillMlp, 1 CrillSrn, 2 CrillSlpFb, 3 CrillSlp, ",
    "4 CrillModal, 5 Me, 6 MergeV1, 7 MergeV2, 8 Meeden, 9 DelayedEsrn, ",
    "10 DelayedHybrid, 11 DelayedSdm, 12 DelayedNarx, 13 DelayedEsrn16 }\n",
    "ControllerConfig = struct { eta_reward: f32, eta_punish: f32, momentum: f32, ",
    "init_weight: f32, bias: bool, learning: bool, module_training: ModuleTraining, ",
    "gate_rule: GateRule, gamma: f32, critic: CriticConfig }\n",
    "ModuleTraining = enum { 0 Figure13, 1 Prose }\n",
    "GateRule = enum { 0 Posterior, 1 Share }\n",
    "CriticConfig = struct { light_combine: Combine, range_combine: Combine, ",
    "range_threshold: f32, light_deadband: f32, merge: SignalMerge, mode: CriticMode, ",
    "robust: RobustCritic, field: FieldCritic }\n",
    "Combine = enum { 0 Max, 1 Min, 2 Mean, 3 Sum }\n",
    "SignalMerge = enum { 0 Priority, 1 Sum, 2 Selector }\n",
    "CriticMode = enum { 0 Thesis, 1 Robust, 2 Field }\n",
    "RobustCritic = struct { light_fast: f32, light_slow: f32, light_k: f32, range_fast: f32, ",
    "range_slow: f32, range_k: f32, noise_rate: f32, noise_floor: f32 }\n",
    "FieldCritic = struct { moves: [u8; 8], forget: f32, gradient_prior: f32, k: f32, ",
    "change_k: f32, raw_k: f32, noise_rate: f32, baseline: f32, ",
    "range_alpha: f32, range_jump: f32, explore: f32, blind_k: f32, gain_prior: f32, ",
    "heading_cos: f32 }\n",
    "SensorFrame = struct { tick: u32, bump: Vec<bool, 8>, range: Vec<f32, 12>, ",
    "light: Vec<f32, 4>, extra: Vec<f32, 4> }\n",
    "MotorCommand = struct { tick: u32, motor: u8, telemetry: Telemetry }\n",
    "Telemetry = struct { search: Vec<f32, 4>, reinforcement: Vec<i8, 3>, signal: i8, ",
    "module: Option<u8>, gate: Vec<f32, 4> }\n",
    "StateChunk = struct { index: u16, total: u16, words: u32, data: Vec<u32, 32>, ",
    "crc: u32 }\n",
    "Fault = struct { code: FaultCode, tick: u32, detail: u32 }\n",
    "FaultCode = enum { 0 BadFrame, 1 OutOfSequence, 2 VersionMismatch, 3 SchemaMismatch, ",
    "4 WrongController, 5 BadState, 6 NotReady, 7 Unsupported }\n",
);

/// FNV-1a, 32 bits (offset basis `0x811c9dc5`, prime `0x01000193`), usable in const.
pub const fn fnv1a32(bytes: &[u8]) -> u32 {
    let mut hash: u32 = 0x811c_9dc5;
    let mut rest = bytes;
    while let [byte, tail @ ..] = rest {
        hash ^= *byte as u32;
        hash = hash.wrapping_mul(0x0100_0193);
        rest = tail;
    }
    hash
}

/// Identifies the wire schema: `fnv1a32(SCHEMA.as_bytes())`.
pub const SCHEMA_ID: u32 = fnv1a32(SCHEMA.as_bytes());

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a32_matches_reference_vectors() {
        // Published FNV-1a-32 test vectors.
        assert_eq!(fnv1a32(b""), 0x811c_9dc5);
        assert_eq!(fnv1a32(b"a"), 0xe40c_292c);
        assert_eq!(fnv1a32(b"foobar"), 0xbf9c_f968);
    }

    #[test]
    fn schema_id_is_hash_of_schema_text() {
        assert_eq!(SCHEMA_ID, fnv1a32(SCHEMA.as_bytes()));
    }
}
