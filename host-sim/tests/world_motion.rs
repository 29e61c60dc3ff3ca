//! Motor schemes, blocked moves and tunnelling.

use host_sim::world::geometry::{Aabb, Seg, SegGrid, V2, unit_deg};
use host_sim::world::robot::{self, Diagonal, absolute_move};
use host_sim::world::{Pose, Shape, Sim, World};
use proptest::prelude::*;

fn world(body: &str) -> World {
    match World::parse(body, "test") {
        Ok(w) => w,
        Err(e) => panic!("test world invalid: {e:?}"),
    }
}

#[test]
fn absolute_complement_is_the_opposite_move_for_all_eight_codes() {
    for diag in [Diagonal::Unit, Diagonal::Pixel] {
        for code in 0u8..8 {
            let a = absolute_move(code, diag);
            let b = absolute_move(!code & 0b111, diag);
            // exact negation (0.0 == -0.0 for the zero component)
            assert!(
                a.x == -b.x && a.y == -b.y,
                "code {code:03b}: {a:?} vs complement {b:?} ({diag:?})"
            );
        }
    }
    assert_eq!(
        absolute_move(0b101, Diagonal::Unit),
        V2::new(0.0, 1.0),
        "north = 101"
    );
    assert_eq!(
        absolute_move(0b010, Diagonal::Unit),
        V2::new(0.0, -1.0),
        "south = 010"
    );
}

#[test]
fn absolute_moves_in_the_simulator_are_unit_steps_in_eight_directions() {
    let w = world("size 100 100\nrobot absolute\nstart 50 50\ntask open\n");
    let s = std::f64::consts::FRAC_1_SQRT_2;
    let want = [
        (robot::NORTH, 0.0, 1.0),
        (robot::SOUTH, 0.0, -1.0),
        (robot::EAST, 1.0, 0.0),
        (robot::WEST, -1.0, 0.0),
        (robot::NORTH_EAST, s, s),
        (robot::SOUTH_WEST, -s, -s),
        (robot::SOUTH_EAST, s, -s),
        (robot::NORTH_WEST, -s, s),
    ];
    for (code, dx, dy) in want {
        let mut sim = Sim::new(&w, 0);
        let o = sim.step(code);
        assert!(o.moved && !o.bumped);
        let p = sim.pose();
        assert!(
            (p.x - 50.0 - dx).abs() < 1e-12 && (p.y - 50.0 - dy).abs() < 1e-12,
            "code {code:03b}: {p:?}"
        );
        assert_eq!(
            p.heading_deg, 90.0,
            "the absolute robot's frame stays north"
        );
        // the complement brings it back
        sim.step(!code & 0b111);
        let q = sim.pose();
        assert!((q.x - 50.0).abs() < 1e-12 && (q.y - 50.0).abs() < 1e-12);
    }
}

#[test]
fn pixel_diagonal_moves_one_in_each_axis() {
    let w = world("size 100 100\nrobot absolute\nstart 50 50\ntask open\ndiagonal pixel\n");
    let mut sim = Sim::new(&w, 0);
    sim.step(robot::NORTH_EAST);
    assert_eq!((sim.pose().x, sim.pose().y), (51.0, 51.0));
}

#[test]
fn relative_turns_in_place_and_moves_along_its_heading() {
    let w = world("size 100 100\nrobot relative\nstart 50 50 0\ntask open\n");
    let mut sim = Sim::new(&w, 0);
    let o = sim.step(robot::TURN_LEFT);
    assert!(o.moved && !o.bumped);
    assert_eq!(sim.pose().heading_deg, 45.0);
    assert_eq!(
        (sim.pose().x, sim.pose().y),
        (50.0, 50.0),
        "turning does not translate"
    );
    sim.step(robot::TURN_LEFT);
    assert_eq!(sim.pose().heading_deg, 90.0);
    sim.step(robot::STRAIGHT);
    assert_eq!(
        (sim.pose().x, sim.pose().y),
        (50.0, 51.0),
        "straight = along the heading"
    );
    sim.step(robot::REVERSE);
    assert_eq!(
        (sim.pose().x, sim.pose().y),
        (50.0, 50.0),
        "reverse keeps the heading"
    );
    assert_eq!(sim.pose().heading_deg, 90.0);
    sim.step(robot::TURN_RIGHT);
    assert_eq!(sim.pose().heading_deg, 45.0);
    // complement of a turn is the opposite turn; of straight is reverse
    assert_eq!(!robot::TURN_LEFT & 0b11, robot::TURN_RIGHT);
    assert_eq!(!robot::STRAIGHT & 0b11, robot::REVERSE);
    // eight left turns come back round
    let h = sim.pose().heading_deg;
    for _ in 0..8 {
        sim.step(robot::TURN_LEFT);
    }
    assert_eq!(sim.pose().heading_deg, h);
}

