//! The physical bounds of a scenario's numbers beyond `Scenario::validate`'s basic ranges
//! (friction, disturbance, mismatch, initial state, sensor), and the check that the plant's
//! mismatched robot is still a robot (docs/model.md, Checks). Each bound is one constant.

use crate::config::{Checker, ConfigError};
use crate::plant::imperfections::{DisturbanceConfig, Friction, Mismatch, PerLimb};
use crate::robot::params::MAX_MASS;
use crate::robot::RobotParams;
use crate::run::sensor::SensorConfig;

/// Largest |initial.error| per axis (m, rad): beyond it the start is not "near the reference".
pub const MAX_INITIAL_ERROR: f64 = 1.0;
/// Largest |initial.velocity| per axis (m/s, rad/s).
pub const MAX_INITIAL_VELOCITY: f64 = 10.0;
/// Largest actuator force limit (N).
pub const MAX_FORCE_LIMIT: f64 = 1e7;
/// Largest force of friction or disturbance (N): more than any actuator limit could fight.
pub const MAX_FORCE: f64 = 1e5;
/// Largest torque of the disturbance (N m).
pub const MAX_TORQUE: f64 = 1e4;
/// Largest viscous coefficient of a prismatic joint (N s/m).
pub const MAX_VISCOUS: f64 = 1e5;
/// Largest viscous coefficient of a passive joint (N m s/rad).
pub const MAX_PASSIVE_VISCOUS: f64 = 1e3;
/// Largest Coulomb smoothing velocity (m/s).
pub const MAX_COULOMB_VELOCITY: f64 = 10.0;
/// Largest |offset| of a mismatched point or centre of mass, and of the payload's position (m).
pub const MAX_OFFSET: f64 = 1.0;
/// Largest standard deviation of the sensor noise (m, rad, /s).
pub const MAX_SENSOR_STD: f64 = 1.0;

/// `key[i]` within [-lim, lim].
fn bounded(lim: f64) -> impl Fn(&Checker, &str, f64) -> Result<(), ConfigError> {
    move |c: &Checker, k: &str, v: f64| c.range_closed(k, v, -lim, lim)
}

/// `[initial]` and `controller.force_limit`.
pub fn check_initial(
    c: &Checker,
    error: &[f64; 4],
    velocity: &[f64; 4],
    force_limit: Option<&[f64; 4]>,
) -> Result<(), ConfigError> {
    c.each("initial.error", error, bounded(MAX_INITIAL_ERROR))?;
    c.each("initial.velocity", velocity, bounded(MAX_INITIAL_VELOCITY))?;
    if let Some(l) = force_limit {
        c.each("controller.force_limit", l, |c, k, v| {
            c.range_open_closed(k, v, 0.0, MAX_FORCE_LIMIT)
        })?;
    }
    Ok(())
}

/// A per-limb value in [0, hi]: named once when given once (all limbs the same), else per limb.
fn per_limb(c: &Checker, key: &str, v: &PerLimb, hi: f64) -> Result<(), ConfigError> {
    if v.0.iter().all(|x| x.to_bits() == v.0[0].to_bits()) {
        return c.range_closed(key, v.0[0], 0.0, hi);
    }
    for (i, x) in v.0.iter().enumerate() {
        c.range_closed(&format!("{key}[{i}]"), *x, 0.0, hi)?;
    }
    Ok(())
}

/// `[friction]`.
pub fn check_friction(c: &Checker, f: &Friction) -> Result<(), ConfigError> {
    per_limb(c, "friction.coulomb", &f.coulomb, MAX_FORCE)?;
    per_limb(c, "friction.viscous", &f.viscous, MAX_VISCOUS)?;
    c.range_closed(
        "friction.passive_viscous",
        f.passive_viscous,
        0.0,
        MAX_PASSIVE_VISCOUS,
    )?;
    c.range_open_closed(
        "friction.coulomb_velocity",
        f.coulomb_velocity,
        0.0,
        MAX_COULOMB_VELOCITY,
    )
}

/// `[disturbance]`: amplitudes bounded, frequencies below the Nyquist frequency of the control
/// period `dt`.
pub fn check_disturbance(c: &Checker, d: &DisturbanceConfig, dt: f64) -> Result<(), ConfigError> {
    for (key, v, hi) in [
        ("disturbance.force_amplitude", d.force_amplitude, MAX_FORCE),
        ("disturbance.force_noise_std", d.force_noise_std, MAX_FORCE),
        (
            "disturbance.torque_amplitude",
            d.torque_amplitude,
            MAX_TORQUE,
        ),
        (
            "disturbance.torque_noise_std",
            d.torque_noise_std,
            MAX_TORQUE,
        ),
    ] {
        c.range_closed(key, v, 0.0, hi)?;
    }
    for (key, v) in [
        ("disturbance.force_frequency", d.force_frequency),
        ("disturbance.torque_frequency", d.torque_frequency),
    ] {
        c.range_closed_open(key, v, 0.0, 0.5 / dt)
            .map_err(|e| e.noted("Hz, below the Nyquist frequency of the control period"))?;
    }
    Ok(())
}

