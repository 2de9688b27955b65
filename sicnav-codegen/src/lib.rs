//! sicnav code generator.
