//! How the LLM client waits between attempts: tokio's timer, or, in tests, a sleeper
//! that records the waits the client asked for (so a test checks that `Retry-After` was
//! honoured from the requested delay, not from the wall clock).

use std::fmt::Debug;
use std::future::Future;
use std::pin::Pin;
use std::time::Duration;

/// What [`Sleeper::sleep`] returns: the wait, to be awaited.
pub type SleepFuture = Pin<Box<dyn Future<Output = ()> + Send>>;

/// Waits between retries.
///
/// ```
/// use std::time::Duration;
/// use deligrasp_planner::{Sleeper, TokioSleeper};
/// deligrasp_planner::block_on(TokioSleeper.sleep(Duration::from_millis(1))).unwrap();
/// ```
pub trait Sleeper: Debug + Send + Sync {
    /// Waits `duration`.
    fn sleep(&self, duration: Duration) -> SleepFuture;
}

/// tokio's timer: what a client waits with unless told otherwise.
#[derive(Debug, Clone, Copy, Default)]
pub struct TokioSleeper;

impl Sleeper for TokioSleeper {
    fn sleep(&self, duration: Duration) -> SleepFuture {
        // The timer is made when first polled, inside the runtime.
        Box::pin(async move { tokio::time::sleep(duration).await })
    }
}
