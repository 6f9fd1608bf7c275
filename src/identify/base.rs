//! Base parameters: the combinations of the standard parameters that the forces determine
//! (docs/identification.md, Base parameters), found by QR with column pivoting on the
//! column-scaled regressor, and the condition number of the base regressor that an exciting
//! trajectory should make small.
//!
//! Some columns of Y are structurally zero (the cylinder mass: B_i does not move) or equal to
//! others (cylinder and piston inertias: both bodies turn with the leg). With W the regressor
//! stacked over rich random states and scaled to unit columns, QR with column pivoting takes,
//! at each step, the first column in [`PARAM_NAMES`] order that still adds a direction (its
//! remaining norm above [`RANK_TOL`]); those are independent, and the rest are exactly
//! W_dep = W_ind K, so Y theta = W_ind beta with beta = theta_ind + K theta_dep.

use nalgebra::{DMatrix, DVector, Vector4};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::plant::imperfections::Friction;
use crate::robot::parameter_groups::EstimateSet;
use crate::robot::regressor::{
    random_state, regressor, RegressorBlock, Theta, N_PARAMS, PARAM_NAMES,
};
use crate::robot::{ModelData, ModelError, RobotModel};

/// Relative tolerance on the pivots |R_kk| / |R_00| of the unit-column regressor: structurally
/// dependent columns give ~1e-15, the weakest identifiable ones on random states ~1e-3.
pub const RANK_TOL: f64 = 1e-8;

/// Random states the structural base is computed from (seeded; the same base every time).
const STRUCTURAL_SAMPLES: usize = 200;

/// Which standard parameters are identifiable and how the others fold into them.
#[derive(Debug, Clone, PartialEq)]
pub struct BaseParameters {
    /// Independent columns (indices into [`PARAM_NAMES`]), ascending.
    pub independent: Vec<usize>,
    /// Dependent columns, ascending.
    pub dependent: Vec<usize>,
    /// beta = theta_ind + k theta_dep (independent.len() x dependent.len()).
    pub k: DMatrix<f64>,
}

impl BaseParameters {
    /// The base of `model`'s regressor, from seeded random states across the workspace: it
    /// depends on the structure (geometry, variant), not on any one trajectory.
    pub fn structural(model: &RobotModel, coulomb_velocity: f64) -> Result<Self, ModelError> {
        Ok(Self::from_stacked(&Self::structural_stack(
            model,
            coulomb_velocity,
        )))
    }

