//! ORCA geometry (filled in by the simulator work).
