//! sicnav simulator.
