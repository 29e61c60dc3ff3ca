//! The sensor models of a real board (docs/WORLD-FORMAT.md, "Sensor models"): each
//! model's effect, determinism, the world-file syntax and its errors, and that a world
//! without models (or with Gaussian noise only) reads exactly what it always read.

use host_sim::world::{
    BankModel, Fault, FaultMode, Readings, SensorKind, SensorModels, Sim, World, WorldError,
};

fn crill_with(extra: &str) -> World {
    let mut text = host_sim::world::builtin::text("crill-lights")
        .unwrap_or("")
        .to_string();
    text.push_str(extra);
    World::parse(&text, "models").unwrap_or_else(|e| panic!("{e:?}"))
}

fn xorshift(s: &mut u64) -> u64 {
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    *s
}

/// The readings of `ticks` ticks of a random walk (motor changes every 6 ticks).
fn walk(sim: &mut Sim, ticks: usize, motor_seed: u64) -> Vec<Readings> {
    let mut rng = motor_seed;
    let mut bits = 0u8;
    let mut out = Vec::new();
    for t in 0..ticks {
        if t.is_multiple_of(6) {
            bits = (xorshift(&mut rng) & 7) as u8;
        }
        out.push(sim.sense());
        sim.step(bits);
    }
    out
}

fn bits_of(r: &[Readings]) -> Vec<Vec<u64>> {
    r.iter()
        .map(|r| {
            let mut v: Vec<u64> = r.bump.iter().map(|&b| u64::from(b)).collect();
            v.extend(r.range.iter().map(|x| u64::from(x.to_bits())));
            v.extend(r.light.iter().map(|x| u64::from(x.to_bits())));
            v.extend(r.extra.iter().map(|x| u64::from(x.to_bits())));
            v
        })
        .collect()
}

/// FNV-1a over every reading's bits.
fn fingerprint(r: &[Readings]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for row in bits_of(r) {
        for x in row {
            for b in x.to_le_bytes() {
                h ^= u64::from(b);
                h = h.wrapping_mul(0x0100_0000_01b3);
            }
        }
    }
    h
}

/// Readings fingerprints recorded with the simulator before the sensor models existed
/// (same worlds, seeds and motor walks): the models must leave them unchanged.
#[test]
fn worlds_without_models_and_noise_only_worlds_read_what_they_always_read() {
    let cases = [
        ("crill-lights", "", 5u64, HISTORICAL[0]),
        (
            "crill-lights",
            "noise range 0.05\nnoise light 0.05\n",
            5,
            HISTORICAL[1],
        ),
        ("crill-lights", "noise light 0.002\n", 77, HISTORICAL[2]),
        ("delayed-shapes-a", "noise light 0.03\n", 9, HISTORICAL[3]),
    ];
    for (name, extra, seed, want) in cases {
        let mut text = host_sim::world::builtin::text(name)
            .unwrap_or("")
            .to_string();
        text.push_str(extra);
        let w = World::parse(&text, name).expect("valid");
        let got = fingerprint(&walk(&mut Sim::new(&w, seed), 1500, 3));
        assert_eq!(got, want, "{name} + {extra:?} seed {seed}: {got:#x}");
    }
}

const HISTORICAL: [u64; 4] = [
    0xb906_58dc_fce4_90bc,
    0x6617_f2d9_41c5_dbb4,
    0x7612_64f4_0d0d_f802,
    0xdc17_26be_2527_def1,
];

#[test]
fn a_world_with_models_switched_off_is_the_same_run_as_the_plain_world() {
    let plain = World::builtin("crill-lights").expect("built-in");
    let off = plain
        .with_sensor_models(SensorModels::none())
        .expect("valid");
    assert!(!off.sensor_models().is_active());
    let a = bits_of(&walk(&mut Sim::new(&plain, 4), 800, 9));
    let b = bits_of(&walk(&mut Sim::new(&off, 4), 800, 9));
    assert_eq!(a, b);
}

#[test]
fn the_same_seed_gives_the_same_readings_bit_for_bit() {
    let w = crill_with(
        "noise range 0.02\nnoise light 0.02\nadc light 10\nadc range 10\ngain light 0.1\n\
         gain range 0.1\noffset light 0.02\ndrift range 0.01 500\nambient 0.01\n\
         bump_false 0.01\nbump_miss 0.1\nstuck range 2 0.4 from 300\n",
    );
    let a = bits_of(&walk(&mut Sim::new(&w, 11), 1200, 5));
    let b = bits_of(&walk(&mut Sim::new(&w, 11), 1200, 5));
    assert_eq!(a, b);
    let c = bits_of(&walk(&mut Sim::new(&w, 12), 1200, 5));
    assert_ne!(a, c, "another seed, another calibration and noise");
}

