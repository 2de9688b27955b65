//! sicnav mapping and planning.
