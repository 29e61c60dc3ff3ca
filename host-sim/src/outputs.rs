//! Output files of the studies (`--json FILE`, `--out DIR`): checked before any work
//! starts ([`check_json`], [`check_dir`]), written so that a reader never sees half a
//! file ([`write_text`]), and never lost ([`save_fallback`]).
//!
//! - `--out DIR` is created (with its parents) and a probe file is created, written
//!   and removed in it: a read-only filesystem, a missing permission, or a file where
//!   a directory is expected is reported before the first run.
//! - `--json FILE` (a new or a regular file): its directory must exist and take a
//!   probe file, and an existing file must open for writing. At the end the text goes
//!   to a temporary file beside it, which is then renamed over it.
//! - `--json` naming a character device (`/dev/full`, `/dev/null`, a terminal) is
//!   opened up front and written one newline (whitespace, which a JSON reader skips),
//!   so a device that takes no data (`/dev/full`: no space) is found then; a FIFO or a
//!   socket is not probed (opening one waits for its reader). Other non-regular files
//!   and symbolic links are written in place, as before.
//! - If a write still fails at the end, the text is saved to a fallback file (in the
//!   temporary directory, else the working directory) and the error names it.

use std::io::Write;
use std::os::unix::fs::FileTypeExt;
use std::path::{Path, PathBuf};

/// Checks `--json` and `--out` (creating the directory) before any work.
///
/// # Errors
/// As [`check_json`] and [`check_dir`].
pub fn check(json: Option<&str>, out: Option<&Path>) -> Result<(), String> {
    if let Some(j) = json {
        check_json(j)?;
    }
    if let Some(d) = out {
        check_dir(d)?;
    }
    Ok(())
}

/// Checks `--json DEST` (`-` = stdout: nothing to check) before any work.
///
/// # Errors
/// A message naming `--json`, the path and what is wrong.
pub fn check_json(dest: &str) -> Result<(), String> {
    if dest == "-" {
        return Ok(());
    }
    let path = Path::new(dest);
    let bad = |why: String| format!("--json {dest}: {why}");
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.is_dir() => Err(bad("is a directory, not a file".into())),
        Ok(m) if m.is_file() => {
            std::fs::OpenOptions::new()
                .write(true)
                .open(path)
                .map_err(|e| bad(format!("cannot be opened for writing: {e}")))?;
            probe_dir(&parent_of(path)).map_err(bad)
        }
        Ok(_) => probe_special(path).map_err(bad),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            let dir = parent_of(path);
            match std::fs::metadata(&dir) {
                Ok(m) if m.is_dir() => probe_dir(&dir).map_err(bad),
                Ok(_) => Err(bad(format!("{} is not a directory", dir.display()))),
                Err(e) => Err(bad(format!("directory {}: {e}", dir.display()))),
            }
        }
        Err(e) => Err(bad(e.to_string())),
    }
}

/// Checks (and creates) `--out DIR` before any work.
///
/// # Errors
/// A message naming `--out`, the path and what is wrong.
pub fn check_dir(dir: &Path) -> Result<(), String> {
    let bad = |why: String| format!("--out {}: {why}", dir.display());
    if let Ok(m) = std::fs::metadata(dir)
        && !m.is_dir()
    {
        return Err(bad("exists and is not a directory".into()));
    }
    std::fs::create_dir_all(dir).map_err(|e| bad(format!("cannot create the directory: {e}")))?;
    probe_dir(dir).map_err(bad)
}

fn parent_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Creates, writes and removes a probe file in `dir`.
fn probe_dir(dir: &Path) -> Result<(), String> {
    let p = dir.join(format!(".host-sim-probe-{}", std::process::id()));
    let r = std::fs::File::create(&p)
        .and_then(|mut f| f.write_all(b"probe\n").and_then(|()| f.sync_all()));
    let _ = std::fs::remove_file(&p);
    r.map_err(|e| format!("cannot write files in {}: {e}", dir.display()))
}

/// A character device takes one newline; FIFOs and sockets are not probed.
fn probe_special(path: &Path) -> Result<(), String> {
    let m = std::fs::metadata(path).map_err(|e| e.to_string())?;
    if !m.file_type().is_char_device() {
        return Ok(());
    }
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(|e| format!("cannot be opened for writing: {e}"))?;
    f.write_all(b"\n")
        .and_then(|()| f.flush())
        .map_err(|e| format!("takes no data: {e}"))
}

