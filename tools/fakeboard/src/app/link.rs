//! The serial side: a pseudo-terminal pair or a real device, written without ever blocking the
//! tick loop.
//!
//! Writes are non-blocking and frame by frame. When the output is full a real line would just
//! lose the bytes nobody reads; a pseudo-terminal instead holds them and then blocks the writer.
//! So on a pseudo-terminal the board discards the slave's unread input (nobody is reading, or
//! not fast enough) and writes the frame again whole, as a UART would keep transmitting; on a
//! device it gives the frame up. Either way the tick loop never waits and the loss is counted.

use std::io;
use std::os::fd::{AsRawFd, RawFd};
use std::time::Duration;

use crate::{LinkCounters, SentFrame};
use anyhow::{Context, Result};
use serialport::{SerialPort, TTYPort};
use tracing::{debug, warn};

pub struct Link {
    port: TTYPort,
    fd: RawFd,
    /// The pseudo-terminal's slave side, held open (never read) so that the master does not
    /// see a hangup while no host has the path open.
    pty_slave: Option<TTYPort>,
    pub counters: LinkCounters,
    write_failing: bool,
}

impl Link {
    /// A new pseudo-terminal pair; returns the link (master) and the slave's path.
    pub fn open_pty() -> Result<(Self, String)> {
        let (master, slave) = TTYPort::pair().context("cannot create a pseudo-terminal pair")?;
        let path = slave.name().context("the pseudo-terminal's slave has no path")?;
        Ok((Self::new(master, Some(slave))?, path))
    }

    /// A serial device at `baud`.
    pub fn open_device(path: &str, baud: u32) -> Result<Self> {
        let port = serialport::new(path, baud)
            .timeout(Duration::from_millis(10))
            .open_native()
            .with_context(|| format!("cannot open serial port {path} at {baud} baud"))?;
        Self::new(port, None)
    }

    fn new(port: TTYPort, pty_slave: Option<TTYPort>) -> Result<Self> {
        let fd = port.as_raw_fd();
        set_nonblocking(fd).context("cannot make the port non-blocking")?;
        Ok(Self { port, fd, pty_slave, counters: LinkCounters::default(), write_failing: false })
    }

    /// A second handle on the port for the reader thread, reading with `timeout`.
    pub fn reader(&self, timeout: Duration) -> Result<TTYPort> {
        let mut r = self.port.try_clone_native().context("cannot clone the port for reading")?;
        r.set_timeout(timeout)?;
        Ok(r)
    }

    /// Writes a tick's bytes: the garbage before the first frame, then each frame copy.
    /// Calls `on_frame(frame, on_the_wire)` for every frame tried, in order.
    pub fn send(
        &mut self,
        bytes: &[u8],
        frames: &[SentFrame],
        mut on_frame: impl FnMut(&SentFrame, bool),
    ) {
        let first = frames.iter().find(|f| !f.dropped).map_or(bytes.len(), |f| f.offset);
        self.write_segment(&bytes[..first]);
        for f in frames {
            let whole = !f.dropped && self.write_segment(&bytes[f.offset..f.offset + f.len]);
            if !f.dropped && !whole {
                self.counters.frames_unsent += 1;
            }
            on_frame(f, whole);
        }
    }

    /// Writes `seg` whole if the port takes it; returns whether it did.
    fn write_segment(&mut self, seg: &[u8]) -> bool {
        if seg.is_empty() {
            return true;
        }
        let first = match self.write_some(seg) {
            Ok(n) => n,
            Err(e) => return self.write_error(e),
        };
        self.counters.bytes_written += first as u64;
        if first == seg.len() {
            self.write_ok();
            return true;
        }
        if self.pty_slave.is_some() {
            // Whatever is queued is stale, this frame's head included: drop it and start the
            // frame again, so the host never sees half of it.
            self.flush_pty_input();
            match self.write_some(seg) {
                Ok(n) => {
                    self.counters.bytes_written += n as u64;
                    if n == seg.len() {
                        self.write_ok();
                        return true;
                    }
                    self.counters.bytes_unsent += (seg.len() - n) as u64;
                }
                Err(e) => return self.write_error(e),
            }
        } else {
            self.counters.bytes_unsent += (seg.len() - first) as u64;
        }
        false
    }

    /// Non-blocking writes until `seg` is written or the port is full.
    fn write_some(&mut self, seg: &[u8]) -> io::Result<usize> {
        let mut done = 0;
        while done < seg.len() {
            let rest = &seg[done..];
            // SAFETY: `self.fd` is the open descriptor of `self.port`, which lives as long as
            // `self`; the pointer and length describe the live slice `rest`.
            let n = unsafe { libc::write(self.fd, rest.as_ptr().cast(), rest.len()) };
            if n >= 0 {
                done += n as usize;
                continue;
            }
            let err = io::Error::last_os_error();
            match err.kind() {
                io::ErrorKind::Interrupted => continue,
                io::ErrorKind::WouldBlock => break,
                _ => return Err(err),
            }
        }
        Ok(done)
    }

    fn flush_pty_input(&mut self) {
        let Some(slave) = &self.pty_slave else {
            return;
        };
        let fd = slave.as_raw_fd();
        let mut queued: libc::c_int = 0;
        // SAFETY: `fd` is the slave's open descriptor; FIONREAD writes one c_int to `queued`.
        if unsafe { libc::ioctl(fd, libc::FIONREAD, &mut queued) } == 0 {
            self.counters.pty_bytes_flushed += queued.max(0) as u64;
        }
        // SAFETY: `fd` is the slave's open descriptor; TCIFLUSH only discards its input queue.
        if unsafe { libc::tcflush(fd, libc::TCIFLUSH) } == 0 {
            self.counters.pty_flushes += 1;
            if self.counters.pty_flushes == 1 || self.counters.pty_flushes.is_power_of_two() {
                debug!(
                    flushes = self.counters.pty_flushes,
                    "pseudo-terminal output full: discarded unread bytes"
                );
            }
        }
    }

    fn write_ok(&mut self) {
        if self.write_failing {
            self.write_failing = false;
            warn!("serial writes work again");
        }
    }

    fn write_error(&mut self, e: io::Error) -> bool {
        self.counters.write_errors += 1;
        if !self.write_failing {
            self.write_failing = true;
            warn!("serial write failed: {e}; ticking on and counting");
        }
        false
    }
}

fn set_nonblocking(fd: RawFd) -> io::Result<()> {
    // SAFETY: `fd` is an open descriptor owned by the caller's port; F_GETFL takes no argument.
    let flags = unsafe { libc::fcntl(fd, libc::F_GETFL) };
    if flags < 0 {
        return Err(io::Error::last_os_error());
    }
    // SAFETY: as above; F_SETFL with the old flags plus O_NONBLOCK.
    if unsafe { libc::fcntl(fd, libc::F_SETFL, flags | libc::O_NONBLOCK) } < 0 {
        return Err(io::Error::last_os_error());
    }
    Ok(())
}
