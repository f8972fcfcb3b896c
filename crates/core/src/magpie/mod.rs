//! The MAGPIE gripper's geometry and force calibration: how an aperture becomes servo
//! positions and how a force becomes a load register value. Pure functions of the
//! calibration constants, shared by the simulator and the real driver.

pub mod force_curve;
pub mod linkage;

pub use force_curve::ForceCurve;
pub use linkage::Linkage;
