//! IvP function builders (spec §3).
