//! The bounded queues from the control thread to the slow consumers (telemetry, logging, the
//! monitor page): the control thread pushes and never waits; when a queue is full the new item is
//! dropped and counted.
//!
//! Underneath is `rtrb`, a wait-free single-producer single-consumer ring: the buffer is
//! allocated once by [`bounded`]; a push is two atomic loads, a write into a preallocated slot and
//! one atomic store, with no lock, no system call and no allocation (proved by
//! `tests/runtime_no_alloc.rs`). `std::sync::mpsc::sync_channel` was the alternative: its bounded
//! flavour is also a preallocated array, but a send that finds the receiver parked takes a mutex
//! and makes a futex system call to wake it, which the control thread should not do. The price of
//! the ring is that the consumer polls ([`Receiver::drain`] from a thread that sleeps between
//! drains) instead of blocking.
//!
//! The policy when full is *drop the newest*: the item being pushed is handed back to the caller
//! inside [`Dropped`] (so that, if it owns heap memory, the caller decides where it is freed)
//! and [`Sender::dropped`] / [`Receiver::dropped`] count it. The consumer reads the counter too,
//! so a telemetry writer can record the gap.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

/// Why a queue could not be built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QueueError {
    /// A capacity of 0 items was asked for.
    ZeroCapacity,
}

impl core::fmt::Display for QueueError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::ZeroCapacity => write!(f, "a queue needs a capacity of at least 1 item, not 0"),
        }
    }
}

impl core::error::Error for QueueError {}

/// An item the queue had no room for, handed back to the pusher; it was counted as dropped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Dropped<T>(pub T);

/// The control thread's end: [`try_push`](Self::try_push) never blocks and never allocates.
#[derive(Debug)]
pub struct Sender<T> {
    ring: rtrb::Producer<T>,
    dropped: Arc<AtomicU64>,
}

/// The slow consumer's end: pops or drains what the control thread pushed, in order.
#[derive(Debug)]
pub struct Receiver<T> {
    ring: rtrb::Consumer<T>,
    dropped: Arc<AtomicU64>,
}

/// A queue holding up to `capacity` items, its buffer allocated here and never again.
///
/// ```
/// use endoctl_host::runtime::queue::{bounded, Dropped};
/// let (mut tx, mut rx) = bounded::<u32>(2)?;
/// assert_eq!(tx.try_push(1), Ok(()));
/// assert_eq!(tx.try_push(2), Ok(()));
/// assert_eq!(tx.try_push(3), Err(Dropped(3)));
/// assert_eq!(rx.dropped(), 1);
/// assert_eq!(rx.pop(), Some(1));
/// # Ok::<(), endoctl_host::runtime::queue::QueueError>(())
/// ```
pub fn bounded<T>(capacity: usize) -> Result<(Sender<T>, Receiver<T>), QueueError> {
    if capacity == 0 {
        return Err(QueueError::ZeroCapacity);
    }
    let (producer, consumer) = rtrb::RingBuffer::new(capacity);
    let dropped = Arc::new(AtomicU64::new(0));
    Ok((
        Sender {
            ring: producer,
            dropped: Arc::clone(&dropped),
        },
        Receiver {
            ring: consumer,
            dropped,
        },
    ))
}

impl<T> Sender<T> {
    /// Queues `item`, or, when the queue is full, counts it as dropped and hands it back.
    /// Wait-free: returns after a bounded number of steps whatever the consumer does.
    pub fn try_push(&mut self, item: T) -> Result<(), Dropped<T>> {
        match self.ring.push(item) {
            Ok(()) => Ok(()),
            Err(rtrb::PushError::Full(item)) => {
                self.dropped.fetch_add(1, Ordering::Relaxed);
                Err(Dropped(item))
            }
        }
    }

    /// Items dropped so far because the queue was full.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// Free slots right now.
    pub fn free(&self) -> usize {
        self.ring.slots()
    }

    /// The queue's capacity (items).
    pub fn capacity(&self) -> usize {
        self.ring.buffer().capacity()
    }

