//! From the fit back to a robot file (docs/identification.md, Physical parameters): the
//! nearest consistent set (the constrained fit's start where the
//! unconstrained one is not physical), and the robot file of a parameter vector.

use nalgebra::{Matrix3, Matrix4, Vector3};

use crate::robot::params::COM_BODY_MULTIPLE;
use crate::robot::regressor::{
    inertia_from_vec, pseudo_inertia, set_pseudo_inertia, theta_from_params, LimbFriction, Theta,
    COULOMB, N_PARAMS, OFFSET, PSEUDO_INERTIA_FLOOR, VISCOUS,
};
use crate::robot::RobotParams;

/// The nearest consistent parameters (Frobenius norm, each body on its own): the platform's
/// pseudo-inertia with its eigenvalues clipped at [`PSEUDO_INERTIA_FLOOR`] of its trace; each
/// leg body's offset >= 0, transverse inertia about its COM > 0 and axial inertia in
/// (0, 2 transverse]; friction >= 0. Returns what was changed, one line each.
pub fn make_consistent(th: &mut Theta, nominal: &RobotParams) -> Vec<String> {
    let mut notes = Vec::new();
    let j = pseudo_inertia(th);
    let eig = j.symmetric_eigen();
    let floor = PSEUDO_INERTIA_FLOOR * j.trace().abs().max(1e-12);
    if eig.eigenvalues.min() < floor {
        let clipped = eig.eigenvalues.map(|l| l.max(floor));
        let j2 = eig.eigenvectors * Matrix4::from_diagonal(&clipped) * eig.eigenvectors.transpose();
        set_pseudo_inertia(th, &j2);
        notes.push(format!(
            "platform: pseudo-inertia eigenvalues {:?} clipped at {floor:e}",
            eig.eigenvalues.as_slice()
        ));
    }
    let bodies = [
        (11, "leg_cylinder", nominal.leg_cylinder.length),
        (15, "leg_piston", nominal.leg_piston.length),
    ];
    for (k, name, length) in bodies {
        let m = th[k];
        if th[k + 1] < 0.0 {
            notes.push(format!("{name}: first moment {} set to 0", th[k + 1]));
            th[k + 1] = 0.0;
        }
        // The robot file's range of the offset: a centre of mass on or near the body.
        let max_first = m * COM_BODY_MULTIPLE * length;
        if th[k + 1] > max_first {
            notes.push(format!(
                "{name}: first moment {} lowered to {max_first} (offset {COM_BODY_MULTIPLE} x length)",
                th[k + 1]
            ));
            th[k + 1] = max_first;
        }
        let d = th[k + 1] / m;
        let it_com = th[k + 2] - m * d * d;
        let min_it = 1e-9;
        if it_com < min_it {
            notes.push(format!(
                "{name}: transverse inertia about the COM {it_com:e} raised to {min_it:e}"
            ));
            th[k + 2] = min_it + m * d * d;
        }
        let it_com = th[k + 2] - m * d * d;
        let ia = th[k + 3].clamp(min_it.min(2.0 * it_com), 2.0 * it_com);
        if ia != th[k + 3] {
            notes.push(format!(
                "{name}: axial inertia {:e} clamped to {ia:e}",
                th[k + 3]
            ));
            th[k + 3] = ia;
        }
    }
    notes.extend(clamp_friction(th));
    notes
}

/// Coulomb and viscous coefficients >= 0 (the scenario's range); returns what was changed.
pub fn clamp_friction(th: &mut Theta) -> Vec<String> {
    let mut notes = Vec::new();
    for j in COULOMB..OFFSET {
        if th[j] < 0.0 {
            notes.push(format!(
                "{}: {} set to 0",
                crate::robot::regressor::PARAM_NAMES[j],
                th[j]
            ));
            th[j] = 0.0;
        }
    }
    notes
}

/// A robot file with the inertial parameters of `th` (the rest from `nominal`).
pub fn to_params(th: &Theta, nominal: &RobotParams) -> RobotParams {
    let mut p = nominal.clone();
    let m = th[0];
    let c = Vector3::new(th[1], th[2], th[3]) / m;
    let i_a0 = inertia_from_vec(&th.as_slice()[4..10]);
    let i_com = i_a0 - (Matrix3::identity() * c.dot(&c) - c * c.transpose()) * m;
    p.platform.mass = m;
    p.platform.com = c.into();
    // Exactly symmetric, as the robot file requires.
    p.platform.inertia =
        std::array::from_fn(|r| std::array::from_fn(|s| 0.5 * (i_com[(r, s)] + i_com[(s, r)])));
    p.central.piston_mass = th[10];
    for (k, b) in [(11, &mut p.leg_cylinder), (15, &mut p.leg_piston)] {
        b.mass = th[k];
        b.com_offset = th[k + 1] / th[k];
        b.inertia_transverse = th[k + 2] - th[k] * b.com_offset * b.com_offset;
        b.inertia_axial = th[k + 3];
        // A fit on the triangle inequality's boundary (I_axial = 2 I_transverse) is left a few
        // ulps beyond it by the subtraction above: the boundary is what the fit meant.
        let bound = 2.0 * b.inertia_transverse;
        if b.inertia_axial > bound && b.inertia_axial <= bound * (1.0 + BOUNDARY_ROUNDING) {
            b.inertia_axial = bound;
        }
    }
    p
}

