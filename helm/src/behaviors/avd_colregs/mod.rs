//! The parts of BHV_AvdColregsV22 (spec §8.7) that do not depend on the helm: the
//! encounter classification and its mode/submode hysteresis ([`modes`]), the
//! per-mode objective functions ([`aof`]) and the velocity filter
//! ([`velocity_filter`]). The behaviour itself, which feeds them from the contact
//! state and posts the results, is [`super::avd_colregs_v22`].
//!
//! They are split out so that each can be tested at chosen points without a helm:
//! a mode transition is a pure function of the contact state, and an objective is
//! an [`crate::build::Aof`] that can be evaluated at any (course, speed).

pub mod aof;
pub mod modes;
pub mod velocity_filter;