/// Writes `text` to `dest` (`-` = stdout): a new or regular file through a
/// temporary file beside it and a rename, anything else in place. On failure the
/// text is saved by [`save_fallback`] under `name` and the error says where.
///
/// # Errors
/// A message naming `dest`, why, and where the text went instead.
pub fn write_text(text: &str, dest: &str, name: &str) -> Result<(), String> {
    let r = if dest == "-" {
        let mut out = std::io::stdout().lock();
        out.write_all(text.as_bytes())
            .and_then(|()| out.flush())
            .map_err(|e| format!("cannot write JSON to stdout: {e}"))
    } else {
        write_file(text, Path::new(dest)).map_err(|e| format!("cannot write {dest}: {e}"))
    };
    r.map_err(|e| with_fallback(e, text, name))
}

fn write_file(text: &str, path: &Path) -> std::io::Result<()> {
    let regular_or_new = match std::fs::symlink_metadata(path) {
        Ok(m) => m.is_file(),
        Err(e) => e.kind() == std::io::ErrorKind::NotFound,
    };
    if !regular_or_new {
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .truncate(true)
            .open(path)?;
        return f.write_all(text.as_bytes()).and_then(|()| f.flush());
    }
    let file_name = path
        .file_name()
        .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    let tmp = parent_of(path).join(format!(".{file_name}.tmp-{}", std::process::id()));
    let r = std::fs::File::create(&tmp)
        .and_then(|mut f| f.write_all(text.as_bytes()).and_then(|()| f.sync_all()))
        .and_then(|()| std::fs::rename(&tmp, path));
    if r.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    r
}

/// `error`, plus where the text was saved instead (or that it could not be).
pub fn with_fallback(error: String, text: &str, name: &str) -> String {
    match save_fallback(text, name) {
        Ok(p) => format!("{error}; the results are saved in {}", p.display()),
        Err(e) => format!("{error}; saving them elsewhere failed too: {e}"),
    }
}

/// Saves `text` to `host-sim-NAME-PID-SECS.json` in the temporary directory (else
/// the working directory) and returns its path.
///
/// # Errors
/// Neither place takes the file.
pub fn save_fallback(text: &str, name: &str) -> Result<PathBuf, String> {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let file = format!("host-sim-{name}-{}-{secs}.json", std::process::id());
    let mut last = String::new();
    for dir in [std::env::temp_dir(), PathBuf::from(".")] {
        let p = dir.join(&file);
        match std::fs::write(&p, text) {
            Ok(()) => return Ok(p),
            Err(e) => last = format!("{}: {e}", p.display()),
        }
    }
    Err(last)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_to_dev_full_is_refused_up_front() {
        let e = check_json("/dev/full").unwrap_err();
        assert!(e.starts_with("--json /dev/full: takes no data"), "{e}");
        assert_eq!(check_json("/dev/null"), Ok(()));
        assert_eq!(check_json("-"), Ok(()));
    }

    #[test]
    fn json_in_a_missing_directory_or_on_a_directory_is_refused() {
        let d = tempfile::tempdir().unwrap();
        let missing = d.path().join("nope/r.json");
        let e = check_json(missing.to_str().unwrap()).unwrap_err();
        assert!(e.contains("nope") && e.contains("No such file"), "{e}");
        let e = check_json(d.path().to_str().unwrap()).unwrap_err();
        assert!(e.contains("is a directory"), "{e}");
        let ok = d.path().join("r.json");
        assert_eq!(check_json(ok.to_str().unwrap()), Ok(()));
        assert!(!ok.exists(), "the check creates nothing");
        assert_eq!(
            std::fs::read_dir(d.path()).unwrap().count(),
            0,
            "no probe left"
        );
    }

    #[test]
    fn out_dir_is_created_and_a_file_in_its_place_is_refused() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("a/b");
        assert_eq!(check_dir(&out), Ok(()));
        assert!(out.is_dir());
        assert_eq!(std::fs::read_dir(&out).unwrap().count(), 0, "no probe left");
        let f = d.path().join("file");
        std::fs::write(&f, "x").unwrap();
        let e = check_dir(&f).unwrap_err();
        assert!(e.contains("not a directory"), "{e}");
        let e = check_dir(&f.join("sub")).unwrap_err();
        assert!(e.contains("cannot create the directory"), "{e}");
    }

    #[test]
    fn a_failed_write_saves_the_text_and_names_the_fallback() {
        let e = write_text("{\"x\": 1}\n", "/dev/full", "test").unwrap_err();
        assert!(e.starts_with("cannot write /dev/full"), "{e}");
        let saved = e.split("the results are saved in ").nth(1).expect(&e);
        assert_eq!(std::fs::read_to_string(saved).unwrap(), "{\"x\": 1}\n");
        std::fs::remove_file(saved).unwrap();
    }

    #[test]
    fn writes_go_through_a_temporary_file_and_replace_the_old_text() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("r.json");
        std::fs::write(&p, "old old old old").unwrap();
        write_text("new\n", p.to_str().unwrap(), "test").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "new\n");
        assert_eq!(
            std::fs::read_dir(d.path()).unwrap().count(),
            1,
            "no temporary left"
        );
    }
}
