//! The recorder's hand-over from the control loop to the writer thread: a queue that
//! holds at most `capacity` items, allocates only for the items it holds, and wakes the
//! writer only for a batch.
//!
//! Why not `std::sync::mpsc`: its bounded flavour allocates and stamps every slot when it
//! is made (megabytes of fresh pages for a few thousand log items, touched before the
//! first message), and either flavour wakes a waiting receiver on every send: a futex
//! wake and a context switch per message, more CPU than encoding it. Here the items go
//! into one vector under a lock; the sender wakes the writer only when [`WAKE_BATCH`]
//! items wait or for a control item (a flush, a sync, the end), and the writer takes the
//! whole vector at once. Between batches the writer wakes on its own deadline (the
//! recorder's flush interval), so nothing waits longer than that. A wake is sent only to
//! a writer that is waiting (std's condvar makes a futex call for every notify, waiter
//! or not: while the writer worked through a burst, every message past the batch size
//! paid one, a third of what logging cost the control loop).

use std::collections::VecDeque;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{RecvTimeoutError, SendError, TrySendError};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// Items waiting that make the sender wake the writer: enough that a burst (a simulated
/// grasp logs its whole run at once) costs a handful of wake-ups, few enough that the
/// writer keeps up with a real run well within its flush interval.
pub(crate) const WAKE_BATCH: usize = 256;

/// What both sides share.
struct Queue<T> {
    state: Mutex<State<T>>,
    ready: Condvar,
    /// Items handed over and not yet taken by the receiver's caller.
    queued: AtomicUsize,
}

struct State<T> {
    items: VecDeque<T>,
    /// The sender is gone: once the items are taken, the receiver is disconnected.
    closed: bool,
    /// The receiver is gone: sending fails.
    deaf: bool,
    /// The receiver waits on `ready` and no wake has been sent since.
    waiting: bool,
}

impl<T> State<T> {
    /// Whether to wake the receiver now (at most once per wait).
    fn take_wake(&mut self) -> bool {
        std::mem::take(&mut self.waiting)
    }
}

impl<T> Queue<T> {
    fn lock(&self) -> MutexGuard<'_, State<T>> {
        // A poisoned lock only means the other side panicked holding it; the items and
        // flags inside are still whole (every change is one push or one swap).
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// A queue of at most `capacity` items in flight (at least one).
pub(crate) fn channel<T>(capacity: usize) -> (Sender<T>, Receiver<T>) {
    let queue = Arc::new(Queue {
        state: Mutex::new(State {
            items: VecDeque::new(),
            closed: false,
            deaf: false,
            waiting: false,
        }),
        ready: Condvar::new(),
        queued: AtomicUsize::new(0),
    });
    (
        Sender {
            queue: Arc::clone(&queue),
            capacity: capacity.max(1),
        },
        Receiver {
            queue,
            taken: VecDeque::new(),
        },
    )
}

/// The sending side (one: dropping it ends the queue).
pub(crate) struct Sender<T> {
    queue: Arc<Queue<T>>,
    capacity: usize,
}

impl<T> std::fmt::Debug for Sender<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Sender")
            .field("queued", &self.queue.queued.load(Ordering::Relaxed))
            .field("capacity", &self.capacity)
            .finish()
    }
}

impl<T> Sender<T> {
    /// Hands `item` over whatever the count and wakes the receiver (a control item the
    /// caller then waits on); `Err` gives it back if the receiver is gone.
    pub(crate) fn send(&self, item: T) -> Result<(), SendError<T>> {
        let mut state = self.queue.lock();
        if state.deaf {
            return Err(SendError(item));
        }
        self.queue.queued.fetch_add(1, Ordering::AcqRel);
        state.items.push_back(item);
        let wake = state.take_wake();
        drop(state);
        if wake {
            self.queue.ready.notify_one();
        }
        Ok(())
    }

    /// Hands `item` over if there is room, never waiting; wakes the receiver only when
    /// a batch is waiting.
    pub(crate) fn try_send(&self, item: T) -> Result<(), TrySendError<T>> {
        // Counted before it is queued, so the bound holds against the receiver taking
        // items meanwhile.
        if self.queue.queued.fetch_add(1, Ordering::AcqRel) >= self.capacity {
            self.queue.queued.fetch_sub(1, Ordering::AcqRel);
            return Err(TrySendError::Full(item));
        }
        let mut state = self.queue.lock();
        if state.deaf {
            drop(state);
            self.queue.queued.fetch_sub(1, Ordering::AcqRel);
            return Err(TrySendError::Disconnected(item));
        }
        state.items.push_back(item);
        let wake = state.items.len() >= WAKE_BATCH && state.take_wake();
        drop(state);
        if wake {
            self.queue.ready.notify_one();
        }
        Ok(())
    }
}

impl<T> Drop for Sender<T> {
    fn drop(&mut self) {
        self.queue.lock().closed = true;
        self.queue.ready.notify_one();
    }
}

/// The receiving side.
pub(crate) struct Receiver<T> {
    queue: Arc<Queue<T>>,
    /// The last batch taken, not yet handed to the caller.
    taken: VecDeque<T>,
}

impl<T> Receiver<T> {
    /// The next item, waiting at most `timeout` for one (less if the sender wakes it).
    pub(crate) fn recv_timeout(&mut self, timeout: Duration) -> Result<T, RecvTimeoutError> {
        if self.taken.is_empty() {
            self.take_batch(timeout)?;
        }
        self.next_taken().ok_or(RecvTimeoutError::Timeout)
    }

