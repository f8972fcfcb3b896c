//! What carries the fingers up and down: the simulation's own lift, or an arm outside it
//! whose tool speed is reported to it (`deligrasp sim-bus --arm`).

use crate::gripper::LiftProfile;

/// Below this upward speed a followed tool counts as at rest, m/s (0.1 mm/s).
const AT_REST_M_PER_S: f64 = 1e-4;

/// The most acceleration read off two reports, m/s²: a report late after a gap is not a
/// jolt the object feels.
const MAX_ACCEL_M_PER_S2: f64 = 20.0;

/// The fingers' vertical motion once a lift has begun.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Carrier {
    /// A move along `profile` begun at `started_s`: the simulation's own lift
    /// (`vertical` 1: straight up) or the simulated arm's (`vertical` the share of the
    /// path that is upward, -1 for straight down).
    Lift {
        profile: LiftProfile,
        started_s: f64,
        vertical: f64,
    },
    /// An arm's tool at its last reported speed (up positive), accelerating as it did
    /// between its last two reports.
    Arm {
        speed_m_per_s: f64,
        accel_m_per_s2: f64,
        reported_s: f64,
    },
}

impl Carrier {
    /// An arm's lift, if its tool moves up at `speed_m_per_s`: before that the object rests
    /// on the table.
    pub(super) fn arm_from(speed_m_per_s: f64, t_s: f64) -> Option<Self> {
        let arm = Self::Arm {
            speed_m_per_s,
            accel_m_per_s2: 0.0,
            reported_s: t_s,
        };
        arm.lifts().then_some(arm)
    }

    /// An arm come to rest at `t_s`, holding the object where it is.
    pub(super) fn at_rest(t_s: f64) -> Self {
        Self::Arm {
            speed_m_per_s: 0.0,
            accel_m_per_s2: 0.0,
            reported_s: t_s,
        }
    }

    /// Whether this motion picks an object up off the table (one at rest on it stays
    /// there for any other).
    pub(super) fn lifts(&self) -> bool {
        match *self {
            Self::Lift { vertical, .. } => vertical > 0.0,
            Self::Arm { speed_m_per_s, .. } => speed_m_per_s > AT_REST_M_PER_S,
        }
    }

    /// Whether this is a move that sets the object down, and it has ended or brought the
    /// object (at `height_mm` above the table) back onto it.
    pub(super) fn has_set_down(&self, t_s: f64, height_mm: f64) -> bool {
        match *self {
            Self::Lift {
                profile,
                started_s,
                vertical,
            } => vertical < 0.0 && (height_mm <= 0.0 || t_s - started_s >= profile.duration_s()),
            Self::Arm { .. } => false,
        }
    }

    /// Takes an arm's next report; the simulation's own lift ignores it.
    pub(super) fn report(&mut self, speed: f64, t_s: f64) {
        if let Self::Arm {
            speed_m_per_s,
            accel_m_per_s2,
            reported_s,
        } = self
        {
            let dt_s = t_s - *reported_s;
            if dt_s > 0.0 {
                let accel = (speed - *speed_m_per_s) / dt_s;
                *accel_m_per_s2 = accel.clamp(-MAX_ACCEL_M_PER_S2, MAX_ACCEL_M_PER_S2);
                *reported_s = t_s;
            }
            *speed_m_per_s = speed;
        }
    }

    /// The upward acceleration at `t_s`, m/s².
    pub(super) fn accel_at(&self, t_s: f64) -> f64 {
        match *self {
            Self::Lift {
                profile,
                started_s,
                vertical,
            } => vertical * profile.accel_at(t_s - started_s),
            Self::Arm { accel_m_per_s2, .. } => accel_m_per_s2,
        }
    }

    /// The upward speed after a tick of `dt_s` at `accel`, from `speed` before it, m/s.
    pub(super) fn next_speed(&self, speed: f64, accel: f64, dt_s: f64) -> f64 {
        match *self {
            // A move keeps its direction: rounding never turns it back.
            Self::Lift { vertical, .. } if vertical >= 0.0 => (speed + accel * dt_s).max(0.0),
            Self::Lift { .. } => (speed + accel * dt_s).min(0.0),
            Self::Arm { speed_m_per_s, .. } => speed_m_per_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_arm_lift_begins_when_the_tool_rises() {
        assert_eq!(Carrier::arm_from(0.0, 1.0), None);
        assert_eq!(Carrier::arm_from(-0.01, 1.0), None);
        let mut arm = Carrier::arm_from(0.001, 1.0).unwrap();
        arm.report(0.003, 1.002);
        assert!((arm.accel_at(5.0) - 1.0).abs() < 1e-9);
        assert_eq!(arm.next_speed(0.0, 1.0, 0.001), 0.003);
        // A report after a long gap is no jolt; two at the same instant change no rate.
        arm.report(0.1, 1.003);
        assert_eq!(arm.accel_at(0.0), MAX_ACCEL_M_PER_S2);
        arm.report(-0.02, 1.003);
        assert_eq!(arm.accel_at(0.0), MAX_ACCEL_M_PER_S2);
        assert_eq!(arm.next_speed(0.0, 0.0, 0.001), -0.02);
    }

    #[test]
    fn the_own_lift_ignores_reports() {
        let profile = LiftProfile::default();
        let mut lift = Carrier::Lift {
            profile,
            started_s: 2.0,
            vertical: 1.0,
        };
        lift.report(1.0, 2.01);
        assert_eq!(lift.accel_at(2.01), profile.accel_at(0.01));
        assert_eq!(lift.next_speed(0.0, -1.0, 0.001), 0.0);
        let down = Carrier::Lift {
            profile,
            started_s: 2.0,
            vertical: -1.0,
        };
        assert_eq!(down.accel_at(2.01), -profile.accel_at(0.01));
        assert_eq!(down.next_speed(0.0, 1.0, 0.001), 0.0);
    }
}
