//! Both sides of a pair on one CPU: the bench's thread and the MuJoCo server are pinned to the
//! CPU the bench starts on, so that a pair ratio never compares two differently loaded (or
//! differently fast) vCPUs. Restored when the [`Pinned`] guard drops.

/// The calling thread's affinity before pinning; restores it on drop.
pub struct Pinned {
    old: libc::cpu_set_t,
    pub cpu: usize,
}

/// Pins the calling thread to the CPU it runs on now; None where the system refuses.
pub fn pin_to_current_cpu() -> Option<Pinned> {
    // SAFETY: sched_getcpu takes no arguments; a negative result is an error.
    let cpu = unsafe { libc::sched_getcpu() };
    let cpu = usize::try_from(cpu).ok()?;
    // SAFETY: cpu_set_t is plain data (all-zero is the empty set); the calls read and write one
    // set of the size given, for the calling thread (pid 0).
    unsafe {
        let mut old: libc::cpu_set_t = std::mem::zeroed();
        let size = std::mem::size_of::<libc::cpu_set_t>();
        if libc::sched_getaffinity(0, size, &mut old) != 0 {
            return None;
        }
        let mut one: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut one);
        if libc::sched_setaffinity(0, size, &one) != 0 {
            return None;
        }
        Some(Pinned { old, cpu })
    }
}

impl Drop for Pinned {
    fn drop(&mut self) {
        // SAFETY: restores the set read by sched_getaffinity for the calling thread.
        unsafe {
            libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &self.old);
        }
    }
}