#[test]
fn track_robot_moves_forward_and_backward_only() {
    let w = world("size 100 20\nrobot track\nradius 4\nstart 50 10 0\ntask open\n");
    let mut sim = Sim::new(&w, 0);
    sim.step(robot::FORWARD);
    assert_eq!(sim.pose().x, 51.0);
    sim.step(robot::BACKWARD);
    sim.step(robot::BACKWARD);
    assert_eq!(sim.pose().x, 49.0);
    assert_eq!(sim.pose().y, 10.0);
    // drive into the far end: stops at contact, bumps
    let mut bumped = false;
    for _ in 0..100 {
        if sim.step(robot::FORWARD).bumped {
            bumped = true;
            break;
        }
    }
    assert!(bumped, "the track end stops the robot");
    assert!((sim.pose().x - 96.0).abs() < 1e-5);
}

#[test]
fn set_pose_refuses_overlaps_and_bad_headings() {
    let w = world(
        "size 100 100\nrobot relative\nradius 5\nstart 20 20 0\ntask open\nbox 40 40 20 20\n",
    );
    let mut sim = Sim::new(&w, 0);
    let p = |x, y, h| Pose {
        x,
        y,
        heading_deg: h,
    };
    assert!(sim.set_pose(p(50.0, 50.0, 0.0)).is_err(), "inside the box");
    assert!(
        sim.set_pose(p(37.0, 50.0, 0.0)).is_err(),
        "overlapping its edge"
    );
    assert!(
        sim.set_pose(p(2.0, 50.0, 0.0)).is_err(),
        "overlapping the enclosure"
    );
    assert!(
        sim.set_pose(p(30.0, 30.0, 10.0)).is_err(),
        "not start + k·45°"
    );
    assert!(sim.set_pose(p(f64::NAN, 30.0, 0.0)).is_err());
    sim.set_pose(p(30.0, 30.0, 135.0)).expect("valid pose");
    assert_eq!(sim.pose().heading_deg, 135.0);
}

/// Every solid segment of a world (enclosure and bump objects), brute force.
fn solids(w: &World) -> Vec<Seg> {
    let mut v: Vec<Seg> = w.enclosure().to_vec();
    for o in w.objects.iter().filter(|o| o.flags.bump) {
        v.extend(o.edges());
    }
    v
}

