//! The studies' outputs: the summary table, the Markdown report that sets our results
//! beside the thesis' findings finding by finding, the charts (like
//! figs. 27 and 29) and example trajectories (like fig. 28).
//!
//! Every verdict in the report is computed from the results; nothing is written in
//! advance.

use std::fmt::Write as _;
use std::path::Path;

use super::chart::{Series, score_chart};
use super::experiment::{
    ALPHA, DelayedError, LateralScore, NetName, NetSpec, Point, RepeatScore, Settings, StudyReport,
    binomial_p, score,
};
use super::{study1, study2};
use crate::report::stats;

fn gain_text(g: Option<f32>) -> String {
    g.map_or_else(|| "-".to_string(), |g| format!("{g}"))
}

/// The (net, gain) pairs of a report, in order.
fn keys(r: &StudyReport) -> Vec<(String, Option<f32>)> {
    let mut k: Vec<(String, Option<f32>)> = Vec::new();
    for p in &r.points {
        if !k.iter().any(|(n, g)| *n == p.net && *g == p.gain) {
            k.push((p.net.clone(), p.gain));
        }
    }
    k
}

fn label(net: &str, gain: Option<f32>) -> String {
    match gain {
        Some(g) => format!("{net} g={g}"),
        None => net.to_string(),
    }
}

/// A table of scores: one row per net and gain, one column per delay.
pub fn summary_table(r: &StudyReport) -> String {
    let mut s = String::new();
    let delays: Vec<u32> = r.settings.delays.clone();
    let _ = writeln!(
        s,
        "{} — score = 2 x fraction correct - 1 ({} = {})",
        r.experiment,
        if r.experiment == study1::NAME {
            "columns: delay"
        } else {
            "columns: go-signal step"
        },
        delays
            .iter()
            .map(|d| d.to_string())
            .collect::<Vec<_>>()
            .join(" ")
    );
    for (net, gain) in keys(r) {
        let _ = write!(s, "{:<14}", label(&net, gain));
        for p in r.series(&net, gain) {
            let mark = if p.above_chance { '*' } else { ' ' };
            let _ = write!(s, " {:>5.2}{mark}", p.score);
        }
        s.push('\n');
    }
    let _ = writeln!(s, "(* above chance, one-sided binomial p < {ALPHA})");
    for d in &r.depth {
        let _ = writeln!(
            s,
            "depth of memory {}: {} (falls to chance at {})",
            label(&d.net, d.gain),
            d.depth,
            d.falls_to_chance_at
                .map_or_else(|| "never".to_string(), |x| x.to_string())
        );
    }
    s
}

/// The chart of a report: one line per net and gain; `bold` highlights one; `choice`:
/// the forced-choice score instead of the U-turn score.
pub fn chart_of(
    r: &StudyReport,
    bold: Option<(&str, Option<f32>)>,
    only: &[(String, Option<f32>)],
    choice: bool,
) -> crate::draw::Canvas {
    let series: Vec<Series> = keys(r)
        .into_iter()
        .filter(|k| only.is_empty() || only.contains(k))
        .map(|(net, gain)| Series {
            label: label(&net, gain),
            points: r
                .series(&net, gain)
                .iter()
                .map(|p| {
                    (
                        f64::from(p.delay),
                        if choice { p.choice_score } else { p.score },
                    )
                })
                .collect(),
            bold: bold.is_some_and(|(n, g)| n == net && g == gain),
        })
        .collect();
    let what = if choice {
        "forced-choice score"
    } else {
        "score"
    };
    if r.experiment == study1::NAME {
        score_chart(
            &format!("Study 1: enhanced SRN, {what} by delay (cf. fig. 27)"),
            "delay from losing the stimulus to the turn (steps)",
            &series,
            None,
        )
    } else {
        let td = r.settings.train_delay.unwrap_or(5);
        score_chart(
            &format!("Study 2: {what} by go-signal step (cf. fig. 29)"),
            "go-signal step after losing the stimulus (test)",
            &series,
            Some((f64::from(td), "trained")),
        )
    }
}

/// The U-turn score chart ([`chart_of`]).
pub fn chart(
    r: &StudyReport,
    bold: Option<(&str, Option<f32>)>,
    only: &[(String, Option<f32>)],
) -> crate::draw::Canvas {
    chart_of(r, bold, only, false)
}

fn pct(a: u32, b: u32) -> String {
    if b == 0 {
        "–".to_string()
    } else {
        format!("{:.0}%", 100.0 * f64::from(a) / f64::from(b))
    }
}

