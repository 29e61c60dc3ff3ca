//! The laps of `--laps N > 1`: per run the ticks and reference optimum of each completed
//! lap; per variant and lap the summary (completed, mean and s.d. of ticks and of
//! ticks / that lap's optimum); Welch's test of lap 1 against lap N; and their forms in
//! the report — the JSON ([`VariantLaps`], `lap_results` of each variant), `laps.csv`
//! ([`csv`], one row per run per lap begun), the Markdown section ([`markdown`]) and
//! the learning curve over laps ([`curve_data`], `laps-curve.png`).
//!
//! **× optimum per lap** is a run's lap ticks divided by *that lap's* optimum (lap 1:
//! the world's; lap `k ≥ 2`: searched from where lap `k − 1` ended), so laps that start
//! in different places are compared on one scale. The lap summaries are over the runs
//! that completed the lap; a run that failed lap `k` counts in laps `1 … k − 1` only.
//!
//! **The test.** Welch's two-sided t-test (unequal variances) of lap 1 against lap N
//! on × optimum (and, beside it, on ticks); "lap N is significantly faster than lap 1"
//! when p < [`ALPHA`] and lap N's mean is the lower. The laps of one run are not
//! independent; Welch ignores the pairing, which makes it the more conservative of the
//! two (runs that fail a lap drop out of the later laps, so a paired test would have to
//! drop them from lap 1 too).

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use super::stats::{self, Welch};
use super::{Report, RunRecord, VariantReport};
use crate::plots::curves::{Bars, Curve, Curves};

/// Significance level of the lap-1-against-lap-N verdict (two-sided).
pub const ALPHA: f64 = 0.05;

/// One lap of one variant, over the runs that completed it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LapSummary {
    /// The lap, 1-based.
    pub lap: u32,
    /// Runs that completed it.
    pub completed: u32,
    /// Mean ticks of the lap.
    pub mean_ticks: Option<f64>,
    /// Sample s.d. of the lap's ticks.
    pub sd_ticks: Option<f64>,
    /// Mean of the lap's reference optima (lap 1: the world's).
    pub mean_optimal_ticks: Option<f64>,
    /// Mean of ticks / the lap's optimum.
    pub mean_x_optimum: Option<f64>,
    /// Sample s.d. of ticks / the lap's optimum.
    pub sd_x_optimum: Option<f64>,
}

/// Lap 1 against lap N.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LapTest {
    /// The first lap (1).
    pub first: u32,
    /// The last lap (N).
    pub last: u32,
    /// Welch's test on × optimum (`null`: fewer than two runs in a lap, or no spread).
    pub x_optimum: Option<Welch>,
    /// Welch's test on ticks.
    pub ticks: Option<Welch>,
    /// Lap N is faster (lower mean × optimum) with p < [`ALPHA`].
    pub significantly_faster: bool,
    /// The verdict in words ("lap 5 is significantly faster than lap 1 (p = …)").
    pub verdict: String,
}

/// A variant's laps (`lap_results` in the JSON). Per-run arrays in run-index order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VariantLaps {
    /// Laps asked for (N).
    pub laps: u32,
    /// Per run: laps completed (N for a successful run).
    pub completed: Vec<u32>,
    /// Per run: ticks of each completed lap.
    pub ticks: Vec<Vec<u32>>,
    /// Per run: each completed lap's reference optimum from its start pose (`null`:
    /// no path found).
    pub optimal_ticks: Vec<Vec<Option<u32>>>,
    /// Per run: ticks / optimum of each completed lap.
    pub x_optimum: Vec<Vec<Option<f64>>>,
    /// Per lap 1 … N.
    pub per_lap: Vec<LapSummary>,
    /// Lap 1 against lap N.
    pub first_vs_last: LapTest,
}

fn ratio(t: u32, o: Option<u32>) -> Option<f64> {
    o.filter(|&o| o > 0).map(|o| f64::from(t) / f64::from(o))
}

