//! The MCAP recorder: a run as a viewer-ready MCAP file. The channels are listed in
//! [`super`] and declared once, as the table [`channels::CHANNELS`].

pub mod channel_list;
pub mod channels;
pub mod encoder;
pub mod metadata;
pub mod recorder;
pub mod run_info;
pub mod size;
pub mod writer;

pub use channel_list::{channels_json, CHANNELS_FILE};
pub use recorder::{McapRecorder, CHUNK_SIZE};
pub use run_info::{RunInfo, SourceFile, RUN_EPOCH_NS};