fn sum<'a>(ps: impl Iterator<Item = &'a Point>, f: impl Fn(&Point) -> u32) -> u32 {
    ps.map(f).sum()
}

/// The Markdown report (see the module docs) of a run that took `secs` seconds.
pub fn report_md(r: &StudyReport, s: &Settings, secs: f64) -> String {
    report_md_timed(r, s, Some(secs))
}

/// The Markdown report; `secs`: the run time, `None` for a report joined from shards
/// by `merge-results` (its one line that differs from the unsharded run's).
pub fn report_md_timed(r: &StudyReport, s: &Settings, secs: Option<f64>) -> String {
    let mut m = String::new();
    let st = &r.settings;
    let study1 = r.experiment == study1::NAME;
    let _ = writeln!(
        m,
        "# {} — {}\n",
        r.experiment,
        if study1 {
            "memory depth of the enhanced SRN (thesis ch. 9, study 1)"
        } else {
            "temporal generalisation with a go-signal (thesis ch. 9, study 2)"
        }
    );
    let _ = writeln!(
        m,
        "Seed {}, {} training seed(s) per {}, test starts at lateral offsets {:?} in both \
         worlds, demonstrations from {:?}; training (recipe `{}`, {}): phase 1 lr {} momentum {} \
         (≤ {} epochs), phase 2 lr {} momentum {} (≤ {} epochs, start: {:?}), decision-frame \
         weight {}, weights ±{}, no bias; \
         controllers reached {}; verdict = direction of the first net {}×45° turn within {} \
         ticks.\n",
        r.seed,
        st.seeds,
        if study1 { "point" } else { "net" },
        st.laterals,
        st.train_laterals,
        st.recipe.name(),
        st.train.training.name(),
        st.train.phase1.lr,
        st.train.phase1.momentum,
        st.train.phase1.epochs,
        st.train.phase2.lr,
        st.train.phase2.momentum,
        st.train.phase2.epochs,
        st.train.phase2_start,
        st.train.decision_weight,
        st.train.init_weight,
        match st.path.as_str() {
            "direct" => "in-process (direct)".to_string(),
            p => format!(
                "through the firmware's control loop over `{p}` (weights restored as a checkpoint)"
            ),
        },
        st.judge_steps,
        st.tick_limit,
    );
    match secs {
        Some(secs) => {
            let _ = writeln!(m, "Run time {secs:.1} s with {} job(s).\n", s.jobs);
        }
        None => {
            let _ = writeln!(
                m,
                "Joined from shards with `merge-results` (run times: the shards' own).\n"
            );
        }
    }
    let _ = writeln!(
        m,
        "Score = 2 × (fraction of tests whose U-turn went the right way) − 1; chance = 0; \
         a test without a U-turn counts as not correct (so a net that never turns scores \
         −1). *Choice* is the forced choice at the decision tick (the tick the teacher turned \
         / the go-signal flashed): which of the two turn outputs was larger — chance 0 \
         whatever the net's threshold (a test that never reaches that tick counts as not \
         correct). ★ = above chance (one-sided binomial p < {ALPHA}).\n"
    );
    let _ = writeln!(
        m,
        "![chart]({0}-chart.png)\n\nThe forced choice at the decision tick: \
         ![choice]({0}-choice.png)\n",
        if study1 { "study1" } else { "study2" }
    );
    // the table
    let _ = writeln!(m, "## Results\n");
    let _ = write!(
        m,
        "| net | gain | {} |",
        if study1 { "delay" } else { "go step" }
    );
    let _ = writeln!(
        m,
        " tests | correct | score | choice | no turn | early turn |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|---|---|");
    for p in &r.points {
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {} | {:.2}{} | {:.2} | {} | {} |",
            p.net,
            gain_text(p.gain),
            p.delay,
            p.tests,
            p.correct,
            p.score,
            if p.above_chance { " ★" } else { "" },
            p.choice_score,
            p.no_turn,
            p.early
        );
    }
    m.push('\n');
    if study1 {
        study1_findings(&mut m, r);
    } else {
        study2_findings(&mut m, r);
    }
    common_notes(&mut m, r);
    m
}

/// The verdict of a finding that compares nets, gains or delays: only testable when
/// something scores above chance.
fn relative_verdict(r: &StudyReport, holds: bool, partly: bool) -> &'static str {
    if r.points.iter().any(|p| p.above_chance) {
        verdict(holds, partly)
    } else {
        "**cannot be tested** (no point scores above chance, so there is no effect to compare)"
    }
}

