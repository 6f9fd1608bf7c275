//! What the online estimator shows of each period: the recorded `/estimate/parameters` and
//! `/estimate/residual`, and the run's final estimate in its summary.

use serde::{Deserialize, Serialize};

/// The consistent estimate with the standard deviations of the raw state, and the residual.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct EstimateSample {
    /// Platform mass with its payload (kg).
    pub mass: f64,
    pub mass_std: f64,
    /// Centre of mass in the platform frame, relative to A0 (m).
    pub com: [f64; 3],
    pub com_std: [f64; 3],
    /// Per-limb Coulomb force (N) and viscous coefficient (N s/m).
    pub coulomb: [f64; 4],
    pub coulomb_std: [f64; 4],
    pub viscous: [f64; 4],
    pub viscous_std: [f64; 4],
    /// Measured (filtered) force minus the model's before this period's update (N per limb);
    /// zero in a period with no update.
    pub residual: [f64; 4],
    /// Whether the controller runs on the estimate this period.
    pub handed_on: bool,
    /// When the guard first let the estimate through (s).
    pub started_at: Option<f64>,
    /// Payload changes detected so far, and when the last one was (s; docs/online.md, Changes).
    #[serde(default)]
    pub changes: u32,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub last_change_at: Option<f64>,
}
