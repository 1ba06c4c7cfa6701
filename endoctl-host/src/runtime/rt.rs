//! Real-time scheduling and locked memory for the control thread, when the process is allowed
//! them, and a clear account when it is not.
//!
//! [`request_realtime`] asks for two things and never fails, panics or aborts: it returns an
//! [`RtReport`] whose `Display` is one line per item saying what was granted, or what was refused
//! and how to allow it. The station logs the report and runs either way (at normal priority, the
//! loop works; its lateness report then shows what the scheduler cost).
//!
//! 1. **`SCHED_FIFO`** at a given priority for the *calling* thread (call it from the control
//!    thread): a runnable FIFO thread preempts every normal thread. The kernel refuses (`EPERM`)
//!    without `CAP_SYS_NICE` unless `RLIMIT_RTPRIO` allows the priority; with the capability it
//!    can still refuse inside a cgroup that has no real-time budget (RT group scheduling).
//! 2. **`mlockall(MCL_CURRENT | MCL_FUTURE)`** for the whole process, so that no page the loop
//!    touches is ever paged out or faulted in late. Without `CAP_IPC_LOCK` the kernel caps locked
//!    memory at `RLIMIT_MEMLOCK`, and with `MCL_FUTURE` every allocation past that cap would fail
//!    later, aborting the process in the middle of a procedure. So when the limit is finite and
//!    the capability is missing, the lock is *not attempted*: it is reported as refused up front.
//!
//! Threads created by a `SCHED_FIFO` thread inherit its policy: spawn the slow consumers (the
//! telemetry writer, the logger) before the control thread calls [`request_realtime`].
//!
//! Only Linux is supported; elsewhere both items report "not supported". The calls go through
//! safe APIs (`thread-priority` for the policy, `nix` for `mlockall` and `getrlimit`).

/// A `SCHED_FIFO` priority, 1 (lowest) to 99 (highest).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct RtPriority(u8);

/// A priority outside 1..=99.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RtPriorityError {
    /// The priority asked for.
    pub requested: u8,
}

impl core::fmt::Display for RtPriorityError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "SCHED_FIFO priority {} is outside 1..=99",
            self.requested
        )
    }
}

impl core::error::Error for RtPriorityError {}

impl RtPriority {
    /// The lowest FIFO priority.
    pub const MIN: Self = Self(1);
    /// The highest FIFO priority (above the kernel's own threaded interrupts at 50: use with care).
    pub const MAX: Self = Self(99);

    /// A priority in 1..=99.
    ///
    /// ```
    /// use endoctl_host::runtime::rt::RtPriority;
    /// assert_eq!(RtPriority::new(80).map(|p| p.get()), Ok(80));
    /// assert!(RtPriority::new(0).is_err());
    /// ```
    pub const fn new(priority: u8) -> Result<Self, RtPriorityError> {
        if priority >= 1 && priority <= 99 {
            Ok(Self(priority))
        } else {
            Err(RtPriorityError {
                requested: priority,
            })
        }
    }

    /// The priority number.
    pub const fn get(self) -> u8 {
        self.0
    }
}

/// A resource limit as the kernel reports it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Limit {
    /// `RLIM_INFINITY`.
    Unlimited,
    /// A finite soft limit (`RLIMIT_RTPRIO`: a priority; `RLIMIT_MEMLOCK`: bytes).
    Value(u64),
    /// It could not be read.
    Unknown,
}

/// Why an item was refused, with what the kernel said and the limits that decide it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Refusal {
    /// The error number returned (`EPERM` = 1, `ENOMEM` = 12, …); 0 when refused before trying.
    pub errno: i32,
    /// The relevant soft limit: `RLIMIT_RTPRIO` for scheduling, `RLIMIT_MEMLOCK` for memory.
    pub soft_limit: Limit,
    /// Whether the relevant capability (`CAP_SYS_NICE` / `CAP_IPC_LOCK`) is in the effective set;
    /// `None` if it could not be read.
    pub capability: Option<bool>,
}

/// The outcome of one item.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// In force.
    Granted,
    /// Refused (or, for memory locking, not attempted because it would be unsafe).
    Refused(Refusal),
    /// This operating system is not supported (Linux only).
    NotSupported,
}

