//! The SocketCAN link (platforms spec §2.5): a raw CAN socket on a Linux interface
//! (`can0`, `vcan0`, `slcan0`) through the `socketcan` crate's tokio socket.
//!
//! Opening checks the interface first (`/sys/class/net/IFACE/flags`, bit `IFF_UP`), so a
//! missing or down interface fails the open with a message saying which (and the driver
//! retries with backoff), then binds a raw socket to it and asks for the controller's
//! bus-off, restart and controller-problem error frames. Running:
//!
//! * a bus-off error frame ⇒ [`CanError::BusOff`]; other error frames (a controller
//!   warning, an overflow) are counted;
//! * `ENETDOWN` on read or write (the interface was set down) ⇒ [`CanError::Down`];
//!   `ENODEV`/`ENXIO` (it was removed, e.g. a USB adapter unplugged) ⇒
//!   [`CanError::Unplugged`];
//! * `ENOBUFS` on write (the transmit queue is full, e.g. nobody acknowledges on a real
//!   bus) drops that frame and counts it: the next refresh follows.
//!
//! This machine's kernel has no AF_CAN (the socket call fails with EAFNOSUPPORT, which is
//! reported and retried like a missing interface); the link is tested inside
//! `../shared/tools/vcan-vm` (`tests/tests/can_vcan.rs`).

use backseat_protocols::can::{CanFrame, Dlc, ExtendedId, Id, StandardId};
use socketcan::{EmbeddedFrame, SocketOptions};

use super::{CanError, CanLink};
use crate::driver::{DriverError, ErrorKind};

/// Error classes we ask the kernel for (linux/can/error.h): controller problems,
/// bus-off, restarted.
const ERR_MASK: u32 = 0x0004 | 0x0040 | 0x0100;
/// The bus-off class bit of an error frame's id.
const CAN_ERR_BUSOFF: u32 = 0x0040;

/// An open SocketCAN interface.
#[derive(Debug)]
pub struct SocketCanLink {
    sock: socketcan::tokio::CanSocket,
    iface: String,
    errors: u64,
}

/// Whether `iface` exists and is up, from sysfs.
fn interface_state(iface: &str) -> Result<(), DriverError> {
    let path = format!("/sys/class/net/{iface}/flags");
    let text = std::fs::read_to_string(&path).map_err(|_| {
        DriverError::new(
            ErrorKind::Disconnected,
            format!("{iface}: no such network interface"),
        )
    })?;
    let flags = u32::from_str_radix(text.trim().trim_start_matches("0x"), 16).unwrap_or(0);
    if flags & 1 == 0 {
        return Err(DriverError::new(
            ErrorKind::Disconnected,
            format!("{iface}: interface down"),
        ));
    }
    Ok(())
}

impl SocketCanLink {
    /// Open a raw CAN socket on `iface`.
    pub fn open(iface: &str) -> Result<SocketCanLink, DriverError> {
        interface_state(iface)?;
        let sock = socketcan::tokio::CanSocket::open(iface).map_err(|e| {
            DriverError::new(
                ErrorKind::Disconnected,
                format!("{iface}: cannot open a CAN socket: {e}"),
            )
        })?;
        sock.set_error_filter(ERR_MASK).map_err(|e| {
            DriverError::new(
                ErrorKind::Disconnected,
                format!("{iface}: error filter: {e}"),
            )
        })?;
        Ok(SocketCanLink {
            sock,
            iface: iface.to_string(),
            errors: 0,
        })
    }

    fn io_error(&self, e: std::io::Error) -> CanError {
        let iface = self.iface.clone();
        match e.raw_os_error() {
            Some(libc::ENETDOWN) => CanError::Down { iface },
            Some(libc::ENODEV | libc::ENXIO) => CanError::Unplugged {
                iface,
                detail: e.to_string(),
            },
            _ => CanError::Io {
                iface,
                detail: e.to_string(),
            },
        }
    }
}

/// Our frame as the crate's.
fn to_socketcan(f: &CanFrame) -> Option<socketcan::CanFrame> {
    let id: socketcan::Id = match f.id() {
        Id::Standard(s) => socketcan::StandardId::new(s.as_raw())?.into(),
        Id::Extended(e) => socketcan::ExtendedId::new(e.as_raw())?.into(),
    };
    if f.is_remote() {
        socketcan::CanFrame::new_remote(id, usize::from(f.dlc().get()))
    } else {
        socketcan::CanFrame::new(id, f.data())
    }
}

/// The crate's frame as ours (`None` for an error frame).
fn from_socketcan(f: &socketcan::CanFrame) -> Option<CanFrame> {
    let id: Id = match f.id() {
        socketcan::Id::Standard(s) => StandardId::new(s.as_raw())?.into(),
        socketcan::Id::Extended(e) => ExtendedId::new(e.as_raw())?.into(),
    };
    match f {
        socketcan::CanFrame::Data(d) => CanFrame::new(id, d.data()),
        socketcan::CanFrame::Remote(r) => {
            Some(CanFrame::remote(id, Dlc::new(u8::try_from(r.dlc()).ok()?)?))
        }
        socketcan::CanFrame::Error(_) => None,
    }
}

impl CanLink for SocketCanLink {
    async fn transmit(&mut self, frame: &CanFrame) -> Result<(), CanError> {
        let Some(f) = to_socketcan(frame) else {
            // Every frame of ours is valid classic CAN; nothing to send otherwise.
            self.errors += 1;
            return Ok(());
        };
        match self.sock.write_frame(f).await {
            Ok(()) => Ok(()),
            Err(e) if e.raw_os_error() == Some(libc::ENOBUFS) => {
                self.errors += 1;
                Ok(())
            }
            Err(e) => Err(self.io_error(e)),
        }
    }

    async fn receive(&mut self) -> Result<CanFrame, CanError> {
        loop {
            let f = match self.sock.read_frame().await {
                Ok(f) => f,
                Err(e) => return Err(self.io_error(e)),
            };
            if let socketcan::CanFrame::Error(e) = &f {
                if e.error_bits() & CAN_ERR_BUSOFF != 0 {
                    return Err(CanError::BusOff {
                        iface: self.iface.clone(),
                        detail: "error frame".into(),
                    });
                }
                self.errors += 1;
                continue;
            }
            match from_socketcan(&f) {
                Some(f) => return Ok(f),
                None => self.errors += 1,
            }
        }
    }

    fn take_rx_errors(&mut self) -> u64 {
        std::mem::take(&mut self.errors)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_convert_both_ways() {
        let e = CanFrame::new(ExtendedId::new(0x1404_060A).unwrap(), &[1, 2, 3]).unwrap();
        let s = CanFrame::new(StandardId::new(0x7FF).unwrap(), &[]).unwrap();
        let r = CanFrame::remote(ExtendedId::new(5).unwrap(), Dlc::new(4).unwrap());
        for f in [e, s, r] {
            let theirs = to_socketcan(&f).unwrap();
            assert_eq!(from_socketcan(&theirs), Some(f));
        }
    }

    #[test]
    fn missing_interfaces_are_retryable_errors() {
        let e = SocketCanLink::open("nosuchcan9").unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Disconnected);
        assert!(e.message.contains("no such network interface"), "{e}");
        // `lo` exists and is up, but is no CAN interface (and this host may have no
        // AF_CAN at all): still a retryable error, never a panic.
        if let Err(e) = SocketCanLink::open("lo") {
            assert_eq!(e.kind(), ErrorKind::Disconnected, "{e}");
        }
    }
}
