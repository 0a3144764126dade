//! Jerk-limited straight moves, the shape ArduPilot 4.x flies (its
//! `SCurve`, AP_Math): each speed change is a jerk pulse up, a stretch of
//! constant acceleration and a jerk pulse down; each jerk pulse ramps the
//! jerk up and down along a raised cosine of duration `jerk_time` (ArduPilot:
//! twice `ATC_INPUT_TC`, the attitude controller's time constant, because a
//! multicopter leans to accelerate). `jerk_time = 0` gives plain
//! constant-jerk ramps, PX4's trajectory generator.
//!
//! A stop-to-stop move is a ramp from rest to the peak speed, a cruise, and
//! the same ramp mirrored; a move too short to reach the speed limit ramps
//! to the highest speed it can reach in half its length.
//!
//! Formulas are derived here from that shape (see the segment functions);
//! nothing here allocates, and no input makes anything panic: lengths or
//! limits that are not positive and finite give a zero move.

use std::f64::consts::PI;

/// The limits of one move, SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Cruise speed, m/s.
    pub speed: f64,
    /// Acceleration limit, m/s².
    pub accel: f64,
    /// Jerk limit, m/s³.
    pub jerk: f64,
    /// Duration of each raised-cosine jerk ramp, s (0: constant jerk).
    pub jerk_time: f64,
}

impl Limits {
    fn valid(&self) -> bool {
        pos(self.speed)
            && pos(self.accel)
            && pos(self.jerk)
            && self.jerk_time.is_finite()
            && self.jerk_time >= 0.0
    }
}

fn pos(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

/// The jerk ramp of an autopilot's moves, s: ArduPilot's raised cosine of
/// twice `ATC_INPUT_TC` (0.15 s by default), PX4's constant jerk (0).
pub fn jerk_time_s(autopilot: crate::scenario::model::Autopilot) -> f64 {
    match autopilot {
        crate::scenario::model::Autopilot::ArduPilot => 0.3,
        crate::scenario::model::Autopilot::Px4 => 0.0,
    }
}

/// The most a straight 3D move may reach along its line, as both
/// autopilots limit it (ArduPilot's `kinematic_limit`, which `SCurve` applies
/// to the speed and the acceleration of every leg; PX4 scales its velocity
/// setpoint the same way to respect `MPC_Z_V_AUTO_UP` / `_DN`): the
/// horizontal limit `max_xy` holds for the horizontal part as long as the
/// vertical part stays within `max_up` (climbing) or `max_down`
/// (descending); steeper, the vertical limit decides. `h` and `dz` are the
/// move's horizontal and vertical extents (m, `dz` > 0 up).
pub fn kinematic_limit(h: f64, dz: f64, max_xy: f64, max_up: f64, max_down: f64) -> f64 {
    let len = h.hypot(dz);
    if !pos(len) {
        return 0.0;
    }
    let max_z = if dz > 0.0 { max_up } else { max_down };
    let (cos, sin) = (h / len, dz.abs() / len);
    if cos <= 0.0 {
        return max_z;
    }
    if sin <= 0.0 {
        return max_xy;
    }
    (max_xy / cos).min(max_z / sin)
}

/// Metres flown while the speed changes from `v0` to `v1` (m/s) as fast as
/// `lim` allows (its `speed` is not used): the ramp's shape is that of a
/// ramp from rest to `|v1 - v0|`, symmetric about its middle, so the mean
/// speed is `(v0 + v1) / 2`. 0 for a speed that is not positive and finite.
pub fn change_m(v0: f64, v1: f64, lim: &Limits) -> f64 {
    if !(pos(v0) && pos(v1)) {
        return 0.0;
    }
    let dv = (v1 - v0).abs();
    let ramp = Ramp::to_speed(dv, &Limits { speed: dv, ..*lim });
    (v0 + v1) / 2.0 * ramp.duration()
}

/// A speed change from rest to `peak`: jerk pulse up (ramp `tj`, hold `t2`,
/// ramp `tj`), constant acceleration for `t4`, jerk pulse down.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ramp {
    /// Jerk ramp duration actually used (shorter than the limit's for small
    /// speed changes: same snap, lower jerk), s.
    pub tj: f64,
    /// Peak jerk, m/s³.
    pub jerk: f64,
    /// Constant-jerk time in each pulse, s.
    pub t2: f64,
    /// Constant-acceleration time, s.
    pub t4: f64,
    /// Speed at the end, m/s.
    pub peak: f64,
}

