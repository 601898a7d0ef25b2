//! One module per command family.

pub mod logic;
