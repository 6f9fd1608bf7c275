//! Reading configuration files (robot, scenario, study) and the one-line errors that name the
//! file, the key and the allowed range; [`outputs`]: the rules every output file follows;
//! [`numeric_csv`]: the one reader of numeric CSV input; [`memory`]: the memory free.

mod checker;
mod error;
pub mod memory;
pub mod numeric_csv;
pub mod outputs;

pub use checker::{echo, number_text, Checker};
pub use error::{read_config, ConfigError};
