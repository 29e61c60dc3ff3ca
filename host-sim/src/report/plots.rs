//! Report pictures — thin adapters from a [`Report`] to the plain data of
//! [`crate::plots`]:
//!
//! - [`box_plot`]: ticks per variant (successful runs) — box from the first to the
//!   third quartile, the median as a bar, whiskers to the furthest run within 1.5 IQR
//!   (Tukey), runs beyond as open circles, every run as a small dot, the thesis' mean
//!   (where given) as a red diamond, the reference optimum as a dashed green line and
//!   the number of failed runs written above each box;
//! - [`learning_curves`]: reward and punishment rate (per tick, in buckets of ticks)
//!   averaged over runs, one colour per variant (reward solid, punishment dashed);
//! - [`trajectory`]: one run's path drawn on its world ([`crate::render`]).

use crate::draw::Canvas;
use crate::plots::box_plot::{BoxPlot, Group};
use crate::plots::curves::{Curve, Curves};
use crate::report::stats;
use crate::report::{Report, VariantReport};
use crate::world::{Trace, World};

pub use crate::plots::{color, nice_step};

/// The box plot's data for a report (see the module docs). `thesis_mean(name)` gives
/// the thesis' mean for a variant, if any.
pub fn box_plot_data(report: &Report, thesis_mean: &dyn Fn(&str) -> Option<f64>) -> BoxPlot {
    let groups = report.variants.iter().map(|v| {
        let values = v.success_ticks();
        let q = |p| stats::quantile(&values, p);
        let failed = v.runs.saturating_sub(v.successes);
        Group {
            label: v.name.clone(),
            sublabel: format!("{}/{} ok", v.successes, v.runs),
            quartiles: q(0.25)
                .zip(q(0.5))
                .zip(q(0.75))
                .map(|((a, b), c)| [a, b, c]),
            values,
            marker: thesis_mean(&v.name),
            note: (failed > 0).then(|| format!("{failed} failed")),
        }
    });
    BoxPlot {
        title: format!(
            "{}: ticks to success per variant (successful runs)",
            report.experiment
        ),
        subtitle: format!(
            "seed {}, {} runs/variant, limit {}; red diamond: thesis mean; dashed: optimum",
            report.seed, report.runs_per_variant, report.tick_limit
        ),
        y_label: "ticks".into(),
        groups: groups.collect(),
        reference: report.optimal_ticks.map(f64::from),
        fallback_max: f64::from(report.tick_limit.max(1)),
        size: (BoxPlot::default_width(report.variants.len()), 560),
    }
}

/// Box plot of ticks per variant ([`box_plot_data`]).
pub fn box_plot(report: &Report, thesis_mean: &dyn Fn(&str) -> Option<f64>) -> Canvas {
    crate::plots::box_plot::box_plot(&box_plot_data(report, thesis_mean))
}

/// Mean reward and punishment rate per bucket over the runs of a variant: for each
/// bucket, the mean over runs that reached it of (count / ticks of that run in it).
/// Returns `(bucket start tick, reward rate, punish rate)`.
pub fn mean_curve(v: &VariantReport, bucket: u32) -> Vec<(f64, f64, f64)> {
    let b = f64::from(bucket.max(1));
    let nb = v.reward_curve.iter().map(Vec::len).max().unwrap_or(0);
    let mut out = Vec::with_capacity(nb);
    for k in 0..nb {
        let (mut rs, mut ps, mut n) = (0.0, 0.0, 0.0);
        for (run, (rw, pn)) in v.reward_curve.iter().zip(&v.punish_curve).enumerate() {
            let (Some(&r), Some(&p)) = (rw.get(k), pn.get(k)) else {
                continue;
            };
            let ran = f64::from(v.ticks_run.get(run).copied().unwrap_or(0));
            let in_bucket = (ran - k as f64 * b).clamp(0.0, b);
            if in_bucket <= 0.0 {
                continue;
            }
            rs += f64::from(r) / in_bucket;
            ps += f64::from(p) / in_bucket;
            n += 1.0;
        }
        if n > 0.0 {
            out.push((k as f64 * b, rs / n, ps / n));
        }
    }
    out
}

/// The learning curves' data for a report (see the module docs).
pub fn learning_curves_data(report: &Report) -> Curves {
    let bucket = report.curve_bucket.max(1);
    let half = f64::from(bucket) / 2.0;
    let means: Vec<Vec<(f64, f64, f64)>> = report
        .variants
        .iter()
        .map(|v| mean_curve(v, bucket))
        .collect();
    let xmax = means
        .iter()
        .flat_map(|c| c.last().map(|p| p.0 + f64::from(bucket)))
        .fold(f64::from(bucket), f64::max);
    let curves = report.variants.iter().zip(&means).map(|(v, m)| Curve {
        label: v.name.clone(),
        solid: m.iter().map(|p| (p.0 + half, p.1)).collect(),
        dashed: m.iter().map(|p| (p.0 + half, p.2)).collect(),
    });
    Curves {
        title: format!(
            "{}: reinforcement rate per tick, mean of runs, buckets of {bucket} ticks",
            report.experiment
        ),
        subtitle: format!(
            "seed {}, {} runs/variant; solid = reward, dashed = punishment",
            report.seed, report.runs_per_variant
        ),
        x_label: "tick".into(),
        y_label: "rate".into(),
        x: (0.0, xmax),
        y: (0.0, 1.0),
        curves: curves.collect(),
        size: (1000, 520),
    }
}

/// Learning curves of every variant ([`learning_curves_data`]).
pub fn learning_curves(report: &Report) -> Canvas {
    crate::plots::curves::curves(&learning_curves_data(report))
}

/// One run's trajectory drawn on its world (the header line gives the world, the
/// lights out and the final tick; report.md names the run).
pub fn trajectory(world: &World, trace: &Trace) -> Canvas {
    let opts = crate::render::RenderOptions {
        width_px: 900,
        beams: false,
        labels: true,
        optimum: false,
        ..crate::render::RenderOptions::default()
    };
    crate::render::render_world(world, None, Some(trace), &opts)
}
