//! The IvP solver (spec §2).