#[test]
fn a_restored_state_replays_the_models_even_in_a_sim_of_another_seed() {
    let w = crill_with("gain light 0.2\nbump_false 0.2\ndrift light 0.05 300\n");
    let mut sim = Sim::new(&w, 21);
    walk(&mut sim, 400, 3);
    let st = sim.state();
    let json = serde_json::to_string(&st).expect("serialise");
    let a = bits_of(&walk(&mut sim, 400, 13));
    let mut other = Sim::new(&w, 0);
    other
        .restore(serde_json::from_str(&json).expect("deserialise"))
        .expect("fits");
    assert_eq!(a, bits_of(&walk(&mut other, 400, 13)));
}

#[test]
fn true_readings_draw_nothing_from_the_run() {
    let w = crill_with("noise light 0.05\ngain light 0.1\nadc light 8\n");
    let a = bits_of(&walk(&mut Sim::new(&w, 3), 300, 1));
    let mut sim = Sim::new(&w, 3);
    let mut rng = 1u64;
    let mut bits = 0u8;
    let mut b = Vec::new();
    for t in 0..300 {
        if t % 6 == 0 {
            bits = (xorshift(&mut rng) & 7) as u8;
        }
        let truth = sim.true_readings();
        assert!(truth.light.iter().all(|v| (0.0..=1.0).contains(v)));
        b.push(sim.sense());
        sim.step(bits);
    }
    assert_eq!(a, bits_of(&b));
}

#[test]
fn quantised_readings_sit_on_the_adc_levels() {
    let w = crill_with("adc light 10\nadc range 6\nnoise light 0.01\n");
    let r = walk(&mut Sim::new(&w, 2), 1000, 7);
    let mut levels = std::collections::BTreeSet::new();
    for row in &r {
        for (vals, n) in [(&row.light[..], 1023.0f64), (&row.range[..], 63.0)] {
            for &v in vals {
                let x = f64::from(v) * n;
                assert!((x - x.round()).abs() < 1e-3, "{v} is not a level of {n}");
                if n == 63.0 {
                    levels.insert(x.round() as i64);
                }
            }
        }
    }
    assert!(
        levels.len() > 5,
        "range readings use several levels: {levels:?}"
    );
}

#[test]
fn gains_and_offsets_are_drawn_once_per_run_within_their_range() {
    let w = crill_with("gain light 0.1\noffset range 0.05\n");
    let (mut lo, mut hi) = (f64::MAX, f64::MIN);
    let (mut olo, mut ohi) = (f64::MAX, f64::MIN);
    for seed in 0..200 {
        let sim = Sim::new(&w, seed);
        for i in 0..4 {
            let (g, o) = sim.calibration(SensorKind::Light, i).expect("light sensor");
            assert!((0.9..=1.1).contains(&g), "gain {g}");
            assert_eq!(o, 0.0, "no light offset");
            lo = lo.min(g);
            hi = hi.max(g);
            let (g, o) = sim.calibration(SensorKind::Range, i).expect("range sensor");
            assert_eq!(g, 1.0, "no range gain");
            assert!((-0.05..=0.05).contains(&o), "offset {o}");
            olo = olo.min(o);
            ohi = ohi.max(o);
        }
    }
    assert!(
        lo < 0.91 && hi > 1.09,
        "gains spread over the range: {lo}..{hi}"
    );
    assert!(olo < -0.045 && ohi > 0.045, "offsets spread: {olo}..{ohi}");
    assert!(Sim::new(&w, 0).calibration(SensorKind::Bump, 0).is_none());
    assert!(Sim::new(&w, 0).calibration(SensorKind::Light, 4).is_none());

    // the reading is gain × the true value (no noise, no quantisation here)
    let mut sim = Sim::new(&w, 8);
    for _ in 0..200 {
        let truth = sim.true_readings();
        let got = sim.sense();
        for i in 0..4 {
            let (g, _) = sim.calibration(SensorKind::Light, i).expect("light");
            let want = (g * f64::from(truth.light[i])).clamp(0.0, 1.0);
            assert!((f64::from(got.light[i]) - want).abs() < 1e-6);
        }
        sim.step(0b101);
    }
}

