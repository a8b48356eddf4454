//! Pseudo-terminals for twins and tests (platforms spec §7): a twin holds the master side
//! ([`PtyMaster`], async), the real driver opens the slave's path like any serial port
//! (tokio-serial opens ptys; baud and parity are accepted and ignored).
//!
//! [`PtyPair::open`] optionally points a stable symlink at the slave (`/tmp/x/gps` →
//! `/dev/pts/7`), so a test can "unplug" the device by dropping the pair and "replug" it
//! by opening a new pair on the same link, while the driver's configured path stays the
//! same. The pair keeps its own slave descriptor open, so the master never sees EIO while
//! the driver is between opens; dropping the pair closes both sides, and the driver then
//! reads EOF or EIO, as from an unplugged USB adapter.

use std::io;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};

use tokio_serial::{SerialPort, SerialStream};

/// A pty: the async master for the twin, the slave path for the driver.
#[derive(Debug)]
pub struct PtyPair {
    /// The master side (an async byte stream).
    pub master: PtyMaster,
    slave: std::fs::File,
    slave_path: PathBuf,
    link: Option<PathBuf>,
}

/// The master side of a pty: an async byte stream (tokio-serial's, which sets the pair to
/// raw mode: no echo, no line editing).
pub type PtyMaster = SerialStream;

impl PtyPair {
    /// A new raw-mode pty; with `link`, a symlink to the slave is (re)created there.
    pub fn open(link: Option<&Path>) -> io::Result<PtyPair> {
        let (master, slave) = SerialStream::pair().map_err(io::Error::from)?;
        let slave_path = slave
            .name()
            .map(PathBuf::from)
            .ok_or_else(|| io::Error::other("the pty's slave has no name"))?;
        // Keep the slave open with a plain descriptor (no flock, unlike tokio-serial's,
        // which would stop the driver from opening the port exclusively), so the master
        // never reads EIO while the driver is between opens.
        let keep = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .custom_flags(libc::O_NOCTTY)
            .open(&slave_path)?;
        drop(slave);
        if let Some(l) = link {
            match std::fs::remove_file(l) {
                Ok(()) => {}
                Err(e) if e.kind() == io::ErrorKind::NotFound => {}
                Err(e) => return Err(e),
            }
            std::os::unix::fs::symlink(&slave_path, l)?;
        }
        Ok(PtyPair {
            master,
            slave: keep,
            slave_path,
            link: link.map(Path::to_path_buf),
        })
    }

    /// The path a driver opens: the symlink when there is one, else `/dev/pts/N`.
    pub fn path(&self) -> &Path {
        self.link.as_deref().unwrap_or(&self.slave_path)
    }

    /// The real slave device (`/dev/pts/N`).
    pub fn slave_path(&self) -> &Path {
        &self.slave_path
    }

    /// Split into the master (for the twin) and a guard that keeps the slave side open
    /// (and the symlink in place) until dropped.
    pub fn into_parts(self) -> (PtyMaster, SlaveGuard) {
        (
            self.master,
            SlaveGuard {
                _slave: self.slave,
                link: self.link,
            },
        )
    }
}

/// Keeps a pty's slave side open (and its symlink in place) while held.
#[derive(Debug)]
pub struct SlaveGuard {
    _slave: std::fs::File,
    link: Option<PathBuf>,
}

impl Drop for SlaveGuard {
    fn drop(&mut self) {
        if let Some(l) = &self.link {
            let _ = std::fs::remove_file(l);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::{open_stream, LinkConfig};
    use tokio::io::{AsyncReadExt, AsyncWriteExt};

    #[tokio::test]
    async fn a_serial_driver_talks_to_the_twin_through_a_pty() {
        let dir = std::env::temp_dir().join(format!("backseat-pty-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let link = dir.join("gps");
        let pair = PtyPair::open(Some(&link)).unwrap();
        assert_eq!(pair.path(), link);
        let (mut master, guard) = pair.into_parts();
        let cfg: LinkConfig = format!("serial:{}:4800", link.display()).parse().unwrap();
        let mut port = open_stream(&cfg).await.unwrap();
        master.write_all(b"$GPHDT,10.0,T*00\r\n").await.unwrap();
        let mut buf = [0u8; 18];
        port.read_exact(&mut buf).await.unwrap();
        assert_eq!(&buf, b"$GPHDT,10.0,T*00\r\n");
        port.write_all(b"$PYDIR,10,10*00\r\n").await.unwrap();
        let mut back = [0u8; 17];
        master.read_exact(&mut back).await.unwrap();
        assert_eq!(&back, b"$PYDIR,10,10*00\r\n");
        // Unplug: the driver's side reads EOF or an error.
        drop(master);
        drop(guard);
        assert!(!link.exists());
        let mut rest = [0u8; 8];
        let r = port.read(&mut rest).await;
        assert!(matches!(r, Ok(0) | Err(_)), "{r:?}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
