//! The 29-bit DroneCAN (UAVCAN v0) CAN id: message, anonymous message and
//! service frames (spec §2.1 "Message frame ID", "Service frame ID").
//!
//! ```text
//!  bit   28..24    23 ............ 8   7   6 .... 0
//!  msg   priority  type id (16)        0   source node (1..=127)
//!  anon  priority  discriminator(14)   0   0
//!                  + type id low 2 bits in 9..8
//!  svc   priority  service id (23..16) 1   source node
//!                  request (15), destination node (14..8)
//! ```
//!
//! Priority 0 is the highest. A message whose source field is 0 is anonymous
//! (sent by a node without an id, e.g. during dynamic node id allocation); only
//! the low two bits of its type id travel in the id, so the receiver must know
//! which anonymous types it accepts.

use core::fmt;

use thiserror::Error;

use crate::can::ExtendedId;

/// A transfer priority, `0..=31` (0 highest).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Priority(u8);

impl Priority {
    /// The highest priority (0).
    pub const HIGHEST: Priority = Priority(0);
    /// The lowest priority (31).
    pub const LOWEST: Priority = Priority(31);
    /// The priority pydronecan's `broadcast` uses by default, and the one of
    /// the spec's test vectors (20).
    pub const DEFAULT: Priority = Priority(20);

    /// `p`, or `None` above 31.
    pub const fn new(p: u8) -> Option<Priority> {
        if p <= 31 {
            Some(Priority(p))
        } else {
            None
        }
    }

    /// The numeric value.
    pub const fn get(self) -> u8 {
        self.0
    }
}

/// A node id, `1..=127` (0 means "anonymous" on the wire and is not a node).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct NodeId(u8);

impl NodeId {
    /// `n`, or `None` outside `1..=127`.
    pub const fn new(n: u8) -> Option<NodeId> {
        if n >= 1 && n <= 127 {
            Some(NodeId(n))
        } else {
            None
        }
    }

    /// The numeric value.
    pub const fn get(self) -> u8 {
        self.0
    }
}

impl fmt::Display for NodeId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0)
    }
}

/// What a transfer is: a broadcast message, a service request or a response.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TransferKind {
    /// A broadcast message (including anonymous ones).
    Message,
    /// A service request to one node.
    Request,
    /// A service response from one node.
    Response,
}

/// A decoded DroneCAN frame id.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FrameId {
    /// A message from a node.
    Message {
        /// Transfer priority.
        priority: Priority,
        /// Message data type id (16 bits).
        type_id: u16,
        /// Sending node.
        source: NodeId,
    },
    /// A message from a node without an id.
    Anonymous {
        /// Transfer priority.
        priority: Priority,
        /// Random value that keeps simultaneous anonymous frames apart (14 bits).
        discriminator: u16,
        /// The low 2 bits of the message data type id.
        type_id_low: u8,
    },
    /// A service request or response.
    Service {
        /// Transfer priority.
        priority: Priority,
        /// Service data type id (8 bits).
        service_id: u8,
        /// Request (`true`) or response.
        request: bool,
        /// Node addressed.
        destination: NodeId,
        /// Sending node.
        source: NodeId,
    },
}

/// Why a 29-bit id is not a valid DroneCAN id.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum IdError {
    /// A service frame names node 0 as its source or destination.
    #[error("service frame id {raw:#010x} has node 0 as source or destination")]
    ServiceNodeZero {
        /// The raw id.
        raw: u32,
    },
    /// An anonymous discriminator above 14 bits.
    #[error("anonymous discriminator {0} does not fit in 14 bits")]
    Discriminator(u16),
}

impl FrameId {
    /// A message id.
    pub const fn message(priority: Priority, type_id: u16, source: NodeId) -> FrameId {
        FrameId::Message {
            priority,
            type_id,
            source,
        }
    }

    /// An anonymous message id; `type_id` is cut to its low 2 bits as on the
    /// wire. Fails if `discriminator` needs more than 14 bits.
    pub const fn anonymous(
        priority: Priority,
        type_id: u16,
        discriminator: u16,
    ) -> Result<FrameId, IdError> {
        if discriminator > 0x3FFF {
            return Err(IdError::Discriminator(discriminator));
        }
        Ok(FrameId::Anonymous {
            priority,
            discriminator,
            type_id_low: (type_id & 3) as u8,
        })
    }

    /// A service request (`request == true`) or response id.
    pub const fn service(
        priority: Priority,
        service_id: u8,
        request: bool,
        destination: NodeId,
        source: NodeId,
    ) -> FrameId {
        FrameId::Service {
            priority,
            service_id,
            request,
            destination,
            source,
        }
    }

    /// Decode a 29-bit id. Message and anonymous ids always decode; a service
    /// id with node 0 at either end is rejected.
    pub fn from_raw(id: ExtendedId) -> Result<FrameId, IdError> {
        let raw = id.as_raw();
        let priority = Priority(((raw >> 24) & 0x1F) as u8);
        let source = (raw & 0x7F) as u8;
        if raw & 0x80 != 0 {
            let destination = ((raw >> 8) & 0x7F) as u8;
            match (NodeId::new(source), NodeId::new(destination)) {
                (Some(source), Some(destination)) => Ok(FrameId::Service {
                    priority,
                    service_id: ((raw >> 16) & 0xFF) as u8,
                    request: raw & 0x8000 != 0,
                    destination,
                    source,
                }),
                _ => Err(IdError::ServiceNodeZero { raw }),
            }
        } else if let Some(source) = NodeId::new(source) {
            Ok(FrameId::Message {
                priority,
                type_id: ((raw >> 8) & 0xFFFF) as u16,
                source,
            })
        } else {
            Ok(FrameId::Anonymous {
                priority,
                discriminator: ((raw >> 10) & 0x3FFF) as u16,
                type_id_low: ((raw >> 8) & 3) as u8,
            })
        }
    }

