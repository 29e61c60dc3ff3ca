//! No clipped text in the pictures the CLI writes: every picture kind, at its default
//! size and at a small width, with long names and titles, has every text inside the
//! canvas, no two texts overlapping and no text crossing a plot frame.

use host_sim::draw::Canvas;
use host_sim::plots::box_plot::{BoxPlot, Group, box_plot};
use host_sim::plots::curves::{Curve, Curves, curves};
use host_sim::plots::score::{SIZE, Series, score_chart_sized};
use host_sim::render::{RenderOptions, render_world, trace_of_moves};
use host_sim::world::World;

const SMALL: u32 = 320;
const LONG_NAME: &str = "a-world-file-with-a-rather-long-name-from-some-directory";

fn assert_clean(what: &str, c: &Canvas) {
    let problems = c.layout_problems();
    assert!(
        problems.is_empty(),
        "{what} ({}x{}):\n{}",
        c.width(),
        c.height(),
        problems.join("\n")
    );
    assert!(!c.text_boxes().is_empty(), "{what}: no text at all");
    // to look at them: PICTURE_TEXT_OUT=/some/dir cargo test --test picture_text
    if let Some(dir) = std::env::var_os("PICTURE_TEXT_OUT") {
        let name: String = what
            .chars()
            .map(|ch| if ch.is_ascii_alphanumeric() { ch } else { '-' })
            .collect();
        let path = std::path::Path::new(&dir).join(format!("{name}.png"));
        c.save(&path).expect("save");
    }
}

#[test]
fn world_pictures_keep_their_text_inside_at_every_width() {
    for name in host_sim::world::builtin_names() {
        let plain = World::builtin(name).expect("builtin");
        let trace = trace_of_moves(&plain, &[0, 1, 2, 3, 0, 0, 1]);
        for long in [false, true] {
            let w = if long {
                let mut d = (*plain).clone();
                d.name = LONG_NAME.into();
                World::from_desc(d).expect("renamed")
            } else {
                plain.clone()
            };
            for width in [RenderOptions::default().width_px, 480, SMALL] {
                let opts = RenderOptions {
                    width_px: width,
                    optimum: true,
                    ..RenderOptions::default()
                };
                let c = render_world(&w, None, Some(&trace), &opts);
                assert_clean(&format!("render {name} long={long} {width}"), &c);
                let opts = RenderOptions {
                    caption: Some(format!("{LONG_NAME} delay=12: expected left, turned none")),
                    ..opts
                };
                let c = render_world(&w, None, Some(&trace), &opts);
                assert_clean(&format!("render {name} captioned {width}"), &c);
            }
        }
    }
}

fn groups(names: &[&str]) -> Vec<Group> {
    names
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let values: Vec<f64> = (0..10)
                .map(|k| 2000.0 + 300.0 * (k * (i + 1)) as f64)
                .collect();
            Group {
                label: n.to_string(),
                sublabel: "7/10 ok".into(),
                quartiles: Some([2600.0, 3400.0, 4200.0]),
                values,
                marker: Some(3000.0 + 500.0 * i as f64),
                note: Some("3 failed".into()),
            }
        })
        .collect()
}

#[test]
fn box_plots_keep_their_text_inside_at_every_width() {
    for names in [
        &["crill-mlp", "merge-v1", "merge-v2", "me"][..],
        &["one-variant-with-a-very-long-name-indeed"][..],
    ] {
        let p = BoxPlot {
            title: format!("{LONG_NAME}: ticks to success per variant (successful runs)"),
            subtitle: "seed 12345678901, 30 runs/variant, limit 100000; red diamond: thesis mean; dashed: optimum".into(),
            y_label: "ticks".into(),
            groups: groups(names),
            reference: Some(1800.0),
            fallback_max: 100_000.0,
            size: (BoxPlot::default_width(names.len()), 560),
        };
        assert_clean("box plot default", &box_plot(&p));
        let small = BoxPlot {
            size: (SMALL, 560),
            ..p.clone()
        };
        assert_clean("box plot small", &box_plot(&small));
        let short = BoxPlot {
            title: "merge: ticks".into(),
            ..p
        };
        assert_clean("box plot short title", &box_plot(&short));
    }
}

#[test]
fn learning_curves_keep_their_text_inside_at_every_width() {
    let curve = |i: usize| Curve {
        label: [
            "crill-mlp",
            "merge-v1",
            "merge-v2-with-a-long-variant-name",
            "me",
        ][i]
            .into(),
        solid: (0..40)
            .map(|k| (k as f64 * 500.0 + 250.0, 0.5 + 0.01 * k as f64))
            .collect(),
        dashed: (0..40)
            .map(|k| (k as f64 * 500.0 + 250.0, 0.4 - 0.01 * k as f64))
            .collect(),
    };
    let p = Curves {
        title: format!(
            "{LONG_NAME}: reinforcement rate per tick, mean of runs, buckets of 500 ticks"
        ),
        subtitle: "seed 1, 30 runs/variant; solid = reward, dashed = punishment".into(),
        x_label: "tick".into(),
        y_label: "rate".into(),
        x: (0.0, 20_000.0),
        y: (0.0, 1.0),
        curves: (0..4).map(curve).collect(),
        size: (1000, 520),
    };
    assert_clean("curves default", &curves(&p));
    assert_clean(
        "curves small",
        &curves(&Curves {
            size: (SMALL, 520),
            ..p
        }),
    );
}

#[test]
fn score_charts_keep_their_text_inside_at_every_width() {
    let series: Vec<Series> = (0..9)
        .map(|i| Series {
            label: format!("enhanced-srn g {:.1}", 0.1 * i as f64),
            points: (1..=40)
                .map(|d| (f64::from(d), 1.0 - f64::from(d) / 20.0))
                .collect(),
            bold: i == 3,
        })
        .collect();
    for size in [SIZE, (SMALL, SIZE.1)] {
        for mark in [None, Some((5.0, "trained")), Some((39.0, "trained"))] {
            let c = score_chart_sized(
                size,
                "Study 2: forced-choice score by go-signal step (cf. fig. 29)",
                "go-signal step after losing the stimulus (test)",
                &series,
                mark,
            );
            assert_clean(&format!("score chart {size:?} {mark:?}"), &c);
        }
    }
}
