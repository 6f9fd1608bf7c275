//! The fit (docs/identification.md, Estimation): maximum a posteriori least squares of the
//! estimated parameters, with the forces of the fixed ones taken out, each sample weighted by the
//! noise that reaches its forces ([`super::weights`]), physically consistent by construction
//! ([`super::consistent`]), and its covariance from the residual as it is ([`super::covariance`]).
//!
//! The regressor is streamed: each pass evaluates it sample by sample into a running QR of the
//! whitened rows, so memory does not grow with the run beyond the samples themselves. Every
//! solve is a QR, never the normal equations.

use nalgebra::{Cholesky, DMatrix, DVector, Matrix4, Vector4};

use super::consistent::{minimise, LinearCost, Parametrisation};
use super::coulomb::{coulomb_columns, ColumnRates};
use super::covariance::sandwich;
use super::measured::{MeasuredError, Samples};
use super::physical::make_consistent;
use super::weights::NoiseModel;
use crate::robot::parameter_groups::EstimateSet;
use crate::robot::regressor::{regressor, RegressorBlock, Theta, COULOMB, N_PARAMS};
use crate::robot::{ModelData, RobotModel, RobotParams};

/// Samples per cutoff period kept after filtering: the low-passed run is oversampled, and
/// decimating it changes no information but the cost.
pub const SAMPLES_PER_CUTOFF_PERIOD: f64 = 10.0;

/// Rows of the running QR between two reductions.
const QR_BLOCK_ROWS: usize = 512;

/// The upper-triangular factor of a tall matrix, accumulated row by row.
struct RunningQr {
    r: DMatrix<f64>,
    buf: DMatrix<f64>,
    filled: usize,
}

impl RunningQr {
    fn new(cols: usize) -> Self {
        Self {
            r: DMatrix::zeros(0, cols),
            buf: DMatrix::zeros(QR_BLOCK_ROWS, cols),
            filled: 0,
        }
    }

    fn push(&mut self, row: impl Iterator<Item = f64>) {
        for (c, v) in row.enumerate() {
            self.buf[(self.filled, c)] = v;
        }
        self.filled += 1;
        if self.filled == QR_BLOCK_ROWS {
            self.reduce();
        }
    }

    fn reduce(&mut self) {
        let cols = self.buf.ncols();
        let top = self.r.nrows();
        let mut m = DMatrix::zeros(top + self.filled, cols);
        m.view_mut((0, 0), (top, cols)).copy_from(&self.r);
        m.view_mut((top, 0), (self.filled, cols))
            .copy_from(&self.buf.rows(0, self.filled));
        self.filled = 0;
        self.r = if m.nrows() >= cols { m.qr().r() } else { m };
    }

    fn finish(mut self) -> DMatrix<f64> {
        self.reduce();
        let cols = self.r.ncols();
        let mut out = DMatrix::zeros(cols, cols);
        let rows = self.r.nrows().min(cols);
        out.view_mut((0, 0), (rows, cols))
            .copy_from(&self.r.rows(0, rows));
        out
    }
}

/// What the fit needs besides the samples.
pub struct FitInput<'a> {
    pub model: &'a RobotModel,
    pub nominal: &'a RobotParams,
    pub set: EstimateSet,
    /// Prior mean and standard deviation of every column.
    pub prior_mean: Theta,
    pub prior_std: Theta,
    pub coulomb_velocity: f64,
    /// White-noise standard deviation of each limb length (m), from the spectra.
    pub limb_length_noise: [f64; 4],
    /// Initial force noise per actuator (N), from the spectra.
    pub force_noise: [f64; 4],
    pub column_rates: ColumnRates,
}

/// The identified parameters of one run.
#[derive(Debug, Clone)]
pub struct Fit {
    pub set: EstimateSet,
    /// The estimated columns (indices into the regressor's), ascending.
    pub columns: Vec<usize>,
    /// All parameters: the estimated ones fitted, the rest from the prior mean.
    pub theta: Theta,
    /// Covariance of the estimated entries: the sandwich, and the Coulomb columns' systematic
    /// part when [`Fit::add_systematic`] was given one.
    pub cov: DMatrix<f64>,
    /// The posterior covariance if the residuals were white, H^-1: with the prior's, it says
    /// how much each quantity owes to the data.
    pub information_cov: DMatrix<f64>,
    pub prior_std: Theta,
    /// Force noise and model error per actuator (N), from the residual.
    pub noise_std: [f64; 4],
    /// Block length of the covariance (samples after decimation) and the decimation stride.
    pub block: usize,
    pub stride: usize,
    /// Condition number of the whitened, column-scaled data matrix of the estimated columns.
    pub condition: f64,
    /// The unconstrained maximum a posteriori estimate was not physical: the estimate is the
    /// best physical one, on the boundary of what a robot can be.
    pub constrained: bool,
    /// Samples used (after decimation).
    pub samples: usize,
}

