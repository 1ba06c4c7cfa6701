//! The operator's commands on their way to the control thread: any number of senders (the
//! terminal, the twin's dentist, the monitor page), one receiver polled once per tick.
//!
//! The controller takes at most one event per tick, so commands queue (bounded, [`CAPACITY`])
//! and go one per tick in order. **Stop never queues**: it sets a flag the control thread reads
//! first every tick, so a Stop is never dropped by a full queue, never waits behind other
//! commands, and reaches the controller on the next tick. Sending never blocks.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};

use super::Command;

/// Commands that can wait in the queue.
pub const CAPACITY: usize = 32;

/// Why a command was not queued.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SendError {
    /// The queue holds [`CAPACITY`] commands; send again.
    Full(Command),
    /// The station has stopped.
    Closed(Command),
}

impl core::fmt::Display for SendError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Full(c) => write!(f, "command {c} not queued: {CAPACITY} commands waiting"),
            Self::Closed(c) => write!(f, "command {c} not sent: the station has stopped"),
        }
    }
}

impl std::error::Error for SendError {}

#[derive(Debug, Default)]
struct Shared {
    stop: AtomicBool,
    sent: AtomicU64,
}

/// A sender of operator commands; clone it for every source.
#[derive(Clone, Debug)]
pub struct CommandSender {
    queue: SyncSender<Command>,
    shared: Arc<Shared>,
}

impl CommandSender {
    /// Sends a command without blocking (Stop always succeeds while the station runs).
    pub fn send(&self, command: Command) -> Result<(), SendError> {
        if command == Command::Stop {
            self.shared.stop.store(true, Ordering::Release);
            self.shared.sent.fetch_add(1, Ordering::Relaxed);
            return Ok(());
        }
        match self.queue.try_send(command) {
            Ok(()) => {
                self.shared.sent.fetch_add(1, Ordering::Relaxed);
                Ok(())
            }
            Err(TrySendError::Full(c)) => Err(SendError::Full(c)),
            Err(TrySendError::Disconnected(c)) => Err(SendError::Closed(c)),
        }
    }
}

/// The control thread's end.
#[derive(Debug)]
pub struct CommandChannel {
    queue: Receiver<Command>,
    shared: Arc<Shared>,
}

impl CommandChannel {
    /// A new channel and its first sender.
    ///
    /// ```
    /// use endoctl_host::operator::{Command, CommandChannel};
    /// let (mut rx, tx) = CommandChannel::new();
    /// tx.send(Command::Start).unwrap();
    /// tx.send(Command::Stop).unwrap();
    /// assert_eq!(rx.next(), Some(Command::Stop)); // Stop goes first
    /// assert_eq!(rx.next(), Some(Command::Start));
    /// assert_eq!(rx.next(), None);
    /// ```
    pub fn new() -> (Self, CommandSender) {
        let (queue, rx) = sync_channel(CAPACITY);
        let shared = Arc::new(Shared::default());
        (
            Self {
                queue: rx,
                shared: Arc::clone(&shared),
            },
            CommandSender { queue, shared },
        )
    }

    /// The command for this tick: a pending Stop first, else the oldest queued command.
    #[allow(clippy::should_implement_trait)] // not an iterator: `None` means "none this tick"
    pub fn next(&mut self) -> Option<Command> {
        if self.shared.stop.swap(false, Ordering::AcqRel) {
            return Some(Command::Stop);
        }
        self.queue.try_recv().ok()
    }

    /// Commands sent so far (all senders).
    pub fn sent(&self) -> u64 {
        self.shared.sent.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_queue_refuses_without_blocking_but_stop_still_goes() {
        let (mut rx, tx) = CommandChannel::new();
        for _ in 0..CAPACITY {
            tx.send(Command::Register).unwrap();
        }
        assert_eq!(
            tx.send(Command::Start),
            Err(SendError::Full(Command::Start))
        );
        tx.send(Command::Stop).unwrap();
        assert_eq!(rx.next(), Some(Command::Stop));
        assert_eq!(rx.next(), Some(Command::Register));
    }

    #[test]
    fn commands_keep_their_order_one_per_call() {
        let (mut rx, tx) = CommandChannel::new();
        let other = tx.clone();
        tx.send(Command::PtmConnected).unwrap();
        other.send(Command::Register).unwrap();
        tx.send(Command::Start).unwrap();
        let got: Vec<_> = std::iter::from_fn(|| rx.next()).collect();
        assert_eq!(
            got,
            [Command::PtmConnected, Command::Register, Command::Start]
        );
        assert_eq!(rx.sent(), 3);
    }

    #[test]
    fn a_dropped_station_refuses() {
        let (rx, tx) = CommandChannel::new();
        drop(rx);
        assert_eq!(
            tx.send(Command::Start),
            Err(SendError::Closed(Command::Start))
        );
    }
}