    /// The 29-bit id.
    pub const fn to_raw(self) -> ExtendedId {
        let raw = match self {
            FrameId::Message {
                priority,
                type_id,
                source,
            } => ((priority.0 as u32) << 24) | ((type_id as u32) << 8) | source.0 as u32,
            FrameId::Anonymous {
                priority,
                discriminator,
                type_id_low,
            } => {
                ((priority.0 as u32) << 24)
                    | (((discriminator & 0x3FFF) as u32) << 10)
                    | (((type_id_low & 3) as u32) << 8)
            }
            FrameId::Service {
                priority,
                service_id,
                request,
                destination,
                source,
            } => {
                ((priority.0 as u32) << 24)
                    | ((service_id as u32) << 16)
                    | ((request as u32) << 15)
                    | ((destination.0 as u32) << 8)
                    | 0x80
                    | source.0 as u32
            }
        };
        // Every field is masked to its width above, so this is below 2^29.
        ExtendedId::masked(raw)
    }

    /// The transfer priority.
    pub const fn priority(self) -> Priority {
        match self {
            FrameId::Message { priority, .. }
            | FrameId::Anonymous { priority, .. }
            | FrameId::Service { priority, .. } => priority,
        }
    }

    /// Message, request or response.
    pub const fn kind(self) -> TransferKind {
        match self {
            FrameId::Message { .. } | FrameId::Anonymous { .. } => TransferKind::Message,
            FrameId::Service { request: true, .. } => TransferKind::Request,
            FrameId::Service { request: false, .. } => TransferKind::Response,
        }
    }

    /// The sending node; `None` for an anonymous frame.
    pub const fn source(self) -> Option<NodeId> {
        match self {
            FrameId::Message { source, .. } | FrameId::Service { source, .. } => Some(source),
            FrameId::Anonymous { .. } => None,
        }
    }

    /// The addressed node of a service frame.
    pub const fn destination(self) -> Option<NodeId> {
        match self {
            FrameId::Service { destination, .. } => Some(destination),
            _ => None,
        }
    }

    /// The data type id as far as the id carries it (only the low 2 bits for
    /// an anonymous frame).
    pub const fn type_id(self) -> u16 {
        match self {
            FrameId::Message { type_id, .. } => type_id,
            FrameId::Anonymous { type_id_low, .. } => type_id_low as u16,
            FrameId::Service { service_id, .. } => service_id as u16,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn node(n: u8) -> NodeId {
        NodeId::new(n).unwrap()
    }

    #[test]
    fn spec_vector_ids() {
        // RawCommand from node 10 at priority 20 (spec §2.1 test vectors).
        let id = FrameId::message(Priority::DEFAULT, 1030, node(10));
        assert_eq!(id.to_raw().as_raw(), 0x1404060A);
        // esc.Status.
        let id = FrameId::message(Priority::DEFAULT, 1034, node(10));
        assert_eq!(id.to_raw().as_raw(), 0x14040A0A);
        assert_eq!(FrameId::from_raw(id.to_raw()), Ok(id));
    }

    #[test]
    fn service_layout() {
        // GetNodeInfo (1) request from 10 to 42, priority 30.
        let id = FrameId::service(Priority::new(30).unwrap(), 1, true, node(42), node(10));
        let raw = id.to_raw().as_raw();
        assert_eq!(
            raw,
            (30 << 24) | (1 << 16) | (1 << 15) | (42 << 8) | 0x80 | 10
        );
        assert_eq!(FrameId::from_raw(id.to_raw()), Ok(id));
        assert_eq!(id.kind(), TransferKind::Request);
        assert_eq!(id.destination(), Some(node(42)));
        // Node 0 at either end is not a service frame.
        let bad = ExtendedId::new(raw & !0x7F).unwrap();
        assert!(matches!(
            FrameId::from_raw(bad),
            Err(IdError::ServiceNodeZero { .. })
        ));
    }

    #[test]
    fn anonymous_layout() {
        let id = FrameId::anonymous(Priority::LOWEST, 1, 0x1234).unwrap();
        let raw = id.to_raw().as_raw();
        assert_eq!(raw, (31 << 24) | (0x1234 << 10) | (1 << 8));
        assert_eq!(FrameId::from_raw(id.to_raw()), Ok(id));
        assert_eq!(id.source(), None);
        assert!(FrameId::anonymous(Priority::LOWEST, 1, 0x4000).is_err());
    }

    #[test]
    fn newtype_ranges() {
        assert!(Priority::new(32).is_none());
        assert!(NodeId::new(0).is_none());
        assert!(NodeId::new(128).is_none());
        assert!(NodeId::new(127).is_some());
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            rng_seed: proptest::test_runner::RngSeed::Fixed(12),
            ..ProptestConfig::default()
        })]
        /// Every valid id decodes and re-encodes to itself.
        #[test]
        fn raw_round_trip(raw in 0u32..=0x1FFF_FFFF) {
            let ext = ExtendedId::new(raw).unwrap();
            match FrameId::from_raw(ext) {
                Ok(id) => prop_assert_eq!(id.to_raw(), ext),
                Err(IdError::ServiceNodeZero { .. }) => {
                    prop_assert!(raw & 0x80 != 0);
                    prop_assert!(raw & 0x7F == 0 || (raw >> 8) & 0x7F == 0);
                }
                Err(e) => prop_assert!(false, "unexpected {e}"),
            }
        }
    }
}