impl VariantLaps {
    /// The laps of a variant's runs (any order; sorted by run index here); `None` for
    /// `laps ≤ 1`.
    pub fn from_records(runs: &[RunRecord], laps: u32) -> Option<VariantLaps> {
        if laps <= 1 {
            return None;
        }
        let mut runs: Vec<&RunRecord> = runs.iter().collect();
        runs.sort_by_key(|r| r.index);
        let x_optimum: Vec<Vec<Option<f64>>> = runs
            .iter()
            .map(|r| {
                r.lap_ticks
                    .iter()
                    .enumerate()
                    .map(|(k, &t)| ratio(t, r.lap_optimal_ticks.get(k).copied().flatten()))
                    .collect()
            })
            .collect();
        let per_lap: Vec<LapSummary> = (0..laps as usize)
            .map(|k| summary(&runs, &x_optimum, k))
            .collect();
        let first_vs_last = test(&runs, &x_optimum, laps);
        Some(VariantLaps {
            laps,
            completed: runs
                .iter()
                .map(|r| u32::try_from(r.lap_ticks.len()).unwrap_or(u32::MAX))
                .collect(),
            ticks: runs.iter().map(|r| r.lap_ticks.clone()).collect(),
            optimal_ticks: runs.iter().map(|r| r.lap_optimal_ticks.clone()).collect(),
            x_optimum,
            per_lap,
            first_vs_last,
        })
    }
}

/// Lap `k` (0-based): ticks and × optimum of the runs that completed it.
fn lap_values(runs: &[&RunRecord], xo: &[Vec<Option<f64>>], k: usize) -> (Vec<f64>, Vec<f64>) {
    let ticks = runs
        .iter()
        .filter_map(|r| r.lap_ticks.get(k).map(|&t| f64::from(t)))
        .collect();
    let x = xo
        .iter()
        .filter_map(|v| v.get(k).copied().flatten())
        .collect();
    (ticks, x)
}

fn summary(runs: &[&RunRecord], xo: &[Vec<Option<f64>>], k: usize) -> LapSummary {
    let (ticks, x) = lap_values(runs, xo, k);
    let optima: Vec<f64> = runs
        .iter()
        .filter_map(|r| r.lap_optimal_ticks.get(k).copied().flatten().map(f64::from))
        .collect();
    LapSummary {
        lap: u32::try_from(k + 1).unwrap_or(u32::MAX),
        completed: u32::try_from(ticks.len()).unwrap_or(u32::MAX),
        mean_ticks: stats::mean(&ticks),
        sd_ticks: stats::sd(&ticks),
        mean_optimal_ticks: stats::mean(&optima),
        mean_x_optimum: stats::mean(&x),
        sd_x_optimum: stats::sd(&x),
    }
}

fn test(runs: &[&RunRecord], xo: &[Vec<Option<f64>>], laps: u32) -> LapTest {
    let last = laps as usize - 1;
    let (t1, x1) = lap_values(runs, xo, 0);
    let (tn, xn) = lap_values(runs, xo, last);
    let w = stats::welch(&x1, &xn);
    let faster = w.is_some_and(|w| w.p < ALPHA)
        && stats::mean(&xn)
            .zip(stats::mean(&x1))
            .is_some_and(|(n, f)| n < f);
    let means = format!(
        "mean × optimum {} → {}",
        f2(stats::mean(&x1)),
        f2(stats::mean(&xn))
    );
    let verdict = match w {
        None => format!(
            "lap {laps} against lap 1: no test ({} runs completed lap 1, {} lap {laps}; Welch needs two in each, with some spread)",
            x1.len(),
            xn.len()
        ),
        Some(w) if faster => format!(
            "lap {laps} is significantly faster than lap 1 (p = {}; {means})",
            p_text(w.p)
        ),
        Some(w) if w.p < ALPHA => format!(
            "lap {laps} is not significantly faster than lap 1: it is significantly slower (p = {}; {means})",
            p_text(w.p)
        ),
        Some(w) => format!(
            "lap {laps} is not significantly faster than lap 1 (p = {}; {means})",
            p_text(w.p)
        ),
    };
    LapTest {
        first: 1,
        last: laps,
        x_optimum: w,
        ticks: stats::welch(&t1, &tn),
        significantly_faster: faster,
        verdict,
    }
}

