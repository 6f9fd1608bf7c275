//! The distribution of the estimated physical parameters that a study draws robots from
//! (`robot_distribution` of the report; docs/identification.md, Uncertainty).

use super::estimate::Fit;
use crate::robot::parameter_groups::Group;
use crate::robot::regressor::{COULOMB, VISCOUS};

/// Mean and covariance of physical parameters, keyed by their paths in the robot file or the
/// scenario's `[friction]`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Distribution {
    pub keys: Vec<String>,
    pub mean: Vec<f64>,
    pub covariance: Vec<Vec<f64>>,
}

/// The distribution of the estimated physical parameters a study draws from: platform mass
/// and centre of mass (when the payload is estimated) and per-limb Coulomb and viscous friction
/// (when friction is), the fit's covariance mapped through the Jacobian of theta_S -> (m,
/// c = h / m, F_c, c_v).
pub fn distribution(fit: &Fit) -> Distribution {
    let th = &fit.theta;
    let pos = |j: usize| fit.columns.iter().position(|&i| i == j);
    let mut keys = Vec::new();
    let mut mean = Vec::new();
    let mut rows: Vec<Vec<(usize, f64)>> = Vec::new();
    if fit.set.contains(Group::Payload) {
        let m = th[0];
        keys.push("platform.mass".to_string());
        mean.push(m);
        rows.push(vec![(0, 1.0)]);
        for r in 0..3 {
            keys.push(format!("platform.com[{r}]"));
            mean.push(th[1 + r] / m);
            rows.push(vec![(1 + r, 1.0 / m), (0, -th[1 + r] / (m * m))]);
        }
    }
    if fit.set.contains(Group::Friction) {
        for (name, first) in [("coulomb", COULOMB), ("viscous", VISCOUS)] {
            for i in 0..4 {
                keys.push(format!("friction.{name}[{i}]"));
                mean.push(th[first + i]);
                rows.push(vec![(first + i, 1.0)]);
            }
        }
    }
    let mut jac = nalgebra::DMatrix::zeros(keys.len(), fit.columns.len());
    for (r, entries) in rows.iter().enumerate() {
        for &(j, v) in entries {
            if let Some(a) = pos(j) {
                jac[(r, a)] += v;
            }
        }
    }
    let cov = &jac * &fit.cov * jac.transpose();
    let covariance = (0..keys.len())
        .map(|r| {
            (0..keys.len())
                .map(|c| 0.5 * (cov[(r, c)] + cov[(c, r)]))
                .collect()
        })
        .collect();
    Distribution {
        keys,
        mean,
        covariance,
    }
}
