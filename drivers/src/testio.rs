//! The partial-IO test kit (STYLE §4, §5.2): readers that hand bytes over a few at a time,
//! or return `Pending` between chunks, so every framer and driver is tested against the
//! reads a real serial port or socket gives (one byte, a burst, nothing for a while).
//! Used by the drivers' tests; public so the daemon's and end-to-end tests can use it too.

use std::io;
use std::pin::Pin;
use std::task::{Context, Poll};

use tokio::io::{AsyncRead, ReadBuf};

/// Hands out `data` in chunks of at most `chunk` bytes per read, then EOF.
#[derive(Debug, Clone)]
pub struct ChunkedReader {
    data: Vec<u8>,
    pos: usize,
    chunk: usize,
}

impl ChunkedReader {
    /// A reader of `data`, `chunk` (≥ 1) bytes per read.
    pub fn new(data: impl Into<Vec<u8>>, chunk: usize) -> ChunkedReader {
        ChunkedReader {
            data: data.into(),
            pos: 0,
            chunk: chunk.max(1),
        }
    }
}

impl AsyncRead for ChunkedReader {
    fn poll_read(
        mut self: Pin<&mut Self>,
        _cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        let n = self
            .chunk
            .min(buf.remaining())
            .min(self.data.len() - self.pos);
        let start = self.pos;
        buf.put_slice(&self.data[start..start + n]);
        self.pos += n;
        Poll::Ready(Ok(()))
    }
}

/// Like [`ChunkedReader`], but every other read returns `Pending` (after waking the task),
/// as a socket with nothing buffered does.
#[derive(Debug, Clone)]
pub struct IntermittentReader {
    inner: ChunkedReader,
    pending_next: bool,
}

impl IntermittentReader {
    /// A reader of `data`, `chunk` bytes per ready read, alternating with `Pending`.
    pub fn new(data: impl Into<Vec<u8>>, chunk: usize) -> IntermittentReader {
        IntermittentReader {
            inner: ChunkedReader::new(data, chunk),
            pending_next: true,
        }
    }
}

impl AsyncRead for IntermittentReader {
    fn poll_read(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        if self.pending_next {
            self.pending_next = false;
            cx.waker().wake_by_ref();
            return Poll::Pending;
        }
        self.pending_next = true;
        Pin::new(&mut self.inner).poll_read(cx, buf)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tokio::io::AsyncReadExt;

    #[tokio::test]
    async fn readers_deliver_everything_in_order() {
        let data: Vec<u8> = (0..=255u8).collect();
        for chunk in [1, 3, 7, 300] {
            let mut out = Vec::new();
            ChunkedReader::new(data.clone(), chunk)
                .read_to_end(&mut out)
                .await
                .unwrap();
            assert_eq!(out, data);
            let mut out = Vec::new();
            IntermittentReader::new(data.clone(), chunk)
                .read_to_end(&mut out)
                .await
                .unwrap();
            assert_eq!(out, data);
        }
    }
}
