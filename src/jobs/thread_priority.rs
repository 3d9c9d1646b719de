//! Job threads yield to the API: a worker's rayon threads ask for long time slices (and, if
//! configured, run at a higher nice value), so that an API thread waking while a job keeps every
//! core busy can take a core from them. A job still takes every cycle the API leaves idle. Linux
//! keeps both per thread, so only the pool's threads change; elsewhere this does nothing. What
//! the slices bought, measured (docs/performance.md): no change in the reads' p99 that shows on
//! this machine, half as many late wake-ups of a timer-driven thread in the same process.

/// How much lower than the process's the priority of a worker's job threads is by default, in
/// nice steps (the scale runs from -20 to 19): none, since a nice value counts against every
/// other process on the machine too, and beside a busy one at normal priority the jobs got a small
/// share of the cores (at 10, a job through the service took 1.4-1.6 times the command line's
/// time while a build ran). At 10 the API's threads weigh about ten times a job's.
pub const DEFAULT_JOB_NICENESS: u8 = 0;

/// Lowers the calling thread's priority by `steps` nice steps (0 leaves it; 19 is the floor). A
/// thread may always lower its own priority, so a failure is only logged: the job runs anyway.
pub fn lower_this_thread(steps: u8) {
    if steps == 0 {
        return;
    }
    #[cfg(target_os = "linux")]
    {
        let Some(now) = this_thread_nice() else { return };
        let nice = (now + i32::from(steps)).min(19);
        // SAFETY: gettid and setpriority take and return plain integers; `who` is this thread.
        let lowered = unsafe {
            let thread = libc::syscall(libc::SYS_gettid) as libc::id_t;
            libc::setpriority(libc::PRIO_PROCESS, thread, nice)
        };
        if lowered != 0 {
            let error = std::io::Error::last_os_error();
            tracing::warn!(%error, nice, "a job thread keeps the process's priority");
        }
    }
}

/// The time slice a job thread asks the scheduler for by default: the longest Linux grants.
pub const DEFAULT_JOB_TIME_SLICE: std::time::Duration = std::time::Duration::from_millis(100);

/// Asks the scheduler to run the calling thread in slices of `slice` (Linux 6.12 and later;
/// clamped to 0.1–100 ms) at its weight unchanged. A thread that asks for long slices is the
/// one a waking thread with a shorter slice preempts (the scheduler picks the earliest virtual
/// deadline, and a long slice puts it far off): a job thread doing so hands a core to an API
/// thread that wakes, without giving up its share of the CPU to other processes as a higher
/// nice value does. An older kernel refuses; that is only logged.
pub fn ask_for_time_slice(slice: std::time::Duration) {
    #[cfg(target_os = "linux")]
    {
        // Read first, so that the thread's policy and nice value are written back unchanged.
        let Some(mut attr) = this_thread_sched_attr() else { return };
        attr.size = std::mem::size_of::<SchedAttr>() as u32;
        attr.sched_runtime = slice.as_nanos().min(u128::from(u64::MAX)) as u64;
        // SAFETY: the kernel reads `size` bytes of `attr`, which lives across the call; pid 0
        // is the calling thread.
        let set =
            unsafe { libc::syscall(libc::SYS_sched_setattr, 0, &attr as *const SchedAttr, 0u32) };
        if set != 0 {
            let error = std::io::Error::last_os_error();
            tracing::debug!(%error, "a job thread keeps the scheduler's time slice");
        }
    }
}

/// The calling thread's requested time slice, if the kernel reports one (Linux).
pub fn this_thread_time_slice() -> Option<std::time::Duration> {
    #[cfg(target_os = "linux")]
    {
        this_thread_sched_attr().map(|attr| std::time::Duration::from_nanos(attr.sched_runtime))
    }
    #[cfg(not(target_os = "linux"))]
    None
}

#[cfg(target_os = "linux")]
fn this_thread_sched_attr() -> Option<SchedAttr> {
    let mut attr = SchedAttr::default();
    let size = std::mem::size_of::<SchedAttr>() as u32;
    // SAFETY: the kernel writes at most `size` bytes into `attr`; pid 0 is this thread.
    let got = unsafe {
        libc::syscall(libc::SYS_sched_getattr, 0, &mut attr as *mut SchedAttr, size, 0u32)
    };
    (got == 0).then_some(attr)
}

/// The kernel's `struct sched_attr`, its first version (48 bytes).
#[cfg(target_os = "linux")]
#[repr(C)]
#[derive(Default)]
struct SchedAttr {
    size: u32,
    sched_policy: u32,
    sched_flags: u64,
    sched_nice: i32,
    sched_priority: u32,
    sched_runtime: u64,
    sched_deadline: u64,
    sched_period: u64,
}

/// This thread's nice value (Linux; `None` elsewhere or if it cannot be read).
pub fn this_thread_nice() -> Option<i32> {
    #[cfg(target_os = "linux")]
    {
        // getpriority returns the nice value itself, which may be -1: errno tells.
        // SAFETY: as above; errno is this thread's.
        unsafe {
            let thread = libc::syscall(libc::SYS_gettid) as libc::id_t;
            *libc::__errno_location() = 0;
            let nice = libc::getpriority(libc::PRIO_PROCESS, thread);
            (*libc::__errno_location() == 0).then_some(nice)
        }
    }
    #[cfg(not(target_os = "linux"))]
    None
}

#[cfg(all(test, target_os = "linux"))]
mod tests {
    use super::*;

    #[test]
    fn a_thread_gets_the_slice_it_asks_for_and_keeps_its_nice_value() {
        let (before, nice, slice) = std::thread::spawn(|| {
            let before = this_thread_time_slice();
            lower_this_thread(2);
            let nice = this_thread_nice();
            ask_for_time_slice(std::time::Duration::from_millis(40));
            (before, (nice, this_thread_nice()), this_thread_time_slice())
        })
        .join()
        .unwrap();
        assert_ne!(before, Some(std::time::Duration::from_millis(40)));
        assert_eq!(slice, Some(std::time::Duration::from_millis(40)));
        assert_eq!(nice.0, nice.1, "asking for a slice leaves the nice value");
    }

    #[test]
    fn lowers_only_the_calling_thread() {
        let before = this_thread_nice().expect("readable");
        let lowered = std::thread::spawn(move || {
            lower_this_thread(3);
            this_thread_nice()
        })
        .join()
        .unwrap();
        assert_eq!(lowered, Some((before + 3).min(19)));
        assert_eq!(this_thread_nice(), Some(before), "the caller's thread is untouched");
    }
}
