//! The bounds on every input (docs/EXPERIMENTS.md "Bounds", docs/WORLD-FORMAT.md
//! "Bounds"): each number a user gives and each file `host-sim` reads has an upper
//! bound, checked before anything is allocated from it, with an error that names the
//! input, the value and the bound. Files are read through [`read_capped`], which never
//! reads more than its cap (so `--world /dev/zero` fails at once).

use std::io::Read;
use std::path::Path;

/// Most runs per variant (`--runs`).
pub const MAX_RUNS: u32 = 100_000;
/// Largest tick limit (`--tick-limit`, and a world's `max_ticks` when it governs).
pub const MAX_TICK_LIMIT: u32 = 1_000_000_000;
/// Most worker threads (`--jobs`).
pub const MAX_JOBS: u64 = 256;
/// Largest checkpoint interval (`--checkpoint-every`; at least 1).
pub const MAX_CHECKPOINT_EVERY: u32 = MAX_TICK_LIMIT;
/// Most learning-curve buckets one report holds: runs × ⌈tick limit / curve bucket⌉
/// over the selected variants (8 bytes each in memory, about 25 in the JSON): 100,000
/// runs of each of table 6's four variants at the default tick limit fit.
pub const MAX_REPORT_BUCKETS: u64 = 20_000_000;
/// Largest world file (bytes).
pub const MAX_WORLD_FILE_BYTES: u64 = 8 << 20;
/// Most objects (walls, polygons, boxes) in a world.
pub const MAX_OBJECTS: usize = 10_000;
/// Most vertices of one polygon.
pub const MAX_POLYGON_VERTICES: usize = 10_000;
/// Most vertices of all objects of a world together (a wall has 2, a box 4).
pub const MAX_WORLD_VERTICES: usize = 100_000;
/// Largest result file `merge-results` reads (bytes).
pub const MAX_REPORT_FILE_BYTES: u64 = 1 << 30;

/// `n` bytes in words (`8 MiB`, `1 GiB`, or bytes).
pub fn bytes_text(n: u64) -> String {
    if n >= 1 << 30 && n.is_multiple_of(1 << 30) {
        format!("{} GiB", n >> 30)
    } else if n >= 1 << 20 && n.is_multiple_of(1 << 20) {
        format!("{} MiB", n >> 20)
    } else {
        format!("{n} bytes")
    }
}

/// Reads the text file `path`, at most `cap` bytes; `what` names the kind of file in
/// the bound's message (`world file`).
///
/// # Errors
/// Why, without the path (callers name it): the file cannot be opened or read, is
/// larger than `cap`, or is not UTF-8.
pub fn read_capped(path: &Path, cap: u64, what: &str) -> Result<String, String> {
    let f = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let mut buf = Vec::new();
    f.take(cap.saturating_add(1))
        .read_to_end(&mut buf)
        .map_err(|e| e.to_string())?;
    if buf.len() as u64 > cap {
        return Err(larger_than(cap, what));
    }
    String::from_utf8(buf).map_err(|e| format!("not UTF-8 text: {e}"))
}

/// Most bytes of a trace file (`render --trace`).
pub const MAX_TRACE_FILE_BYTES: u64 = 256 << 20;

/// Reads a result file (`merge-results` input): JSON text of at most
/// [`MAX_REPORT_FILE_BYTES`]; what is not JSON text fails on its first byte (so
/// `merge-results /dev/zero` fails at once).
///
/// # Errors
/// A message naming the file and what is wrong.
pub fn read_result_file(path: &Path) -> Result<String, String> {
    let name = path.display();
    let f = std::fs::File::open(path).map_err(|e| format!("cannot read {name}: {e}"))?;
    let mut r = std::io::BufReader::new(f);
    let mut skipped = 0u64;
    let first = loop {
        if skipped > MAX_REPORT_FILE_BYTES {
            return Err(format!(
                "{name}: {}",
                larger_than(MAX_REPORT_FILE_BYTES, "result file")
            ));
        }
        let buf =
            std::io::BufRead::fill_buf(&mut r).map_err(|e| format!("cannot read {name}: {e}"))?;
        let Some(&b) = buf.first() else {
            return Err(format!("{name}: empty, not an experiment report"));
        };
        if b.is_ascii_whitespace() {
            std::io::BufRead::consume(&mut r, 1);
            skipped += 1;
            continue;
        }
        break b;
    };
    if first != b'{' {
        return Err(format!(
            "{name}: not an experiment report (a JSON object starts with `{{`, this file with byte {first:#04x})"
        ));
    }
    let cap = MAX_REPORT_FILE_BYTES;
    let mut buf = Vec::new();
    r.take(cap.saturating_add(1))
        .read_to_end(&mut buf)
        .map_err(|e| format!("cannot read {name}: {e}"))?;
    if buf.len() as u64 > cap {
        return Err(format!("{name}: {}", larger_than(cap, "result file")));
    }
    String::from_utf8(buf).map_err(|e| format!("{name}: not UTF-8 text: {e}"))
}

/// `larger than 8 MiB (the bound on a world file)`.
pub fn larger_than(cap: u64, what: &str) -> String {
    format!("larger than {} (the bound on a {what})", bytes_text(cap))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn read_capped_refuses_dev_zero_naming_the_cap() {
        let e = read_capped(Path::new("/dev/zero"), 1 << 20, "world file").unwrap_err();
        assert_eq!(e, "larger than 1 MiB (the bound on a world file)");
    }

    #[test]
    fn result_files_that_are_not_json_objects_fail_on_the_first_byte() {
        let t = std::time::Instant::now();
        let e = read_result_file(Path::new("/dev/zero")).unwrap_err();
        assert!(
            e.contains("/dev/zero") && e.contains("not an experiment report"),
            "{e}"
        );
        assert!(t.elapsed().as_secs() < 2, "{:?}", t.elapsed());
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("r.json");
        std::fs::write(&p, b"  {\"a\": 1}").unwrap();
        assert_eq!(read_result_file(&p).unwrap(), "{\"a\": 1}");
    }
}
