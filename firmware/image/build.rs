//! Decides whether this build is the freestanding image and, if so, links it with no
//! start files, no system libraries, statically and not position-independent.
//!
//! The image is built in the `image` profile (`cargo build --profile image -p
//! firmware-image`), which has `panic = "abort"`. Every other profile unwinds, and a
//! `no_std` binary cannot be compiled with unwinding panics on stable Rust (and a
//! workspace-wide build unifies `std` into shared dependencies such as `serde_core`), so
//! there the binary is built hosted (std) and none of these link arguments apply.
//!
//! A build script is not told the profile's name or its panic strategy, only its output
//! directory, `<target dir>/<profile>/build/<package>-<hash>/out`; the profile is read
//! from there. `FIRMWARE_IMAGE_FREESTANDING=1` (or `0`) overrides the guess. The source
//! refuses a freestanding build with `panic = "unwind"` (`compile_error!` in src/board.rs).

use std::env;
use std::path::Path;

/// The profile whose builds are the freestanding image.
const IMAGE_PROFILE: &str = "image";

fn main() {
    println!("cargo::rerun-if-changed=build.rs");
    println!("cargo::rerun-if-env-changed=FIRMWARE_IMAGE_FREESTANDING");
    println!("cargo::rustc-check-cfg=cfg(freestanding)");

    let freestanding = match env::var("FIRMWARE_IMAGE_FREESTANDING").as_deref() {
        Ok("1") => true,
        Ok("0") => false,
        _ => env::var_os("OUT_DIR").is_some_and(|out| {
            Path::new(&out)
                .ancestors()
                .nth(3)
                .and_then(Path::file_name)
                .is_some_and(|p| p == IMAGE_PROFILE)
        }),
    };
    if !freestanding {
        return;
    }
    println!("cargo::rustc-cfg=freestanding");
    for arg in [
        // Our own `_start` (src/rt.rs), no crt1.o / crti.o / crtbegin.o.
        "-nostartfiles",
        // No libc, no libgcc, no libgcc_s: compiler_builtins (linked with core) covers the
        // compiler's helper functions, src/rt.rs the memory functions.
        "-nostdlib",
        // No dynamic section, no PT_INTERP: the kernel runs it directly.
        "-static",
        // rustc links executables as PIE by default; a PIE needs a loader (or a
        // self-relocating start-up) to apply its relocations. The last of -pie / -no-pie wins.
        "-no-pie",
        "-Wl,--gc-sections",
        "-Wl,--build-id=none",
    ] {
        println!("cargo::rustc-link-arg-bins={arg}");
    }
}