impl Ramp {
    const ZERO: Ramp = Ramp {
        tj: 0.0,
        jerk: 0.0,
        t2: 0.0,
        t4: 0.0,
        peak: 0.0,
    };

    /// The fastest ramp from rest to `v` within `lim`.
    pub fn to_speed(v: f64, lim: &Limits) -> Ramp {
        if !pos(v) || !lim.valid() {
            return Ramp::ZERO;
        }
        let (j, tj, a_max) = (lim.jerk, lim.jerk_time, lim.accel);
        // Peak acceleration of a pulse-only ramp (t4 = 0) that reaches v:
        // a pulse with peak a gains a * (tj + a / j).
        let a_pulse = if tj > 0.0 {
            j * (-tj + (tj * tj + 4.0 * v / j).sqrt()) / 2.0
        } else {
            (v * j).sqrt()
        };
        if a_pulse <= a_max {
            if a_pulse >= j * tj {
                Ramp {
                    tj,
                    jerk: j,
                    t2: a_pulse / j - tj,
                    t4: 0.0,
                    peak: v,
                }
            } else {
                // tiny change: shorter jerk ramps at the same snap, no hold;
                // a pulse of ramps tjs gains 2 j tjs³ / tj
                let tjs = (v * tj / (2.0 * j)).cbrt();
                Ramp {
                    tj: tjs,
                    jerk: j * tjs / tj,
                    t2: 0.0,
                    t4: 0.0,
                    peak: v,
                }
            }
        } else {
            // the acceleration limit is reached: hold it for t4
            let (tjs, js) = if a_max >= j * tj {
                (tj, j)
            } else {
                let tjs = (a_max * tj / j).sqrt();
                (tjs, j * tjs / tj)
            };
            let t2 = (a_max / js - tjs).max(0.0);
            let gained = a_max * (2.0 * tjs + t2);
            Ramp {
                tj: tjs,
                jerk: js,
                t2,
                t4: ((v - gained) / a_max).max(0.0),
                peak: v,
            }
        }
    }

    /// Duration, s.
    pub fn duration(&self) -> f64 {
        4.0 * self.tj + 2.0 * self.t2 + self.t4
    }

    /// Distance covered, m. The acceleration is symmetric about the ramp's
    /// middle, so the speed is antisymmetric about half the peak there and
    /// the mean speed is half the peak.
    pub fn distance(&self) -> f64 {
        self.peak * self.duration() / 2.0
    }

    /// Distance covered `t` seconds after the start (past the end: cruising
    /// at the peak).
    pub fn distance_at(&self, t: f64) -> f64 {
        self.at(t).0
    }

    /// (distance, speed, acceleration) `t` seconds after the start (past
    /// the end: cruising at the peak).
    pub fn at(&self, t: f64) -> (f64, f64, f64) {
        if !pos(t) {
            return (0.0, 0.0, 0.0);
        }
        let (tj, j) = (self.tj, self.jerk);
        let segments = [
            (Seg::Rise, tj, j),
            (Seg::Hold, self.t2, j),
            (Seg::Fall, tj, j),
            (Seg::Hold, self.t4, 0.0),
            (Seg::Rise, tj, -j),
            (Seg::Hold, self.t2, -j),
            (Seg::Fall, tj, -j),
        ];
        let mut s = State::default();
        let mut left = t;
        for (kind, dur, jerk) in segments {
            if left <= 0.0 {
                break;
            }
            let dt = left.min(dur);
            s = s.advance(kind, dur, jerk, dt);
            left -= dur;
        }
        if left > 0.0 {
            // past the end: cruise at the peak
            s.x += s.v * left;
        }
        (s.x, s.v, s.a)
    }
}

