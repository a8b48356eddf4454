//! Contacts and obstacles: the geometry and bookkeeping the contact behaviours share,
//! and the pure cores of the contact manager and the obstacle manager (spec §4.13,
//! §8.6–§8.8, §10).
//!
//! * [`cpa_engine`]: closest point of approach, rate of closure, bearing rate, passing
//!   and crossing tests between ownship and one contact (§8.7.2).
//! * [`extrapolator`]: a contact's position moved forward in time with speed decay.
//! * [`filter`]: match/ignore filters by name, group, type and region.
//! * [`manager`] (with [`alert`]): the contact manager, pContactMgrV20 (§10).
//! * [`obstacles`]: the obstacle manager, pObstacleMgr (§8.8.1).
//! * [`obstacle_field`]: a fixed obstacle field for simulations (uFldObstacleSim subset, §8.8.5).
//! * [`polygon_ops`]: obstacle buffers, heading rays against polygons, bearing extents,
//!   convex hulls.
//!
//! The cores take time as an input and return the variables they would post; the
//! daemon's bus adapters (`daemon/src/apps/`) feed them mail and publish their posts.

pub mod alert;
pub mod cpa_engine;
pub mod extrapolator;
pub mod filter;
pub mod manager;
pub mod obstacle_field;
pub mod obstacles;
pub mod polygon_ops;

pub use cpa_engine::{cpa_lanes, heading_index, CpaEngine, CpaRow, CpaTables};
pub use extrapolator::LinearExtrapolator;
pub use filter::ExFilterSet;
pub use manager::ContactManager;
pub use obstacle_field::ObstacleField;
pub use obstacles::ObstacleManager;
