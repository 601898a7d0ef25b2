//! Steps per second of the diffdrive environment (filled in below).
fn main() {}