fn f1(x: Option<f64>) -> String {
    x.map_or_else(|| "—".to_string(), |v| format!("{v:.1}"))
}

fn f2(x: Option<f64>) -> String {
    x.map_or_else(|| "—".to_string(), |v| format!("{v:.2}"))
}

fn p_text(p: f64) -> String {
    if p < 1e-4 {
        format!("{p:.1e}")
    } else {
        format!("{p:.4}")
    }
}

fn welch_cells(w: Option<&Welch>) -> String {
    w.map_or_else(
        || "— | — | —".to_string(),
        |w| format!("{:.3} | {:.2} | {}", w.t, w.df, p_text(w.p)),
    )
}

/// Lines for the table printed to stdout: × optimum per lap and the verdict, per
/// variant (empty for one lap).
pub fn summary_lines(r: &Report) -> String {
    let mut s = String::new();
    if r.laps <= 1 {
        return s;
    }
    let _ = writeln!(
        s,
        "laps: {} per run, tick limit {} per lap (completed and mean above: all laps); mean × optimum per lap (runs that completed it):",
        r.laps, r.tick_limit
    );
    for v in &r.variants {
        let Some(l) = &v.lap_results else { continue };
        let cells: Vec<String> = l
            .per_lap
            .iter()
            .map(|p| format!("{} ({})", f2(p.mean_x_optimum), p.completed))
            .collect();
        let _ = writeln!(s, "{:<20} {}", v.name, cells.join("  "));
        let _ = writeln!(s, "{:<20} {}", "", l.first_vs_last.verdict);
    }
    s
}

/// The report's "Laps" section (empty for one lap).
pub fn markdown(r: &Report) -> String {
    let mut s = String::new();
    if r.laps <= 1 {
        return s;
    }
    let _ = writeln!(s, "## Laps: learning over {} laps\n", r.laps);
    let _ = writeln!(
        s,
        "Each run went through the light sequence {n} times: when the last light went out, light 1 came on \
         again and the next lap started from the robot's place and heading with everything the controller \
         had learned. The tick limit, {lim}, is per lap; a run that fails a lap keeps the laps it finished. \
         × optimum = the lap's ticks / the reference optimum from the lap's own start pose (lap 1: the \
         world's start, {opt}). Means over the runs that completed the lap.\n",
        n = r.laps,
        lim = r.tick_limit,
        opt = r
            .optimal_ticks
            .map_or_else(|| "none".to_string(), |o| format!("{o} ticks"))
    );
    let _ = writeln!(
        s,
        "| variant | lap | completed | mean ticks | s.d. | mean optimum | mean × optimum | s.d. × optimum |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for v in &r.variants {
        let Some(l) = &v.lap_results else { continue };
        for p in &l.per_lap {
            let _ = writeln!(
                s,
                "| `{}` | {} | {}/{} | {} | {} | {} | {} | {} |",
                v.name,
                p.lap,
                p.completed,
                v.runs,
                f1(p.mean_ticks),
                f1(p.sd_ticks),
                f1(p.mean_optimal_ticks),
                f2(p.mean_x_optimum),
                f2(p.sd_x_optimum)
            );
        }
    }
    let _ = writeln!(
        s,
        "\nWelch's t-test, lap 1 against lap {n} (two-sided, unequal variances; significant at p < {ALPHA}):\n",
        n = r.laps
    );
    let _ = writeln!(
        s,
        "| variant | on | t | df | p | on | t | df | p |\n|---|---|---|---|---|---|---|---|---|"
    );
    for v in &r.variants {
        let Some(l) = &v.lap_results else { continue };
        let t = &l.first_vs_last;
        let _ = writeln!(
            s,
            "| `{}` | × optimum | {} | ticks | {} |",
            v.name,
            welch_cells(t.x_optimum.as_ref()),
            welch_cells(t.ticks.as_ref())
        );
    }
    let _ = writeln!(s);
    for v in &r.variants {
        if let Some(l) = &v.lap_results {
            let _ = writeln!(s, "- `{}`: {}.", v.name, l.first_vs_last.verdict);
        }
    }
    let _ = writeln!(s, "\n![mean × optimum per lap](laps-curve.png)\n");
    s
}

