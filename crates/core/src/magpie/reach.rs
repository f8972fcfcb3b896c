//! Whether a calibration's linkage can do what its limits promise: reach every aperture
//! in their range, move it finely enough per servo tick for the controller's steps, and
//! stay within each finger's angle limits (and so on the servo's 0-300 degree dial).

use super::linkage::Linkage;
use super::Calibration;
use crate::error::InputError;

/// The most aperture one servo tick may move anywhere in the range, mm. The controller
/// closes in steps of about 1 mm; the MAGPIE's linkage moves at most 0.46 mm per tick.
pub const MAX_APERTURE_MM_PER_TICK: f64 = 1.0;

/// Checks the linkage against the calibration's aperture limits and angle limits.
pub(super) fn check(cal: &Calibration) -> Result<(), InputError> {
    let range_mm = [cal.limits.min_aperture_mm, cal.limits.max_aperture_mm];
    check_reach(&cal.linkage, range_mm)?;
    check_resolution(&cal.linkage, range_mm)?;
    check_angles(cal, range_mm)
}

/// The crank sweeps the range; the range lies where it sweeps. Which field is named is
/// a judgement: a crank too short for the span, an offset when the range is nowhere in
/// reach, else the aperture limit beyond what the linkage reaches.
fn check_reach(l: &Linkage, [lo, hi]: [f64; 2]) -> Result<(), InputError> {
    let [reach_lo, reach_hi] = l.reach_mm();
    if hi - lo > reach_hi - reach_lo {
        return Err(InputError::new(
            "linkage.crank_mm",
            l.crank_mm,
            format!(
                "a crank of at least {:.2} mm, to sweep apertures {lo}-{hi} mm",
                (hi - lo) / 4.0
            ),
        ));
    }
    if hi < reach_lo || lo > reach_hi {
        let fx = l.finger_x_offset_mm;
        let (from, to) = (hi / 2.0 - l.crank_mm - fx, lo / 2.0 + l.crank_mm - fx);
        return Err(InputError::new(
            "linkage.servo_x_offset_mm",
            l.servo_x_offset_mm,
            format!(
                "a number in [{from:.2}, {to:.2}] mm, for the linkage (crank_mm {}, \
                 finger_x_offset_mm {fx}) to reach apertures {lo}-{hi} mm",
                l.crank_mm
            ),
        ));
    }
    if lo < reach_lo {
        return Err(InputError::new(
            "limits.min_aperture_mm",
            lo,
            format!("at least {reach_lo:.2} mm, the narrowest the linkage closes"),
        ));
    }
    if hi > reach_hi {
        return Err(InputError::new(
            "limits.max_aperture_mm",
            hi,
            format!("at most {reach_hi:.2} mm, the widest the linkage opens"),
        ));
    }
    Ok(())
}

/// The servo's resolution through the linkage, at its coarsest over the range.
fn check_resolution(l: &Linkage, [lo, hi]: [f64; 2]) -> Result<(), InputError> {
    let worst_mm_per_tick = l.worst_aperture_mm_per_tick([lo, hi]).unwrap_or(0.0);
    if worst_mm_per_tick > MAX_APERTURE_MM_PER_TICK {
        return Err(InputError::new(
            "linkage.crank_mm",
            l.crank_mm,
            format!(
                "a linkage that moves the aperture at most {MAX_APERTURE_MM_PER_TICK} mm per \
                 servo tick over apertures {lo}-{hi} mm; this one moves up to {:.2} mm (a \
                 crank of at most about {:.0} mm)",
                worst_mm_per_tick,
                l.crank_mm * MAX_APERTURE_MM_PER_TICK / worst_mm_per_tick
            ),
        ));
    }
    Ok(())
}

/// Each finger's servo angles over the range lie on the dial and within its limits.
fn check_angles(cal: &Calibration, [lo, hi]: [f64; 2]) -> Result<(), InputError> {
    let l = &cal.linkage;
    for (n, (finger, [lim_lo, lim_hi])) in l
        .fingers
        .iter()
        .zip(cal.finger_angle_limits_deg)
        .enumerate()
    {
        let angle = |a: f64| {
            l.crank_deg_for_half_aperture_mm(a / 2.0)
                .map_or(f64::NAN, |theta| finger.zero_deg + finger.sign * theta)
        };
        let (at_lo, at_hi) = (angle(lo), angle(hi));
        let (need_lo, need_hi) = (at_lo.min(at_hi), at_lo.max(at_hi));
        let need = format!(
            "[{need_lo:.1}, {need_hi:.1}] degrees, the servo angles of finger {} for \
             apertures {lo}-{hi} mm",
            n + 1
        );
        if !(need_lo >= 0.0 && need_hi <= 300.0) {
            return Err(InputError::new(
                "linkage.fingers.zero_deg",
                finger.zero_deg,
                format!(
                    "an angle that keeps the servo on its 0-300 degree dial; this one gives {need}"
                ),
            ));
        }
        if !(lim_lo <= need_lo && need_hi <= lim_hi) {
            let short = if lim_lo > need_lo { lim_lo } else { lim_hi };
            return Err(InputError::new(
                "finger_angle_limits_deg",
                short,
                format!("limits that include {need}"),
            ));
        }
    }
    Ok(())
}
