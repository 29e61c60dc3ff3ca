//! Trajectory traces: CSV `tick,x,y,heading` (one row per tick, header optional,
//! `#` comment lines and blank lines ignored, extra columns after `heading` ignored so
//! experiments may append their own). `heading` is degrees counter-clockwise from east.

use std::path::{Path, PathBuf};

use super::{Pose, Sim};

/// One row of a trace.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TracePoint {
    /// Tick of the pose.
    pub tick: u64,
    /// Pose at that tick.
    pub pose: Pose,
}

/// A trajectory.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    /// Rows in order.
    pub points: Vec<TracePoint>,
}

/// A trace file could not be read or parsed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TraceError {
    /// It could not be read / written.
    Io {
        /// Path given.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// A row is malformed.
    Row {
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
}

impl std::fmt::Display for TraceError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TraceError::Io { path, message } => write!(f, "trace {}: {message}", path.display()),
            TraceError::Row { line, message } => write!(f, "trace line {line}: {message}"),
        }
    }
}

impl std::error::Error for TraceError {}

impl Trace {
    /// An empty trace.
    pub fn new() -> Trace {
        Trace::default()
    }

    /// Append a pose.
    pub fn push(&mut self, tick: u64, pose: Pose) {
        self.points.push(TracePoint { tick, pose });
    }

    /// Append the simulator's current tick and pose.
    pub fn record(&mut self, sim: &Sim) {
        self.push(sim.tick(), sim.pose());
    }

    /// Parse CSV text.
    pub fn parse(text: &str) -> Result<Trace, TraceError> {
        let mut t = Trace::new();
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            let s = raw.trim();
            if s.is_empty() || s.starts_with('#') {
                continue;
            }
            if s.starts_with("tick") {
                continue; // header
            }
            let cols: Vec<&str> = s.split(',').map(str::trim).collect();
            if cols.len() < 4 {
                return Err(TraceError::Row {
                    line,
                    message: format!("expected tick,x,y,heading, got {} columns", cols.len()),
                });
            }
            let tick = cols[0].parse::<u64>().map_err(|_| TraceError::Row {
                line,
                message: format!("tick `{}` is not a whole number", cols[0]),
            })?;
            let mut v = [0.0f64; 3];
            for (k, name) in ["x", "y", "heading"].iter().enumerate() {
                v[k] = match cols[k + 1].parse::<f64>() {
                    Ok(x) if x.is_finite() => x,
                    _ => {
                        return Err(TraceError::Row {
                            line,
                            message: format!("{name} `{}` is not a finite number", cols[k + 1]),
                        });
                    }
                };
            }
            t.push(
                tick,
                Pose {
                    x: v[0],
                    y: v[1],
                    heading_deg: v[2],
                },
            );
        }
        Ok(t)
    }

    /// Read a CSV file.
    pub fn load(path: impl AsRef<Path>) -> Result<Trace, TraceError> {
        let path = path.as_ref();
        let cap = crate::limits::MAX_TRACE_FILE_BYTES;
        let text = crate::limits::read_capped(path, cap, "trace file").map_err(|message| {
            TraceError::Io {
                path: path.to_path_buf(),
                message,
            }
        })?;
        Trace::parse(&text)
    }

    /// CSV text with a header. Coordinates are written with Rust's shortest exact
    /// representation, so parsing the text gives the same bits back.
    pub fn to_csv(&self) -> String {
        let mut s = String::from("tick,x,y,heading\n");
        for p in &self.points {
            s.push_str(&format!(
                "{},{},{},{}\n",
                p.tick, p.pose.x, p.pose.y, p.pose.heading_deg
            ));
        }
        s
    }

    /// Write a CSV file.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), TraceError> {
        let path = path.as_ref();
        std::fs::write(path, self.to_csv()).map_err(|e| TraceError::Io {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
    }
}
