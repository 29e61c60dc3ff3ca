//! `report.md` and the `--out DIR` directory: `report.md`, `report.json`, `runs.csv`,
//! `ticks-boxplot.png`, `trajectory-VARIANT.png` (the run closest to the median, drawn
//! on the world), `learning-curves.png`; with `--laps N > 1` also `laps.csv` and
//! `laps-curve.png` ([`super::laps`]).
//!
//! The report sets our table beside the thesis' row by row, gives the ratio of mean
//! ticks to the world's reference optimum, where failed runs got stuck, the ticks at
//! which each light went out, which module / expert drove, Welch's t-tests between
//! every pair of variants, and "Reproduction, honestly": every thesis claim judged
//! from the numbers of this run ([`claims`]), never from fixed text.

use std::fmt::Write as _;
use std::path::Path;

use crate::report::{Report, VariantReport, stats};
use crate::study::Experiment;
use crate::world::{Trace, World};

fn io(e: impl std::fmt::Display) -> String {
    e.to_string()
}

fn f1(x: Option<f64>) -> String {
    x.map_or_else(|| "—".to_string(), |v| format!("{v:.1}"))
}

fn pct(v: &VariantReport) -> String {
    if v.runs == 0 {
        "—".into()
    } else {
        format!("{:.0}%", 100.0 * v.success_rate())
    }
}

/// The results table printed to stdout: ours beside the thesis'.
pub fn summary_table(exp: &Experiment, r: &Report) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} — world {}, seed {}, {} runs/variant, tick limit {}, optimum {}",
        exp.title,
        r.world,
        r.seed,
        r.runs_per_variant,
        r.tick_limit,
        r.optimal_ticks
            .map_or_else(|| "n/a".to_string(), |o| o.to_string())
    );
    if let Some(sh) = r.shard {
        let _ = writeln!(s, "(shard {}/{} only)", sh.index, sh.count);
    }
    let _ = writeln!(
        s,
        "{:<20} {:>9} {:>9} {:>8} {:>6} | {:>9} {:>9} {:>8}",
        "variant", "completed", "mean", "sd", "×opt", "thesis", "mean", "sd"
    );
    for v in &r.variants {
        let t = exp.thesis_row(&v.name);
        // with laps, ticks are of all laps: × optimum is per lap (the Laps section)
        let ratio = match (v.mean_ticks, r.optimal_ticks) {
            (Some(m), Some(o)) if o > 0 && r.laps <= 1 => format!("{:.2}", m / f64::from(o)),
            _ => "—".into(),
        };
        let _ = writeln!(
            s,
            "{:<20} {:>9} {:>9} {:>8} {:>6} | {:>9} {:>9} {:>8}",
            v.name,
            format!("{}/{}", v.successes, v.runs),
            f1(v.mean_ticks),
            f1(v.sd_ticks),
            ratio,
            t.and_then(|t| t.completed_pct)
                .map_or_else(|| "—".to_string(), |p| format!("{p:.0}%")),
            t.and_then(|t| t.mean)
                .map_or_else(|| "—".to_string(), |m| format!("{m:.1}")),
            t.and_then(|t| t.sd)
                .map_or_else(|| "—".to_string(), |m| format!("{m:.1}")),
        );
    }
    s.push_str(&super::laps::summary_lines(r));
    for line in link_notes(r) {
        let _ = writeln!(s, "{line}");
    }
    s
}

/// One line per run whose link saw a misbehaving peer (frames injected by another
/// publisher, frames of the board that answered nothing); none for clean runs.
pub fn link_notes(r: &Report) -> Vec<String> {
    let mut out = Vec::new();
    for v in &r.variants {
        for (i, l) in v.link.iter().enumerate() {
            if let Some(text) = l.as_ref().and_then(|l| l.misbehaviour()) {
                let run = v.run_index.get(i).copied().unwrap_or(i as u32);
                out.push(format!("link: {} run {run}: {text}", v.name));
            }
        }
    }
    out
}

