//! The machinery every command and experiment drives: map a scenario or a recording with
//! every algorithm, score it against the truths and export it ([`mapping`]), with DS against
//! Bayes one change at a time alongside ([`ablation`]); track its
//! movers with the HBOF and score the estimates ([`tracking`]). It sits below the
//! experiments and the commands: neither depends on the other.

pub mod ablation;
pub mod aliasing;
pub mod mapping;
pub mod tracking;