impl Fit {
    /// Adds the shift to `other` (the same fit on the other estimate of the Coulomb columns'
    /// rates, [`ColumnRates`]) to the covariance as a systematic error, d d^T: what the data
    /// cannot resolve near rest is reported, not hidden in a narrow interval.
    pub fn add_systematic(&mut self, other: &Fit) {
        let d = DVector::from_iterator(
            self.columns.len(),
            self.columns.iter().map(|&j| self.theta[j] - other.theta[j]),
        );
        self.cov += &d * d.transpose();
    }
}

/// Per-sample regressor rows with the Coulomb columns as the forces saw them.
struct Rows<'a> {
    input: &'a FitInput<'a>,
    samples: &'a Samples,
    coulomb: Option<Vec<Vector4<f64>>>,
    data: ModelData,
    y: RegressorBlock,
}

impl<'a> Rows<'a> {
    /// The Coulomb columns of [`coulomb_columns`]: the forces were filtered after the friction's
    /// near-step at each reversal, so the column must be too, with the step at the true reversal.
    fn new(input: &'a FitInput<'a>, samples: &'a Samples) -> Self {
        let coulomb = coulomb_columns(
            samples,
            input.coulomb_velocity,
            &input.limb_length_noise,
            input.column_rates,
        );
        Self {
            input,
            samples,
            coulomb,
            data: ModelData::new(),
            y: RegressorBlock::zeros(),
        }
    }

    fn at(&mut self, k: usize, source: &str) -> Result<&RegressorBlock, MeasuredError> {
        let s = self.samples;
        regressor(
            self.input.model,
            &mut self.data,
            &s.x[k],
            &s.xd[k],
            &s.xdd[k],
            self.input.coulomb_velocity,
            &mut self.y,
        )
        .map_err(|e| MeasuredError::new(source, format!("t = {} s: {e}", s.t[k])))?;
        if let Some(c) = &self.coulomb {
            for i in 0..4 {
                self.y[(i, COULOMB + i)] = c[k][i];
            }
        }
        Ok(&self.y)
    }
}

/// Whitening of one sample: L^-1 with L L^T its force covariance.
fn whitener(propagated: &Matrix4<f64>, force_var: &Vector4<f64>) -> Matrix4<f64> {
    let c = propagated + Matrix4::from_diagonal(force_var);
    Cholesky::new(c)
        .and_then(|ch| ch.l().try_inverse())
        .unwrap_or_else(|| Matrix4::from_diagonal(&force_var.map(|v| 1.0 / v.sqrt())))
}