    /// The regressor over the seeded random states of [`Self::structural`].
    fn structural_stack(model: &RobotModel, coulomb_velocity: f64) -> DMatrix<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(0x1DE7_B45E);
        let mut w = DMatrix::zeros(4 * STRUCTURAL_SAMPLES, N_PARAMS);
        let mut data = ModelData::new();
        let mut y = RegressorBlock::zeros();
        let mut row = 0;
        while row < w.nrows() {
            let [x, xd, xdd] = random_state(&mut rng);
            if regressor(model, &mut data, &x, &xd, &xdd, coulomb_velocity, &mut y).is_err() {
                continue;
            }
            w.view_mut((row, 0), (4, N_PARAMS)).copy_from(&y);
            row += 4;
        }
        w
    }

    /// The base of the columns `set` estimates (the others are known and taken out of the
    /// forces): [`Self::structural`] with the other columns removed.
    pub fn structural_of(
        model: &RobotModel,
        coulomb_velocity: f64,
        set: EstimateSet,
    ) -> Result<Self, ModelError> {
        let mut w = Self::structural_stack(model, coulomb_velocity);
        for j in 0..N_PARAMS {
            if !set.estimates(j) {
                w.column_mut(j).fill(0.0);
            }
        }
        let mut b = Self::from_stacked(&w);
        // Known columns are neither estimated nor folded into the estimated ones.
        let keep: Vec<usize> = (0..b.dependent.len())
            .filter(|&d| set.estimates(b.dependent[d]))
            .collect();
        b.k = b.k.select_columns(keep.iter());
        b.dependent = keep.iter().map(|&d| b.dependent[d]).collect();
        Ok(b)
    }

    /// The base of a stacked regressor `w` (rows: samples x limbs; columns: [`PARAM_NAMES`]).
    pub fn from_stacked(w: &DMatrix<f64>) -> Self {
        let p = w.ncols();
        let scale = column_norms(w);
        let top = scale.iter().cloned().fold(0.0, f64::max);
        let mut ws = w.clone();
        for (j, s) in scale.iter().enumerate() {
            let d = if *s > 1e-300 { *s } else { 1.0 };
            ws.column_mut(j).scale_mut(1.0 / d);
        }
        // Columns that are (numerically) zero are dependent with no combination at all.
        for (j, s) in scale.iter().enumerate() {
            if *s <= 1e-12 * top {
                ws.column_mut(j).fill(0.0);
            }
        }
        let (r, perm, rank) = qr_with_pivots(&ws, Pivot::Priority);
        let r11 = r.view((0, 0), (rank, rank)).into_owned();
        let r12 = r.view((0, rank), (rank, p - rank)).into_owned();
        let ks = r11
            .solve_upper_triangular(&r12)
            .expect("pivots above the tolerance are non-zero");
        // Unscale: W_d = W_i D_i^-1 K_s D_d.
        let mut ind: Vec<(usize, usize)> = (0..rank).map(|k| (perm[k], k)).collect();
        let mut dep: Vec<(usize, usize)> = (rank..p).map(|k| (perm[k], k - rank)).collect();
        ind.sort_unstable();
        dep.sort_unstable();
        let mut k = DMatrix::zeros(rank, p - rank);
        for (a, &(ci, ki)) in ind.iter().enumerate() {
            for (b, &(cd, kd)) in dep.iter().enumerate() {
                let sd = if scale[cd] > 1e-12 * top {
                    scale[cd]
                } else {
                    0.0
                };
                k[(a, b)] = ks[(ki, kd)] * sd / scale[ci];
            }
        }
        Self {
            independent: ind.iter().map(|c| c.0).collect(),
            dependent: dep.iter().map(|c| c.0).collect(),
            k,
        }
    }

    /// The base parameters beta of a standard parameter vector.
    pub fn beta(&self, theta: &Theta) -> DVector<f64> {
        let ti = DVector::from_iterator(
            self.independent.len(),
            self.independent.iter().map(|&j| theta[j]),
        );
        let td = DVector::from_iterator(
            self.dependent.len(),
            self.dependent.iter().map(|&j| theta[j]),
        );
        ti + &self.k * td
    }

    /// A readable name for base parameter `a`: the independent column plus what folds into it.
    pub fn name(&self, a: usize) -> String {
        let mut s = PARAM_NAMES[self.independent[a]].to_string();
        for (b, &d) in self.dependent.iter().enumerate() {
            let c = self.k[(a, b)];
            if c.abs() > 1e-9 {
                s.push_str(&format!(
                    " {} {:.6} {}",
                    if c < 0.0 { "-" } else { "+" },
                    c.abs(),
                    PARAM_NAMES[d]
                ));
            }
        }
        s
    }
}

/// Euclidean norm of every column.
pub fn column_norms(w: &DMatrix<f64>) -> Vec<f64> {
    w.column_iter().map(|c| c.norm()).collect()
}

/// The pivot rule of [`qr_with_pivots`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pivot {
    /// The classic rule: the largest remaining column norm first.
    Largest,
    /// The first column, in the given order, whose remaining norm exceeds [`RANK_TOL`] (of the
    /// unit columns): the base parameters then keep the physical meaning of the earliest
    /// columns (the platform's before the limbs'), and what folds into them is named.
    Priority,
}

