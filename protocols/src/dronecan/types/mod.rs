//! The DSDL data types backseat speaks (spec §2.1 table), each implementing
//! [`DataType`](super::dsdl::DataType). Values were checked against pydronecan
//! 1.0.27's DSDL definitions and signatures.

pub mod actuator;
pub mod esc;
pub mod protocol;
pub mod safety;

pub use actuator::ArrayCommand;
pub use esc::{RPMCommand, RawCommand, Status as EscStatus};
pub use protocol::{GetNodeInfoRequest, GetNodeInfoResponse, Health, Mode, NodeStatus};
pub use safety::ArmingStatus;