fn verdict(holds: bool, partly: bool) -> &'static str {
    if holds {
        "**holds**"
    } else if partly {
        "**partly**"
    } else {
        "**does not hold**"
    }
}

/// Finding 1's aside: the scores from the aisle centre alone — the start the
/// demonstrations were driven from, and the thesis' reading of fig. 27 if its lateral
/// starts were only the later repeats of successes (finding 6). Empty when the centre
/// was not tested or is the only start.
fn centre_only(r: &StudyReport) -> String {
    let centre = |p: &Point| p.by_lateral.iter().find(|l| l.lateral == 0.0).copied();
    let with: Vec<(&Point, LateralScore)> = r
        .points
        .iter()
        .filter_map(|p| centre(p).map(|c| (p, c)))
        .collect();
    if with.is_empty() || with.iter().all(|(p, c)| c.tests == p.tests) {
        return String::new();
    }
    let above = with
        .iter()
        .filter(|(_, c)| binomial_p(c.correct, c.tests) < ALPHA)
        .count();
    let short: Vec<&LateralScore> = with
        .iter()
        .filter(|(p, _)| p.delay <= 3)
        .map(|(_, c)| c)
        .collect();
    let (c, t) = (
        short.iter().map(|l| l.correct).sum::<u32>(),
        short.iter().map(|l| l.tests).sum::<u32>(),
    );
    let best = with
        .iter()
        .max_by(|a, b| score(a.1.correct, a.1.tests).total_cmp(&score(b.1.correct, b.1.tests)))
        .map(|(p, l)| {
            format!(
                "{:.2} (g={}, delay {}: {} of {})",
                score(l.correct, l.tests),
                gain_text(p.gain),
                p.delay,
                l.correct,
                l.tests
            )
        })
        .unwrap_or_default();
    format!(
        " From the aisle centre alone (the demonstrations' start; the thesis repeated its \
         successes from other starts afterwards, finding 6): {above} of {} points above \
         chance, {c} of {t} U-turns correct at delays ≤ 3 ({}), best {best}; the verdict \
         is on the full design.",
        with.len(),
        pct(c, t)
    )
}

fn study1_findings(m: &mut String, r: &StudyReport) {
    let _ = writeln!(m, "## The thesis' findings beside ours\n");
    let above: Vec<&Point> = r.points.iter().filter(|p| p.above_chance).collect();
    let short: Vec<&Point> = r.points.iter().filter(|p| p.delay <= 3).collect();
    let short_above = short.iter().filter(|p| p.above_chance).count();
    let _ = writeln!(
        m,
        "1. *\"Clearly, this SRN has some ability to handle long-term dependencies\" over delays \
         1–20 (fig. 27).* Ours: {} of {} (gain, delay) points score above chance; at delays ≤ 3 \
         {} of {}. Best score {:.2}.{} — {}\n",
        above.len(),
        r.points.len(),
        short_above,
        short.len(),
        r.points
            .iter()
            .map(|p| p.score)
            .fold(f64::NEG_INFINITY, f64::max),
        centre_only(r),
        verdict(
            !above.is_empty() && short_above * 2 >= short.len(),
            !above.is_empty()
        )
    );
    let depths: Vec<f64> = r.depth.iter().map(|d| f64::from(d.depth)).collect();
    let mean_depth = stats::mean(&depths).unwrap_or(0.0);
    let _ = writeln!(
        m,
        "2. *Mean best depth of memory about five steps (the go-signal delay of study 2 was \
         chosen from it).* Ours (the largest delay up to which every delay scores above \
         chance): {}; mean {:.1}. — {}\n",
        r.depth
            .iter()
            .map(|d| format!(
                "g={} → {} (falls to chance at {})",
                gain_text(d.gain),
                d.depth,
                d.falls_to_chance_at
                    .map_or_else(|| "no tested delay".to_string(), |x| x.to_string())
            ))
            .collect::<Vec<_>>()
            .join("; "),
        mean_depth,
        verdict((3.0..=8.0).contains(&mean_depth), mean_depth >= 1.0)
    );
    let lo: Vec<&Point> = r.points.iter().filter(|p| p.delay <= 10).collect();
    let hi: Vec<&Point> = r.points.iter().filter(|p| p.delay > 10).collect();
    let spread = |ps: &[&Point]| {
        let v: Vec<f64> = ps.iter().map(|p| p.score).collect();
        stats::sd(&v).unwrap_or(0.0)
    };
    let _ = writeln!(
        m,
        "3. *\"The longer the temporal dependency in the training set, the more erratic was the \
         behaviour\".* Ours: score s.d. over points {:.2} at delays ≤ 10, {:.2} above 10; \
         tests without a U-turn {} / {} vs {} / {}. — {}\n",
        spread(&lo),
        spread(&hi),
        sum(lo.iter().copied(), |p| p.no_turn),
        sum(lo.iter().copied(), |p| p.tests),
        sum(hi.iter().copied(), |p| p.no_turn),
        sum(hi.iter().copied(), |p| p.tests),
        relative_verdict(r, !hi.is_empty() && spread(&hi) > spread(&lo), false)
    );
    let far: Vec<&Point> = r.points.iter().filter(|p| p.delay >= 15).collect();
    let near: Vec<&Point> = r.points.iter().filter(|p| p.delay < 15).collect();
    let e_far = sum(far.iter().copied(), |p| p.early);
    let t_far = sum(far.iter().copied(), |p| p.tests);
    let e_near = sum(near.iter().copied(), |p| p.early);
    let t_near = sum(near.iter().copied(), |p| p.tests);
    let _ = writeln!(
        m,
        "4. *\"Tests at the far end of the range often led to the robot turning before it had \
         passed the notch in one of the environments\".* Ours: first turn before the stimulus \
         was lost in {} of {} tests at delays ≥ 15 ({}), {} of {} below ({}). — {}\n",
        e_far,
        t_far,
        pct(e_far, t_far),
        e_near,
        t_near,
        pct(e_near, t_near),
        verdict(
            t_far > 0 && e_far * 4 >= t_far && e_far * t_near > e_near * t_far,
            t_far > 0 && e_far > 0
        )
    );
    let mid: Vec<&Point> = r
        .points
        .iter()
        .filter(|p| (6..=14).contains(&p.delay) && !p.above_chance)
        .collect();
    let pairs = sum(mid.iter().copied(), |p| p.pairs);
    let same = sum(mid.iter().copied(), |p| p.same_both);
    let _ = writeln!(
        m,
        "5. *\"Unsuccessful tests in the middle of the range usually merely led to the robot \
         turning in the same direction in both environments\".* Ours: in the points at delays \
         6–14 that are not above chance, {} of {} (seed, lateral) pairs turned the same way in \
         both worlds ({}); the rest include runs that made no U-turn at all. — {}\n",
        same,
        pairs,
        pct(same, pairs),
        verdict(pairs > 0 && same * 2 > pairs, same > 0)
    );
    lateral_finding(m, r, 6);
    phase1_finding(m, r, 7);
}

