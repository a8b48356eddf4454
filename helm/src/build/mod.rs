//! IvP function builders (spec §3, MOOS-IvP `lib_ivpbuild`).
//!
//! Behaviours describe their preferences with these builders and hand the resulting
//! [`IvpFunction`](crate::ivp::IvpFunction)s to the solver:
//!
//! * one-dimensional "ZAIC" builders: [`ZaicPeak`] (§3.1), [`ZaicLeq`] / [`ZaicHeq`]
//!   on the shared [`Hleq`] parameters (§3.2), [`ZaicSpd`] (§3.3), [`ZaicHdg`] (§3.4)
//!   and [`ZaicVector`] (§3.5);
//! * [`PdMapBuilder`]: control points to linear pieces (§3.3);
//! * [`Reflector`]: piecewise-linear approximation of an arbitrary objective
//!   ([`Aof`]) by uniform tiling, directed and smart refinement (§3.6);
//! * [`couple`] / [`couple3`]: the `OF_Coupler` that joins functions over disjoint
//!   variables (§3.7).
//!
//! Every builder reports bad parameters as a [`BuildError`] instead of producing no
//! function, and none of them panics on any input.

mod coupler;
mod fit;
mod flat;
mod pdmap_builder;
mod reflector;
mod rng;
mod zaic_hdg;
mod zaic_heq;
mod zaic_hleq;
mod zaic_leq;
mod zaic_peak;
mod zaic_spd;
mod zaic_vector;

pub use coupler::{couple, couple3, couple_unnormalized};
pub(crate) use coupler::{couple_flat, CouplePartner};
pub use fit::{fit_pieces, Segment, FIT_TOLERANCE};
pub(crate) use flat::FlatPieces;
pub use pdmap_builder::PdMapBuilder;
#[cfg(test)]
pub(crate) use reflector::corner_mismatch;
pub use reflector::{
    gen_unif_box, parse_point_box, parse_region_box, Aof, IndexBox, Reflector, ReflectorParams,
    DEFAULT_SEED,
};
pub use rng::SplitMix64;
pub use zaic_hdg::ZaicHdg;
pub use zaic_heq::ZaicHeq;
pub use zaic_hleq::{Hleq, BREAK_TIES};
pub use zaic_leq::ZaicLeq;
pub use zaic_peak::{PeakComponent, ZaicPeak};
pub use zaic_spd::ZaicSpd;
pub use zaic_vector::ZaicVector;

use crate::ivp::{Domain, IvpError};

/// What can go wrong building an IvP function.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BuildError {
    /// The named decision variable is not in the domain.
    #[error("variable `{name}` is not in the domain")]
    UnknownVariable {
        /// The requested variable.
        name: String,
    },
    /// `minutil` must be strictly below `maxutil`.
    #[error("minutil {minutil} must be less than maxutil {maxutil}")]
    BadUtilityRange {
        /// The minimum utility given.
        minutil: f64,
        /// The maximum utility given.
        maxutil: f64,
    },
    /// A parameter that must be non-negative (or finite) is not.
    #[error("parameter `{param}` has invalid value {value}: {why}")]
    BadParam {
        /// The parameter's name.
        param: &'static str,
        /// The value given.
        value: f64,
        /// What is wrong with it.
        why: &'static str,
    },
    /// A ZAIC_PEAK component index that does not exist.
    #[error("component {index} does not exist (there are {count})")]
    NoSuchComponent {
        /// The index asked for.
        index: usize,
        /// How many components there are.
        count: usize,
    },
    /// A linear ramp would span zero grid steps (the reference divides by zero here).
    #[error("the ramp of `{builder}` is narrower than one grid step (basewidth {basewidth})")]
    ZeroWidthRamp {
        /// The builder at fault.
        builder: &'static str,
        /// The base width given.
        basewidth: f64,
    },
    /// The domain cannot carry this function (e.g. a single point, or too few).
    #[error("domain `{domain}` is unsuitable: {why}")]
    BadDomain {
        /// The domain, as text.
        domain: String,
        /// What is wrong.
        why: &'static str,
    },
    /// Control points that are not usable by the piece builder.
    #[error("bad control points: {why} (at point {at})")]
    BadControlPoints {
        /// Which point is at fault.
        at: usize,
        /// What is wrong.
        why: &'static str,
    },
    /// Two functions to couple share a variable.
    #[error("cannot couple functions that share variable `{name}`")]
    SharedVariable {
        /// The shared variable.
        name: String,
    },
    /// Coupling weights must both be positive.
    #[error("coupling weights must be > 0, got {w1} and {w2}")]
    BadWeights {
        /// The first weight.
        w1: f64,
        /// The second weight.
        w2: f64,
    },
    /// A Reflector create-string parameter could not be used.
    #[error("reflector parameter `{param}` = `{value}`: {why}")]
    ReflectorParam {
        /// The parameter's name.
        param: String,
        /// Its value.
        value: String,
        /// What is wrong.
        why: String,
    },
    /// A box string (`discrete @ x:3, y:2`, `native @ x:1:5, ...`) could not be read.
    #[error("bad box `{text}`: {why}")]
    BadBox {
        /// The offending text.
        text: String,
        /// What is wrong.
        why: String,
    },
    /// The function came out with no pieces.
    #[error("the builder produced no pieces")]
    NoPieces,
    /// An error from the IvP core.
    #[error(transparent)]
    Ivp(#[from] IvpError),
}

/// The one-variable sub-domain named `var`, or [`BuildError::UnknownVariable`].
pub(crate) fn one_var(domain: &Domain, var: &str) -> Result<Domain, BuildError> {
    domain
        .sub_domain(&[var])
        .ok_or_else(|| BuildError::UnknownVariable {
            name: var.to_string(),
        })
}

/// Rejects a non-finite parameter.
pub(crate) fn finite(param: &'static str, value: f64) -> Result<f64, BuildError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(BuildError::BadParam {
            param,
            value,
            why: "it must be a finite number",
        })
    }
}

/// Rounds a non-negative native offset to an index as the reference does:
/// `(int)(x + 0.5)`, i.e. truncation toward zero after adding a half, then clamped
/// to `0..=max`.
pub(crate) fn round_index(x: f64, max: u32) -> u32 {
    let t = (x + 0.5).trunc();
    if t.is_nan() || t <= 0.0 {
        0
    } else if t >= f64::from(max) {
        max
    } else {
        t as u32
    }
}