impl Outcome {
    /// In force.
    pub fn is_granted(&self) -> bool {
        matches!(self, Self::Granted)
    }
}

/// What [`request_realtime`] obtained: one [`Outcome`] per item.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RtReport {
    /// The FIFO priority asked for.
    pub priority: RtPriority,
    /// `SCHED_FIFO` for the calling thread.
    pub scheduling: Outcome,
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)` for the process.
    pub memory_lock: Outcome,
}

impl RtReport {
    /// Both items are in force.
    pub fn all_granted(&self) -> bool {
        self.scheduling.is_granted() && self.memory_lock.is_granted()
    }

    /// Logs the report through `tracing`, one event per item: `info` for a grant, `warn` for a
    /// refusal or an unsupported OS (the station runs on either way).
    pub fn log(&self) {
        let text = self.to_string();
        let outcomes = [self.scheduling, self.memory_lock];
        for (line, outcome) in text.lines().zip(outcomes) {
            if outcome.is_granted() {
                tracing::info!(target: "endoctl_host::rt", "{line}");
            } else {
                tracing::warn!(target: "endoctl_host::rt", "{line}");
            }
        }
    }
}

/// Asks for `SCHED_FIFO` at `priority` for the calling thread, then for locked memory, and
/// reports on both. Never fails; see the module docs.
///
/// ```no_run
/// use endoctl_host::runtime::rt::{request_realtime, RtPriority};
/// let report = request_realtime(RtPriority::new(80)?);
/// println!("{report}");
/// # Ok::<(), endoctl_host::runtime::rt::RtPriorityError>(())
/// ```
pub fn request_realtime(priority: RtPriority) -> RtReport {
    RtReport {
        priority,
        scheduling: request_fifo(priority),
        memory_lock: request_memory_lock(),
    }
}

/// `SCHED_FIFO` at `priority` for the calling thread.
pub fn request_fifo(priority: RtPriority) -> Outcome {
    imp::request_fifo(priority)
}

/// `mlockall(MCL_CURRENT | MCL_FUTURE)`, unless the memlock limit makes it unsafe (module docs).
pub fn request_memory_lock() -> Outcome {
    imp::request_memory_lock()
}

#[cfg(target_os = "linux")]
mod imp {
    use super::{Limit, Outcome, Refusal, RtPriority};
    use nix::sys::resource::{Resource, getrlimit};

    /// Capability bit numbers (linux/capability.h).
    const CAP_IPC_LOCK: u32 = 14;
    const CAP_SYS_NICE: u32 = 23;

    fn soft_limit(resource: Resource) -> Limit {
        match getrlimit(resource) {
            Ok((soft, _hard)) if soft == nix::sys::resource::RLIM_INFINITY => Limit::Unlimited,
            Ok((soft, _hard)) => Limit::Value(soft),
            Err(_) => Limit::Unknown,
        }
    }

    /// Whether capability `bit` is in this process's effective set (from `/proc/self/status`).
    fn has_capability(bit: u32) -> Option<bool> {
        let status = std::fs::read_to_string("/proc/self/status").ok()?;
        let hex = status
            .lines()
            .find_map(|line| line.strip_prefix("CapEff:"))?
            .trim();
        let set = u64::from_str_radix(hex, 16).ok()?;
        Some(set >> bit & 1 == 1)
    }

    pub(super) fn request_fifo(priority: RtPriority) -> Outcome {
        use thread_priority::{
            Error, RealtimeThreadSchedulePolicy, ThreadPriority, ThreadPriorityValue,
            ThreadSchedulePolicy, set_thread_priority_and_policy, thread_native_id,
        };
        let refused = |errno: i32| {
            Outcome::Refused(Refusal {
                errno,
                soft_limit: soft_limit(Resource::RLIMIT_RTPRIO),
                capability: has_capability(CAP_SYS_NICE),
            })
        };
        let Ok(value) = ThreadPriorityValue::try_from(priority.get()) else {
            return refused(nix::errno::Errno::EINVAL as i32);
        };
        match set_thread_priority_and_policy(
            thread_native_id(),
            ThreadPriority::Crossplatform(value),
            ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
        ) {
            Ok(()) => Outcome::Granted,
            Err(Error::OS(errno)) => refused(errno),
            Err(_) => refused(nix::errno::Errno::EINVAL as i32),
        }
    }