/// `[mismatch]`: the payload and every offset (the scales are checked by the scenario).
pub fn check_mismatch(c: &Checker, m: &Mismatch) -> Result<(), ConfigError> {
    c.range_closed("mismatch.payload_mass", m.payload_mass, 0.0, MAX_MASS)?;
    let offsets: [(&str, &[f64]); 3] = [
        ("mismatch.platform_com_offset", &m.platform_com_offset),
        (
            "mismatch.leg_com_offset",
            std::slice::from_ref(&m.leg_com_offset),
        ),
        ("mismatch.payload_position", &m.payload_position),
    ];
    for (key, vs) in offsets {
        c.each(key, vs, bounded(MAX_OFFSET))?;
    }
    for (key, points) in [
        ("mismatch.base_point_offset", &m.base_point_offset),
        ("mismatch.platform_point_offset", &m.platform_point_offset),
    ] {
        for (i, p) in points.iter().enumerate() {
            c.each(&format!("{key}[{i}]"), p, bounded(MAX_OFFSET))?;
        }
    }
    Ok(())
}

/// `[sensor]`.
pub fn check_sensor(c: &Checker, s: &SensorConfig) -> Result<(), ConfigError> {
    for (key, vs) in [
        ("sensor.position_noise_std", &s.position_noise_std),
        ("sensor.velocity_noise_std", &s.velocity_noise_std),
    ] {
        c.each(key, vs, |c, k, v| c.range_closed(k, v, 0.0, MAX_SENSOR_STD))?;
    }
    Ok(())
}

/// The plant's robot: `nominal` with `mismatch`, checked as a robot file is. A failure names
/// the mismatch key of `origin` that breaks it (each key set alone is tried first; when only
/// their combination fails, every key set is named).
pub fn mismatched_params(
    mismatch: &Mismatch,
    nominal: &RobotParams,
    origin: &str,
) -> Result<RobotParams, ConfigError> {
    let params = mismatch.apply(nominal);
    let Err(err) = params.validate("the plant's robot") else {
        return Ok(params);
    };
    let set = set_keys(mismatch);
    let culprit = set
        .iter()
        .find(|(_, alone)| alone.apply(nominal).validate("").is_err())
        .map(|(k, _)| format!("mismatch.{k}"))
        .unwrap_or_else(|| {
            let keys: Vec<String> = set.iter().map(|(k, _)| format!("mismatch.{k}")).collect();
            keys.join(" + ")
        });
    let why = match err {
        ConfigError::Invalid { field, msg, .. } => format!("`{field}` {msg}"),
        other => other.to_string(),
    };
    Err(Checker::new(origin).invalid(
        &culprit,
        format!("makes the plant's robot impossible: {why}"),
    ))
}

/// Each key of `m` that differs from the identity, with the mismatch that sets only it.
fn set_keys(m: &Mismatch) -> Vec<(String, Mismatch)> {
    let identity = toml::Table::try_from(Mismatch::default()).expect("a mismatch serialises");
    let given = toml::Table::try_from(m).expect("a mismatch serialises");
    given
        .into_iter()
        .filter(|(k, v)| identity.get(k) != Some(v))
        .filter_map(|(k, v)| {
            let mut alone = identity.clone();
            alone.insert(k.clone(), v);
            alone.try_into().ok().map(|a| (k, a))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mismatch_that_breaks_the_robot_is_named() {
        let nominal = RobotParams::default();
        let mut m = Mismatch {
            leg_mass_scale: 2.0,
            ..Default::default()
        };
        m.platform_point_offset[0] = [-0.1813, 0.0, 0.0];
        let e = mismatched_params(&m, &nominal, "s.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("s.toml: field `mismatch.platform_point_offset` makes the plant's robot impossible: `legs[0].platform`"),
            "{e}"
        );
        m.platform_point_offset[0] = [0.0; 3];
        let p = mismatched_params(&m, &nominal, "s.toml").unwrap();
        assert_eq!(p.leg_piston.mass, 2.0 * nominal.leg_piston.mass);
    }

    #[test]
    fn offsets_are_bounded_and_named_with_their_index() {
        let c = Checker::new("s.toml");
        let mut m = Mismatch::default();
        m.base_point_offset[1][1] = f64::INFINITY;
        let e = check_mismatch(&c, &m).unwrap_err().to_string();
        assert!(
            e.contains("`mismatch.base_point_offset[1][1]` is inf; allowed range [-1, 1]"),
            "{e}"
        );
        let d = DisturbanceConfig {
            force_frequency: 900.0,
            ..Default::default()
        };
        let e = check_disturbance(&c, &d, 1e-3).unwrap_err().to_string();
        assert!(e.contains("[0, 500)") && e.contains("Nyquist"), "{e}");
    }
}
