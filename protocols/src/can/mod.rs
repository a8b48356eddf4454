//! CAN building blocks shared by the CAN codecs (spec §2): the classic frame and
//! its id and length newtypes.

pub mod frame;

pub use frame::{CanFrame, Dlc, ExtendedId, Id, StandardId};
