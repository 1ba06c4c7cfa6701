//! The surgical workflow of Fig. 12 (docs/system.md §7), layer 3: a pure, tick-driven state
//! machine. This module owns the states, events and reasons, the validated workflow
//! configuration (the paper's numbers, the S2/S3 limits, the working length), the per-tick
//! decision and the audit ring of every state change. It uses layer 1 (`num`, `time`) and the
//! [`Wrench`](crate::ft::Wrench) type; it computes nothing from sensors itself (the caller passes
//! an [`Observation`]) and commands no motion.
//!
//! [`Workflow::step`] takes the tick's time, an [`Observation`] computed by the caller (depth,
//! axial force and torque, lateral force, tracking error, patient speed, validity flags) and at
//! most one [`Event`], and returns an [`Output`]: the state, the control [`Mode`], the desired
//! wrench on the file, the [`Handpiece`] command, whether motion is allowed, an ignored-event
//! diagnostic (F13) and the latched fault. It never fails, never allocates and does O(1) work.
//!
//! # Sign convention
//! Every wrench is the wrench on the file in {F} ([`Wrench`](crate::ft::Wrench)), z along the
//! file toward the tip. Pushing the file into the canal reads f_z < 0, so Insertion and Cleaning
//! & Shaping command **desired f_z = −F** (−0.4 N; −0.4/−0.6/−0.8/−1.0 N) and Disengage commands
//! **desired f_z = +0.8 N** (withdrawal). Reverse commands a zero wrench (the reversed rotation
//! releases the file; the admittance lets it back out). Insertion ends when the measured push
//! reaches the insertion force: f_z ≤ −0.4 N. The drilling torque's sign follows the rotation
//! direction (the paper's −8 mN·m is forward cutting), so both the 8 N·mm reverse threshold and
//! the 12 N·mm S2 limit apply to |τ_z|.
//!
//! # Tick order
//! 1. The event, per (state, event) below.
//! 2. Observation faults, in every state but Halted: a non-finite value → Halt (F2); the wrench
//!    flagged invalid → Halt (F6). During the automated procedure only (Insertion, Cleaning &
//!    Shaping, Reverse, Disengage): lateral force > 3.9 N or |τ_z| > 12 N·mm → Halt in the same
//!    tick (S2 instant tier, F7); lateral force > 3.0 N or |τ_z| > 10 N·mm for 50 observations in
//!    a row (100 ms at 500 Hz) → Halt (S2 sustained tier, F7; the count restarts on one
//!    observation below the tier and is zero outside the automated states); no valid PTM pose → Troubleshooting (F4); patient speed > 2.5 mm/s or
//!    tracking error > 1.5 mm → Halt (S3, F8). In HRC the F/T sensor reads the dentist's hand
//!    and the PTM loop is off, so S2/S3 are not applied there. Limits are exclusive: a value
//!    equal to the limit is allowed. A clock that goes backwards → Halt (F9).
//! 3. The state's own progress: Insertion → Cleaning & Shaping when f_z ≤ −insertion force or
//!    the previous depth is matched (after a file exchange with resume); Cleaning & Shaping steps
//!    its force every 15 s within the torque threshold, |τ_z| > 8 N·mm → Reverse; Reverse → Cleaning
//!    & Shaping after 1 s; Disengage → Idle at depth ≤ 0; depth ≥ working length in Insertion,
//!    Cleaning & Shaping or at the end of Reverse → Disengage (F12).
//!
//! The output describes the state after the tick, so a tick never outputs Insertion or Cleaning
//! & Shaping at or past the working length, nor a rotating file after a halt.
//!
//! # State table (state × event → state; "ign." = ignored with a diagnostic, F13)
//! | state \ event | PtmConnected | Register | Start | FlushRequest | Stop | Reset | FileExchange | PtmFault | Sensor/Robot/Overrun/Following/Workspace |
//! |---|---|---|---|---|---|---|---|---|---|
//! | Idle | Idle (connected) | Idle (registered; ign. without PTM) | Insertion if connected, registered, tracking and wrench valid; else ign. | ign. | Halted | ign. | Idle (PTM, registration cleared) | Idle (PTM cleared) | Halted |
//! | Insertion | ign. | ign. | ign. | Disengage | Halted | ign. | ign. | Troubleshooting | Halted |
//! | CleaningShaping | ign. | ign. | ign. | Disengage | Halted | ign. | ign. | Troubleshooting | Halted |
//! | Reverse | ign. | ign. | ign. | Disengage | Halted | ign. | ign. | Troubleshooting | Halted |
//! | Disengage | ign. | ign. | ign. | ign. | Halted | ign. | ign. | Troubleshooting | Halted |
//! | Troubleshooting | Troubleshooting (connected) | ign. | ign. | ign. | Halted | Idle | ign. | Troubleshooting (PTM cleared) | Halted |
//! | Halted | ign. | ign. | ign. | ign. | ign. | Idle | ign. | ign. | Halted |
//!
//! # Decisions
//! - **Stop** halts from every state (zero velocity, rotation off, absorbing until Reset): the
//!   operator's stop button must stop all motion, including HRC motion. Reset then goes to Idle
//!   (HRC) and never restarts the procedure.
//! - **Reverse retry limit**: [`WorkflowConfig::max_consecutive_reverses`], default 1. Each
//!   entry into Reverse counts; the count resets once |τ_z| has stayed within the threshold in
//!   Cleaning & Shaping for [`WorkflowConfig::reverse_clear_time`] (default 1 s). Torque beyond
//!   the threshold with the count at the limit (i.e. again right after a reverse) →
//!   Troubleshooting (F7 "beyond it again after reversing → HRC"). During Reverse itself only the
//!   S2 limit applies (reversing torque is expected).
//! - **S3** (patient too fast, tracking error too large) halts: docs/system.md §2 "faster patient
//!   motion → the robot halts for manual intervention". Filtering out one-sample glitches is the
//!   caller's (F8).
//! - **PtmFault** goes to Troubleshooting (HRC), as §7 says for a loose string or the stroke
//!   limit; every other fault event halts.
//! - Insertion runs **without rotation** (the paper rotates only in Cleaning & Shaping and
//!   reverses in Reverse/Disengage); the force step survives a Reverse; entering Idle clears the
//!   registration (p_d is registered each time Idle is left), so every Start needs a Register.
//! - Insertion ends at whichever comes first, the insertion force or the previous depth.
//! - A halt or troubleshooting reason is latched in [`Output::fault`] until Reset.
//!
//! # Audit ring
//! Every state change goes through one private function (smoltcp's `set_state`) that writes a
//! [`Transition`] (time, from, to, [`Reason`]) into a fixed ring of capacity `N` (default
//! [`AUDIT_CAPACITY`]; hand-written, with no index that can panic, F15); read it with
//! [`Workflow::audit`], oldest first.

mod config;
mod error;
mod machine;
mod types;

pub use config::{FORCE_STEPS, WorkflowConfig};
pub use error::WorkflowError;
pub use machine::{AUDIT_CAPACITY, Workflow};
pub use types::{
    Direction, EVENTS, Event, Handpiece, Mode, Observation, Output, REASONS, Reason, STATES, State,
    Transition,
};