/// How a claim fared.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// The numbers of this run support it.
    Holds,
    /// They do not.
    DoesNotHold,
    /// The variants it is about were not run.
    NotTested,
}

impl Verdict {
    fn text(self) -> &'static str {
        match self {
            Verdict::Holds => "**holds**",
            Verdict::DoesNotHold => "**does not hold**",
            Verdict::NotTested => "not tested",
        }
    }
}

/// A thesis claim judged against this run.
#[derive(Clone, Debug, PartialEq)]
pub struct Claim {
    /// The claim.
    pub claim: String,
    /// How it fared.
    pub verdict: Verdict,
    /// The numbers behind the verdict.
    pub evidence: String,
}

fn holds(b: bool) -> Verdict {
    if b {
        Verdict::Holds
    } else {
        Verdict::DoesNotHold
    }
}

/// Ranking key: success rate (higher first), then mean ticks (lower first).
fn rank<'a>(vs: &[&'a VariantReport]) -> Vec<&'a VariantReport> {
    let mut v = vs.to_vec();
    v.sort_by(|a, b| {
        b.success_rate().total_cmp(&a.success_rate()).then(
            a.mean_ticks
                .unwrap_or(f64::INFINITY)
                .total_cmp(&b.mean_ticks.unwrap_or(f64::INFINITY)),
        )
    });
    v
}

fn brief(v: &VariantReport) -> String {
    format!(
        "{} {}/{} ({}), mean {}",
        v.name,
        v.successes,
        v.runs,
        pct(v),
        f1(v.mean_ticks)
    )
}

fn welch_text(a: &VariantReport, b: &VariantReport) -> String {
    match stats::welch(&a.success_ticks(), &b.success_ticks()) {
        Some(w) => format!(
            "Welch {} vs {}: t = {:.2}, df = {:.1}, p = {}",
            a.name,
            b.name,
            w.t,
            w.df,
            p_text(w.p)
        ),
        None => format!(
            "Welch {} vs {}: undefined (too few successes)",
            a.name, b.name
        ),
    }
}

fn p_text(p: f64) -> String {
    if p < 1e-4 {
        format!("{p:.1e}")
    } else {
        format!("{p:.4}")
    }
}

/// The light (1-based) failed runs were seeking, with counts, most common first.
fn stuck_counts(v: &VariantReport) -> Vec<(u32, u32)> {
    let mut counts: std::collections::BTreeMap<u32, u32> = Default::default();
    for (t, f) in v.ticks.iter().zip(&v.furthest_light) {
        if t.is_none() {
            *counts.entry(f + 1).or_default() += 1;
        }
    }
    let mut c: Vec<(u32, u32)> = counts.into_iter().collect();
    c.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    c
}

/// The thesis' claims judged from this run's numbers.
pub fn claims(r: &Report) -> Vec<Claim> {
    match r.experiment.as_str() {
        "crill" => crill_claims(r),
        "merge" => merge_claims(r),
        "meeden" => meeden_claims(r),
        _ => Vec::new(),
    }
}

const MLP_BEST: &str = "MLP modules are best among the Crill variants";
const SRN_SECOND: &str = "SRN modules come second";
const SLP_WORST: &str = "SLP modules are worst and the only variant below 100% completion";
const MODAL_FAILS: &str =
    "Modality-limited Crill is disastrous: it usually fails, not getting beyond light 2";

