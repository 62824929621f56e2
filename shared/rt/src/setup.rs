//! What a 1 kHz process asks of the OS besides its scheduling class ([`crate::sched`]): to run
//! on one CPU, and to have its memory locked and its stack prefaulted, so that neither a
//! migration nor a page fault lands on its loop. Every service takes the same flags,
//! [`RtArgs`] (`--cpu N`, `--lock-memory`), and calls [`RtArgs::apply`] first thing; what the
//! OS refused comes back as sentences for the service to log, and the service runs on without
//! it. [`inspect`] reads what another process actually got (policy, CPUs, locked memory), so
//! that a supervisor can show it rather than trust it.
//!
//! - `--cpu N`: sched_setaffinity(2) of the calling thread, inherited by every thread it starts
//!   later (so: before the service starts its threads).
//! - `--lock-memory`: mlockall(2) `MCL_CURRENT | MCL_FUTURE`, then a 256 KiB stack prefault.
//!   Asking needs `CAP_IPC_LOCK` or an unlimited `RLIMIT_MEMLOCK` (`ulimit -l`): under a finite
//!   limit, `MCL_FUTURE` would make the process's later mappings (iceoryx2's shared memory,
//!   thread stacks) fail once the limit is reached, so it is not asked then, and said so.

use std::io;

/// Bytes of stack touched by [`prefault_stack`]: far more than any loop of ours uses.
pub const STACK_PREFAULT_BYTES: usize = 256 * 1024;

/// Linux's `CAP_IPC_LOCK` capability number (capabilities(7)).
pub const CAP_IPC_LOCK: u32 = 14;

/// The real-time flags every service takes.
#[derive(clap::Args, Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RtArgs {
    /// Pin this process (and the threads it starts) to CPU N (sched_setaffinity).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(0..1024))]
    pub cpu: Option<u16>,
    /// Lock all memory, current and future (mlockall), and prefault the stack, so that no page
    /// fault lands on the loop. Needs CAP_IPC_LOCK or `ulimit -l unlimited`.
    #[arg(long)]
    pub lock_memory: bool,
}

impl RtArgs {
    /// Pins and locks as asked; one sentence per thing the OS refused (empty: all granted).
    pub fn apply(&self) -> Vec<String> {
        let mut refused = Vec::new();
        if let Some(cpu) = self.cpu {
            if let Err(e) = pin_to_cpu(usize::from(cpu)) {
                refused.push(format!("cannot pin to CPU {cpu} ({e}): running on any CPU"));
            }
        }
        if self.lock_memory {
            match lock_memory() {
                Ok(()) => prefault_stack(),
                Err(e) => refused.push(format!("memory not locked: {e}")),
            }
        }
        refused
    }

    /// The same flags as arguments, for a supervisor starting a service with them.
    pub fn to_args(&self) -> Vec<String> {
        let mut args = Vec::new();
        if let Some(cpu) = self.cpu {
            args.extend(["--cpu".to_owned(), cpu.to_string()]);
        }
        if self.lock_memory {
            args.push("--lock-memory".to_owned());
        }
        args
    }
}

/// Pins the calling thread (and the threads it starts from now on) to CPU `cpu`.
pub fn pin_to_cpu(cpu: usize) -> io::Result<()> {
    if cpu >= libc::CPU_SETSIZE as usize {
        return Err(io::Error::from_raw_os_error(libc::EINVAL));
    }
    // SAFETY: an all-zero `cpu_set_t` is the empty set (it is a plain bit array).
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    // SAFETY: `cpu` is below CPU_SETSIZE, checked above, so CPU_SET writes inside `set`.
    unsafe { libc::CPU_SET(cpu, &mut set) };
    // SAFETY: `set` is a valid, initialised cpu_set_t of the size passed; pid 0 is the calling
    // thread; the call only reads `set`.
    if unsafe { libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) } != 0 {
        return Err(io::Error::last_os_error());
    }
    Ok(())
}

