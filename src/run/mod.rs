//! One run: the scenario file, the assembly of controller, plant and sensor, the closed loop,
//! the recorder interface it writes to, and the metrics and outcome it ends with; the online
//! parameter estimator that runs in the loop beside the controller (`estimator`).

pub mod bounds;
pub mod budget;
pub mod build;
pub mod closed_loop;
pub mod estimator;
pub mod metrics;
pub mod outcome;
pub mod recorder;
pub mod reference_check;
pub mod scenario;
pub mod scenario_base;
pub mod sensor;