/// The repeats of every point summed per |offset| and side (`lateral` holds the offset),
/// away-side first, by offset.
fn repeat_rows(r: &StudyReport) -> Vec<RepeatScore> {
    let mut rows: Vec<RepeatScore> = Vec::new();
    for x in r.points.iter().flat_map(|p| &p.repeats) {
        RepeatScore::add_to(
            &mut rows,
            x.lateral.abs(),
            x.towards_stimulus,
            x.tests,
            x.correct,
        );
    }
    rows.sort_by(|a, b| {
        a.towards_stimulus
            .cmp(&b.towards_stimulus)
            .then(a.lateral.total_cmp(&b.lateral))
    });
    rows
}

/// `(holds, partly)` for the thesis' "repeated … with the exception of starting points
/// very close to the wall containing the stimulus": it holds when every offset away
/// from the wall repeats and every offset towards it repeats but the largest (the
/// "very close" one, excused); partly when only the away side repeats. No rows, or no
/// away rows: neither.
fn repeat_verdict(rows: &[RepeatScore]) -> (bool, bool) {
    let any_away = rows.iter().any(|y| !y.towards_stimulus);
    let away_ok = rows
        .iter()
        .filter(|y| !y.towards_stimulus)
        .all(RepeatScore::repeated);
    let max_towards = rows
        .iter()
        .filter(|y| y.towards_stimulus)
        .map(|y| y.lateral)
        .fold(0.0f64, f64::max);
    let towards_ok = rows
        .iter()
        .filter(|y| y.towards_stimulus && y.lateral < max_towards)
        .all(RepeatScore::repeated);
    (any_away && away_ok && towards_ok, any_away && away_ok)
}

