//! What is built on runs: the paper's CTC vs GA-CTC comparison and its figures, robustness
//! studies, and the benchmark beside MuJoCo.

pub mod bench;
pub mod compare;
pub mod identify_page;
pub mod plot;
pub mod study;
