//! One module per command family.

pub mod eval;
pub mod import;
pub mod logic;
pub mod render;
pub mod report;
pub mod train;
