//! Symbolic engine of the sicnav code generator.