    /// The receiver has been dropped: nothing pushed from now on will be read.
    pub fn is_abandoned(&self) -> bool {
        self.ring.is_abandoned()
    }
}

impl<T> Receiver<T> {
    /// The oldest queued item, if any.
    pub fn pop(&mut self) -> Option<T> {
        self.ring.pop().ok()
    }

    /// Hands every item queued right now to `each`, oldest first, and returns how many there
    /// were. Items pushed while draining are left for the next call, so a drain always ends.
    pub fn drain(&mut self, mut each: impl FnMut(T)) -> usize {
        let queued = self.ring.slots();
        let mut taken = 0;
        while taken < queued {
            match self.ring.pop() {
                Ok(item) => each(item),
                Err(rtrb::PopError::Empty) => break,
            }
            taken += 1;
        }
        taken
    }

    /// Items queued right now.
    pub fn len(&self) -> usize {
        self.ring.slots()
    }

    /// Nothing is queued right now.
    pub fn is_empty(&self) -> bool {
        self.ring.is_empty()
    }

    /// Items the sender dropped so far because the queue was full.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// The sender has been dropped (the control loop ended): once drained, nothing more comes.
    pub fn is_abandoned(&self) -> bool {
        self.ring.is_abandoned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_capacity_is_refused() {
        assert_eq!(bounded::<u8>(0).err(), Some(QueueError::ZeroCapacity));
        assert!(QueueError::ZeroCapacity.to_string().contains("at least 1"));
    }

    #[test]
    fn a_full_queue_drops_counts_and_returns() {
        let (mut tx, mut rx) = bounded::<u64>(4).unwrap();
        assert_eq!(tx.capacity(), 4);
        for i in 0..4 {
            assert_eq!(tx.try_push(i), Ok(()));
        }
        assert_eq!(tx.free(), 0);
        // Nobody drains: every further push must return at once, rejected.
        for i in 0..100_000_u64 {
            assert_eq!(tx.try_push(100 + i), Err(Dropped(100 + i)));
        }
        assert_eq!(tx.dropped(), 100_000);
        assert_eq!(rx.dropped(), 100_000);
        assert_eq!(rx.len(), 4);
        let mut got = Vec::new();
        assert_eq!(rx.drain(|v| got.push(v)), 4);
        assert_eq!(got, [0, 1, 2, 3]);
        assert!(rx.is_empty());
        assert_eq!(rx.pop(), None);
        // Room again.
        assert_eq!(tx.try_push(7), Ok(()));
        assert_eq!(rx.pop(), Some(7));
    }

    #[test]
    fn order_is_kept_across_threads_and_nothing_is_lost_uncounted() {
        const N: u64 = 200_000;
        let (mut tx, mut rx) = bounded::<u64>(64).unwrap();
        let producer = std::thread::spawn(move || {
            let mut queued = 0_u64;
            for i in 0..N {
                if tx.try_push(i).is_ok() {
                    queued += 1;
                }
            }
            (queued, tx.dropped())
        });
        let mut received = Vec::new();
        loop {
            let done = rx.is_abandoned();
            rx.drain(|v| received.push(v));
            if done && rx.is_empty() {
                break;
            }
            std::thread::yield_now();
        }
        let (queued, dropped) = producer.join().unwrap();
        assert_eq!(received.len() as u64, queued);
        assert_eq!(queued + dropped, N);
        assert_eq!(rx.dropped(), dropped);
        assert!(received.windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn abandonment_is_visible_from_both_ends() {
        let (tx, rx) = bounded::<u8>(1).unwrap();
        assert!(!tx.is_abandoned());
        drop(rx);
        assert!(tx.is_abandoned());
        let (mut tx, rx) = bounded::<u8>(1).unwrap();
        assert_eq!(tx.try_push(1), Ok(()));
        drop(tx);
        assert!(rx.is_abandoned());
        assert_eq!(rx.len(), 1);
    }
}
