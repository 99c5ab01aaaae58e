//! Pinning, real-time priority and memory locking, from config, with a clear one-line
//! warning and a fallback when the OS refuses.

use efds_config::{PolicyName, ProcessPlacement};
use shared_types::SchedPolicy;
use thread_priority::unix::{
    set_thread_priority_and_policy, thread_native_id, RealtimeThreadSchedulePolicy, ScheduleParams,
    ThreadSchedulePolicy,
};
use thread_priority::ThreadPriority;

/// What a process actually got (after any fallback).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlacementOutcome {
    /// The CPU it is pinned to, `None` if unpinned.
    pub cpu: Option<usize>,
    /// The policy it runs under.
    pub policy: SchedPolicy,
    /// Its real-time priority (0 for SCHED_OTHER).
    pub priority: i32,
}

/// The CPUs this process may run on now (the caller's current affinity mask).
pub fn available_cpus() -> Vec<usize> {
    core_affinity::get_core_ids()
        .map(|ids| ids.into_iter().map(|id| id.id).collect())
        .unwrap_or_default()
}

/// The CPUs of the machine (online), independent of the caller's own mask.
pub fn online_cpu_count() -> usize {
    // SAFETY: sysconf has no preconditions.
    let count = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN) };
    usize::try_from(count).unwrap_or(1).max(1)
}

/// Pin the calling thread and set its policy and priority. Each refusal prints one warning
/// line on stderr naming the process, what was asked and what is used instead; it never
/// fails the process.
pub fn apply_placement(process: &str, placement: &ProcessPlacement) -> PlacementOutcome {
    let cpu = pin(process, placement.cpu);
    let (policy, priority) = match placement.policy {
        PolicyName::Other => (SchedPolicy::Other, 0),
        PolicyName::Fifo => set_fifo(process, placement.priority),
    };
    PlacementOutcome {
        cpu,
        policy,
        priority,
    }
}

fn pin(process: &str, cpu: i32) -> Option<usize> {
    let Ok(cpu) = usize::try_from(cpu) else {
        return None; // −1: unpinned by choice
    };
    let online = online_cpu_count();
    if cpu >= online {
        eprintln!(
            "warning: {process}: cannot pin to CPU {cpu}: this machine has CPUs 0 to {}; running unpinned",
            online - 1
        );
        return None;
    }
    // Set the mask directly rather than through core_affinity, whose list of cores is
    // only the caller's current mask (a child inherits its parent's pinning).
    if cpu >= 1024 {
        eprintln!("warning: {process}: CPU {cpu} is beyond CPU_SETSIZE; running unpinned");
        return None;
    }
    // SAFETY: `set` is a valid, zeroed cpu_set_t and `cpu` < 1024 = CPU_SETSIZE, so
    // CPU_SET writes inside it; sched_setaffinity only reads it.
    let rc = unsafe {
        let mut set: libc::cpu_set_t = core::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        libc::sched_setaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &set)
    };
    if rc == 0 {
        Some(cpu)
    } else {
        let err = std::io::Error::last_os_error();
        eprintln!(
            "warning: {process}: the OS refused pinning to CPU {cpu} ({err}; a cpuset may exclude it); running unpinned"
        );
        None
    }
}

fn set_fifo(process: &str, priority: i32) -> (SchedPolicy, i32) {
    let policy = ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo);
    let value = ThreadPriority::from_posix(ScheduleParams {
        sched_priority: priority,
    });
    match set_thread_priority_and_policy(thread_native_id(), value, policy) {
        Ok(()) => (SchedPolicy::Fifo, priority),
        Err(err) => {
            eprintln!(
                "warning: {process}: SCHED_FIFO priority {priority} refused ({err:?}; needs root or CAP_SYS_NICE / an rtprio limit); running SCHED_OTHER"
            );
            (SchedPolicy::Other, 0)
        }
    }
}

/// Lock all current and future memory so that no page fault stalls a tick. Prints one
/// warning line and returns false when refused (no CAP_IPC_LOCK, RLIMIT_MEMLOCK too low).
pub fn lock_memory(process: &str) -> bool {
    // SAFETY: mlockall has no memory-safety preconditions.
    let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    if rc == 0 {
        true
    } else {
        let err = std::io::Error::last_os_error();
        eprintln!(
            "warning: {process}: cannot lock memory ({err}); page faults may cause deadline misses"
        );
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unpinned_other_is_applied_without_privileges() {
        let outcome = apply_placement(
            "test",
            &ProcessPlacement {
                cpu: -1,
                policy: PolicyName::Other,
                priority: 0,
            },
        );
        assert_eq!(
            outcome,
            PlacementOutcome {
                cpu: None,
                policy: SchedPolicy::Other,
                priority: 0
            }
        );
    }

    #[test]
    fn a_cpu_that_does_not_exist_falls_back_to_unpinned() {
        let outcome = apply_placement(
            "test",
            &ProcessPlacement {
                cpu: 1000,
                policy: PolicyName::Other,
                priority: 0,
            },
        );
        assert_eq!(outcome.cpu, None);
    }

    #[test]
    fn online_cpus_are_counted() {
        assert!(online_cpu_count() >= 1);
    }
}