fn lateral_finding(m: &mut String, r: &StudyReport, n: usize) {
    // The thesis' check: runs that succeeded from the demonstrated start (the centre),
    // repeated from other lateral starts — split by the start's side, because its
    // exception is "starting points very close to the wall containing the stimulus".
    // Summed over every point (a point without successes from the centre adds nothing).
    let rows = repeat_rows(r);
    let nets: u32 = r.points.iter().map(|p| p.centre_successes).sum();
    let (holds, partly) = repeat_verdict(&rows);
    let text = if rows.is_empty() {
        "no net turned the right way from the centre in both worlds, so there is no success to repeat".to_string()
    } else {
        let part = |towards: bool| {
            rows.iter()
                .filter(|y| y.towards_stimulus == towards)
                .map(|y| {
                    let (c, t) = (y.correct, y.tests);
                    format!("{} units: {c} of {t} ({})", y.lateral, pct(c, t))
                })
                .collect::<Vec<_>>()
                .join(", ")
        };
        format!(
            "of the {nets} nets that turned the right way from the centre in both worlds, tests from starts *away from* the stimulus wall turned the right \
             way again at {}; from starts *towards* it at {}",
            part(false),
            part(true)
        ) + if r.experiment == study1::NAME {
            " (a repeat counts when it is above chance, p < 0.05; from a start away from the \
             stimulus wall the aisle itself looks wider on the stimulus side all the way, as \
             the notch does, so those repeats need no memory — the starts towards the wall \
             are the test)"
        } else {
            " (a repeat counts when it is above chance, p < 0.05)"
        }
    };
    let _ = writeln!(
        m,
        "{n}. *Success was repeated from different lateral starting points, except very close to \
         the wall with the stimulus.* Ours, {text}. — {}\n",
        verdict(holds, partly)
    );
}

fn phase1_finding(m: &mut String, r: &StudyReport, n: usize) {
    // Study 2 repeats each net's phase-1 checks in every go-step point: count one.
    let first = r.settings.delays.first().copied();
    let pts: Vec<&Point> = if r.experiment == study2::NAME {
        r.points.iter().filter(|p| Some(p.delay) == first).collect()
    } else {
        r.points.iter().collect()
    };
    let c = sum(pts.iter().copied(), |p| p.phase1_correct);
    let t = sum(pts.iter().copied(), |p| p.phase1_tests);
    let _ = writeln!(
        m,
        "{n}. *First-phase training (one environment at a time, tested in the same \
         environment) \"proved to be a relatively trivial problem for all the controllers\".* \
         Ours: the phase-1 nets made the right U-turn in their own world in {c} of {t} checks \
         ({}). — {}\n",
        pct(c, t),
        verdict(t > 0 && c * 10 >= t * 9, c * 2 > t)
    );
}

fn mean_score(r: &StudyReport, net: &str, gain: Option<f32>, skip: Option<u32>) -> f64 {
    let v: Vec<f64> = r
        .series(net, gain)
        .iter()
        .filter(|p| Some(p.delay) != skip)
        .map(|p| p.score)
        .collect();
    stats::mean(&v).unwrap_or(0.0)
}

