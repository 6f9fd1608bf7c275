//! Physical consistency by construction (docs/identification.md, Consistency inside the fit):
//! the estimated parameters as a function of unconstrained coordinates phi whose every value is
//! a physical robot, and the maximum a posteriori cost minimised over phi by Levenberg-Marquardt.
//!
//! - Payload: the platform's pseudo-inertia J = U U^T (about A0) with U upper triangular, its
//!   diagonal exp(alpha) exp(d_k) and last entry exp(alpha): the log-Cholesky parametrisation of
//!   Rucker and Wensing (2022). J is positive definite for every phi, which holds exactly when the
//!   mass is positive and the inertia about the centre of mass is a physical one (Wensing, Kim
//!   and Slotine 2017).
//! - Legs: masses and transverse inertias about the centre of mass as exponentials, each
//!   centre-of-mass offset a logistic inside [0, 2 x the body's length] (the robot file's range),
//!   each axial inertia a logistic inside (0, 2 x transverse].
//! - Friction: Coulomb and viscous coefficients kept >= 0 by projection (they enter linearly).
//! - Offsets: free.

use nalgebra::{DMatrix, DVector, Matrix4};

use crate::robot::parameter_groups::{EstimateSet, Group};
use crate::robot::params::COM_BODY_MULTIPLE;
use crate::robot::regressor::{pseudo_inertia, set_pseudo_inertia, Theta, COULOMB, OFFSET};
use crate::robot::RobotParams;

/// Coordinates are clamped to this magnitude: exp(+-40) spans every physical scale here.
const PHI_LIMIT: f64 = 40.0;

/// The map phi -> theta for the estimated groups; the other entries of theta stay fixed.
#[derive(Debug, Clone)]
pub struct Parametrisation {
    set: EstimateSet,
    /// The fixed entries (and the template every phi fills).
    base: Theta,
    /// The leg bodies' lengths (cylinder, piston): their offsets' range.
    lengths: [f64; 2],
    /// Number of coordinates.
    pub len: usize,
}

fn logistic(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

fn logit(p: f64) -> f64 {
    let p = p.clamp(1e-12, 1.0 - 1e-12);
    (p / (1.0 - p)).ln()
}

impl Parametrisation {
    pub fn new(set: EstimateSet, base: Theta, nominal: &RobotParams) -> Self {
        let len = set.groups().map(|g| g.columns().len()).sum();
        Self {
            set,
            base,
            lengths: [nominal.leg_cylinder.length, nominal.leg_piston.length],
            len,
        }
    }

    /// theta of coordinates phi (a physical robot for every phi).
    pub fn theta(&self, phi: &[f64]) -> Theta {
        let mut th = self.base;
        let mut k = 0;
        let mut next = || {
            let v = phi[k].clamp(-PHI_LIMIT, PHI_LIMIT);
            k += 1;
            v
        };
        for g in self.set.groups() {
            match g {
                Group::Payload => {
                    let alpha = next();
                    let d = [next(), next(), next()];
                    let s = [next(), next(), next()]; // s12, s13, s23
                    let t = [next(), next(), next()];
                    let mut u = Matrix4::zeros();
                    for r in 0..3 {
                        u[(r, r)] = d[r].exp();
                        u[(r, 3)] = t[r];
                    }
                    u[(0, 1)] = s[0];
                    u[(0, 2)] = s[1];
                    u[(1, 2)] = s[2];
                    u[(3, 3)] = 1.0;
                    let j = (u * u.transpose()) * (2.0 * alpha).exp();
                    set_pseudo_inertia(&mut th, &j);
                }
                Group::Legs => {
                    th[10] = next().exp();
                    for (b, col) in [11, 15].into_iter().enumerate() {
                        let m = next().exp();
                        let d = COM_BODY_MULTIPLE * self.lengths[b] * logistic(next());
                        let it = next().exp();
                        let ia = 2.0 * it * logistic(next());
                        th[col] = m;
                        th[col + 1] = m * d;
                        th[col + 2] = it + m * d * d;
                        th[col + 3] = ia;
                    }
                }
                Group::Friction => {
                    for j in COULOMB..OFFSET {
                        th[j] = next().max(0.0);
                    }
                }
                Group::Offsets => {
                    for j in OFFSET..OFFSET + 4 {
                        th[j] = next();
                    }
                }
            }
        }
        th
    }

    /// Coordinates of a consistent theta (the inverse of [`Self::theta`]); `None` when theta is
    /// not physical (pseudo-inertia not positive definite, a leg body outside its bounds).
    pub fn phi(&self, th: &Theta) -> Option<Vec<f64>> {
        let mut phi = Vec::with_capacity(self.len);
        for g in self.set.groups() {
            match g {
                Group::Payload => {
                    // J = U U^T with U upper triangular: the Cholesky factor of the reversed J.
                    let j = pseudo_inertia(th);
                    let p = Matrix4::new(
                        0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0,
                        0.0,
                    );
                    let l = (p * j * p).cholesky()?.l();
                    let u = p * l * p;
                    let e = u[(3, 3)];
                    let un = u / e;
                    phi.push(e.ln());
                    for r in 0..3 {
                        phi.push(un[(r, r)].ln());
                    }
                    phi.extend([un[(0, 1)], un[(0, 2)], un[(1, 2)]]);
                    phi.extend([un[(0, 3)], un[(1, 3)], un[(2, 3)]]);
                }
                Group::Legs => {
                    if th[10] <= 0.0 {
                        return None;
                    }
                    phi.push(th[10].ln());
                    for (b, col) in [11, 15].into_iter().enumerate() {
                        let m = th[col];
                        let dmax = COM_BODY_MULTIPLE * self.lengths[b];
                        let d = th[col + 1] / m;
                        let it = th[col + 2] - m * d * d;
                        let ia = th[col + 3];
                        if !(m > 0.0 && (0.0..=dmax).contains(&d) && it > 0.0) {
                            return None;
                        }
                        if !(ia > 0.0 && ia <= 2.0 * it) {
                            return None;
                        }
                        phi.extend([m.ln(), logit(d / dmax), it.ln(), logit(ia / (2.0 * it))]);
                    }
                }
                Group::Friction => {
                    if (COULOMB..OFFSET).any(|j| th[j] < 0.0) {
                        return None;
                    }
                    phi.extend((COULOMB..OFFSET).map(|j| th[j]));
                }
                Group::Offsets => phi.extend((OFFSET..OFFSET + 4).map(|j| th[j])),
            }
        }
        phi.iter()
            .all(|v| v.is_finite())
            .then_some(phi.iter().map(|v| v.clamp(-PHI_LIMIT, PHI_LIMIT)).collect())
    }
}

/// A least-squares cost |r(theta)|^2 with r linear in the estimated entries of theta:
/// r = A theta_S - b (data and prior rows stacked; `columns` the estimated entries).
pub struct LinearCost<'a> {
    pub a: &'a DMatrix<f64>,
    pub b: &'a DVector<f64>,
    pub columns: &'a [usize],
}

