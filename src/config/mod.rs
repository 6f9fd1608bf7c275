//! Reading configuration files (robot, scenario, study) and the one-line errors that name the
//! file, the key and the allowed range.

mod checker;
mod error;

pub use checker::{number_text, Checker};
pub use error::{read_config, ConfigError};