fn study2_findings(m: &mut String, r: &StudyReport) {
    let _ = writeln!(m, "## The thesis' findings beside ours\n");
    let td = r.settings.train_delay;
    // The thesis' findings are about its nets: an extension's points (esrn-16) are in
    // the table and charts, not here.
    let ks: Vec<(String, Option<f32>)> = keys(r)
        .into_iter()
        .filter(|(n, _)| NetName::from_name(n).is_none_or(NetName::is_thesis))
        .collect();
    let mut general = Vec::new();
    for (net, gain) in &ks {
        let n_above = r
            .series(net, *gain)
            .iter()
            .filter(|p| Some(p.delay) != td && p.above_chance)
            .count();
        general.push((label(net, *gain), n_above));
    }
    let comparison: Vec<&(String, usize)> = general
        .iter()
        .filter(|(l, _)| !l.starts_with("esrn") || l == "esrn g=0.3")
        .collect();
    let all_some = !comparison.is_empty() && comparison.iter().all(|(_, n)| *n > 0);
    let _ = writeln!(
        m,
        "1. *\"All the networks had some temporal generalisation ability\" (fig. 29).* Ours: go \
         steps other than the trained one ({}) scoring above chance — {}. — {}\n",
        td.map_or_else(|| "?".into(), |d| d.to_string()),
        general
            .iter()
            .map(|(l, n)| format!("{l}: {n}"))
            .collect::<Vec<_>>()
            .join(", "),
        verdict(all_some, comparison.iter().any(|(_, n)| *n > 0))
    );
    let esrn: Vec<(f32, f64)> = ks
        .iter()
        .filter(|(n, g)| n == "esrn" && g.is_some())
        .map(|(n, g)| (g.unwrap_or(0.0), mean_score(r, n, *g, td)))
        .collect();
    if esrn.len() > 1 {
        let best =
            esrn.iter().copied().fold(
                (0.0f32, f64::NEG_INFINITY),
                |a, b| if b.1 > a.1 { b } else { a },
            );
        let rising: Vec<(f32, f64)> = esrn.iter().copied().filter(|(g, _)| *g > 0.3).collect();
        let falls = !rising.is_empty()
            && rising.iter().all(|(_, s)| {
                *s < esrn
                    .iter()
                    .find(|(g, _)| (*g - 0.3).abs() < 1e-6)
                    .map_or(f64::INFINITY, |x| x.1)
            });
        let _ = writeln!(
            m,
            "2. *Enhanced SRN: gain 0.3 \"produced the most noticeable effects but generalisation \
             tended to disappear as the gain was increased\".* Ours, mean score over the untrained \
             go steps per gain: {}; best g={}. — {}\n",
            esrn.iter()
                .map(|(g, s)| format!("g={g}: {s:.2}"))
                .collect::<Vec<_>>()
                .join(", "),
            best.0,
            relative_verdict(
                r,
                (best.0 - 0.3).abs() < 1e-6 && falls,
                (best.0 - 0.3).abs() < 1e-6 || falls
            )
        );
    }
    let mut means: Vec<(String, f64)> = ks
        .iter()
        .filter(|(n, g)| n != "esrn" || *g == Some(0.3))
        .map(|(n, g)| (label(n, *g), mean_score(r, n, *g, td)))
        .collect();
    means.sort_by(|a, b| b.1.total_cmp(&a.1));
    let rank = |name: &str| means.iter().position(|(l, _)| l == name);
    let table = means
        .iter()
        .map(|(l, s)| format!("{l} {s:.2}"))
        .collect::<Vec<_>>()
        .join(" > ");
    if let Some(k) = rank("narx") {
        let _ = writeln!(
            m,
            "3. *\"The reasonable performance of the NARX network (with three output feedback \
             delay lines) was surprising\".* Ours, nets by mean score over the untrained go \
             steps: {table}; NARX ranks {} of {}. — {}\n",
            k + 1,
            means.len(),
            relative_verdict(
                r,
                k < means.len().div_ceil(2) && means[k].1 > 0.0,
                k < means.len().div_ceil(2)
            )
        );
    }
    if let Some(k) = rank("hybrid") {
        let _ = writeln!(
            m,
            "4. *\"The generalization ability overall was somewhat disappointing, particularly in \
             the case of the hybrid network\".* Ours: the hybrid ranks {} of {} (mean {:.2}); \
             overall mean over all nets {:.2}. — {}\n",
            k + 1,
            means.len(),
            means[k].1,
            stats::mean(&means.iter().map(|x| x.1).collect::<Vec<_>>()).unwrap_or(0.0),
            relative_verdict(r, k + 1 == means.len(), k + 1 > means.len() / 2)
        );
    }
    lateral_finding(m, r, 5);
    phase1_finding(m, r, 6);
}

fn common_notes(m: &mut String, r: &StudyReport) {
    let tests = sum(r.points.iter(), |p| p.tests);
    let no_turn = sum(r.points.iter(), |p| p.no_turn);
    let choice = sum(r.points.iter(), |p| p.choice_correct);
    let wrong: Vec<f64> = r.points.iter().map(|p| p.train_wrong).collect();
    let _ = writeln!(m, "## Notes, honestly\n");
    let _ = writeln!(
        m,
        "- Over all points {} of {} tests made no U-turn at all ({}); the forced choice at the \
         decision tick was right in {} ({}), where chance is 50%. A net that keeps no memory of \
         the stimulus sees the same inputs at the decision tick in both worlds and is trained \
         towards both turns there, so its two turn outputs settle near their mean (≈ 0.5, just \
         below the threshold): it then does not turn, rather than turning the same way in both \
         worlds as the thesis' failing nets did.",
        no_turn,
        tests,
        pct(no_turn, tests),
        choice,
        pct(choice, tests)
    );
    let _ = writeln!(
        m,
        "- After phase 2 the nets reproduce their training sets teacher-forced except for a \
         mean {:.1}% of frames (the turn frames whose right answer depends on memory).",
        100.0 * stats::mean(&wrong).unwrap_or(0.0)
    );
    let _ = writeln!(
        m,
        "- The thesis' worlds (figs. 24–26), robot geometry and epoch counts are lost; ours are \
         documented in docs/WORLD-FORMAT.md and docs/DELAYED.md. The numbers of fig. 27 / 29 \
         are lost too, so only the shape of the findings can be compared."
    );
    // Said only where it explains what happened: many tests without a U-turn.
    if r.experiment == study1::NAME && no_turn * 4 > tests {
        let _ = writeln!(
            m,
            "- Study 1 has no go-signal: the net must time the first turn itself, d steps after \
             the stimulus is lost, from inputs that do not change during the delay (a straight \
             aisle). With one-step backprop the hidden state barely differs between \
             consecutive delay steps, which is why the nets rarely start the turn at all \
             (see docs/DELAYED.md, \"Why the nets fail here\")."
        );
    }
    let _ = writeln!(
        m,
        "\nFiles: `report.json` (every point), `points.csv`, the chart, and example \
         trajectories (`example-*.png`, the phase-2 net of seed 0 from the aisle centre)."
    );
}

