//! The MAGPIE gripper: its geometry and force calibration (pure functions shared by the
//! simulator and the driver), the real driver over a Dynamixel bus, and a virtual bus
//! that puts the simulated MAGPIE behind the real byte protocol.

mod arrays;
pub mod calibration;
pub mod clock;
pub mod driver;
pub mod force_curve;
pub mod linkage;
mod reach;
pub mod registers;
pub mod virtual_bus;

pub use calibration::{Calibration, SafeAction};
pub use clock::{Clock, WallClock};
pub use driver::Magpie;
pub use force_curve::{ForceCurve, SWITCH_TOLERANCE_N};
pub use linkage::Linkage;
pub use reach::MAX_APERTURE_MM_PER_TICK;
pub use registers::RegisterRanges;