impl LinearCost<'_> {
    fn residual(&self, th: &Theta) -> DVector<f64> {
        let ts = DVector::from_iterator(self.columns.len(), self.columns.iter().map(|&j| th[j]));
        self.a * ts - self.b
    }
}

/// Levenberg-Marquardt over phi from `start`; returns the best phi and its cost.
pub fn minimise(par: &Parametrisation, cost: &LinearCost, start: Vec<f64>) -> (Vec<f64>, f64) {
    let n = start.len();
    let eval = |phi: &[f64]| cost.residual(&par.theta(phi));
    let mut phi = start;
    let mut r = eval(&phi);
    let mut f = r.norm_squared();
    let mut lambda = 1e-3;
    for _ in 0..300 {
        // Forward-difference Jacobian of r in phi.
        let mut jac = DMatrix::zeros(r.len(), n);
        for k in 0..n {
            let h = 1e-7 * phi[k].abs().max(1.0);
            let mut p = phi.clone();
            p[k] += h;
            jac.set_column(k, &((eval(&p) - &r) / h));
        }
        let jtj = jac.transpose() * &jac;
        let g = jac.transpose() * &r;
        let mut improved = false;
        for _ in 0..20 {
            let mut lhs = jtj.clone();
            for k in 0..n {
                lhs[(k, k)] += lambda * jtj[(k, k)].max(1e-12);
            }
            let Some(step) = lhs.cholesky().map(|c| c.solve(&(-&g))) else {
                lambda *= 10.0;
                continue;
            };
            let trial: Vec<f64> = phi.iter().zip(step.iter()).map(|(a, b)| a + b).collect();
            let rt = eval(&trial);
            let ft = rt.norm_squared();
            if ft < f {
                let gain = (f - ft) / f.max(1e-300);
                phi = trial;
                r = rt;
                f = ft;
                lambda = (lambda / 3.0).max(1e-12);
                improved = gain > 1e-15;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    (phi, f)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::identify::prior::Prior;

    #[test]
    fn every_coordinate_is_a_physical_robot_and_phi_inverts_theta() {
        let p = RobotParams::default();
        let th0 = Prior::mean(&p);
        let par = Parametrisation::new(EstimateSet::ALL, th0, &p);
        let mut th = th0;
        for j in COULOMB..OFFSET {
            th[j] = 1.0 + j as f64;
        }
        let phi = par.phi(&th).expect("the nominal robot is consistent");
        assert_eq!(phi.len(), par.len);
        let back = par.theta(&phi);
        assert!((back - th).amax() < 1e-9 * th.amax(), "{:?}", back - th);
        // Arbitrary coordinates: still a robot the robot checks accept.
        let mut rng_phi: Vec<f64> = phi
            .iter()
            .enumerate()
            .map(|(k, v)| v + 0.02 * ((k * 37 % 11) as f64 - 5.0))
            .collect();
        rng_phi[0] -= 0.5;
        let th2 = par.theta(&rng_phi);
        assert!(pseudo_inertia(&th2).symmetric_eigenvalues().min() > 0.0);
        let robot = crate::identify::physical::to_params(&th2, &p);
        robot.validate("phi").unwrap();
    }
}