    pub(super) fn request_memory_lock() -> Outcome {
        use nix::sys::mman::{MlockAllFlags, mlockall};
        let limit = soft_limit(Resource::RLIMIT_MEMLOCK);
        let capability = has_capability(CAP_IPC_LOCK);
        if limit != Limit::Unlimited && capability != Some(true) {
            return Outcome::Refused(Refusal {
                errno: 0,
                soft_limit: limit,
                capability,
            });
        }
        match mlockall(MlockAllFlags::MCL_CURRENT | MlockAllFlags::MCL_FUTURE) {
            Ok(()) => Outcome::Granted,
            Err(errno) => Outcome::Refused(Refusal {
                errno: errno as i32,
                soft_limit: limit,
                capability,
            }),
        }
    }

    pub(super) fn errno_name(errno: i32) -> nix::errno::Errno {
        nix::errno::Errno::from_raw(errno)
    }
}

#[cfg(not(target_os = "linux"))]
mod imp {
    use super::{Outcome, RtPriority};

    pub(super) fn request_fifo(_priority: RtPriority) -> Outcome {
        Outcome::NotSupported
    }

    pub(super) fn request_memory_lock() -> Outcome {
        Outcome::NotSupported
    }

    pub(super) fn errno_name(errno: i32) -> String {
        format!("errno {errno}")
    }
}

impl core::fmt::Display for Limit {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Unlimited => write!(f, "unlimited"),
            Self::Value(v) => write!(f, "{v}"),
            Self::Unknown => write!(f, "unreadable"),
        }
    }
}

/// `EPERM`, the same number on every Linux architecture.
const EPERM: i32 = 1;

fn capability_text(capability: Option<bool>) -> &'static str {
    match capability {
        Some(true) => "present",
        Some(false) => "absent",
        None => "unknown",
    }
}

