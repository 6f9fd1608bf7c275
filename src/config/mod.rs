//! Reading configuration files (robot, scenario, study) and the one-line errors that name the
//! file, the key and the allowed range; [`outputs`]: the rules every output file follows.

mod checker;
mod error;
pub mod outputs;

pub use checker::{number_text, Checker};
pub use error::{read_config, ConfigError};