/// Table 2: the ranking of the four module variants, the modality-limited variant, and
/// (not the thesis') the two fig. 13 readings.
fn crill_claims(r: &Report) -> Vec<Claim> {
    let get = |n: &str| r.variant(n);
    let four: Vec<&VariantReport> = ["crill-mlp", "crill-srn", "crill-slp-fb", "crill-slp"]
        .iter()
        .filter_map(|n| get(n))
        .collect();
    let mut out = if four.len() == 4 {
        crill_ranking(&four)
    } else {
        [MLP_BEST, SRN_SECOND, SLP_WORST]
            .iter()
            .map(|c| not_tested(c, "the four module variants"))
            .collect()
    };
    out.push(match get("crill-modal") {
        Some(v) => modal_claim(v),
        None => not_tested(MODAL_FAILS, "crill-modal"),
    });
    if let (Some(a), Some(b)) = (get("crill-mlp"), get("crill-mlp-figure13")) {
        out.push(Claim {
            claim: format!(
                "(Not a thesis claim: the two fig. 13 readings) the default reading `{}` performs at least as well as the other",
                a.module_training
            ),
            verdict: holds(rank(&[a, b]).first().is_some_and(|v| v.name == a.name)),
            evidence: format!("{}; {}; {}", brief(a), brief(b), welch_text(a, b)),
        });
    }
    out
}

