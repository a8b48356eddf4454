//! IvP domains and functions: the data the helm's behaviors produce and the solver
//! combines (spec §1, MOOS-IvP `lib_ivpcore`).
//!
//! * [`Domain`] / [`Dim`]: the discrete decision space (course, speed, depth, ...).
//! * [`Piece`] / [`PieceRef`]: an integer box with a linear interior function.
//! * [`IvpFunction`]: pieces partitioning a domain, a priority weight, and a [`Grid`]
//!   for fast neighbourhood lookups and upper bounds.

mod domain;
pub mod encode;
mod function;
mod grid;
mod piece;

pub use domain::{Dim, DimSpec, Domain, Snap};
pub use function::IvpFunction;
pub(crate) use function::{check_piece_bounds, Extremes};
pub use grid::Grid;
pub use piece::{Piece, PieceRef};

/// The most dimensions a function may have (fixed-size scratch arrays rely on it).
pub const MAX_DIMS: usize = 16;

/// What can go wrong building domains and functions.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IvpError {
    /// A dimension's parameters are inconsistent.
    #[error("bad dimension `{name}`: {why}")]
    BadDimension {
        /// The dimension's name.
        name: String,
        /// What is wrong.
        why: String,
    },
    /// A `name:low:high:points` string could not be parsed.
    #[error("bad domain spec `{spec}`: {why}")]
    BadDomainSpec {
        /// The offending text.
        spec: String,
        /// What is wrong.
        why: String,
    },
    /// Two dimensions share a name.
    #[error("dimension `{0}` appears twice")]
    DuplicateDimension(String),
    /// A function needs at least one dimension.
    #[error("a function needs a non-empty domain")]
    EmptyDomain,
    /// More dimensions than [`MAX_DIMS`].
    #[error("{0} dimensions is more than the supported {MAX_DIMS}")]
    TooManyDimensions(usize),
    /// A piece's vectors do not match the domain's dimension count.
    #[error("piece {piece} does not have {expected} dimensions")]
    PieceShape {
        /// The piece's position.
        piece: usize,
        /// The domain's dimension count.
        expected: usize,
    },
    /// A piece's bounds are reversed or leave the domain.
    #[error("piece {piece} spans {lo}..={hi} on `{dim}`, outside the domain or reversed")]
    PieceOutOfDomain {
        /// The piece's position.
        piece: usize,
        /// The dimension at fault.
        dim: String,
        /// The piece's low index.
        lo: u32,
        /// The piece's high index.
        hi: u32,
    },
    /// A point is held by no piece or by several.
    #[error("point {point:?} lies in {holders} pieces, not exactly one")]
    NotAPartition {
        /// The point.
        point: Vec<u32>,
        /// How many pieces hold it.
        holders: usize,
    },
    /// A dimension is missing from the target domain.
    #[error("dimension `{0}` is not in the domain")]
    UnknownDimension(String),
    /// A dimension of the same name has a different range or resolution.
    #[error("dimension `{0}` differs in range or resolution")]
    DomainMismatch(String),
}