/// Relative excess over a bound that is rounding, not a body (the subtraction of m d^2 from
/// the moment about the joint loses up to a few hundred ulps).
const BOUNDARY_ROUNDING: f64 = 1e-12;

/// The friction entries of theta.
pub fn friction_of(th: &Theta) -> LimbFriction {
    LimbFriction {
        coulomb: std::array::from_fn(|i| th[COULOMB + i]),
        viscous: std::array::from_fn(|i| th[VISCOUS + i]),
        offset: std::array::from_fn(|i| th[OFFSET + i]),
    }
}

/// theta of the nominal robot with zero friction (the fill's reference).
pub fn nominal_theta(nominal: &RobotParams) -> Theta {
    let th = theta_from_params(nominal, &LimbFriction::default());
    debug_assert_eq!(th.len(), N_PARAMS);
    th
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn consistent_parameters_pass_and_the_projection_repairs_the_others() {
        let p = RobotParams::default();
        let mut th = nominal_theta(&p);
        assert!(make_consistent(&mut th, &p).is_empty());
        assert!(to_params(&th, &p).validate("t").is_ok());
        // A platform inertia that violates the triangle inequality, a negative mass, a
        // negative transverse inertia of a leg body, and negative friction.
        let mut bad = th;
        bad[9] = 10.0 * bad[4];
        bad[15] = 0.2; // keep the piston mass, break its transverse inertia:
        bad[17] = -1e-3;
        bad[COULOMB] = -0.5;
        // A leg cylinder's centre of mass far beyond the body (the robot file refuses it).
        bad[12] = bad[11] * 10.0 * p.leg_cylinder.length;
        let notes = make_consistent(&mut bad, &p);
        assert!(
            notes
                .iter()
                .any(|n| n.starts_with("leg_cylinder: first moment")),
            "{notes:?}"
        );
        assert!(notes.iter().any(|n| n.starts_with("platform")), "{notes:?}");
        assert!(
            notes.iter().any(|n| n.starts_with("leg_piston")),
            "{notes:?}"
        );
        assert!(notes.iter().any(|n| n.contains("coulomb[0]")), "{notes:?}");
        assert!(pseudo_inertia(&bad).symmetric_eigenvalues().min() > 0.0);
        to_params(&bad, &p).validate("t").unwrap();
        // The projection moves only what was wrong.
        assert_eq!(bad[COULOMB + 1], th[COULOMB + 1]);
        assert_eq!(bad[16], th[16]);
    }

    #[test]
    fn a_leg_body_on_the_triangle_boundary_stays_a_valid_robot_file() {
        let p = RobotParams::default();
        let mut th = nominal_theta(&p);
        let k = 15;
        let t = to_params(&th, &p).leg_piston.inertia_transverse;
        // One ulp beyond the boundary (as the subtraction leaves it), and clearly beyond.
        th[k + 3] = f64::from_bits((2.0 * t).to_bits() + 1);
        let q = to_params(&th, &p);
        assert_eq!(
            q.leg_piston.inertia_axial,
            2.0 * q.leg_piston.inertia_transverse
        );
        q.validate("identified robot").unwrap();
        th[k + 3] = 2.0 * t * (1.0 + 1e-6);
        let e = to_params(&th, &p).validate("identified robot").unwrap_err();
        assert!(e.to_string().contains("triangle inequality"), "{e}");
    }

    #[test]
    fn to_params_inverts_theta_from_params() {
        let mut p = RobotParams::default();
        p.platform.com = [0.01, -0.02, 0.03];
        p.platform.inertia[0][1] = 0.001;
        p.platform.inertia[1][0] = 0.001;
        let th = nominal_theta(&p);
        let q = to_params(&th, &p);
        assert!((q.platform.mass - p.platform.mass).abs() < 1e-12);
        for r in 0..3 {
            assert!((q.platform.com[r] - p.platform.com[r]).abs() < 1e-12);
            for c in 0..3 {
                assert!((q.platform.inertia[r][c] - p.platform.inertia[r][c]).abs() < 1e-12);
            }
        }
        assert!((q.leg_piston.inertia_transverse - p.leg_piston.inertia_transverse).abs() < 1e-12);
    }
}