/// The CPUs process (or thread) `pid` may run on (`0`: the calling thread).
pub fn cpus_of(pid: u32) -> io::Result<Vec<usize>> {
    let pid = libc::pid_t::try_from(pid).map_err(|_| io::Error::from_raw_os_error(libc::ESRCH))?;
    // SAFETY: an all-zero `cpu_set_t` is the empty set.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    // SAFETY: `set` is a writable cpu_set_t of the size passed; the call writes only into it.
    if unsafe { libc::sched_getaffinity(pid, std::mem::size_of::<libc::cpu_set_t>(), &mut set) }
        != 0
    {
        return Err(io::Error::last_os_error());
    }
    // SAFETY: every index is below CPU_SETSIZE; CPU_ISSET only reads `set`.
    Ok((0..libc::CPU_SETSIZE as usize).filter(|&c| unsafe { libc::CPU_ISSET(c, &set) }).collect())
}

/// Locks every page of the process, now and from now on (mlockall `MCL_CURRENT | MCL_FUTURE`);
/// refused without `CAP_IPC_LOCK` under a finite `RLIMIT_MEMLOCK` (see the module docs).
pub fn lock_memory() -> io::Result<()> {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let privileged = has_capability(&status, CAP_IPC_LOCK);
    let limit = memlock_limit()?;
    if let Some(why) = lock_refusal(privileged, limit) {
        return Err(io::Error::new(io::ErrorKind::PermissionDenied, why));
    }
    // SAFETY: mlockall(2) takes flags only and changes no memory of ours.
    if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } != 0 {
        return Err(io::Error::last_os_error());
    }
    Ok(())
}

/// Unlocks every page of the process (munlockall), undoing [`lock_memory`]; nothing to
/// report when nothing was locked.
pub fn unlock_memory() {
    // SAFETY: munlockall(2) takes no argument and changes no memory of ours.
    unsafe {
        libc::munlockall();
    }
}

/// The soft `RLIMIT_MEMLOCK` in bytes, `None` when unlimited.
fn memlock_limit() -> io::Result<Option<u64>> {
    let mut lim = libc::rlimit { rlim_cur: 0, rlim_max: 0 };
    // SAFETY: getrlimit(2) writes one rlimit into `lim`, a valid local.
    if unsafe { libc::getrlimit(libc::RLIMIT_MEMLOCK, &mut lim) } != 0 {
        return Err(io::Error::last_os_error());
    }
    Ok((lim.rlim_cur != libc::RLIM_INFINITY).then_some(lim.rlim_cur))
}

/// Why memory is not locked given the capability and the limit (`None` for unlimited), if it
/// is not.
pub fn lock_refusal(cap_ipc_lock: bool, limit_bytes: Option<u64>) -> Option<String> {
    match (cap_ipc_lock, limit_bytes) {
        (true, _) | (false, None) => None,
        (false, Some(bytes)) => Some(format!(
            "no CAP_IPC_LOCK and RLIMIT_MEMLOCK is {} KiB: locking future mappings would make \
             them fail at the limit (raise it: `ulimit -l unlimited`, LimitMEMLOCK=infinity)",
            bytes / 1024
        )),
    }
}

/// Whether the `CapEff` line of a /proc/<pid>/status text has capability `cap`.
pub fn has_capability(status: &str, cap: u32) -> bool {
    status
        .lines()
        .find_map(|l| l.strip_prefix("CapEff:"))
        .and_then(|hex| u64::from_str_radix(hex.trim(), 16).ok())
        .is_some_and(|bits| cap < 64 && bits & (1 << cap) != 0)
}

/// The locked memory (`VmLck`) of a /proc/<pid>/status text, KiB.
pub fn locked_kib(status: &str) -> Option<u64> {
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmLck:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
}

/// Touches [`STACK_PREFAULT_BYTES`] of stack below the caller, so that those pages are
/// mapped (and, after [`lock_memory`], locked) before the loop needs them.
#[inline(never)]
pub fn prefault_stack() {
    let mut buf = [0u8; STACK_PREFAULT_BYTES];
    for i in (0..STACK_PREFAULT_BYTES).step_by(4096) {
        // Not optimised away: the compiler may not assume what `black_box` does with it.
        buf[i] = 1;
    }
    std::hint::black_box(&mut buf);
}