/// Householder QR with column pivoting of a unit-column matrix: R (p x p, upper triangular),
/// the column order (W P = Q R) and the numerical rank (pivots |R_kk| > [`RANK_TOL`] |R_00|
/// for [`Pivot::Largest`]; columns found for [`Pivot::Priority`]).
pub fn qr_with_pivots(w: &DMatrix<f64>, rule: Pivot) -> (DMatrix<f64>, Vec<usize>, usize) {
    let (n, p) = w.shape();
    let mut a = w.clone();
    let mut perm: Vec<usize> = (0..p).collect();
    let steps = n.min(p);
    let mut rank = 0;
    let mut r00: f64 = 0.0;
    for k in 0..steps {
        // Remaining norms below row k (recomputed: p is small).
        let norms: Vec<f64> = (k..p).map(|j| a.view((k, j), (n - k, 1)).norm()).collect();
        let pick = match rule {
            Pivot::Largest => {
                let (j, nj) =
                    norms
                        .iter()
                        .enumerate()
                        .fold((0, -1.0), |b, (j, &v)| if v > b.1 { (j, v) } else { b });
                if k == 0 {
                    r00 = nj;
                }
                (nj > RANK_TOL * r00 && nj > 0.0).then_some(j)
            }
            Pivot::Priority => norms.iter().position(|&v| v > RANK_TOL),
        };
        let Some(j) = pick else {
            break;
        };
        let best = k + j;
        rank += 1;
        // Keep the remaining columns in their order: rotate the pick to position k.
        if rule == Pivot::Priority {
            for m in (k..best).rev() {
                a.swap_columns(m, m + 1);
                perm.swap(m, m + 1);
            }
        } else {
            a.swap_columns(k, best);
            perm.swap(k, best);
        }
        let mut v = a.view((k, k), (n - k, 1)).into_owned();
        let alpha = v.norm();
        if alpha == 0.0 {
            continue;
        }
        let sign = if v[0] >= 0.0 { 1.0 } else { -1.0 };
        v[0] += sign * alpha;
        let vn2 = v.norm_squared();
        // A_k:,k: -= 2 v (v^T A) / (v^T v).
        let mut block = a.view_mut((k, k), (n - k, p - k));
        let vt_a = v.transpose() * &block;
        block -= &v * vt_a * (2.0 / vn2);
    }
    let mut r = DMatrix::zeros(p, p);
    for i in 0..steps {
        for j in i..p {
            r[(i, j)] = a[(i, j)];
        }
    }
    (r, perm, rank)
}

/// The condition number of the column-scaled base regressor stacked over `samples`
/// ((x, x_dot, x_dd) in the model's task coordinates), which an exciting trajectory minimises.
///
/// The base columns are [`BaseParameters::structural`] with the default Coulomb smoothing
/// velocity; each column is divided by its Euclidean norm over the stack (so the number does not
/// depend on the parameters' units) and the result is sigma_max / sigma_min. Infinite when a
/// sample is singular or a base column vanishes along the samples.
pub fn base_regressor_condition(
    model: &RobotModel,
    samples: &[(Vector4<f64>, Vector4<f64>, Vector4<f64>)],
) -> f64 {
    let vc = Friction::default().coulomb_velocity;
    match BaseParameters::structural(model, vc) {
        Ok(base) => base.condition(model, samples, vc),
        Err(_) => f64::INFINITY,
    }
}