/// `laps.csv`: one row per run per lap begun — the completed laps, then the lap a
/// failed run stopped in (`completed` false, `ticks` empty, `ticks_run` the ticks it
/// spent in it). Columns: `experiment, variant, controller, run, seed, lap, completed,
/// start_tick, ticks, ticks_run, optimal_ticks, x_optimum`.
pub fn csv(r: &Report) -> String {
    let mut s = String::from(
        "experiment,variant,controller,run,seed,lap,completed,start_tick,ticks,ticks_run,optimal_ticks,x_optimum\n",
    );
    for v in &r.variants {
        let (Some(l), Ok(recs)) = (&v.lap_results, v.records()) else {
            continue;
        };
        for (i, rec) in recs.iter().enumerate() {
            let mut start = 0u32;
            let xo = l.x_optimum.get(i);
            for (k, &t) in rec.lap_ticks.iter().enumerate() {
                let opt = rec.lap_optimal_ticks.get(k).copied().flatten();
                let x = xo.and_then(|x| x.get(k).copied().flatten());
                let _ = writeln!(
                    s,
                    "{},{},{},{},{},{},true,{start},{t},{t},{},{}",
                    r.experiment,
                    v.name,
                    v.controller,
                    rec.index,
                    rec.seed,
                    k + 1,
                    opt.map_or_else(String::new, |o| o.to_string()),
                    x.map_or_else(String::new, |x| x.to_string())
                );
                start = start.saturating_add(t);
            }
            if !rec.success {
                let _ = writeln!(
                    s,
                    "{},{},{},{},{},{},false,{start},,{},,",
                    r.experiment,
                    v.name,
                    v.controller,
                    rec.index,
                    rec.seed,
                    rec.lap_ticks.len() + 1,
                    rec.ticks_run.saturating_sub(start)
                );
            }
        }
    }
    s
}

/// The learning curve over laps: mean × optimum against lap, one line per variant,
/// bars +/- one s.d. (series nudged apart in x so their bars do not hide each other),
/// and the bars.
pub fn curve_data(r: &Report) -> (Curves, Vec<Bars>) {
    let with: Vec<&VariantReport> = r
        .variants
        .iter()
        .filter(|v| v.lap_results.is_some())
        .collect();
    let n = with.len().max(1) as f64;
    let mut top: f64 = 1.0;
    let mut curves = Vec::new();
    let mut bars = Vec::new();
    for (i, v) in with.iter().enumerate() {
        let nudge = (i as f64 - (n - 1.0) / 2.0) * 0.04;
        let mut solid = Vec::new();
        let mut bar = Vec::new();
        for p in v.lap_results.iter().flat_map(|l| &l.per_lap) {
            let Some(m) = p.mean_x_optimum else { continue };
            let x = f64::from(p.lap) + nudge;
            solid.push((x, m));
            let sd = p.sd_x_optimum.unwrap_or(0.0);
            bar.push((x, (m - sd).max(0.0), m + sd));
            top = top.max(m + sd);
        }
        curves.push(Curve {
            label: v.name.clone(),
            solid,
            dashed: Vec::new(),
        });
        bars.push(bar);
    }
    let c = Curves {
        title: format!(
            "{}: learning over laps, mean ticks / optimum of the lap",
            r.experiment
        ),
        subtitle: format!(
            "seed {}, {} runs/variant, {} laps, limit {} per lap; bars +/- 1 s.d.; 1 = optimum",
            r.seed, r.runs_per_variant, r.laps, r.tick_limit
        ),
        x_label: "lap".into(),
        y_label: "ticks / optimum".into(),
        x: (0.5, f64::from(r.laps) + 0.5),
        y: (0.0, (top * 1.1).ceil()),
        curves,
        size: (1000, 520),
    };
    (c, bars)
}

/// `laps-curve.png`'s picture ([`curve_data`]).
pub fn curve(r: &Report) -> crate::draw::Canvas {
    let (c, bars) = curve_data(r);
    crate::plots::curves::curves_with_bars(&c, &bars, 1.0)
}