/// What a process got, read from outside.
#[derive(Debug, Clone, PartialEq, Eq, Default, serde::Serialize)]
pub struct ProcessRt {
    /// It runs under `SCHED_FIFO`.
    pub fifo: bool,
    /// The CPUs it may run on (empty: could not be read).
    pub cpus: Vec<usize>,
    /// Its locked memory, KiB (`None`: could not be read).
    pub locked_kib: Option<u64>,
}

impl ProcessRt {
    /// One line for people: `SCHED_FIFO, CPU 1, 12345 KiB locked`.
    pub fn describe(&self) -> String {
        let policy = if self.fifo { "SCHED_FIFO" } else { "time-shared" };
        let cpus = match self.cpus.as_slice() {
            [] => "CPUs unknown".to_owned(),
            [one] => format!("CPU {one}"),
            many => {
                format!("CPUs {}", many.iter().map(usize::to_string).collect::<Vec<_>>().join(","))
            }
        };
        let locked = match self.locked_kib {
            Some(0) => "memory not locked".to_owned(),
            Some(k) => format!("{k} KiB locked"),
            None => "locked memory unknown".to_owned(),
        };
        format!("{policy}, {cpus}, {locked}")
    }
}

/// What process `pid` got: its policy, CPUs and locked memory.
pub fn inspect(pid: u32) -> ProcessRt {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    ProcessRt {
        fifo: crate::sched::is_realtime(pid),
        cpus: cpus_of(pid).unwrap_or_default(),
        locked_kib: locked_kib(&status),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const STATUS: &str = "Name:\tproprio\nVmLck:\t  123456 kB\nCapEff:\t0000000000004000\n";

    #[test]
    fn proc_status_is_read() {
        assert_eq!(locked_kib(STATUS), Some(123_456));
        assert!(has_capability(STATUS, CAP_IPC_LOCK));
        assert!(!has_capability(STATUS, 13));
        assert!(!has_capability(STATUS, 99));
        assert_eq!(locked_kib("Name: x\n"), None);
        assert!(!has_capability("CapEff:\tzz\n", CAP_IPC_LOCK));
    }

    #[test]
    fn locking_is_refused_only_under_a_finite_limit_without_the_capability() {
        assert_eq!(lock_refusal(true, Some(8 << 20)), None);
        assert_eq!(lock_refusal(false, None), None);
        let why = lock_refusal(false, Some(8 << 20)).unwrap();
        assert!(why.contains("8192 KiB") && why.contains("ulimit -l"), "{why}");
    }

    #[test]
    fn flags_round_trip_and_a_missing_cpu_is_refused() {
        let a = RtArgs { cpu: Some(3), lock_memory: true };
        assert_eq!(a.to_args(), ["--cpu", "3", "--lock-memory"]);
        assert!(RtArgs::default().to_args().is_empty());
        assert!(RtArgs::default().apply().is_empty());
        assert!(pin_to_cpu(libc::CPU_SETSIZE as usize).is_err());
        // A CPU this machine does not have is refused by the OS, and said so.
        let refused = RtArgs { cpu: Some(1023), lock_memory: false }.apply();
        assert!(refused.len() == 1 && refused[0].contains("CPU 1023"), "{refused:?}");
    }

    #[test]
    fn pinning_a_thread_shows_in_its_affinity() {
        // In a thread of its own: the test runner's threads keep their CPUs.
        std::thread::spawn(|| {
            let all = cpus_of(0).unwrap();
            assert!(!all.is_empty());
            pin_to_cpu(all[0]).unwrap();
            assert_eq!(cpus_of(0).unwrap(), [all[0]]);
        })
        .join()
        .unwrap();
        let me = inspect(std::process::id());
        assert!(!me.fifo && !me.cpus.is_empty() && me.locked_kib.is_some(), "{me:?}");
        assert!(me.describe().contains("time-shared"));
    }
}