/// MLP best, SRN second, SLP worst: `four` are the four module variants.
fn crill_ranking(four: &[&VariantReport]) -> Vec<Claim> {
    let ranked = rank(four);
    let order = ranked
        .iter()
        .map(|v| brief(v))
        .collect::<Vec<_>>()
        .join(" > ");
    let pos = |n: &str| ranked.iter().position(|v| v.name == n);
    let best = pos("crill-mlp") == Some(0);
    let mut ev = format!("ranking by completion, then mean ticks: {order}");
    if let (Some(a), Some(b)) = (ranked.first(), ranked.get(1)) {
        let _ = write!(ev, "; {}", welch_text(a, b));
    }
    let slp = four.iter().find(|v| v.name == "crill-slp");
    let worst = pos("crill-slp") == Some(3);
    let below = slp.is_some_and(|v| v.successes < v.runs);
    let others_full = four
        .iter()
        .filter(|v| v.name != "crill-slp")
        .all(|v| v.successes == v.runs);
    vec![
        Claim {
            claim: MLP_BEST.into(),
            verdict: holds(best),
            evidence: ev,
        },
        Claim {
            claim: SRN_SECOND.into(),
            verdict: holds(pos("crill-srn") == Some(1)),
            evidence: format!("ranking: {order}"),
        },
        Claim {
            claim: SLP_WORST.into(),
            verdict: holds(worst && below && others_full),
            evidence: format!(
                "SLP last: {worst}; SLP below 100%: {below}; all other variants at 100%: {others_full}; completion: {}",
                four.iter()
                    .map(|v| format!("{} {}/{}", v.name, v.successes, v.runs))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        },
    ]
}

/// The modality-limited variant `v` usually fails with at most two lights out.
fn modal_claim(v: &VariantReport) -> Claim {
    let early = v
        .ticks
        .iter()
        .zip(&v.furthest_light)
        .filter(|(t, f)| t.is_none() && **f <= 2)
        .count();
    let ok = v.success_rate() <= 0.5 && 2 * early > v.runs as usize;
    Claim {
        claim: MODAL_FAILS.into(),
        verdict: holds(ok),
        evidence: format!(
            "{}; {} of {} runs failed with at most 2 lights out; stuck on: {}",
            brief(v),
            early,
            v.runs,
            stuck_text(v)
        ),
    }
}

/// Table 6: MERGe v1 as good as Crill-MLP, ME fails, MERGe v2 faster but less reliable.
fn merge_claims(r: &Report) -> Vec<Claim> {
    let get = |n: &str| r.variant(n);
    let mut out = Vec::new();
    let (c, v1, v2, me) = (
        get("crill-mlp"),
        get("merge-v1"),
        get("merge-v2"),
        get("me"),
    );
    out.push(match (c, v1) {
        (Some(c), Some(v1)) => {
            let close_rate = v1.successes + 1 >= c.successes;
            let close_mean = match (c.mean_ticks, v1.mean_ticks) {
                (Some(a), Some(b)) => (b / a - 1.0).abs() <= 0.25,
                _ => false,
            };
            Claim {
                claim: "MERGe v1 is about as good as Crill-MLP (within one run of its completion, mean ticks within ±25%)".into(),
                verdict: holds(close_rate && close_mean),
                evidence: format!(
                    "{}; {}; ratio of means {}; {}",
                    brief(c),
                    brief(v1),
                    match (c.mean_ticks, v1.mean_ticks) {
                        (Some(a), Some(b)) => format!("{:.2}", b / a),
                        _ => "—".into(),
                    },
                    welch_text(c, v1)
                ),
            }
        }
        _ => not_tested("MERGe v1 is about as good as Crill-MLP", "crill-mlp and merge-v1"),
    });
    out.push(match me {
        Some(me) => {
            let stuck = stuck_counts(me);
            let mode = stuck.first().map(|s| s.0);
            let ok = me.success_rate() <= 0.25 && mode == Some(3);
            Claim {
                claim: "ME fails (thesis: 0% completion), usually around light 3".into(),
                verdict: holds(ok),
                evidence: format!("{}; failed runs stuck on: {}", brief(me), stuck_text(me)),
            }
        }
        None => not_tested("ME fails, usually around light 3", "me"),
    });
    out.push(match (v1, v2) {
        (Some(v1), Some(v2)) => {
            let faster = matches!((v2.mean_ticks, v1.mean_ticks), (Some(a), Some(b)) if a < b);
            let less = v2.successes < v1.successes;
            Claim {
                claim: "MERGe v2 is faster than v1 when it succeeds, but less reliable".into(),
                verdict: holds(faster && less),
                evidence: format!(
                    "{}; {}; faster: {faster}; less reliable: {less}; {}",
                    brief(v2),
                    brief(v1),
                    welch_text(v2, v1)
                ),
            }
        }
        _ => not_tested(
            "MERGe v2 is faster when it succeeds but less reliable",
            "merge-v1 and merge-v2",
        ),
    });
    out
}

/// The 1-D validation: the CRBP robot learns on-line and is punished less over time.
fn meeden_claims(r: &Report) -> Vec<Claim> {
    let get = |n: &str| r.variant(n);
    let mut out = Vec::new();
    if let (Some(l), Some(b)) = (get("meeden"), get("meeden-no-learning")) {
        let better = rank(&[l, b]).first().is_some_and(|v| v.name == l.name)
            && (l.successes > b.successes
                || matches!((l.mean_ticks, b.mean_ticks), (Some(x), Some(y)) if x < y));
        out.push(Claim {
            claim: "The CRBP robot learns the task on-line (meets the criterion more often or sooner than the same net without learning)".into(),
            verdict: holds(better),
            evidence: format!("{}; {}", brief(l), brief(b)),
        });
    }
    if let Some(l) = get("meeden") {
        let c = crate::report::plots::mean_curve(l, r.curve_bucket);
        if c.len() >= 4 {
            let k = (c.len() / 4).max(1);
            let first: f64 = c[..k].iter().map(|p| p.2).sum::<f64>() / k as f64;
            let last: f64 = c[c.len() - k..].iter().map(|p| p.2).sum::<f64>() / k as f64;
            out.push(Claim {
                claim: "Learning reduces punishment (bumping into the track's ends, moving away from the light): the punishment rate falls from the first to the last quarter of the run".into(),
                verdict: holds(last < first),
                evidence: format!("mean punishment rate, first quarter {first:.3}/tick, last quarter {last:.3}/tick"),
            });
        }
    }
    out
}

fn not_tested(claim: &str, what: &str) -> Claim {
    Claim {
        claim: claim.into(),
        verdict: Verdict::NotTested,
        evidence: format!("{what} not run (see --variants)"),
    }
}

fn stuck_text(v: &VariantReport) -> String {
    let c = stuck_counts(v);
    if c.is_empty() {
        "no failures".into()
    } else {
        c.iter()
            .map(|(l, n)| format!("light {l} ×{n}"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// The whole `report.md`.
pub fn report_md(exp: &Experiment, r: &Report) -> String {
    let mut s = String::new();
    md_heading(&mut s, exp, r);
    md_results(&mut s, exp, r);
    let notes = link_notes(r);
    if !notes.is_empty() {
        let _ = writeln!(s, "## Link\n");
        for n in notes {
            let _ = writeln!(s, "- {n}");
        }
        let _ = writeln!(s);
    }
    md_lights(&mut s, r);
    s.push_str(&super::laps::markdown(r));
    md_modules(&mut s, r);
    md_welch(&mut s, r);
    md_pictures(&mut s, r);
    md_claims(&mut s, r);
    s
}

/// The title, what ran, the shard note and the command that reproduces it.
fn md_heading(s: &mut String, exp: &Experiment, r: &Report) {
    let _ = writeln!(s, "# {}\n", exp.title);
    let _ = writeln!(
        s,
        "Experiment `{}` on world `{}`: {} runs per variant, seed {}, tick limit {}, transport `{}`.  \n\
         Success: {}. Reference optimum: {}.",
        r.experiment,
        r.world,
        r.runs_per_variant,
        r.seed,
        r.tick_limit,
        r.transport,
        if r.goal == "final-light" {
            "the final light extinguished".to_string()
        } else {
            r.goal.clone()
        },
        r.optimal_ticks.map_or_else(
            || "none (not a light-sequence world)".to_string(),
            |o| format!("{o} ticks")
        )
    );
    if let Some(sh) = r.shard {
        let _ = writeln!(
            s,
            "\n**This is shard {}/{} only** — join the shards with `host-sim merge-results`.",
            sh.index, sh.count
        );
    }
    let _ = writeln!(
        s,
        "\nReproduce: `host-sim experiment {} --runs {} --seed {} --tick-limit {}{}{}{}`\n",
        r.experiment,
        r.runs_per_variant,
        r.seed,
        r.tick_limit,
        if r.laps > 1 {
            format!(" --laps {}", r.laps)
        } else {
            String::new()
        },
        r.overrides
            .iter()
            .map(|o| format!(" --set {o}"))
            .collect::<String>(),
        if r.world_origin != format!("builtin:{}", exp.default_world) {
            format!(
                " --world {}",
                r.world_origin
                    .strip_prefix("builtin:")
                    .unwrap_or(&r.world_origin)
            )
        } else {
            String::new()
        }
    );
}

/// Our table beside the thesis' rows, the variants' summaries and the caveat on the world.
fn md_results(s: &mut String, exp: &Experiment, r: &Report) {
    let table = exp.thesis_table.unwrap_or("the thesis");
    let _ = writeln!(s, "## Results beside {table}\n");
    let _ = writeln!(
        s,
        "| variant | thesis row | thesis completed | thesis mean | thesis s.d. | completed | mean ticks | s.d. | median | min–max | mean / optimum |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|");
    for v in &r.variants {
        let t = exp.thesis_row(&v.name);
        let xs = v.success_ticks();
        let minmax = if xs.is_empty() {
            "—".to_string()
        } else {
            format!(
                "{:.0}–{:.0}",
                xs.iter().copied().fold(f64::INFINITY, f64::min),
                xs.iter().copied().fold(f64::NEG_INFINITY, f64::max)
            )
        };
        // with laps, ticks are of all laps: × optimum is per lap (the Laps section)
        let ratio = match (v.mean_ticks, r.optimal_ticks) {
            (Some(m), Some(o)) if o > 0 && r.laps <= 1 => format!("{:.2}", m / f64::from(o)),
            _ => "—".into(),
        };
        let _ = writeln!(
            s,
            "| `{}` | {} | {} | {} | {} | {}/{} ({}) | {} | {} | {} | {} | {} |",
            v.name,
            t.map_or("—", |t| t.label),
            t.and_then(|t| t.completed_pct)
                .map_or_else(|| "—".to_string(), |p| format!("{p:.0}%")),
            t.and_then(|t| t.mean)
                .map_or_else(|| "—".to_string(), |m| format!("{m:.2}")),
            t.and_then(|t| t.sd)
                .map_or_else(|| "—".to_string(), |m| format!("{m:.2}")),
            v.successes,
            v.runs,
            pct(v),
            f1(v.mean_ticks),
            f1(v.sd_ticks),
            f1(stats::median(&xs)),
            minmax,
            ratio
        );
    }
    let _ = writeln!(s);
    for v in &r.variants {
        if let Some(var) = exp.variant(&v.name) {
            let _ = writeln!(
                s,
                "- `{}`: {} (controller `{}`, fig. 13 reading `{}`, gate rule `{}`).",
                v.name, var.summary, v.controller, v.module_training, v.gate_rule
            );
        }
    }
    let _ = writeln!(
        s,
        "\nMeans and s.d. are over successful runs (sample s.d., n − 1). The thesis' world (figs. 14–15) is lost; \
         ours is `{}` (docs/WORLD-FORMAT.md), so absolute tick counts are not comparable — compare the shape: \
         completion, ranking, and the ratio to the world's reference optimum.\n",
        r.world
    );
}

/// When each light went out and where failed runs got stuck (light-sequence worlds only).
fn md_lights(s: &mut String, r: &Report) {
    if r.light_count > 0 {
        let _ = writeln!(s, "## Progress through the lights\n");
        let _ = writeln!(
            s,
            "Mean tick at which each light went out (over the runs that got there; count in brackets), and where failed runs got stuck (the light they were seeking).\n"
        );
        let _ = write!(s, "| variant |");
        for i in 1..=r.light_count {
            let _ = write!(s, " light {i} |");
        }
        let _ = writeln!(s, " failed runs stuck on |");
        let _ = write!(s, "|---|");
        for _ in 0..r.light_count {
            let _ = write!(s, "---|");
        }
        let _ = writeln!(s, "---|");
        for v in &r.variants {
            let _ = write!(s, "| `{}` |", v.name);
            for i in 0..r.light_count as usize {
                let xs: Vec<f64> = v
                    .light_ticks
                    .iter()
                    .filter_map(|l| l.get(i).map(|&t| f64::from(t)))
                    .collect();
                let _ = write!(s, " {} ({}) |", f1(stats::mean(&xs)), xs.len());
            }
            let _ = writeln!(s, " {} |", stuck_text(v));
        }
        let _ = writeln!(s);
    }
}

/// Which module / expert drove, and the bumps (controllers with modules only).
fn md_modules(s: &mut String, r: &Report) {
    if r.variants
        .iter()
        .any(|v| v.module_ticks.iter().any(|m| !m.is_empty()))
    {
        let _ = writeln!(s, "## Which module / expert drove\n");
        let _ = writeln!(
            s,
            "Share of ticks each module (Crill: touch, range, light) or expert (ME/MERGe: the expert with the largest gate share, as the firmware reports it) drove, mean over runs; and bumping steps per run.\n"
        );
        let _ = writeln!(
            s,
            "| variant | module 1 | module 2 | module 3 | bumps / run |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|");
        for v in &r.variants {
            let mut share = [0.0f64; 3];
            let mut n = 0.0;
            for m in &v.module_ticks {
                let tot: u32 = m.iter().sum();
                if tot > 0 {
                    for (k, x) in m.iter().take(3).enumerate() {
                        share[k] += f64::from(*x) / f64::from(tot);
                    }
                    n += 1.0;
                }
            }
            let bumps: Vec<f64> = v.bumps.iter().map(|&b| f64::from(b)).collect();
            if n > 0.0 {
                let _ = writeln!(
                    s,
                    "| `{}` | {:.1}% | {:.1}% | {:.1}% | {} |",
                    v.name,
                    100.0 * share[0] / n,
                    100.0 * share[1] / n,
                    100.0 * share[2] / n,
                    f1(stats::mean(&bumps))
                );
            } else {
                let _ = writeln!(
                    s,
                    "| `{}` | — | — | — | {} |",
                    v.name,
                    f1(stats::mean(&bumps))
                );
            }
        }
        let _ = writeln!(s);
    }
}

/// Welch's t-tests between every pair of variants.
fn md_welch(s: &mut String, r: &Report) {
    let _ = writeln!(s, "## Welch's t-tests between variants\n");
    let _ = writeln!(
        s,
        "Two-sided, unequal variances, on the ticks of successful runs; df by Welch–Satterthwaite. \
         Undefined where a variant has fewer than two successes.\n"
    );
    let _ = writeln!(s, "| A | B | mean A | mean B | t | df | p |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|");
    for (i, a) in r.variants.iter().enumerate() {
        for b in r.variants.iter().skip(i + 1) {
            match stats::welch(&a.success_ticks(), &b.success_ticks()) {
                Some(w) => {
                    let _ = writeln!(
                        s,
                        "| `{}` | `{}` | {} | {} | {:.3} | {:.2} | {} |",
                        a.name,
                        b.name,
                        f1(a.mean_ticks),
                        f1(b.mean_ticks),
                        w.t,
                        w.df,
                        p_text(w.p)
                    );
                }
                None => {
                    let _ = writeln!(
                        s,
                        "| `{}` | `{}` | {} | {} | — | — | — |",
                        a.name,
                        b.name,
                        f1(a.mean_ticks),
                        f1(b.mean_ticks)
                    );
                }
            }
        }
    }
    let _ = writeln!(s);
}

/// Links to the pictures `write_dir` draws.
fn md_pictures(s: &mut String, r: &Report) {
    let _ = writeln!(s, "## Pictures\n");
    if r.light_count > 0 {
        let _ = writeln!(s, "![ticks per variant](ticks-boxplot.png)\n");
    }
    let _ = writeln!(s, "![learning curves](learning-curves.png)\n");
    for v in &r.variants {
        if let Some(i) = v.typical_run() {
            let _ = writeln!(
                s,
                "![`{}` run {i}, closest to the median](trajectory-{}.png)\n",
                v.name, v.name
            );
        }
    }
}

/// "Reproduction, honestly": every thesis claim judged ([`claims`]).
fn md_claims(s: &mut String, r: &Report) {
    let cl = claims(r);
    if !cl.is_empty() {
        let _ = writeln!(s, "## Reproduction, honestly\n");
        let _ = writeln!(
            s,
            "Each thesis finding judged from this run's numbers (the criteria are in docs/EXPERIMENTS.md). \
             Where a finding does not hold, docs/EXPERIMENTS.md records what we found out about why.\n"
        );
        for c in &cl {
            let _ = writeln!(s, "- {} — {}. {}", c.claim, c.verdict.text(), c.evidence);
        }
        let _ = writeln!(s);
    }
}

/// Writes the `--out` directory (see the module docs); `traces` are the typical
/// trajectories of the variants (by name) in `world`.
///
/// # Errors
/// A file could not be written.
pub fn write_dir(
    exp: &Experiment,
    r: &Report,
    dir: &Path,
    world: &World,
    traces: &[(String, Trace)],
) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let w = |name: &str, text: String| {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(|e| format!("cannot write {}: {e}", p.display()))
    };
    w("report.json", super::json::to_string(r))?;
    w("runs.csv", super::csv::to_string(r))?;
    let thesis = |n: &str| exp.thesis_row(n).and_then(|t| t.mean);
    if r.light_count > 0 {
        super::plots::box_plot(r, &thesis)
            .save(dir.join("ticks-boxplot.png"))
            .map_err(io)?;
    }
    super::plots::learning_curves(r)
        .save(dir.join("learning-curves.png"))
        .map_err(io)?;
    if r.laps > 1 {
        w("laps.csv", super::laps::csv(r))?;
        super::laps::curve(r)
            .save(dir.join("laps-curve.png"))
            .map_err(io)?;
    }
    for (name, trace) in traces {
        super::plots::trajectory(world, trace)
            .save(dir.join(format!("trajectory-{name}.png")))
            .map_err(io)?;
    }
    w("report.md", report_md(exp, r))?;
    Ok(())
}
