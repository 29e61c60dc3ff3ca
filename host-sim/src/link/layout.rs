//! Whether a controller fits a world's robot: the sensor banks the controller reads
//! (bump, range, light, extra channels: its [`SensorShape`]) against the sensors the
//! world's robot has. Checked before a run starts (`experiment`, `view`, the delayed
//! studies), so a mismatch is refused with the bank that differs instead of a
//! `bad-frame` fault at tick 0.

use firmware::controllers::{AnyController, Controller, SensorShape};
use protocol::{ControllerConfig, ControllerKind};

use crate::world::{RobotKind, SensorKind, World, robot};

/// The sensor counts of `world`'s robot, as a sensor frame carries them.
pub fn world_shape(world: &World) -> SensorShape {
    let n = |k: SensorKind| u8::try_from(world.robot.count(k)).unwrap_or(u8::MAX);
    SensorShape {
        bump: n(SensorKind::Bump),
        range: n(SensorKind::Range),
        light: n(SensorKind::Light),
        extra: u8::from(world.go_signal.is_some()),
    }
}

/// The banks in which `need` (the controller's) and `has` (the robot's) differ, in
/// words: `light sensors: expected 4, found 2`, joined by `; ` (`None`: they agree).
pub fn differences(need: SensorShape, has: SensorShape) -> Option<String> {
    let banks = [
        ("bump sensors", need.bump, has.bump),
        ("range finders", need.range, has.range),
        ("light sensors", need.light, has.light),
        ("extra channels (go-signal)", need.extra, has.extra),
    ];
    let d: Vec<String> = banks
        .iter()
        .filter(|(_, a, b)| a != b)
        .map(|(bank, a, b)| format!("{bank}: expected {a}, found {b}"))
        .collect();
    (!d.is_empty()).then(|| d.join("; "))
}

/// Checks that a controller of `kind` with `config` reads exactly the sensor banks of
/// `world`'s robot. A configuration the firmware refuses is not judged here (the
/// board's own refusal names it at the handshake).
///
/// # Errors
/// A message naming the controller, the world and each bank that differs (expected
/// by the controller vs found on the robot).
pub fn check(world: &World, kind: ControllerKind, config: &ControllerConfig) -> Result<(), String> {
    let Ok(c) = AnyController::new(kind, config, 0) else {
        return Ok(());
    };
    check_shape(world, kind, c.sensor_shape())
}

/// As [`check`], for a controller already built (whose shape may depend on more than
/// its configuration, e.g. a delayed net's study layout).
///
/// # Errors
/// As [`check`].
pub fn check_shape(world: &World, kind: ControllerKind, need: SensorShape) -> Result<(), String> {
    match differences(need, world_shape(world)) {
        None => Ok(()),
        Some(d) => Err(format!(
            "controller {} does not fit the robot of world {} ({}): {d}",
            kind.name(),
            world.name,
            world.origin
        )),
    }
}

/// With [`protocol::CriticMode::Field`], writes the world's robot's moves into
/// `config.critic.field.moves` (the critic's odometry: each motor code's compass
/// octant); other modes are left alone.
///
/// # Errors
/// A message naming the world, if its robot's motor codes are not compass moves (only
/// the absolute robot's are: a relative robot's move depends on its heading, a track
/// robot's on its track).
pub fn fit_odometry(world: &World, config: &mut ControllerConfig) -> Result<(), String> {
    if config.critic.mode != protocol::CriticMode::Field {
        return Ok(());
    }
    if world.robot.kind != RobotKind::Absolute {
        return Err(format!(
            "critic=field needs a robot whose motor codes are compass moves (robot absolute); \
             the robot of world {} ({}) is {}",
            world.name,
            world.origin,
            world.robot.kind.keyword()
        ));
    }
    for (code, octant) in (0u8..).zip(config.critic.field.moves.iter_mut()) {
        *octant = absolute_octant(code);
    }
    config.critic.field.baseline = light_baseline(world);
    if !sensors_face_nesw(world, SensorKind::Range) {
        // The range policy's beam directions are north, east, south, west.
        config.critic.field.range_alpha = 0.0;
    }
    Ok(())
}

/// Whether the robot has exactly four sensors of `kind`, facing north, east, south and
/// west in that order.
pub fn sensors_face_nesw(world: &World, kind: SensorKind) -> bool {
    let angles: Vec<f64> = world
        .robot
        .sensors
        .iter()
        .filter(|s| s.kind == kind)
        .map(|s| s.angle_deg.rem_euclid(360.0))
        .collect();
    let nesw = [0.0, 270.0, 180.0, 90.0];
    angles.len() == 4 && angles.iter().zip(nesw).all(|(a, b)| (a - b).abs() < 1e-9)
}

/// The distance between opposite light sensors when the robot's light sensors are
/// exactly four, facing north, east, south and west in that order (the order the field
/// critic reads them in); 0 otherwise (the critic then uses their mean only).
pub fn light_baseline(world: &World) -> f32 {
    if sensors_face_nesw(world, SensorKind::Light) {
        // A robot radius of at most the world's size: the cast is in range.
        #[allow(clippy::cast_possible_truncation)]
        let baseline = (2.0 * world.robot.radius) as f32;
        baseline
    } else {
        0.0
    }
}

/// The compass octant (0 = east, counter-clockwise) of absolute code `code`.
pub fn absolute_octant(code: u8) -> u8 {
    let deg = robot::absolute_direction_deg(code);
    // 0, 45, …, 315 degrees: exact multiples of 45.
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let octant = (deg / 45.0).round() as u8 % 8;
    octant
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_absolute_robot_gives_the_field_critic_its_default_moves() {
        // protocol's default table is the thesis' absolute robot: the two must agree.
        let octants: Vec<u8> = (0..8).map(absolute_octant).collect();
        assert_eq!(octants, protocol::FieldCritic::default().moves);
    }

    #[test]
    fn differences_name_each_bank_that_differs() {
        let need = SensorShape::CRILL;
        assert_eq!(differences(need, need), None);
        let has = SensorShape {
            light: 2,
            range: 0,
            ..need
        };
        assert_eq!(
            differences(need, has).as_deref(),
            Some("range finders: expected 4, found 0; light sensors: expected 4, found 2")
        );
    }

    #[test]
    fn every_experiment_variant_fits_its_default_world() {
        for name in crate::experiments::NAMES {
            let e = crate::experiments::experiment(name).unwrap();
            let w = World::resolve(e.default_world).unwrap();
            for v in &e.variants {
                assert_eq!(check(&w, v.kind, &v.config), Ok(()), "{name}/{}", v.name);
            }
        }
    }
}
