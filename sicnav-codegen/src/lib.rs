//! The sicnav code generator: model config -> block-structured,
//! KKT-reformulated bilevel NLP -> emitted, specialised Rust.
#![warn(missing_docs)]

pub mod formulation;
pub mod generate;
pub mod kkt;
pub mod nlp;
pub mod project;