    /// The next item of the batch already taken, if any: no lock, no wait, no clock.
    pub(crate) fn next_taken(&mut self) -> Option<T> {
        let item = self.taken.pop_front()?;
        self.queue.queued.fetch_sub(1, Ordering::AcqRel);
        Some(item)
    }

    /// Takes every waiting item, waiting at most `timeout` for there to be any.
    fn take_batch(&mut self, timeout: Duration) -> Result<(), RecvTimeoutError> {
        let deadline = Instant::now() + timeout;
        let mut state = self.queue.lock();
        while state.items.is_empty() {
            if state.closed {
                return Err(RecvTimeoutError::Disconnected);
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(RecvTimeoutError::Timeout);
            }
            state.waiting = true;
            state = match self.queue.ready.wait_timeout(state, left) {
                Ok((guard, _)) => guard,
                Err(e) => e.into_inner().0,
            };
            state.waiting = false;
        }
        // `taken` is empty: swapping hands the batch over and keeps both allocations.
        std::mem::swap(&mut self.taken, &mut state.items);
        Ok(())
    }
}

impl<T> Drop for Receiver<T> {
    fn drop(&mut self) {
        self.queue.lock().deaf = true;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn it_holds_at_most_its_capacity_and_frees_room_as_items_leave() {
        let (tx, mut rx) = channel(2);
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
        assert_eq!(tx.queue.queued.load(Ordering::Relaxed), 0);
    }

    #[test]
    fn a_burst_wakes_the_waiting_receiver_once_a_batch_waits() {
        let (tx, mut rx) = channel::<usize>(10 * WAKE_BATCH);
        let got = Arc::new(AtomicUsize::new(0));
        let seen = Arc::clone(&got);
        let receiver = std::thread::spawn(move || {
            // Only a wake-up ends this wait early.
            let first = rx.recv_timeout(Duration::from_secs(60));
            seen.store(1, Ordering::SeqCst);
            (first, rx)
        });
        // Let it start waiting first (items already queued are taken at once).
        std::thread::sleep(Duration::from_millis(100));
        for i in 0..WAKE_BATCH - 1 {
            tx.try_send(i).unwrap();
        }
        std::thread::sleep(Duration::from_millis(100));
        assert_eq!(got.load(Ordering::SeqCst), 0, "woken before a batch waited");
        tx.try_send(WAKE_BATCH - 1).unwrap();
        let (first, mut rx) = receiver.join().unwrap();
        assert_eq!(first, Ok(0));
        // The rest of the batch, in order, without waiting.
        for i in 1..WAKE_BATCH {
            assert_eq!(rx.recv_timeout(Duration::ZERO), Ok(i));
        }
    }

    #[test]
    fn only_a_waiting_receiver_is_sent_a_wake_and_only_once() {
        let (tx, mut rx) = channel::<usize>(10 * WAKE_BATCH);
        // Nobody waits: a burst past the batch size sends no wake at all.
        for i in 0..3 * WAKE_BATCH {
            tx.try_send(i).unwrap();
            assert!(!tx.queue.lock().waiting);
        }
        for i in 0..3 * WAKE_BATCH {
            assert_eq!(rx.recv_timeout(Duration::ZERO), Ok(i));
        }
        let receiver = std::thread::spawn(move || {
            let first = rx.recv_timeout(Duration::from_secs(60));
            (first, rx)
        });
        let started = Instant::now();
        while !tx.queue.lock().waiting {
            assert!(
                started.elapsed() < Duration::from_secs(10),
                "it never waited"
            );
            std::thread::sleep(Duration::from_millis(1));
        }
        for i in 0..2 * WAKE_BATCH {
            tx.try_send(i).unwrap();
        }
        // The wake went with the batch-th item; the flag is down until it waits again.
        assert!(!tx.queue.lock().waiting);
        let (first, _rx) = receiver.join().unwrap();
        assert_eq!(first, Ok(0));
    }

    #[test]
    fn an_item_short_of_a_batch_is_taken_at_the_receivers_deadline() {
        let (tx, mut rx) = channel::<u8>(8);
        tx.try_send(7).unwrap();
        // Queued before the wait: taken at once, not at the deadline.
        let started = Instant::now();
        assert_eq!(rx.recv_timeout(Duration::from_secs(60)), Ok(7));
        assert!(started.elapsed() < Duration::from_secs(5));
        // Queued during the wait, no wake-up: taken when the wait ends.
        let sender = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(20));
            tx.try_send(8).unwrap();
            tx
        });
        assert_eq!(rx.recv_timeout(Duration::from_millis(300)), Ok(8));
        let tx = sender.join().unwrap();
        // A control item wakes it at once.
        let started = Instant::now();
        let sender = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(20));
            tx.send(9).unwrap();
            tx
        });
        assert_eq!(rx.recv_timeout(Duration::from_secs(60)), Ok(9));
        assert!(started.elapsed() < Duration::from_secs(5));
        drop(sender.join().unwrap());
        assert_eq!(
            rx.recv_timeout(Duration::from_secs(60)),
            Err(RecvTimeoutError::Disconnected)
        );
    }

    #[test]
    fn a_dropped_sender_disconnects_the_receiver() {
        let (tx, mut rx) = channel::<u8>(4);
        drop(tx);
        assert_eq!(
            rx.recv_timeout(Duration::from_millis(1)),
            Err(RecvTimeoutError::Disconnected)
        );
    }
}
