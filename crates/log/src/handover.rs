//! The recorder's hand-over from the control loop to the writer thread: a channel that
//! holds at most `capacity` items but allocates only for the items it holds.
//!
//! Why not `std::sync::mpsc::sync_channel`: its bounded flavour allocates and stamps every
//! slot when it is made, which for a few thousand log items (a few hundred bytes each) is
//! megabytes of fresh pages, touched before the first message: more CPU than a simulated
//! grasp's whole log. The unbounded flavour allocates in small blocks as it fills; a count
//! of the items in flight keeps the bound.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError, TrySendError};
use std::sync::Arc;
use std::time::Duration;

/// A channel of at most `capacity` items in flight (at least one).
pub(crate) fn channel<T>(capacity: usize) -> (Sender<T>, Receiver<T>) {
    let (tx, rx) = mpsc::channel();
    let queued = Arc::new(AtomicUsize::new(0));
    let capacity = capacity.max(1);
    (
        Sender {
            tx,
            queued: Arc::clone(&queued),
            capacity,
        },
        Receiver { rx, queued },
    )
}

/// The sending side.
pub(crate) struct Sender<T> {
    tx: mpsc::Sender<T>,
    queued: Arc<AtomicUsize>,
    capacity: usize,
}

impl<T> std::fmt::Debug for Sender<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Sender")
            .field("queued", &self.queued.load(Ordering::Relaxed))
            .field("capacity", &self.capacity)
            .finish()
    }
}

impl<T> Sender<T> {
    /// Hands `item` over whatever the count (a control item the caller then waits on);
    /// `Err` gives it back if the receiver is gone.
    pub(crate) fn send(&self, item: T) -> Result<(), mpsc::SendError<T>> {
        self.queued.fetch_add(1, Ordering::AcqRel);
        self.tx.send(item).inspect_err(|_| {
            self.queued.fetch_sub(1, Ordering::AcqRel);
        })
    }

    /// Hands `item` over if there is room, never waiting.
    pub(crate) fn try_send(&self, item: T) -> Result<(), TrySendError<T>> {
        // Counted before it is sent, so concurrent senders cannot overshoot the bound.
        if self.queued.fetch_add(1, Ordering::AcqRel) >= self.capacity {
            self.queued.fetch_sub(1, Ordering::AcqRel);
            return Err(TrySendError::Full(item));
        }
        self.tx.send(item).map_err(|e| {
            self.queued.fetch_sub(1, Ordering::AcqRel);
            TrySendError::Disconnected(e.0)
        })
    }
}

/// The receiving side.
pub(crate) struct Receiver<T> {
    rx: mpsc::Receiver<T>,
    queued: Arc<AtomicUsize>,
}

impl<T> Receiver<T> {
    /// The next item, waiting at most `timeout`.
    pub(crate) fn recv_timeout(&self, timeout: Duration) -> Result<T, RecvTimeoutError> {
        let item = self.rx.recv_timeout(timeout)?;
        self.queued.fetch_sub(1, Ordering::AcqRel);
        Ok(item)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn it_holds_at_most_its_capacity_and_frees_room_as_items_leave() {
        let (tx, rx) = channel(2);
        assert!(tx.try_send(1).is_ok() && tx.try_send(2).is_ok());
        assert!(matches!(tx.try_send(3), Err(TrySendError::Full(3))));
        assert_eq!(rx.recv_timeout(Duration::ZERO), Ok(1));
        assert!(tx.try_send(4).is_ok());
        assert!(matches!(tx.try_send(5), Err(TrySendError::Full(5))));
        assert_eq!(rx.recv_timeout(Duration::ZERO), Ok(2));
        assert_eq!(rx.recv_timeout(Duration::ZERO), Ok(4));
        assert_eq!(
            rx.recv_timeout(Duration::from_millis(1)),
            Err(RecvTimeoutError::Timeout)
        );
        drop(rx);
        assert!(matches!(tx.try_send(6), Err(TrySendError::Disconnected(6))));
        // A disconnected send leaves no phantom item counted.
        let (tx, rx) = channel::<u8>(1);
        drop(rx);
        assert!(tx.try_send(1).is_err() && tx.try_send(2).is_err());
        assert_eq!(tx.queued.load(Ordering::Relaxed), 0);
    }

    #[test]
    fn a_dropped_sender_disconnects_the_receiver() {
        let (tx, rx) = channel::<u8>(4);
        drop(tx);
        assert_eq!(
            rx.recv_timeout(Duration::from_millis(1)),
            Err(RecvTimeoutError::Disconnected)
        );
    }
}
