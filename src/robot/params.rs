//! Robot parameters: `models/robot.toml`, the one source of truth (docs/model.md: Geometry,
//! Inertial parameters, Universal joints).
//!
//! Loaded with serde (unknown keys rejected) and validated: every error names the file, the
//! field and the allowed range.

use std::path::Path;

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::config::{Checker, ConfigError};

/// The reference parameters, embedded so that the twin runs with no file at all.
pub const DEFAULT_ROBOT_TOML: &str = include_str!("../../models/robot.toml");

/// Largest mass of any body, and of a payload (kg).
pub const MAX_MASS: f64 = 1e4;
/// Largest size of any body, attachment-point distance or stroke (m).
pub const MAX_SIZE: f64 = 10.0;
/// Largest |g| component (m/s^2).
pub const MAX_GRAVITY: f64 = 100.0;
/// Largest principal moment of inertia of any body (kg m^2).
pub const MAX_INERTIA: f64 = 1e3;
/// A centre of mass lies within this multiple of its body's own size (platform radius, limb
/// body length) from the body's reference point.
pub const COM_BODY_MULTIPLE: f64 = 2.0;

/// Everything that describes the robot. Immutable once loaded.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotParams {
    /// A human-readable name, copied into every run's metadata.
    pub name: String,
    /// Gravity in the base frame (m/s^2).
    pub gravity: [f64; 3],
    pub platform: PlatformParams,
    pub central: CentralLimbParams,
    /// The three UPS legs, in order 1, 2, 3.
    pub legs: Vec<LegParams>,
    pub leg_cylinder: LimbBodyParams,
    pub leg_piston: LimbBodyParams,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlatformParams {
    pub mass: f64,
    /// Centre of mass in the platform frame, relative to A0 (m).
    pub com: [f64; 3],
    /// Inertia about the centre of mass, in the platform frame (kg m^2).
    pub inertia: [[f64; 3]; 3],
    pub radius: f64,
    pub thickness: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CentralLimbParams {
    /// Allowed piston length [min, max] (m).
    pub stroke: [f64; 2],
    pub cylinder_mass: f64,
    pub cylinder_radius: f64,
    pub cylinder_length: f64,
    pub piston_mass: f64,
    /// Centre of mass at A0 - offset * w0 (m).
    pub piston_com_offset: f64,
    pub piston_radius: f64,
    pub piston_length: f64,
    pub piston_inertia_transverse: f64,
    pub piston_inertia_axial: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LegParams {
    /// B_i in the base frame (m).
    pub base: [f64; 3],
    /// A_i in the platform frame (m).
    pub platform: [f64; 3],
    /// First universal-joint axis u1, fixed in the base, horizontal, unit.
    pub u_axis: [f64; 3],
    /// Allowed leg length [min, max] (m).
    pub stroke: [f64; 2],
}

/// A slender axisymmetric limb body (cylinder or piston).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimbBodyParams {
    pub mass: f64,
    /// Cylinder: centre of mass at B_i + offset w_i. Piston: at A_i - offset w_i (m).
    pub com_offset: f64,
    pub radius: f64,
    pub length: f64,
    /// Inertia about the centre of mass, perpendicular to the leg axis (kg m^2).
    pub inertia_transverse: f64,
    /// Inertia about the centre of mass, about the leg axis (kg m^2).
    pub inertia_axial: f64,
}

impl Default for RobotParams {
    fn default() -> Self {
        Self::from_toml_str(DEFAULT_ROBOT_TOML, "<embedded models/robot.toml>")
            .expect("the embedded models/robot.toml is valid (tested)")
    }
}

impl RobotParams {
    /// Loads and validates a robot file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        Self::from_toml_str(
            &crate::config::read_config(path)?,
            &path.display().to_string(),
        )
    }

    /// Parses and validates; `origin` names the source in error messages.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let p: RobotParams =
            toml::from_str(text).map_err(|e| ConfigError::parse(origin, text, &e))?;
        p.validate(origin)?;
        Ok(p)
    }

    pub fn platform_inertia(&self) -> Matrix3<f64> {
        Matrix3::from_fn(|r, c| self.platform.inertia[r][c])
    }

    pub fn gravity(&self) -> Vector3<f64> {
        Vector3::from(self.gravity)
    }

    /// Checks physical plausibility; every failure names the field and the allowed range.
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let c = Checker::new(origin);
        c.each("gravity", &self.gravity, |c, k, v| {
            c.range_closed(k, v, -MAX_GRAVITY, MAX_GRAVITY)
        })?;
        self.validate_platform(&c)?;
        self.validate_central(&c)?;
        self.validate_leg_bodies(&c)?;
        self.validate_legs(&c)
    }

    fn validate_platform(&self, c: &Checker) -> Result<(), ConfigError> {
        let pl = &self.platform;
        mass(c, "platform.mass", pl.mass)?;
        size(c, "platform.radius", pl.radius)?;
        size(c, "platform.thickness", pl.thickness)?;
        c.finite_array("platform.com", &pl.com)?;
        com(
            c,
            "platform.com",
            Vector3::from(pl.com).norm(),
            pl.radius.max(pl.thickness),
        )
        .map_err(|e| e.noted("|com| from A0"))?;
        check_inertia(&self.platform_inertia())
            .map_err(|e| c.invalid("platform.inertia", e.to_string()))?;
        Ok(())
    }

    fn validate_central(&self, c: &Checker) -> Result<(), ConfigError> {
        let cl = &self.central;
        mass(c, "central.cylinder_mass", cl.cylinder_mass)?;
        size(c, "central.cylinder_radius", cl.cylinder_radius)?;
        size(c, "central.cylinder_length", cl.cylinder_length)?;
        mass(c, "central.piston_mass", cl.piston_mass)?;
        size(c, "central.piston_radius", cl.piston_radius)?;
        size(c, "central.piston_length", cl.piston_length)?;
        com(
            c,
            "central.piston_com_offset",
            cl.piston_com_offset,
            cl.piston_length,
        )?;
        stroke(
            c,
            "central.stroke",
            cl.stroke,
            cl.cylinder_length + cl.piston_length,
        )?;
        moment(
            c,
            "central.piston_inertia_transverse",
            cl.piston_inertia_transverse,
        )?;
        moment(c, "central.piston_inertia_axial", cl.piston_inertia_axial)?;
        Ok(())
    }

    /// The leg cylinder and piston bodies (shared by the three legs).
    fn validate_leg_bodies(&self, c: &Checker) -> Result<(), ConfigError> {
        for (name, b) in [
            ("leg_cylinder", &self.leg_cylinder),
            ("leg_piston", &self.leg_piston),
        ] {
            mass(c, &format!("{name}.mass"), b.mass)?;
            size(c, &format!("{name}.radius"), b.radius)?;
            size(c, &format!("{name}.length"), b.length)?;
            com(c, &format!("{name}.com_offset"), b.com_offset, b.length)?;
            moment(
                c,
                &format!("{name}.inertia_transverse"),
                b.inertia_transverse,
            )?;
            moment(c, &format!("{name}.inertia_axial"), b.inertia_axial)?;
            // Triangle inequality of an axisymmetric body: I_axial <= 2 I_transverse.
            if b.inertia_axial > 2.0 * b.inertia_transverse {
                return Err(c.invalid(
                    &format!("{name}.inertia_axial"),
                    format!(
                        "is {}; allowed range (0, 2 * inertia_transverse = {}] (triangle inequality)",
                        b.inertia_axial,
                        2.0 * b.inertia_transverse
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The three legs' attachment points, U-joint axes and strokes.
    fn validate_legs(&self, c: &Checker) -> Result<(), ConfigError> {
        if self.legs.len() != 3 {
            return Err(c.invalid(
                "legs",
                format!(
                    "has {} entries; a 3UPS-PS robot has exactly 3",
                    self.legs.len()
                ),
            ));
        }
        for (i, leg) in self.legs.iter().enumerate() {
            let f = |k: &str| format!("legs[{i}].{k}");
            for (k, point) in [("base", leg.base), ("platform", leg.platform)] {
                c.each(&f(k), &point, |c, k, v| {
                    c.range_closed(k, v, -MAX_SIZE, MAX_SIZE)
                })?;
            }
            c.finite_array(&f("u_axis"), &leg.u_axis)?;
            stroke(
                c,
                &f("stroke"),
                leg.stroke,
                self.leg_cylinder.length + self.leg_piston.length,
            )?;
            let u = Vector3::from(leg.u_axis);
            if (u.norm() - 1.0).abs() > 1e-9 || u.z.abs() > 1e-9 {
                return Err(c.invalid(
                    &f("u_axis"),
                    format!("is {:?}; must be a horizontal unit vector (|u| = 1 and u_z = 0 within 1e-9)", leg.u_axis),
                ));
            }
            for (k, other) in self.legs.iter().enumerate().skip(i + 1) {
                let db = (Vector3::from(leg.base) - Vector3::from(other.base)).norm();
                let da = (Vector3::from(leg.platform) - Vector3::from(other.platform)).norm();
                if db < 1e-6 {
                    return Err(c.invalid(&f("base"), format!("coincides with legs[{k}].base; attachment points must be distinct (> 1e-6 m apart)")));
                }
                if da < 1e-6 {
                    return Err(c.invalid(&f("platform"), format!("coincides with legs[{k}].platform; attachment points must be distinct (> 1e-6 m apart)")));
                }
            }
            if Vector3::from(leg.platform).norm() < 1e-6 {
                return Err(c.invalid(
                    &f("platform"),
                    "coincides with A0; must be > 1e-6 m from the platform centre",
                ));
            }
        }
        Ok(())
    }
}

fn mass(c: &Checker, k: &str, v: f64) -> Result<(), ConfigError> {
    c.range_open_closed(k, v, 0.0, MAX_MASS)
}

fn size(c: &Checker, k: &str, v: f64) -> Result<(), ConfigError> {
    c.range_open_closed(k, v, 0.0, MAX_SIZE)
}

fn moment(c: &Checker, k: &str, v: f64) -> Result<(), ConfigError> {
    c.range_open_closed(k, v, 0.0, MAX_INERTIA)
}

/// A centre of mass at `v` from its body's reference point, within a multiple of its size.
fn com(c: &Checker, k: &str, v: f64, body: f64) -> Result<(), ConfigError> {
    c.range_closed(k, v, 0.0, COM_BODY_MULTIPLE * body)
        .map_err(|e| e.noted(&format!("within {COM_BODY_MULTIPLE} x the body's size")))
}

/// A limb's length spans its two bodies at most, end to end.
fn stroke(c: &Checker, field: &str, s: [f64; 2], bodies: f64) -> Result<(), ConfigError> {
    c.finite_array(field, &s)?;
    if s[0] > 0.0 && s[1] > s[0] && s[1] <= bodies {
        Ok(())
    } else {
        Err(c.invalid(
            field,
            format!(
                "is [{}, {}]; must be [min, max] with 0 < min < max <= {bodies} m \
                 (cylinder length + piston length)",
                s[0], s[1]
            ),
        ))
    }
}

/// Why a matrix is not a physical inertia; the message follows the key that holds it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InertiaError {
    #[error("has a non-finite entry")]
    NonFinite,
    #[error("is not symmetric")]
    NotSymmetric,
    #[error("has principal moments {moments:?}; each must be <= {max} kg m^2")]
    TooLarge { moments: [f64; 3], max: f64 },
    #[error("has eigenvalues {moments:?}; all must be > 0 (positive definite)")]
    NotPositiveDefinite { moments: [f64; 3] },
    #[error("principal moments {moments:?} violate the triangle inequality")]
    Triangle { moments: [f64; 3] },
}

/// Symmetric positive definite, and the triangle inequalities of a physical inertia.
fn check_inertia(i: &Matrix3<f64>) -> Result<(), InertiaError> {
    if i.iter().any(|v| !v.is_finite()) {
        return Err(InertiaError::NonFinite);
    }
    if (i - i.transpose()).abs().max() > 1e-12 * i.abs().max().max(1e-300) {
        return Err(InertiaError::NotSymmetric);
    }
    let eig = i.symmetric_eigenvalues();
    let moments = [eig[0], eig[1], eig[2]];
    if eig.iter().any(|&e| e > MAX_INERTIA) {
        return Err(InertiaError::TooLarge {
            moments,
            max: MAX_INERTIA,
        });
    }
    if eig.iter().any(|&e| e <= 0.0) {
        return Err(InertiaError::NotPositiveDefinite { moments });
    }
    let (a, b, c) = (eig[0], eig[1], eig[2]);
    let tol = 1e-12 * (a + b + c);
    if a > b + c + tol || b > a + c + tol || c > a + b + tol {
        return Err(InertiaError::Triangle { moments });
    }
    Ok(())
}

/// The first geometric field (joint points, axes, strokes) in which `a` and `b` differ, by
/// name (`legs[1].base`); `None` when the geometry is the same. Masses and inertias may differ.
pub fn geometry_difference(a: &RobotParams, b: &RobotParams) -> Option<String> {
    if a.central.stroke != b.central.stroke {
        return Some("central.stroke".into());
    }
    if a.legs.len() != b.legs.len() {
        return Some("legs (their number)".into());
    }
    for (i, (x, y)) in a.legs.iter().zip(&b.legs).enumerate() {
        for (field, same) in [
            ("base", x.base == y.base),
            ("platform", x.platform == y.platform),
            ("u_axis", x.u_axis == y.u_axis),
            ("stroke", x.stroke == y.stroke),
        ] {
            if !same {
                return Some(format!("legs[{i}].{field}"));
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_default_is_valid_and_matches_the_documented_convention() {
        let p = RobotParams::default();
        assert_eq!(p.legs.len(), 3);
        assert_eq!(p.platform.mass, 5.5);
        // u1 = (-sin theta_i, cos theta_i, 0) with theta_i the azimuth of B_i (docs/model.md,
        // Universal joints).
        for leg in &p.legs {
            let th = leg.base[1].atan2(leg.base[0]);
            assert!((leg.u_axis[0] + th.sin()).abs() < 1e-12);
            assert!((leg.u_axis[1] - th.cos()).abs() < 1e-12);
        }
    }

    #[test]
    fn captions_reading_is_valid_and_swaps_radii() {
        let text = include_str!("../../models/robot_captions.toml");
        let p = RobotParams::from_toml_str(text, "robot_captions.toml").unwrap();
        let d = RobotParams::default();
        for (a, b) in p.legs.iter().zip(&d.legs) {
            assert_eq!(a.base, b.platform);
            assert_eq!(a.platform, b.base);
        }
    }

    #[test]
    fn errors_name_the_field() {
        let bad = DEFAULT_ROBOT_TOML.replace("mass = 5.5", "mass = -5.5");
        let e = RobotParams::from_toml_str(&bad, "x.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("x.toml") && e.contains("platform.mass") && e.contains("(0, 10000]"),
            "{e}"
        );

        let bad = DEFAULT_ROBOT_TOML.replace("name = ", "colour = \"red\"\nname = ");
        let e = RobotParams::from_toml_str(&bad, "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("colour"), "{e}");

        let bad = DEFAULT_ROBOT_TOML.replacen("stroke = [0.25, 0.40]", "stroke = [0.40, 0.25]", 1);
        let e = RobotParams::from_toml_str(&bad, "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("central.stroke"), "{e}");

        let bad = DEFAULT_ROBOT_TOML.replace("[0.0, 0.0, 0.11]", "[0.0, 0.0, -0.11]");
        let e = RobotParams::from_toml_str(&bad, "x.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("platform.inertia") && e.contains("positive definite"),
            "{e}"
        );

        let bad = DEFAULT_ROBOT_TOML
            .replace("base = [-0.0520, 0.0901, 0.0]", "base = [0.1040, 0.0, 0.0]");
        let e = RobotParams::from_toml_str(&bad, "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("legs[0].base") && e.contains("distinct"), "{e}");
    }

    #[test]
    fn a_geometry_difference_is_named_and_a_mass_is_not_one() {
        let a = RobotParams::default();
        let mut b = a.clone();
        b.platform.mass *= 2.0;
        assert_eq!(geometry_difference(&a, &b), None);
        b.legs[1].base[0] += 1e-3;
        assert_eq!(geometry_difference(&a, &b).as_deref(), Some("legs[1].base"));
    }
}