impl BaseParameters {
    /// [`base_regressor_condition`] with this base (computed once, reused by an optimiser).
    pub fn condition(
        &self,
        model: &RobotModel,
        samples: &[(Vector4<f64>, Vector4<f64>, Vector4<f64>)],
        coulomb_velocity: f64,
    ) -> f64 {
        let nb = self.independent.len();
        if samples.len() * 4 < nb {
            return f64::INFINITY;
        }
        let mut wb = DMatrix::zeros(4 * samples.len(), nb);
        let mut data = ModelData::new();
        let mut y = RegressorBlock::zeros();
        for (s, (x, xd, xdd)) in samples.iter().enumerate() {
            if regressor(model, &mut data, x, xd, xdd, coulomb_velocity, &mut y).is_err() {
                return f64::INFINITY;
            }
            for (a, &j) in self.independent.iter().enumerate() {
                for i in 0..4 {
                    wb[(4 * s + i, a)] = y[(i, j)];
                }
            }
        }
        for mut c in wb.column_iter_mut() {
            let n = c.norm();
            if !(n > 0.0 && n.is_finite()) {
                return f64::INFINITY;
            }
            c /= n;
        }
        // The singular values of R equal those of W (W = Q R): a small SVD.
        let r = wb.qr().r();
        let sv = r.singular_values();
        let (mx, mn) = (sv.max(), sv.min());
        if mn > 0.0 {
            mx / mn
        } else {
            f64::INFINITY
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::regressor::{theta_from_params, LimbFriction};
    use crate::robot::{RobotParams, Variant};
    use rand::Rng;

    #[test]
    fn pivoted_qr_finds_rank_and_combination() {
        // Columns: a, 2a, b, 0, a - b: rank 2; dependents expressed exactly.
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let n = 20;
        let a = DVector::from_fn(n, |_, _| rng.random_range(-1.0..1.0));
        let b = DVector::from_fn(n, |_, _| rng.random_range(-1.0..1.0));
        let w =
            DMatrix::from_columns(&[a.clone(), &a * 2.0, b.clone(), DVector::zeros(n), &a - &b]);
        let base = BaseParameters::from_stacked(&w);
        assert_eq!(base.independent.len(), 2);
        // The priority rule keeps the earliest columns; the classic rule finds the same rank.
        assert_eq!(base.independent, [0, 2]);
        let mut ws = w.clone();
        for mut c in ws.column_iter_mut() {
            let n = c.norm();
            if n > 0.0 {
                c /= n;
            }
        }
        assert_eq!(qr_with_pivots(&ws, Pivot::Largest).2, 2);
        let theta = DVector::from_fn(5, |_, _| rng.random_range(-1.0..1.0));
        let ti = DVector::from_iterator(2, base.independent.iter().map(|&j| theta[j]));
        let td = DVector::from_iterator(3, base.dependent.iter().map(|&j| theta[j]));
        let beta = ti + &base.k * td;
        let wi = w.select_columns(base.independent.iter());
        assert!((&w * &theta - wi * beta).amax() < 1e-12);
        assert!(base.dependent.contains(&3));
    }

    #[test]
    fn the_robot_base_reproduces_the_forces() {
        let params = RobotParams::default();
        let model = RobotModel::new(&params, Variant::Exact);
        let base = BaseParameters::structural(&model, 1e-3).unwrap();
        // The cylinder mass is not identifiable; the inertias of cylinder and piston fold.
        assert!(base.dependent.contains(&11));
        assert!(base.independent.len() < N_PARAMS - 2);
        // Priority keeps the platform's ten; the classic pivoting agrees on the rank.
        assert_eq!(base.independent[..10], [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]);
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let mut w = DMatrix::zeros(400, N_PARAMS);
        let mut data = ModelData::new();
        let mut y = RegressorBlock::zeros();
        for s in 0..100 {
            let [x, xd, xdd] = crate::robot::regressor::tests::random_state(&mut rng);
            regressor(&model, &mut data, &x, &xd, &xdd, 1e-3, &mut y).unwrap();
            w.view_mut((4 * s, 0), (4, N_PARAMS)).copy_from(&y);
        }
        for mut c in w.column_iter_mut() {
            let n = c.norm();
            if n > 0.0 {
                c /= n;
            }
        }
        assert_eq!(qr_with_pivots(&w, Pivot::Largest).2, base.independent.len());
        let fr = LimbFriction {
            coulomb: [1.0, 2.0, 0.5, 1.5],
            viscous: [5.0; 4],
            offset: [0.1, -0.2, 0.0, 0.3],
        };
        let theta = theta_from_params(&params, &fr);
        let beta = base.beta(&theta);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for _ in 0..20 {
            let [x, xd, xdd] = crate::robot::regressor::tests::random_state(&mut rng);
            regressor(&model, &mut data, &x, &xd, &xdd, 1e-3, &mut y).unwrap();
            let tau = y * theta;
            for i in 0..4 {
                let t: f64 = base
                    .independent
                    .iter()
                    .enumerate()
                    .map(|(a, &j)| y[(i, j)] * beta[a])
                    .sum();
                assert!((t - tau[i]).abs() < 1e-9 * tau.amax(), "{t} vs {}", tau[i]);
            }
        }
    }

    #[test]
    fn condition_is_finite_for_rich_motion_and_infinite_for_rest() {
        let model = RobotModel::new(&RobotParams::default(), Variant::Exact);
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let rich: Vec<_> = (0..100)
            .map(|_| {
                let [x, xd, xdd] = crate::robot::regressor::tests::random_state(&mut rng);
                (x, xd, xdd)
            })
            .collect();
        let c = base_regressor_condition(&model, &rich);
        assert!(c.is_finite() && c >= 1.0, "{c}");
        // At rest at one pose most columns are parallel or zero.
        let x = rich[0].0;
        let rest = vec![(x, Vector4::zeros(), Vector4::zeros()); 100];
        let c_rest = base_regressor_condition(&model, &rest);
        assert!(c_rest.is_nan() || c_rest >= 1e6 * c, "{c_rest} vs {c}");
    }
}
