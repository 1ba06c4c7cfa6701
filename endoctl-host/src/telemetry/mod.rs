//! Everything slow that follows the control loop: the [`Hub`] thread drains the station's status
//! queue, keeps the run's [`RunSummary`], logs state changes, and hands every status on to its
//! subscribers (the twin's dentist; the monitor page next) through their own bounded queues.
//! Nothing here can make the control thread wait.

mod hub;
mod summary;

pub use hub::Hub;
pub use summary::{FileRecord, MAX_HOLD_EPISODES, RunSummary, TransitionRecord};
