//! sicnav runtime.