#[test]
fn drift_and_ambient_shift_the_light_reading_within_their_bounds() {
    let w = crill_with("drift light 0.05 200\nambient 0.1\n");
    let mut sim = Sim::new(&w, 6);
    let mut shifts = Vec::new();
    for _ in 0..400 {
        let truth = sim.true_readings();
        let got = sim.sense();
        for i in 0..4 {
            let t = f64::from(truth.light[i]);
            let d = f64::from(got.light[i]) - (t + 0.1);
            if t + 0.1 + 0.05 < 1.0 {
                assert!(d.abs() <= 0.05 + 1e-6, "drift {d} beyond its amplitude");
                shifts.push(d);
            }
        }
        sim.step(0b100);
    }
    let lo = shifts.iter().cloned().fold(f64::MAX, f64::min);
    let hi = shifts.iter().cloned().fold(f64::MIN, f64::max);
    assert!(lo < -0.03 && hi > 0.03, "the drift swings: {lo}..{hi}");
}

#[test]
fn stuck_and_dead_sensors_read_their_value_from_their_tick() {
    let w = crill_with("stuck light 1 0.25\ndead range 0 from 100\nstuck bump 3 1\n");
    let mut sim = Sim::new(&w, 1);
    let truth0 = sim.true_readings();
    for t in 0..200u64 {
        let r = sim.sense();
        assert_eq!(r.light[1], 0.25);
        assert!(r.bump[3], "stuck pressed");
        if t >= 100 {
            assert_eq!(r.range[0], 1.0, "dead range reads nothing in range");
        }
        sim.step(0b101);
    }
    assert!(truth0.range[0] <= 1.0);
    // before its tick a late fault reads the truth
    let mut sim = Sim::new(&w, 1);
    let r = sim.sense();
    assert_eq!(r.range[0], sim.true_readings().range[0]);
}

#[test]
fn bump_false_positives_and_misses_happen_at_their_rates() {
    // open space: only false positives
    let w = crill_with("bump_false 0.1\n");
    let mut sim = Sim::new(&w, 4);
    let (mut fired, mut total) = (0u32, 0u32);
    for _ in 0..2500 {
        let truth = sim.true_readings();
        let r = sim.sense();
        for (b, t) in r.bump.iter().zip(&truth.bump) {
            if !t {
                total += 1;
                fired += u32::from(*b);
            }
        }
        sim.step(0b111); // drifts north-east, bumping now and then
    }
    let rate = f64::from(fired) / f64::from(total);
    assert!((0.08..0.12).contains(&rate), "false-positive rate {rate}");

    // pressed against the south wall: misses
    let w = crill_with("bump_miss 0.3\n");
    let mut sim = Sim::new(&w, 4);
    let (mut missed, mut contacts) = (0u32, 0u32);
    for _ in 0..3000 {
        let truth = sim.true_readings();
        let r = sim.sense();
        for (b, t) in r.bump.iter().zip(&truth.bump) {
            if *t {
                contacts += 1;
                missed += u32::from(!*b);
            }
        }
        sim.step(0b010); // south, into the wall
    }
    assert!(contacts > 1000, "the robot reached the wall: {contacts}");
    let rate = f64::from(missed) / f64::from(contacts);
    assert!((0.26..0.34).contains(&rate), "miss rate {rate}");
}

#[test]
fn the_board_preset_sets_noise_quantisation_and_gain_on_both_banks() {
    let m = SensorModels::board(0.02, Some(10), 0.1);
    for b in [m.range, m.light] {
        assert_eq!(
            b,
            BankModel {
                sigma: 0.02,
                bits: Some(10),
                gain: 0.1,
                ..BankModel::default()
            }
        );
    }
    assert!(!m.bump.is_active() && m.faults.is_empty() && m.ambient == 0.0);
    let w = World::builtin("crill-lights")
        .expect("built-in")
        .with_sensor_models(m.clone())
        .expect("valid");
    assert_eq!(w.sensor_models(), &m);
    assert_eq!(
        m.describe(),
        vec![
            "range: σ 0.02, 10 bit, gain ±10%".to_string(),
            "light: σ 0.02, 10 bit, gain ±10%".to_string()
        ]
    );
}