/// The points as CSV (one row per point).
pub fn points_csv(r: &StudyReport) -> String {
    let mut s = String::from(
        "net,gain,delay,tests,correct,score,p_value,above_chance,choice_correct,choice_score,no_turn,early,pairs,same_both,phase1_tests,phase1_correct,train_wrong,mean_turn_delay\n",
    );
    for p in &r.points {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            p.net,
            p.gain.map_or_else(String::new, |g| g.to_string()),
            p.delay,
            p.tests,
            p.correct,
            p.score,
            p.p_value,
            p.above_chance,
            p.choice_correct,
            p.choice_score,
            p.no_turn,
            p.early,
            p.pairs,
            p.same_both,
            p.phase1_tests,
            p.phase1_correct,
            p.train_wrong,
            p.mean_turn_delay
                .map_or_else(String::new, |x| x.to_string())
        );
    }
    s
}

fn io(path: &Path) -> impl Fn(String) -> DelayedError + '_ {
    move |e| DelayedError::Io(format!("cannot write {}: {e}", path.display()))
}

/// Writes `report.md`, `report.json`, `points.csv`, the chart(s) and example
/// trajectories into `dir`.
///
/// # Errors
/// A file that cannot be written, or an example run that fails.
pub fn write_dir(r: &StudyReport, s: &Settings, dir: &Path, secs: f64) -> Result<(), DelayedError> {
    write_dir_timed(r, s, dir, Some(secs))
}

/// [`write_dir`] with the run time `secs` (`None`: a report joined from shards,
/// [`report_md_timed`]).
///
/// # Errors
/// As [`write_dir`].
pub fn write_dir_timed(
    r: &StudyReport,
    s: &Settings,
    dir: &Path,
    secs: Option<f64>,
) -> Result<(), DelayedError> {
    std::fs::create_dir_all(dir).map_err(|e| io(dir)(e.to_string()))?;
    let write = |name: &str, bytes: &[u8]| {
        let p = dir.join(name);
        std::fs::write(&p, bytes).map_err(|e| io(&p)(e.to_string()))
    };
    write("report.json", r.to_json().as_bytes())?;
    write("points.csv", points_csv(r).as_bytes())?;
    let study1 = r.experiment == study1::NAME;
    type Choice<'a> = (
        &'a str,
        Option<(&'a str, Option<f32>)>,
        Vec<(String, Option<f32>)>,
    );
    let (chart_name, bold, only): Choice<'_> = if study1 {
        ("study1-chart.png", None, Vec::new())
    } else {
        let only: Vec<(String, Option<f32>)> = keys(r)
            .into_iter()
            .filter(|(n, g)| n != "esrn" || *g == Some(0.3))
            .collect();
        ("study2-chart.png", Some(("esrn", Some(0.3))), only)
    };
    let png = chart(r, bold, &only)
        .to_png()
        .map_err(|e| DelayedError::Io(e.to_string()))?;
    write(chart_name, &png)?;
    let png = chart_of(r, bold, &only, true)
        .to_png()
        .map_err(|e| DelayedError::Io(e.to_string()))?;
    write(&chart_name.replace("chart", "choice"), &png)?;
    if !study1 && keys(r).iter().filter(|(n, _)| n == "esrn").count() > 1 {
        let only: Vec<(String, Option<f32>)> =
            keys(r).into_iter().filter(|(n, _)| n == "esrn").collect();
        let png = chart(r, Some(("esrn", Some(0.3))), &only)
            .to_png()
            .map_err(|e| DelayedError::Io(e.to_string()))?;
        write("study2-esrn-gains.png", &png)?;
    }
    examples(r, s, dir)?;
    let mut md = report_md_timed(r, s, secs);
    if !study1 && keys(r).iter().filter(|(n, _)| n == "esrn").count() > 1 {
        md.push_str("\n![enhanced SRN by gain](study2-esrn-gains.png)\n");
    }
    md.push_str("\n![example trajectories](example-a.png) ![](example-b.png)\n");
    write("report.md", md.as_bytes())?;
    Ok(())
}

