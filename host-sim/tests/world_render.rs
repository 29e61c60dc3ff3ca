//! Pictures: PNG and SVG of crill-lights, with and without a trace; trace files.

use host_sim::render::{RenderOptions, render_world, trace_of_moves};
use host_sim::world::{Trace, World};

#[test]
fn renders_crill_lights_png_and_svg() {
    let dir = tempfile::tempdir().expect("tmp dir");
    let w = World::builtin("crill-lights").expect("builtin");
    let c = render_world(&w, None, None, &RenderOptions::default());
    let png = dir.path().join("crill.png");
    let svg = dir.path().join("crill.svg");
    c.save(&png).expect("png");
    c.save(&svg).expect("svg");
    // decode the PNG and check its size and that the lit light's yellow is there
    let dec = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(&png).expect("open"),
    ));
    let mut reader = dec.read_info().expect("png header");
    let (wpx, hpx) = (reader.info().width, reader.info().height);
    assert_eq!(wpx, 1000);
    assert!(hpx > 600 && hpx < 800, "height {hpx}");
    let mut buf = vec![0; reader.output_buffer_size().expect("size")];
    let info = reader.next_frame(&mut buf).expect("frame");
    let px = &buf[..info.buffer_size()];
    let ch = info.color_type.samples();
    let yellow = px
        .chunks(ch)
        .filter(|p| p[0] == 255 && p[1] == 200 && p[2] == 0)
        .count();
    assert!(yellow > 20, "lit light drawn ({yellow} px)");
    let text = std::fs::read_to_string(&svg).expect("svg");
    assert!(text.starts_with("<svg"));
    assert!(
        text.matches("<circle").count() > 5,
        "5 lights and the robot"
    );
    assert!(text.contains(">crill-lights"), "title");
}

#[test]
fn renders_a_trace_and_the_robot_at_its_end() {
    let dir = tempfile::tempdir().expect("tmp dir");
    let w = World::builtin("crill-lights").expect("builtin");
    let moves = w.optimal_path().expect("path").moves.clone();
    let tr = trace_of_moves(&w, &moves[..300]);
    let path = dir.path().join("trace.csv");
    tr.save(&path).expect("write trace");
    let back = Trace::load(&path).expect("read trace");
    assert_eq!(back.points.len(), 301);
    for (a, b) in tr.points.iter().zip(&back.points) {
        assert_eq!(
            a.pose.x.to_bits(),
            b.pose.x.to_bits(),
            "CSV round-trips exactly"
        );
        assert_eq!(a.pose.y.to_bits(), b.pose.y.to_bits());
        assert_eq!(a.tick, b.tick);
    }
    let plain = render_world(&w, None, None, &RenderOptions::default()).to_svg();
    let traced = render_world(&w, None, Some(&back), &RenderOptions::default()).to_svg();
    assert_eq!(
        traced.matches("<polyline").count(),
        plain.matches("<polyline").count() + 1,
        "one more polyline: the trajectory"
    );
    // after 300 optimal ticks lights 1 and 2 are out
    assert!(
        traced.contains("lights 2/5 out"),
        "title shows the replayed lights"
    );
}

#[test]
fn trace_parsing_reports_bad_rows() {
    assert!(Trace::parse("tick,x,y,heading\n0,1,2,90\n1,2,3,90,extra,columns\n").is_ok());
    let e = Trace::parse("0,1,2,90\n1,2,x,90\n").expect_err("bad y");
    assert!(e.to_string().contains("line 2"), "{e}");
    let e = Trace::parse("0,1,2\n").expect_err("short row");
    assert!(e.to_string().contains("line 1"), "{e}");
}

#[test]
fn every_builtin_world_renders() {
    for name in host_sim::world::builtin_names() {
        let w = World::builtin(name).expect("builtin");
        let png = render_world(
            &w,
            None,
            None,
            &RenderOptions {
                width_px: 400,
                ..RenderOptions::default()
            },
        )
        .to_png()
        .expect("png");
        assert!(png.len() > 1000, "{name}");
    }
}
