//! Job threads yield to the API: a worker's rayon threads run at a lower scheduling priority
//! (a higher nice value) than the async runtime's, so a request that arrives while a job keeps
//! every core busy is answered at once instead of waiting out the job's time slices. A job still
//! takes every cycle the API leaves idle. Linux keeps a nice value per thread, so only the
//! pool's threads are lowered; elsewhere this does nothing.

/// How much lower than the process's the priority of a worker's job threads is by default, in
/// nice steps (the scale runs from -20 to 19): at 10 the API's threads weigh about ten times as
/// much as a job's when both want a core.
pub const DEFAULT_JOB_NICENESS: u8 = 10;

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