#[test]
fn models_built_in_code_are_validated() {
    let w = World::builtin("crill-lights").expect("built-in");
    let mut m = SensorModels::board(-0.1, Some(0), 1.5);
    m.faults.push(Fault {
        kind: SensorKind::Light,
        index: 4,
        mode: FaultMode::Dead,
        from_tick: 0,
        line: 0,
    });
    let errs = w.with_sensor_models(m).expect_err("invalid");
    let text: Vec<String> = errs.iter().map(|e| e.to_string()).collect();
    for want in [
        "noise range: sigma must be ≥ 0",
        "adc light: bits must be a whole number in 1..=16",
        "gain light: gain must be in [0, 1)",
        "index: the robot has 4 light sensors (indices 0 to 3), not index 4",
    ] {
        assert!(text.iter().any(|t| t.contains(want)), "{want}: {text:#?}");
    }
}

const GOOD: &str = "size 100 100\nrobot absolute\nstart 20 20\nlight 80 80\nsensor bump 0\n\
                    sensor range 0\nsensor light 0\n";

fn errors(text: &str) -> Vec<WorldError> {
    match World::parse(text, "broken") {
        Ok(_) => panic!("accepted a broken world:\n{text}"),
        Err(e) => e,
    }
}

#[test]
fn bad_model_lines_are_reported_with_their_line() {
    let cases: &[(&str, &str, &str)] = &[
        ("adc light 0", "bits", "a whole number in 1..=16"),
        ("adc range 10.5", "bits", "a whole number in 1..=16"),
        ("adc bump 10", "kind", "adc applies to `range` or `light`"),
        ("gain light 1", "gain", "in [0, 1)"),
        ("gain light -0.1", "gain", "in [0, 1)"),
        ("offset range 2", "offset", "in [0, 1]"),
        ("drift light 0.1", "drift", "expects 3 arguments"),
        ("drift light 0.1 0.5", "period", "≥ 1 tick"),
        ("ambient 1.5", "ambient", "in [0, 1]"),
        ("ambient", "ambient", "expects 1 arguments"),
        ("bump_false 2", "probability", "in [0, 1]"),
        ("bump_miss x", "probability", "not a number"),
        ("stuck light 0 1.5", "value", "in [0, 1]"),
        (
            "stuck light 3 0.5",
            "index",
            "has 1 light sensors (indices 0 to 0)",
        ),
        (
            "stuck bump 0 0.5",
            "value",
            "reads 0 (not pressed) or 1 (pressed)",
        ),
        ("stuck sonar 0 0.5", "kind", "unknown sensor kind"),
        ("dead range 0 after 5", "from", "expected `from TICK`"),
        ("dead range 0 from -5", "from", "not a whole number"),
        ("dead range -1", "index", "not a whole number"),
    ];
    for (line, field, words) in cases {
        let errs = errors(&format!("{GOOD}{line}\n"));
        assert!(
            errs.iter()
                .any(|e| e.line == 8 && e.field == *field && e.message.contains(words)),
            "`{line}`: want line 8 `{field}` with `{words}`, got {errs:#?}"
        );
    }
    let errs = errors(&format!("{GOOD}adc light 10\nadc light 12\n"));
    assert!(errs[0].line == 9 && errs[0].message.contains("first given on line 8"));
    let errs = errors(&format!("{GOOD}dead light 0\nstuck light 0 0.5\n"));
    assert!(
        errs[0].line == 9 && errs[0].message.contains("already has a fault (line 8)"),
        "{errs:?}"
    );
}

#[test]
fn every_model_directive_parses_into_the_struct() {
    let w = World::parse(
        &format!(
            "{GOOD}noise light 0.02\nadc light 12\ngain range 0.05\noffset light 0.01\n\
             drift range 0.02 1000\nambient 0.05\nbump_false 0.001\nbump_miss 0.02\n\
             stuck light 0 0.75 from 40\ndead bump 0\n"
        ),
        "all",
    )
    .unwrap_or_else(|e| panic!("{e:?}"));
    let m = w.sensor_models();
    assert_eq!(m.light.sigma, 0.02);
    assert_eq!(m.light.bits, Some(12));
    assert_eq!(m.range.gain, 0.05);
    assert_eq!(m.light.offset, 0.01);
    assert_eq!((m.range.drift, m.range.drift_period), (0.02, 1000.0));
    assert_eq!(m.ambient, 0.05);
    assert_eq!((m.bump.false_positive, m.bump.miss), (0.001, 0.02));
    assert_eq!(m.faults.len(), 2);
    assert_eq!(m.faults[0].mode, FaultMode::Stuck(0.75));
    assert_eq!((m.faults[0].from_tick, m.faults[0].line), (40, 16));
    assert_eq!(m.faults[1].kind, SensorKind::Bump);
    assert_eq!(m.faults[1].mode, FaultMode::Dead);
}