#[derive(Clone, Copy)]
enum Seg {
    /// Jerk rises from 0 to `jerk` along a raised cosine.
    Rise,
    /// Constant jerk.
    Hold,
    /// Jerk falls from `jerk` to 0 along a raised cosine.
    Fall,
}

#[derive(Clone, Copy, Default)]
struct State {
    a: f64,
    v: f64,
    x: f64,
}

impl State {
    /// `s` seconds into a segment of duration `dur` with peak jerk `jerk`.
    ///
    /// Rise: j(s) = J/2 (1 - cos ws), w = π/dur, so
    ///   a = a0 + J/2 (s - sin(ws)/w),
    ///   v = v0 + a0 s + J/2 (s²/2 + (cos(ws) - 1)/w²),
    ///   x = x0 + v0 s + a0 s²/2 + J/2 (s³/6 + sin(ws)/w³ - s/w²).
    /// Fall: j(s) = J/2 (1 + cos ws): the same with the cosine terms negated.
    fn advance(self, kind: Seg, dur: f64, jerk: f64, s: f64) -> State {
        let State { a, v, x } = self;
        let base_v = v + a * s;
        let base_x = x + v * s + a * s * s / 2.0;
        match kind {
            Seg::Hold => State {
                a: a + jerk * s,
                v: base_v + jerk * s * s / 2.0,
                x: base_x + jerk * s * s * s / 6.0,
            },
            Seg::Rise | Seg::Fall if dur <= 0.0 => self,
            Seg::Rise | Seg::Fall => {
                let sign = if matches!(kind, Seg::Rise) { 1.0 } else { -1.0 };
                let w = PI / dur;
                let (sn, cs) = (w * s).sin_cos();
                let c = jerk / 2.0;
                State {
                    a: a + c * (s - sign * sn / w),
                    v: base_v + c * (s * s / 2.0 + sign * (cs - 1.0) / (w * w)),
                    x: base_x + c * (s * s * s / 6.0 + sign * (sn / (w * w * w) - s / (w * w))),
                }
            }
        }
    }
}

/// A straight stop-to-stop move.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Move {
    /// The ramp at each end (the deceleration mirrors it).
    pub ramp: Ramp,
    /// The speed limit of the move (its ramp may peak lower), m/s.
    pub vmax: f64,
    /// Time at the peak speed between the ramps, s.
    pub cruise: f64,
}

impl Move {
    /// A move of `length` metres within `lim`.
    pub fn new(length: f64, lim: &Limits) -> Move {
        let zero = Move {
            ramp: Ramp::ZERO,
            vmax: 0.0,
            cruise: 0.0,
        };
        if !pos(length) || !lim.valid() {
            return zero;
        }
        let full = Ramp::to_speed(lim.speed, lim);
        let d = full.distance();
        if 2.0 * d <= length {
            return Move {
                ramp: full,
                vmax: lim.speed,
                cruise: (length - 2.0 * d) / lim.speed,
            };
        }
        // too short to reach the speed: the highest peak whose ramps fit
        // (a ramp's distance grows with its peak)
        let (mut lo, mut hi) = (0.0, lim.speed);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if 2.0 * Ramp::to_speed(mid, lim).distance() <= length {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let ramp = Ramp::to_speed(lo, lim);
        Move {
            ramp,
            vmax: lim.speed,
            // the few µm the bisection leaves, at the peak
            cruise: if lo > 0.0 {
                ((length - 2.0 * ramp.distance()) / lo).max(0.0)
            } else {
                0.0
            },
        }
    }

    /// Duration, s.
    pub fn duration(&self) -> f64 {
        2.0 * self.ramp.duration() + self.cruise
    }
}

/// ArduPilot's limits on blending two legs at a pass-through corner.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Blend {
    /// The turn's midpoint must lie within this of the corner, m
    /// (`WPNAV_RADIUS`).
    pub radius: f64,
    /// Horizontal acceleration at the midpoint below this, m/s²
    /// (`WPNAV_ACCEL_C`, default 2 × `WPNAV_ACCEL`).
    pub accel_corner: f64,
    /// Vertical acceleration at the midpoint below this, m/s²
    /// (`WPNAV_ACCEL_Z`).
    pub accel_z: f64,
}

