//! sicnav perception.
