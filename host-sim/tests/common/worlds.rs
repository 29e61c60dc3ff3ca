//! `crill-lights` with sensor-model lines appended, written to a file as a user would:
//! shared by the critic tests.

use std::path::PathBuf;

/// `crill-lights.world` plus `models` (world-file lines), written once per test process
/// under `name` in the test target directory. Tests run in parallel and share the
/// file: each writes a private copy and renames it into place, so a reader never sees a
/// half-written world.
pub fn crill_lights_with(name: &str, models: &str) -> PathBuf {
    let src = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("worlds/crill-lights.world");
    let text = std::fs::read_to_string(&src).expect("crill-lights.world");
    let path = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("{name}.world"));
    let tmp = path
        .with_extension(format!("{:?}.tmp", std::thread::current().id()).replace(['(', ')'], ""));
    std::fs::write(&tmp, format!("{text}\n{models}\n")).expect("write the world");
    std::fs::rename(&tmp, &path).expect("move the world into place");
    path
}
