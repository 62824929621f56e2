//! Signalling other processes: the supervisor's SIGINT to a child it stops, `proprio stop`'s
//! SIGUSR1 to a gateway.

/// Sends `signal` (e.g. `libc::SIGINT`) to the one process `pid`.
///
/// The caller must know that `pid` is the process it means: a child it has not reaped yet, or
/// a pid read from a live registration. A reaped pid may have been reused by another process.
/// A pid that kill(2) would read as a process group (0, or above `i32::MAX`, negative there) is
/// refused as `ESRCH`: no such process.
pub fn send_signal(pid: u32, signal: i32) -> std::io::Result<()> {
    let pid = match i32::try_from(pid) {
        Ok(pid) if pid > 0 => pid,
        _ => return Err(std::io::Error::from_raw_os_error(libc::ESRCH)),
    };
    // SAFETY: kill(2) only sends a signal; it reads no memory of ours.
    if unsafe { libc::kill(pid, signal) } != 0 {
        return Err(std::io::Error::last_os_error());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_child_is_signalled_and_a_missing_process_is_an_error() {
        let mut child = std::process::Command::new("sleep").arg("30").spawn().unwrap();
        send_signal(child.id(), libc::SIGTERM).unwrap();
        let status = child.wait().unwrap();
        use std::os::unix::process::ExitStatusExt;
        assert_eq!(status.signal(), Some(libc::SIGTERM));
        // Signal 0 checks existence only; no process has pid i32::MAX.
        assert!(send_signal(i32::MAX as u32, 0).is_err());
        assert!(send_signal(u32::MAX, 0).is_err());
        // Never the caller's own process group.
        assert!(send_signal(0, 0).is_err());
    }
}