/// The maximum a posteriori fit of `input.set` to `samples` (module docs).
pub fn fit(input: &FitInput, samples: &Samples, source: &str) -> Result<Fit, MeasuredError> {
    let columns = input.set.columns();
    let p = columns.len();
    let fs = 1.0 / samples.dt;
    let stride = samples.cutoff_hz.map_or(1, |fc| {
        ((fs / (SAMPLES_PER_CUTOFF_PERIOD * fc)).floor() as usize).max(1)
    });
    let ks: Vec<usize> = (0..samples.len()).step_by(stride).collect();
    let noise = NoiseModel::new(&input.limb_length_noise, samples.cutoff_hz, fs);
    let zero_force = NoiseModel {
        force_var: Vector4::zeros(),
        ..noise
    };
    let mut data = ModelData::new();
    let propagated: Vec<Matrix4<f64>> = ks
        .iter()
        .map(|&k| zero_force.covariance(input.model, &mut data, &samples.x[k], &samples.xd[k]))
        .collect();
    let mut rows = Rows::new(input, samples);
    let fixed: Vec<usize> = (0..N_PARAMS).filter(|j| !input.set.estimates(*j)).collect();
    let rms_tau = (ks
        .iter()
        .map(|&k| samples.tau[k].norm_squared())
        .sum::<f64>()
        / (4 * ks.len()) as f64)
        .sqrt();
    let floor = (1e-9 * rms_tau).powi(2).max(1e-300);
    let mut force_var = Vector4::from_fn(|i, _| input.force_noise[i].powi(2).max(floor));
    let prior_prec =
        DVector::from_iterator(p, columns.iter().map(|&j| input.prior_std[j].powi(-2)));
    let mut theta = input.prior_mean;
    let mut solution = None;
    // Two passes: the weights from the spectra, then from the first fit's residual.
    for pass in 0..2 {
        let mut qr = RunningQr::new(p + 1);
        for (m, &k) in ks.iter().enumerate() {
            let y = rows.at(k, source)?;
            let mut rhs = samples.tau[k];
            for &j in &fixed {
                rhs -= y.column(j) * input.prior_mean[j];
            }
            let l = whitener(&propagated[m], &force_var);
            let ys = Matrix4xP::from(y, &columns);
            let wy = l * &ys.0;
            let wr = l * rhs;
            for i in 0..4 {
                qr.push(wy.row(i).iter().cloned().chain(std::iter::once(wr[i])));
            }
        }
        let r = qr.finish();
        let sol = solve_map(input, &columns, &r, &prior_prec)?;
        theta = sol.theta;
        solution = Some(sol);
        if pass == 0 {
            // Force noise and model error: what the residual holds beyond the propagated part.
            let mut r2 = Vector4::zeros();
            let mut prop = Vector4::zeros();
            for (m, &k) in ks.iter().enumerate() {
                let y = rows.at(k, source)?;
                let res = samples.tau[k] - y * theta;
                r2 += res.component_mul(&res);
                prop += propagated[m].diagonal();
            }
            let n = ks.len() as f64;
            force_var = Vector4::from_fn(|i, _| {
                let total = r2[i] / n;
                (total - prop[i] / n).max(0.1 * total).max(floor)
            });
        }
    }
    let sol = solution.expect("two passes ran");
    // The scores at the estimate, for the covariance.
    let mut scores = DMatrix::zeros(ks.len(), p);
    let mut r2 = Vector4::zeros();
    for (m, &k) in ks.iter().enumerate() {
        let y = rows.at(k, source)?;
        let res = samples.tau[k] - y * theta;
        r2 += res.component_mul(&res);
        let l = whitener(&propagated[m], &force_var);
        let ys = Matrix4xP::from(y, &columns);
        let g = (l * &ys.0).transpose() * (l * res);
        scores.row_mut(m).copy_from(&g.transpose());
    }
    let (cov, block) = sandwich(&scores, &sol.h_inv, &prior_prec);
    let n = ks.len() as f64;
    Ok(Fit {
        set: input.set,
        columns,
        theta,
        cov,
        information_cov: sol.h_inv,
        prior_std: input.prior_std,
        noise_std: std::array::from_fn(|i| (r2[i] / n).sqrt()),
        block,
        stride,
        condition: sol.condition,
        constrained: sol.constrained,
        samples: ks.len(),
    })
}

/// The regressor's estimated columns of one sample.
struct Matrix4xP(DMatrix<f64>);

impl Matrix4xP {
    fn from(y: &RegressorBlock, columns: &[usize]) -> Self {
        Self(DMatrix::from_fn(4, columns.len(), |i, a| {
            y[(i, columns[a])]
        }))
    }
}

struct MapSolution {
    theta: Theta,
    h_inv: DMatrix<f64>,
    condition: f64,
    constrained: bool,
}