impl core::fmt::Display for RtReport {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let p = self.priority.get();
        match self.scheduling {
            Outcome::Granted => {
                writeln!(f, "real-time scheduling: SCHED_FIFO priority {p} granted")?
            }
            Outcome::NotSupported => writeln!(
                f,
                "real-time scheduling: not supported on this OS (Linux only); the loop runs at normal priority"
            )?,
            Outcome::Refused(r) if r.capability == Some(true) && r.errno == EPERM => writeln!(
                f,
                "real-time scheduling refused: SCHED_FIFO priority {p} failed with {} although CAP_SYS_NICE is present (RLIMIT_RTPRIO {}), so this cgroup has no real-time budget: give it one (cpu.rt_runtime_us) or run outside it; the loop runs at normal priority",
                imp::errno_name(r.errno),
                r.soft_limit
            )?,
            Outcome::Refused(r) => writeln!(
                f,
                "real-time scheduling refused: SCHED_FIFO priority {p} failed with {} (RLIMIT_RTPRIO {}, CAP_SYS_NICE {}); allow it with `setcap cap_sys_nice+ep` on the binary, an `rtprio {p}` entry in limits.conf (or `ulimit -r {p}`), or run as root; the loop runs at normal priority",
                imp::errno_name(r.errno),
                r.soft_limit,
                capability_text(r.capability)
            )?,
        }
        match self.memory_lock {
            Outcome::Granted => write!(
                f,
                "memory locking: mlockall(MCL_CURRENT | MCL_FUTURE) granted"
            ),
            Outcome::NotSupported => write!(
                f,
                "memory locking: not supported on this OS (Linux only); pages may be swapped out"
            ),
            Outcome::Refused(r) => {
                let limit = match r.soft_limit {
                    Limit::Value(bytes) => format!("{} KiB", bytes / 1024),
                    other => other.to_string(),
                };
                if r.errno == 0 {
                    write!(
                        f,
                        "memory locking not attempted: RLIMIT_MEMLOCK is {limit} and CAP_IPC_LOCK is {}, so locking future memory would make allocations past the limit fail; allow it with `ulimit -l unlimited` (or `memlock unlimited` in limits.conf), `setcap cap_ipc_lock+ep` on the binary, or run as root; pages may be swapped out",
                        capability_text(r.capability)
                    )
                } else {
                    write!(
                        f,
                        "memory locking refused: mlockall(MCL_CURRENT | MCL_FUTURE) failed with {} (RLIMIT_MEMLOCK {limit}, CAP_IPC_LOCK {}); allow it with `ulimit -l unlimited` (or `memlock unlimited` in limits.conf), `setcap cap_ipc_lock+ep` on the binary, or run as root; pages may be swapped out",
                        imp::errno_name(r.errno),
                        capability_text(r.capability)
                    )
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn priorities_outside_the_fifo_range_are_refused() {
        assert_eq!(RtPriority::new(0), Err(RtPriorityError { requested: 0 }));
        assert_eq!(
            RtPriority::new(100),
            Err(RtPriorityError { requested: 100 })
        );
        assert_eq!(RtPriority::new(1), Ok(RtPriority::MIN));
        assert_eq!(RtPriority::new(99), Ok(RtPriority::MAX));
        assert!(
            RtPriorityError { requested: 100 }
                .to_string()
                .contains("100")
        );
    }

    #[test]
    fn the_request_returns_a_report_either_way() {
        // Whatever this process is allowed, the call returns and the report reads as two lines.
        // Run on a thread of its own at the lowest priority so that a grant ends with it; undo
        // a granted lock so that the other tests run as before.
        let report = std::thread::spawn(|| request_realtime(RtPriority::MIN))
            .join()
            .unwrap();
        #[cfg(target_os = "linux")]
        if report.memory_lock.is_granted() {
            nix::sys::mman::munlockall().unwrap();
        }
        let text = report.to_string();
        assert_eq!(text.lines().count(), 2, "{text}");
        assert!(
            text.lines()
                .next()
                .unwrap()
                .starts_with("real-time scheduling")
        );
        assert!(text.lines().nth(1).unwrap().starts_with("memory locking"));
        assert_eq!(
            report.all_granted(),
            report.scheduling.is_granted() && report.memory_lock.is_granted()
        );
        #[cfg(not(target_os = "linux"))]
        assert_eq!(report.scheduling, Outcome::NotSupported);
    }

    #[test]
    fn refusals_say_what_and_how_to_allow_it() {
        let report = RtReport {
            priority: RtPriority::new(80).unwrap(),
            scheduling: Outcome::Refused(Refusal {
                errno: 1,
                soft_limit: Limit::Value(0),
                capability: Some(false),
            }),
            memory_lock: Outcome::Refused(Refusal {
                errno: 0,
                soft_limit: Limit::Value(8 * 1024 * 1024),
                capability: Some(false),
            }),
        };
        let text = report.to_string();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 2);
        assert!(lines[0].contains("priority 80"));
        assert!(lines[0].contains("RLIMIT_RTPRIO 0"));
        assert!(lines[0].contains("cap_sys_nice"));
        assert!(lines[0].contains("rtprio 80"));
        assert!(lines[1].contains("8192 KiB"));
        assert!(lines[1].contains("ulimit -l"));
        assert!(lines[1].contains("cap_ipc_lock"));
        assert!(!report.all_granted());

        let budget = RtReport {
            scheduling: Outcome::Refused(Refusal {
                errno: 1,
                soft_limit: Limit::Unlimited,
                capability: Some(true),
            }),
            memory_lock: Outcome::Refused(Refusal {
                errno: 12,
                soft_limit: Limit::Unlimited,
                capability: Some(true),
            }),
            ..report
        };
        let text = budget.to_string();
        assert!(text.contains("cpu.rt_runtime_us"), "{text}");
        assert!(
            text.contains("mlockall(MCL_CURRENT | MCL_FUTURE) failed"),
            "{text}"
        );

        let granted = RtReport {
            scheduling: Outcome::Granted,
            memory_lock: Outcome::Granted,
            ..report
        };
        assert!(granted.all_granted());
        granted.log();
        report.log();
        assert!(granted.to_string().contains("priority 80 granted"));
    }
}