fn assert_clear(w: &World, p: V2, what: &str) {
    let r = w.robot.radius;
    for s in solids(w) {
        let d2 = s.dist2(p);
        assert!(
            d2 >= r * r,
            "{what}: robot at {p:?} is {} from {s:?} (< r = {r})",
            d2.sqrt()
        );
    }
    for o in w.objects.iter().filter(|o| o.flags.bump) {
        if let Shape::Polygon(_) | Shape::Rect { .. } = o.shape {
            assert!(
                !o.contains(p),
                "{what}: robot centre {p:?} inside object on line {}",
                o.line
            );
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Random start poses and random move sequences in crill-lights (unit and pixel
    /// diagonals): after every step the robot is outside every solid.
    #[test]
    fn blocked_moves_leave_the_robot_outside_all_solids(
        x in 7.0f64..313.0, y in 7.0f64..213.0,
        pixel in any::<bool>(),
        moves in proptest::collection::vec((0u8..8, 1usize..40), 1..30),
    ) {
        let mut text = host_sim::world::builtin::text("crill-lights").unwrap_or("").to_string();
        if pixel {
            text.push_str("diagonal pixel\n");
        }
        let w = World::parse(&text, "crill").expect("valid");
        let mut sim = Sim::new(&w, 0);
        prop_assume!(sim.set_pose(Pose { x, y, heading_deg: 90.0 }).is_ok());
        let diag = if pixel { Diagonal::Pixel } else { Diagonal::Unit };
        for (code, reps) in moves {
            for _ in 0..reps {
                let before = sim.pose().pos();
                let o = sim.step(code);
                if o.done {
                    break;
                }
                let after = sim.pose().pos();
                assert_clear(&w, after, "after a step");
                // The absolute robot's move is the code's vector: made in full, or cut
                // short and reported as a bump.
                let m = absolute_move(code, diag);
                let moved = (after - before).len();
                if o.bumped {
                    prop_assert!(moved < m.len(), "bumped at {before:?} yet moved {moved} of {}", m.len());
                } else {
                    prop_assert_eq!(after, before + m, "not bumped at {:?}, yet not moved in full", before);
                }
            }
        }
    }

    /// The swept circle never passes through a thin wall, for any direction and speed.
    #[test]
    fn no_tunnelling_through_a_thin_wall_at_any_heading_or_speed(
        heading in 0.0f64..360.0,
        speed in 0.05f64..25.0,
        y in 20.0f64..80.0,
        r in 0.3f64..6.0,
        gap in 0.0f64..3.0,
    ) {
        // a zero-thickness wall x = 50 longer than any run; start left of it, `gap` clear
        let wall = [Seg::new(V2::new(50.0, -6000.0), V2::new(50.0, 6000.0))];
        let g = SegGrid::build(&wall, Aabb { min: V2::new(-6000.0, -6000.0), max: V2::new(6000.0, 6000.0) }, 7.0);
        let mut p = V2::new(50.0 - r - gap, y);
        let u = unit_deg(heading);
        for i in 0..200 {
            let m = u * speed;
            let t = g.sweep_circle(p, m, r);
            let q = p + m * (t - 1e-9).max(0.0);
            prop_assert!(q.x < 50.0, "step {i}: crossed the wall: {q:?}");
            prop_assert!(wall[0].dist2(q) >= (r - 1e-6) * (r - 1e-6), "step {i}: overlap at {q:?}");
            if t < 1.0 { break; }
            p = q;
        }
    }
}

#[test]
fn relative_robot_never_crosses_a_thin_wall_at_many_start_headings() {
    // the relative robot's headings are start + k·45°: sweep the start heading finely
    let mut checked = 0;
    for i in 0..240 {
        let h = i as f64 * 1.5 + 0.37;
        let text = format!(
            "size 100 100\nrobot relative\nradius 3\nstart 40 50 {h}\ntask open\nwall 50 5 50 95\n"
        );
        let w = world(&text);
        let mut sim = Sim::new(&w, 0);
        // turn towards the wall's side as far as possible, then drive straight
        for k in 0..8 {
            let hd = (h + 45.0 * k as f64).rem_euclid(360.0);
            if !(90.0..=270.0).contains(&hd) {
                break;
            }
            sim.step(robot::TURN_LEFT);
        }
        for step in 0..300 {
            let o = sim.step(robot::STRAIGHT);
            let p = sim.pose();
            assert!(p.x < 50.0, "heading {h}: crossed at step {step}: {p:?}");
            assert_clear(&w, p.pos(), "relative robot");
            if o.bumped && !o.moved {
                break;
            }
        }
        checked += 1;
    }
    assert_eq!(checked, 240);
}

#[test]
fn grazing_a_wall_end_point_is_handled() {
    // drive exactly along a line that passes the end of a wall at distance r
    let w = world(
        "size 100 100\nrobot relative\nradius 5\nstart 20 45 0\ntask open\nwall 50 50 50 90\n",
    );
    let mut sim = Sim::new(&w, 0);
    for _ in 0..70 {
        sim.step(robot::STRAIGHT);
        assert_clear(&w, sim.pose().pos(), "grazing");
    }
    assert!(
        sim.pose().x > 85.0,
        "the robot slips past the end point: {:?}",
        sim.pose()
    );
}
