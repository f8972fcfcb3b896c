//! Where a driver's time comes from: the wall clock on hardware, the simulation's clock
//! when the bus is emulated in memory.

use std::time::{Duration, Instant};

/// A monotonic clock that can also wait.
pub trait Clock {
    /// Seconds since the clock started.
    fn now_s(&self) -> f64;
    /// Waits `duration_s` seconds.
    fn sleep_s(&mut self, duration_s: f64);
}

/// Real time.
#[derive(Debug, Clone, Copy)]
pub struct WallClock {
    start: Instant,
}

impl WallClock {
    /// A clock starting now.
    pub fn new() -> Self {
        Self {
            start: Instant::now(),
        }
    }
}

impl Default for WallClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for WallClock {
    fn now_s(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    fn sleep_s(&mut self, duration_s: f64) {
        if duration_s > 0.0 && duration_s.is_finite() {
            std::thread::sleep(Duration::from_secs_f64(duration_s.min(3600.0)));
        }
    }
}
