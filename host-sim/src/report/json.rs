//! The report as JSON (pretty-printed, one trailing newline; deterministic).

use std::path::Path;

use super::Report;

/// The report as JSON text.
pub fn to_string(r: &Report) -> String {
    // Serialising plain data into a String cannot fail.
    let mut s = serde_json::to_string_pretty(r).unwrap_or_default();
    s.push('\n');
    s
}

/// Writes the report to `dest`: a path, or `-` for stdout ([`crate::outputs::write_text`]:
/// through a temporary file, and saved elsewhere if the write fails).
///
/// # Errors
/// A message naming the file and where the report went instead.
pub fn write(r: &Report, dest: &str) -> Result<(), String> {
    crate::outputs::write_text(&to_string(r), dest, &r.experiment)
}

/// Reads a report written by [`write()`].
///
/// # Errors
/// A message naming the file and what is wrong.
pub fn read(path: &Path) -> Result<Report, String> {
    let text = crate::limits::read_result_file(path)?;
    parse(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Parses a report.
///
/// # Errors
/// serde_json's message (with line and column).
pub fn parse(text: &str) -> Result<Report, String> {
    serde_json::from_str(text).map_err(|e| format!("not an experiment report: {e}"))
}
