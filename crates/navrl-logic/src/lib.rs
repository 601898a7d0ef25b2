//! # navrl-logic: LTLf and LDLf to minimal DFAs (being written)
#![deny(missing_docs)]