/// How long two consecutive moves overlap at a pass-through corner, s.
///
/// ArduPilot starts the next leg before the current one has stopped at the
/// first moment when (a) the current leg is decelerating, (b) it will stop
/// before the next leg ends its acceleration, and (c) at the turn's
/// midpoint, half the remaining time on, the blended target lies within
/// the radius of the corner, is slower than both legs' speed limits and
/// accelerates less than the corner (horizontal) and vertical limits. With
/// `u1`, `u2` the unit directions of the moves, an overlap τ puts the
/// midpoint at `-u1 d1(τ/2) + u2 d2(τ/2)` from the corner, `d` being the
/// distance a move covers from rest (and, mirrored, has left before it
/// stops); speeds add the same way and accelerations with the first one
/// braking. The vehicle takes the corner τ sooner than stopping there.
pub fn corner_overlap(m1: &Move, u1: [f64; 3], m2: &Move, u2: [f64; 3], b: &Blend) -> f64 {
    let t_max = m1.ramp.duration().min(m2.ramp.duration());
    if !pos(t_max) || !pos(b.radius) {
        return 0.0;
    }
    let v_lim = m1.vmax.min(m2.vmax);
    let ok = |tau: f64| {
        let (d1, v1, a1) = m1.ramp.at(tau / 2.0);
        let (d2, v2, a2) = m2.ramp.at(tau / 2.0);
        let mix = |k1: f64, k2: f64| {
            [
                u2[0] * k2 - u1[0] * k1,
                u2[1] * k2 - u1[1] * k1,
                u2[2] * k2 - u1[2] * k1,
            ]
        };
        let p = mix(d1, d2);
        // speeds add along the directions; the first leg brakes
        let v = [
            u1[0] * v1 + u2[0] * v2,
            u1[1] * v1 + u2[1] * v2,
            u1[2] * v1 + u2[2] * v2,
        ];
        let a = mix(a1, a2);
        let norm = |x: [f64; 3]| (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
        // strict limits, as ArduPilot's; an acceleration held at its limit
        // does not pass
        norm(p) < b.radius
            && norm(v) < v_lim
            && a[0].hypot(a[1]) < b.accel_corner - 1e-6
            && a[2].abs() < b.accel_z - 1e-6
    };
    // the first passing moment from the start of the braking, scanned at
    // 0.1 s (the conditions change smoothly), then refined between the
    // last failing and the first passing sample to ~10 ns
    const STEP: f64 = 0.1;
    let mut tau = t_max;
    let mut fail = None;
    while tau > 0.0 {
        if ok(tau) {
            break;
        }
        fail = Some(tau);
        tau -= STEP;
    }
    if tau <= 0.0 {
        return 0.0;
    }
    if let Some(mut hi) = fail {
        let mut lo = tau;
        for _ in 0..24 {
            let mid = 0.5 * (lo + hi);
            if ok(mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        tau = lo;
    }
    tau
}

/// Cross-track error of a PX4 multicopter per m/s of recent ground speed, s
/// (the model of `mission::reach`, calibrated on the SIH record).
pub const PX4_TRACK_S: f64 = 0.2;
/// Time constant of the ground speed that error follows, s.
pub const PX4_TRACK_TAU_S: f64 = 1.0;
/// The distance along a new line over which that error builds up, m.
pub const PX4_TRACK_BUILD_M: f64 = 10.0;
/// The radius margin over the modelled cross-track error, m.
pub const PX4_REACH_MARGIN_M: f64 = 0.2;

/// The smallest acceptance radius a PX4 waypoint passed at up to `speed`
/// m/s is sure to be reached within (the modelled cross-track error plus
/// [`PX4_REACH_MARGIN_M`]).
pub fn px4_reach_radius(speed: f64) -> f64 {
    PX4_TRACK_S * speed.max(0.0) + PX4_REACH_MARGIN_M
}

#[cfg(test)]
mod tests {
    use super::*;

    const BLEND: Blend = Blend {
        radius: 2.0,
        accel_corner: 5.0,
        accel_z: 1.0,
    };

    const AP: Limits = Limits {
        speed: 5.0,
        accel: 2.5,
        jerk: 1.0,
        jerk_time: 0.3,
    };

    /// Integrates the jerk numerically: the closed forms must agree.
    fn numeric_distance(r: &Ramp, t_end: f64) -> (f64, f64) {
        let jerk_at = |t: f64| -> f64 {
            let (tj, j) = (r.tj, r.jerk);
            let b = [tj, tj + r.t2, 2.0 * tj + r.t2, 2.0 * tj + r.t2 + r.t4];
            let pulse = |s: f64| -> f64 {
                if s < tj {
                    j / 2.0 * (1.0 - (PI * s / tj).cos())
                } else if s < tj + r.t2 {
                    j
                } else if s < 2.0 * tj + r.t2 {
                    j / 2.0 * (1.0 + (PI * (s - tj - r.t2) / tj).cos())
                } else {
                    0.0
                }
            };
            if t < b[2] {
                pulse(t)
            } else if t < b[3] {
                0.0
            } else {
                -pulse(t - b[3])
            }
        };
        let n = 200_000;
        let dt = t_end / n as f64;
        let (mut a, mut v, mut x) = (0.0, 0.0, 0.0);
        for i in 0..n {
            let t = (i as f64 + 0.5) * dt;
            let j = jerk_at(t);
            x += v * dt + a * dt * dt / 2.0 + j * dt * dt * dt / 6.0;
            v += a * dt + j * dt * dt / 2.0;
            a += j * dt;
        }
        (x, v)
    }

    #[test]
    fn ramp_closed_forms_match_integration() {
        for v in [0.05, 0.5, 2.0, 5.0, 8.0, 12.0] {
            for lim in [
                AP,
                Limits {
                    jerk_time: 0.0,
                    jerk: 4.0,
                    accel: 3.0,
                    ..AP
                },
            ] {
                let r = Ramp::to_speed(v, &lim);
                let (x, vend) = numeric_distance(&r, r.duration());
                assert!((vend - v).abs() < 1e-3, "v {v}: ends at {vend}");
                assert!(
                    (x - r.distance()).abs() < 1e-3,
                    "v {v}: {x} vs {}",
                    r.distance()
                );
                assert!((r.distance_at(r.duration()) - r.distance()).abs() < 1e-9);
                let half = r.duration() / 2.0;
                let (xh, _) = numeric_distance(&r, half);
                assert!((r.distance_at(half) - xh).abs() < 1e-3);
            }
        }
    }

    #[test]
    fn a_speed_change_covers_the_integrated_distance_either_way() {
        for (v0, v1) in [(8.0, 4.0), (6.0, 3.333), (4.0, 10.0), (5.0, 4.9)] {
            let r = Ramp::to_speed(f64::abs(v1 - v0), &AP);
            // down: the lower speed plus the ramp's own distance, mirrored
            let (x, _) = numeric_distance(&r, r.duration());
            let want = f64::min(v0, v1) * r.duration() + (f64::abs(v1 - v0) * r.duration() - x);
            let want = if v1 > v0 { v0 * r.duration() + x } else { want };
            assert!((change_m(v0, v1, &AP) - want).abs() < 1e-3, "{v0} -> {v1}");
            assert!((change_m(v0, v1, &AP) - change_m(v1, v0, &AP)).abs() < 1e-9);
        }
        // a bigger change takes longer; none, or a stop, takes nothing here
        assert!(change_m(8.0, 4.0, &AP) > change_m(6.0, 4.0, &AP));
        assert_eq!(change_m(4.0, 4.0, &AP), 0.0);
        assert_eq!(change_m(0.0, 4.0, &AP), 0.0);
        assert_eq!(change_m(f64::NAN, 4.0, &AP), 0.0);
    }

    #[test]
    fn ramp_respects_the_limits() {
        let r = Ramp::to_speed(10.0, &AP);
        assert!(r.jerk <= AP.jerk + 1e-12);
        let peak_accel = r.jerk * (r.tj + r.t2);
        assert!(peak_accel <= AP.accel + 1e-9, "{peak_accel}");
        assert!(r.t4 > 0.0, "10 m/s needs the full 2.5 m/s²");
        let r = Ramp::to_speed(5.0, &AP);
        assert_eq!(r.t4, 0.0, "5 m/s at 1 m/s³ never reaches 2.5 m/s²");
    }

    #[test]
    fn short_moves_fit_their_length() {
        for len in [0.01, 0.5, 3.0, 10.0, 23.0, 24.0, 100.0] {
            let m = Move::new(len, &AP);
            let covered = 2.0 * m.ramp.distance() + m.ramp.peak * m.cruise;
            assert!((covered - len).abs() < 1e-6, "{len}: {covered}");
            assert!(m.ramp.peak <= AP.speed + 1e-12);
        }
    }

    #[test]
    fn bad_input_gives_a_zero_move() {
        assert_eq!(Move::new(f64::NAN, &AP).duration(), 0.0);
        assert_eq!(Move::new(-1.0, &AP).duration(), 0.0);
        assert_eq!(
            Move::new(10.0, &Limits { speed: 0.0, ..AP }).duration(),
            0.0
        );
        assert_eq!(
            Move::new(
                10.0,
                &Limits {
                    jerk: f64::INFINITY,
                    ..AP
                }
            )
            .duration(),
            0.0
        );
    }

    #[test]
    fn a_straight_corner_is_one_long_move() {
        // collinear legs overlap fully: the same time as one move of the
        // summed length (both reach the cruise speed)
        let (a, b) = (Move::new(60.0, &AP), Move::new(40.0, &AP));
        let u = [1.0, 0.0, 0.0];
        let tau = corner_overlap(&a, u, &b, u, &BLEND);
        let joined = Move::new(100.0, &AP).duration();
        assert!((a.duration() + b.duration() - tau - joined).abs() < 1e-6);
    }

    #[test]
    fn sharper_corners_overlap_less() {
        let (a, b) = (Move::new(60.0, &AP), Move::new(60.0, &AP));
        let mut last = f64::INFINITY;
        for deg in [10.0_f64, 45.0, 90.0, 135.0, 179.0] {
            let r = deg.to_radians();
            let tau = corner_overlap(&a, [1.0, 0.0, 0.0], &b, [r.cos(), r.sin(), 0.0], &BLEND);
            assert!(tau <= last + 1e-12 && tau > 0.0, "{deg}: {tau}");
            last = tau;
        }
        // no radius: a full stop
        let none = Blend {
            radius: 0.0,
            ..BLEND
        };
        let tau = corner_overlap(&a, [1.0, 0.0, 0.0], &b, [0.0, 1.0, 0.0], &none);
        assert_eq!(tau, 0.0);
    }
}