/// Example trajectories: study 1 — the best-scoring gain at delay 4 (the delay of the
/// thesis' fig. 28, or the nearest tested), study 2 — the enhanced SRN (γ 0.3 if run)
/// at the trained go step.
fn examples(r: &StudyReport, s: &Settings, dir: &Path) -> Result<(), DelayedError> {
    let Some(first) = s.nets.first() else {
        return Ok(());
    };
    let study1 = r.experiment == study1::NAME;
    let delay = if study1 {
        *s.delays.iter().min_by_key(|d| d.abs_diff(4)).unwrap_or(&4)
    } else {
        s.train_delay
    };
    let spec: NetSpec = if study1 {
        let best = r
            .points
            .iter()
            .filter(|p| p.delay == delay)
            .max_by(|a, b| a.score.total_cmp(&b.score));
        s.nets
            .iter()
            .copied()
            .find(|n| best.is_some_and(|b| b.net == n.net.name() && b.gain == n.gain))
            .unwrap_or(*first)
    } else {
        s.nets
            .iter()
            .copied()
            .find(|n| n.net.name() == "esrn" && n.gain == Some(0.3))
            .unwrap_or(*first)
    };
    let out = if study1 {
        study1::example(s, &spec, delay)?
    } else {
        study2::example(s, &spec, delay)?
    };
    let Some(pair) = out.tests.first() else {
        return Ok(());
    };
    for (o, name) in pair.iter().zip(["example-a.png", "example-b.png"]) {
        let Some(trace) = &o.trace else { continue };
        let world = crate::world::World::builtin(&o.world)
            .ok_or_else(|| DelayedError::Io(format!("no world {}", o.world)))?;
        let caption = format!(
            "{} {}={delay}: expected {}, turned {}",
            spec.label(),
            if study1 { "delay" } else { "go" },
            o.expected,
            o.verdict.map_or("none", |v| v.name())
        );
        let opts = crate::render::RenderOptions {
            width_px: 480,
            caption: Some(caption),
            ..crate::render::RenderOptions::default()
        };
        let c = crate::render::render_world(&world, None, Some(trace), &opts);
        let png = c.to_png().map_err(|e| DelayedError::Io(e.to_string()))?;
        let p = dir.join(name);
        std::fs::write(&p, png).map_err(|e| io(&p)(e.to_string()))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(offset: f64, towards: bool, correct: u32, tests: u32) -> RepeatScore {
        RepeatScore {
            lateral: offset,
            towards_stimulus: towards,
            correct,
            tests,
        }
    }

    #[test]
    fn lateral_repeats_hold_when_only_the_start_nearest_the_stimulus_wall_fails() {
        // 18 of 18 is above chance, 9 of 18 is not (p < 0.05 needs 13 of 18).
        assert!(row(4.0, false, 13, 18).repeated());
        assert!(!row(4.0, false, 12, 18).repeated());
        let away = [row(4.0, false, 18, 18), row(8.0, false, 17, 18)];
        let with = |towards: &[RepeatScore]| {
            let mut v = away.to_vec();
            v.extend_from_slice(towards);
            repeat_verdict(&v)
        };
        // Every towards offset repeats, or all but the largest: holds.
        assert_eq!(
            with(&[row(4.0, true, 16, 18), row(8.0, true, 15, 18)]),
            (true, true)
        );
        assert_eq!(
            with(&[row(4.0, true, 16, 18), row(8.0, true, 2, 18)]),
            (true, true)
        );
        // A single towards offset is the largest, so it is excused.
        assert_eq!(with(&[row(4.0, true, 0, 18)]), (true, true));
        // A nearer towards offset fails: only partly (the measured study-1 case).
        assert_eq!(
            with(&[row(4.0, true, 1, 18), row(8.0, true, 3, 18)]),
            (false, true)
        );
        // An away offset fails: neither, whatever the towards side does.
        let mut v = vec![row(4.0, false, 18, 18), row(8.0, false, 9, 18)];
        v.push(row(4.0, true, 18, 18));
        assert_eq!(repeat_verdict(&v), (false, false));
        // Nothing to repeat, or only towards starts: neither.
        assert_eq!(repeat_verdict(&[]), (false, false));
        assert_eq!(repeat_verdict(&[row(4.0, true, 18, 18)]), (false, false));
    }
}