/// min |R_S theta_S - c|^2 + |(theta_S - mean) / std|^2 over physical robots, from the running
/// QR's factor `r` ([R_S c; 0 rho]).
fn solve_map(
    input: &FitInput,
    columns: &[usize],
    r: &DMatrix<f64>,
    prior_prec: &DVector<f64>,
) -> Result<MapSolution, MeasuredError> {
    let p = columns.len();
    let rs = r.view((0, 0), (p, p)).into_owned();
    let c = r.view((0, p), (p, 1)).into_owned();
    let std = DVector::from_iterator(p, columns.iter().map(|&j| input.prior_std[j]));
    let mean = DVector::from_iterator(p, columns.iter().map(|&j| input.prior_mean[j]));
    // Stacked data and prior rows, [R_S; diag(1 / std)] theta_S = [c; mean / std].
    let mut a = DMatrix::zeros(2 * p, p);
    a.view_mut((0, 0), (p, p)).copy_from(&rs);
    let mut b = DVector::zeros(2 * p);
    b.rows_mut(0, p).copy_from(&c.column(0));
    for j in 0..p {
        a[(p + j, j)] = 1.0 / std[j];
        b[p + j] = mean[j] / std[j];
    }
    // Solved in the prior's units (u = theta_S / std) for the conditioning.
    let mut a_u = a.clone();
    for j in 0..p {
        a_u.column_mut(j).scale_mut(std[j]);
    }
    let qr = a_u.clone().qr();
    let mut qtb = b.clone();
    qr.q_tr_mul(&mut qtb);
    let rr = qr.r();
    let u = rr
        .solve_upper_triangular(&qtb.rows(0, p).into_owned())
        .ok_or_else(|| MeasuredError::new("fit", "the posterior is singular".to_string()))?;
    let mut th = input.prior_mean;
    for (a_idx, &j) in columns.iter().enumerate() {
        th[j] = u[a_idx] * std[a_idx];
    }
    let rinv = rr
        .solve_upper_triangular(&DMatrix::identity(p, p))
        .ok_or_else(|| MeasuredError::new("fit", "the posterior is singular".to_string()))?;
    let cov_u = &rinv * rinv.transpose();
    let h_inv = DMatrix::from_fn(p, p, |i, j| cov_u[(i, j)] * std[i] * std[j]);
    // Condition of the data alone, columns scaled to unit norm.
    let mut rs_n = rs.clone();
    for mut col in rs_n.column_iter_mut() {
        let nrm = col.norm();
        if nrm > 0.0 {
            col /= nrm;
        }
    }
    let sv = rs_n.singular_values();
    let condition = if sv.min() > 0.0 {
        sv.max() / sv.min()
    } else {
        f64::INFINITY
    };
    debug_assert_eq!(prior_prec.len(), p);
    let par = Parametrisation::new(input.set, input.prior_mean, input.nominal);
    if par.phi(&th).is_some() {
        return Ok(MapSolution {
            theta: th,
            h_inv,
            condition,
            constrained: false,
        });
    }
    // Not physical: the best physical estimate, from the projected one and from the prior mean.
    let cost = LinearCost {
        a: &a,
        b: &b,
        columns,
    };
    let mut projected = th;
    make_consistent(&mut projected, input.nominal);
    let starts = [par.phi(&projected), par.phi(&input.prior_mean)];
    let best = starts
        .into_iter()
        .flatten()
        .map(|s| minimise(&par, &cost, s))
        .min_by(|x, y| x.1.total_cmp(&y.1))
        .ok_or_else(|| {
            MeasuredError::new(
                "fit",
                "no physical start for the constrained fit".to_string(),
            )
        })?;
    Ok(MapSolution {
        theta: par.theta(&best.0),
        h_inv,
        condition,
        constrained: true,
    })
}

/// Forces predicted along the samples by the full parameter vector `theta`.
pub fn predict(
    model: &RobotModel,
    samples: &Samples,
    theta: &Theta,
    coulomb_velocity: f64,
) -> Result<Vec<Vector4<f64>>, MeasuredError> {
    let input = FitInput {
        model,
        nominal: &RobotParams::default(),
        set: EstimateSet::DEFAULT,
        prior_mean: *theta,
        prior_std: *theta,
        coulomb_velocity,
        limb_length_noise: [0.0; 4],
        force_noise: [0.0; 4],
        column_rates: ColumnRates::Sharp,
    };
    let mut rows = Rows::new(&input, samples);
    (0..samples.len())
        .map(|k| rows.at(k, "predict").map(|y| y * theta))
        .collect()
}

/// RMS force residual / RMS force of a prediction.
pub fn rms_rel_residual(measured: &[Vector4<f64>], predicted: &[Vector4<f64>]) -> f64 {
    let (mut r2, mut t2) = (0.0, 0.0);
    for (m, p) in measured.iter().zip(predicted) {
        r2 += (m - p).norm_squared();
        t2 += m.norm_squared();
    }
    (r2 / t2.max(1e-300)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_running_qr_gives_the_factor_of_the_whole_matrix() {
        let n = 2000;
        let a = DMatrix::from_fn(n, 5, |i, j| {
            ((i * 7 + j * 13) % 17) as f64 + (i as f64).sin()
        });
        let mut qr = RunningQr::new(5);
        for i in 0..n {
            qr.push(a.row(i).iter().cloned());
        }
        let r = qr.finish();
        // R^T R = A^T A.
        let d = r.transpose() * &r - a.transpose() * &a;
        assert!(d.amax() < 1e-9 * (a.transpose() * &a).amax(), "{d}");
    }
}
