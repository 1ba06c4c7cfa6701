//! The station's real-time loop machinery: one control thread at a fixed rate on absolute
//! deadlines, its lateness measured, real-time scheduling and locked memory when allowed, and
//! bounded queues to everything slow.
//!
//! - [`clock`]: [`Clock`], the OS monotonic [`MonotonicClock`] (sleep, then spin the last
//!   stretch) and the test [`FakeClock`].
//! - [`deadline`]: [`Periodic`], deadlines `start + k·period` with a skip-ahead overrun policy,
//!   and [`TickTiming`].
//! - [`lateness`]: [`Lateness`], allocation-free lateness statistics, and [`LatenessReport`].
//! - [`rt`]: [`request_realtime`](rt::request_realtime), `SCHED_FIFO` and `mlockall` with a
//!   report that says how to allow what was refused.
//! - [`queue`]: [`bounded`](queue::bounded), the wait-free queue from the control thread.
//! - [`control_loop`]: [`run_loop`], the runner the station plugs its tick into.
//!
//! The tick path ([`Periodic::wait_next`], [`Lateness::record`], [`queue::Sender::try_push`] and
//! the runner around them) allocates nothing: `tests/runtime_no_alloc.rs` counts. The timing
//! model and the measured figures are in `docs/realtime.md`.

pub mod clock;
pub mod control_loop;
pub mod deadline;
pub mod lateness;
pub mod queue;
pub mod rt;

pub use clock::{Clock, FakeClock, MonotonicClock};
pub use control_loop::{LoopControl, Until, run_loop};
pub use deadline::{Periodic, ScheduleError, TickTiming};
pub use lateness::{Lateness, LatenessReport};
