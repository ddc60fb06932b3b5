//! An interrupted run (SIGINT, SIGTERM, SIGHUP) removes its temporary files before it exits:
//! the signals are blocked in every thread and one thread waits for them, so the clean-up is
//! ordinary code, not a signal handler.

/// Exit status of a run stopped by signal `s`, as a shell reports it.
fn status_of(s: i32) -> i32 {
    128 + s
}

/// Blocks the signals and starts the thread that waits for them; call before any other
/// thread exists (threads inherit the mask). Where the mask cannot be set, the signals keep
/// their default action and the next run removes what is left (dead owners' temporaries).
pub fn install() {
    // SAFETY: plain libc calls on a local, zero-initialised sigset_t.
    unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        for s in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
            libc::sigaddset(&mut set, s);
        }
        if libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut()) != 0 {
            return;
        }
        std::thread::spawn(move || {
            let mut sig: libc::c_int = 0;
            if libc::sigwait(&set, &mut sig) == 0 {
                crate::io::staged::remove_live_and_exit(status_of(sig), sig);
            }
        });
    }
}
