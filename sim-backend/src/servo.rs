//! Joint servo dynamics: each measured joint follows its setpoint through a
//! second-order lag, discretised exactly.
//!
//! Per joint, with setpoint `u` held constant over a step (zero-order hold), the
//! measured position `x` obeys `ẍ = ω²·(u − x) − 2ζω·ẋ`, `ω = 2π·bandwidth_hz`,
//! `ζ = damping`. The step maps `(x − u, ẋ)` through the exact transition matrix
//! `exp(A·dt)` of that equation, so the samples are those of the continuous
//! response for any `dt`: stable for every step length, no overshoot of a step for
//! `ζ ≥ 1`. The matrix is recomputed only when `dt` changes.

use crate::{Joints, NUM_JOINTS};

/// Servo parameters, shared by all joints.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ServoParams {
    /// Natural frequency of the position loop, Hz. Default 40 Hz.
    pub bandwidth_hz: f64,
    /// Damping ratio ζ; 1 is critically damped (the default), above 1 overdamped.
    pub damping: f64,
    /// Largest accepted `|setpoint − measured|` on any joint, radians, before the
    /// drive trips with a following error. Default 0.25 rad (≈ 14°).
    pub following_error_limit: f64,
}

impl Default for ServoParams {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl ServoParams {
    /// The defaults: 40 Hz, critically damped, 0.25 rad following-error limit.
    ///
    /// At 40 Hz and ζ = 1 a joint tracking a constant speed `v` lags by
    /// `2ζ·v/ω`: 0.049 rad for J1 at its 356°/s, 0.156 rad for J6 at its 1125°/s
    /// (notes/rx90.md). The 0.25 rad limit leaves room for that lag at full speed and
    /// still trips on a setpoint jump or a stalled joint.
    pub const DEFAULT: ServoParams = ServoParams {
        bandwidth_hz: 40.0,
        damping: 1.0,
        following_error_limit: 0.25,
    };

    /// True when bandwidth and damping are finite and positive (the following-error
    /// limit is not checked here).
    pub fn is_physical(&self) -> bool {
        let positive = |v: f64| v > 0.0 && v.is_finite();
        positive(self.bandwidth_hz) && positive(self.damping)
    }

    /// Natural frequency ω, rad/s.
    pub fn natural_frequency(&self) -> f64 {
        core::f64::consts::TAU * self.bandwidth_hz
    }

    /// Steady-state lag behind a setpoint moving at constant `speed` (rad/s),
    /// radians: `2ζ·speed/ω`.
    pub fn steady_lag(&self, speed: f64) -> f64 {
        2.0 * self.damping * speed / self.natural_frequency()
    }
}

/// Exact transition of `(x − u, ẋ)` over one step of length `dt`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Transition {
    dt: f64,
    ee: f64,
    ev: f64,
    ve: f64,
    vv: f64,
}

impl Transition {
    /// A transition that no real `dt` matches, so the first step computes one.
    const NONE: Transition = Transition {
        dt: f64::NAN,
        ee: 1.0,
        ev: 0.0,
        ve: 0.0,
        vv: 1.0,
    };

    /// Holds position with zero velocity.
    const fn frozen(dt: f64) -> Self {
        Transition {
            dt,
            ee: 1.0,
            ev: 0.0,
            ve: 0.0,
            vv: 0.0,
        }
    }

    fn new(params: &ServoParams, dt: f64) -> Self {
        let omega = params.natural_frequency();
        let zeta = params.damping;
        let decay = zeta * omega * dt;
        let k = zeta * zeta - 1.0;
        let gamma = omega * k.abs().sqrt();
        let x = gamma * dt;
        // c = e^{−ζωt}·cos(γt) (or cosh), s = e^{−ζωt}·sin(γt)/γ (or sinh), with the
        // critically damped limit c = e^{−ωt}, s = t·e^{−ωt}.
        let (c, s) = if x < 1e-4 {
            let e = (-decay).exp();
            let x2 = if k < 0.0 { -x * x } else { x * x };
            (e * (1.0 + x2 / 2.0), e * dt * (1.0 + x2 / 6.0))
        } else if k < 0.0 {
            let e = (-decay).exp();
            (e * x.cos(), e * x.sin() / gamma)
        } else {
            // e^{−ζωt}·cosh(γt) without overflow: γ ≤ ζω, so both exponents are ≤ 0.
            let (a, b) = ((x - decay).exp(), (-x - decay).exp());
            ((a + b) / 2.0, (a - b) / (2.0 * gamma))
        };
        let zw = zeta * omega;
        Transition {
            dt,
            ee: c + zw * s,
            ev: s,
            ve: -omega * omega * s,
            vv: c - zw * s,
        }
    }
}

/// Per-joint servo: measured joints follow the setpoint with finite bandwidth
/// (critically damped second-order lag by default), with measured velocity.
/// Deterministic and allocation-free.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoModel {
    params: ServoParams,
    position: Joints,
    velocity: Joints,
    transition: Transition,
}

impl ServoModel {
    /// A servo at rest at `initial`. `params` should pass
    /// [`crate::SimConfig::validate`]; with a non-positive or non-finite bandwidth or
    /// damping the joints stop moving (no panic, no NaN in the state).
    pub fn new(params: ServoParams, initial: Joints) -> Self {
        Self {
            params,
            position: initial,
            velocity: [0.0; NUM_JOINTS],
            transition: Transition::NONE,
        }
    }

    /// The parameters in use.
    pub fn params(&self) -> &ServoParams {
        &self.params
    }

    /// Advances the servo by `dt` seconds towards `setpoint`, held over the step.
    ///
    /// A `dt` that is not finite and positive leaves the state unchanged. A joint
    /// whose setpoint is not finite holds its position with zero velocity.
    pub fn step(&mut self, setpoint: &Joints, dt: f64) {
        if !(dt > 0.0 && dt.is_finite()) {
            return;
        }
        self.update_transition(dt);
        let t = self.transition;
        for i in 0..NUM_JOINTS {
            let u = setpoint[i];
            if !u.is_finite() {
                self.velocity[i] = 0.0;
                continue;
            }
            let e = self.position[i] - u;
            let v = self.velocity[i];
            self.position[i] = u + (t.ee * e + t.ev * v);
            self.velocity[i] = t.ve * e + t.vv * v;
        }
    }

    /// Advances the servo by `dt` seconds while the setpoint moves along the
    /// cubic that starts at `from` with rate `from_rate` and ends at `to`
    /// with rate `to_rate` (per joint, radians and rad/s: the Hermite segment
    /// over `dt`), exactly: the response of the continuous model, not a
    /// zero-order hold.
    ///
    /// The model is linear, so with the polynomial particular solution
    /// `x_p = u − α·u' + (α² − β)·u'' + (2αβ − α³)·u'''` (`α = 2ζ/ω`,
    /// `β = 1/ω²`) of `β·ẍ + α·ẋ + x = u`, the difference `x − x_p` obeys the
    /// unforced equation and goes through the same exact transition as
    /// [`ServoModel::step`]. A setpoint sampled every `dt` and joined by such
    /// cubics follows a smooth reference to third order in `dt`, so a coarse
    /// step (milliseconds to tens of them) simulates a smooth joint reference
    /// about as well as stepping at the control rate does.
    ///
    /// With `to == from` and zero rates this is [`ServoModel::step`]. A `dt`
    /// that is not finite and positive leaves the state unchanged; a joint
    /// whose segment is not finite holds its position with zero velocity.
    pub fn step_cubic(
        &mut self,
        from: &Joints,
        from_rate: &Joints,
        to: &Joints,
        to_rate: &Joints,
        dt: f64,
    ) {
        if !(dt > 0.0 && dt.is_finite()) {
            return;
        }
        self.update_transition(dt);
        let t = self.transition;
        if t == Transition::frozen(dt) {
            self.velocity = [0.0; NUM_JOINTS];
            return;
        }
        let omega = self.params.natural_frequency();
        let (alpha, beta) = (2.0 * self.params.damping / omega, 1.0 / (omega * omega));
        let c2 = alpha * alpha - beta;
        let c3 = 2.0 * alpha * beta - alpha * alpha * alpha;
        for i in 0..NUM_JOINTS {
            let (p0, m0, p1, m1) = (from[i], from_rate[i], to[i], to_rate[i]);
            if !(p0.is_finite() && m0.is_finite() && p1.is_finite() && m1.is_finite()) {
                self.velocity[i] = 0.0;
                continue;
            }
            // The Hermite segment's second derivative at both ends and its
            // (constant) third derivative.
            let slope = (p1 - p0) / dt;
            let a0 = (6.0 * slope - 4.0 * m0 - 2.0 * m1) / dt;
            let a1 = (-6.0 * slope + 2.0 * m0 + 4.0 * m1) / dt;
            let jerk = (6.0 * (m0 + m1) - 12.0 * slope) / (dt * dt);
            let xp0 = p0 - alpha * m0 + c2 * a0 + c3 * jerk;
            let vp0 = m0 - alpha * a0 + c2 * jerk;
            let xp1 = p1 - alpha * m1 + c2 * a1 + c3 * jerk;
            let vp1 = m1 - alpha * a1 + c2 * jerk;
            let e = self.position[i] - xp0;
            let v = self.velocity[i] - vp0;
            self.position[i] = xp1 + (t.ee * e + t.ev * v);
            self.velocity[i] = vp1 + (t.ve * e + t.vv * v);
        }
    }

    /// Recomputes the transition when `dt` changed (`dt` finite and positive).
    fn update_transition(&mut self, dt: f64) {
        // Bitwise comparison: NaN (the initial value) never matches.
        if self.transition.dt.to_bits() != dt.to_bits() {
            let t = Transition::new(&self.params, dt);
            let finite = [t.ee, t.ev, t.ve, t.vv].iter().all(|v| v.is_finite());
            self.transition = if self.params.is_physical() && finite {
                t
            } else {
                // Invalid parameters: freeze rather than fill the state with NaN.
                Transition::frozen(dt)
            };
        }
    }

    /// Measured joint positions, radians.
    pub fn position(&self) -> Joints {
        self.position
    }

    /// Measured joint velocities, rad/s.
    pub fn velocity(&self) -> Joints {
        self.velocity
    }

    /// Puts the joints at rest at `q`.
    pub fn reset_to(&mut self, q: Joints) {
        self.position = q;
        self.velocity = [0.0; NUM_JOINTS];
    }

    /// Puts the joints at `q` moving at `v` (to resume a recorded run exactly).
    pub fn set_state(&mut self, q: Joints, v: Joints) {
        self.position = q;
        self.velocity = v;
    }

    /// Stops the joints where they are (brakes on): zero velocity, same position.
    pub fn hold(&mut self) {
        self.velocity = [0.0; NUM_JOINTS];
    }

    /// The first joint whose `|setpoint − measured|` exceeds the following-error
    /// limit; a non-finite setpoint counts as exceeding it.
    pub fn following_error_joint(&self, setpoint: &Joints) -> Option<usize> {
        let limit = self.params.following_error_limit;
        (0..NUM_JOINTS).find(|&i| {
            // Written so that NaN counts as exceeding.
            let within = (setpoint[i] - self.position[i]).abs() <= limit;
            !within
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(damping: f64) -> ServoParams {
        ServoParams {
            damping,
            ..ServoParams::default()
        }
    }

    /// Fine RK4 integration of the continuous model, for reference.
    fn rk4(p: &ServoParams, x0: f64, v0: f64, u: f64, t: f64, steps: usize) -> (f64, f64) {
        let w = p.natural_frequency();
        let z = p.damping;
        let f = |x: f64, v: f64| (v, w * w * (u - x) - 2.0 * z * w * v);
        let h = t / steps as f64;
        let (mut x, mut v) = (x0, v0);
        for _ in 0..steps {
            let (k1x, k1v) = f(x, v);
            let (k2x, k2v) = f(x + h / 2.0 * k1x, v + h / 2.0 * k1v);
            let (k3x, k3v) = f(x + h / 2.0 * k2x, v + h / 2.0 * k2v);
            let (k4x, k4v) = f(x + h * k3x, v + h * k3v);
            x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
            v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        }
        (x, v)
    }

    #[test]
    fn step_response_lags_after_one_millisecond() {
        let mut s = ServoModel::new(ServoParams::default(), [0.0; 6]);
        let target = [0.1, -0.1, 0.05, 0.2, -0.2, 0.01];
        s.step(&target, 0.001);
        for i in 0..6 {
            let (x, u) = (s.position()[i], target[i]);
            assert!(x * u > 0.0 && x.abs() < u.abs(), "joint {i}: {x} vs {u}");
            assert!(s.velocity()[i] * u > 0.0);
        }
    }

    #[test]
    fn converges_within_a_second_at_1_and_10_ms() {
        for dt in [0.001, 0.01] {
            for damping in [0.7, 1.0, 1.5, 5.0] {
                let mut s = ServoModel::new(params(damping), [0.0; 6]);
                let target = [1.0, -0.5, 0.3, 2.0, -1.0, 0.7];
                let steps = (1.0 / dt) as usize;
                for _ in 0..steps {
                    s.step(&target, dt);
                }
                for i in 0..6 {
                    assert!(
                        (s.position()[i] - target[i]).abs() < 1e-6,
                        "dt {dt} ζ {damping}"
                    );
                    assert!(s.velocity()[i].abs() < 1e-4, "dt {dt} ζ {damping}");
                }
            }
        }
    }

    #[test]
    fn no_overshoot_when_damping_is_at_least_one() {
        for dt in [0.0005, 0.001, 0.01] {
            for damping in [1.0, 1.0 + 1e-9, 1.2, 3.0, 50.0] {
                let mut s = ServoModel::new(params(damping), [0.0; 6]);
                let target = [1.0; 6];
                let mut last = 0.0;
                for _ in 0..(2.0 / dt) as usize {
                    s.step(&target, dt);
                    let x = s.position()[0];
                    assert!(
                        x <= 1.0 && x >= last,
                        "ζ {damping} dt {dt}: {x} after {last}"
                    );
                    last = x;
                }
            }
        }
    }

    #[test]
    fn discretisation_is_exact_for_any_damping() {
        for damping in [0.3, 0.999_999_9, 1.0, 1.000_000_1, 2.0, 20.0] {
            let p = params(damping);
            for dt in [0.001, 0.004, 0.01] {
                let mut s = ServoModel::new(p, [0.2; 6]);
                s.velocity = [-3.0; 6];
                s.step(&[1.0; 6], dt);
                let (x, v) = rk4(&p, 0.2, -3.0, 1.0, dt, 20_000);
                assert!((s.position()[0] - x).abs() < 1e-12, "ζ {damping} dt {dt}");
                assert!((s.velocity()[0] - v).abs() < 1e-9, "ζ {damping} dt {dt}");
            }
        }
    }

    #[test]
    fn bad_steps_and_setpoints_leave_the_state_finite() {
        let mut s = ServoModel::new(ServoParams::default(), [0.5; 6]);
        s.step(&[1.0; 6], 0.001);
        let before = s;
        for dt in [0.0, -0.001, f64::NAN, f64::INFINITY] {
            s.step(&[1.0; 6], dt);
            assert_eq!(s, before);
        }
        let mut sp = [1.0; 6];
        sp[2] = f64::NAN;
        s.step(&sp, 0.001);
        assert_eq!(s.position()[2], before.position()[2]);
        assert_eq!(s.velocity()[2], 0.0);
        assert!(
            s.position()
                .iter()
                .chain(s.velocity().iter())
                .all(|v| v.is_finite())
        );
        let mut sp = s.position();
        sp[2] = f64::NAN;
        assert_eq!(s.following_error_joint(&sp), Some(2));
    }

    #[test]
    fn invalid_parameters_freeze_instead_of_producing_nan() {
        for bad in [
            ServoParams {
                bandwidth_hz: f64::NAN,
                ..ServoParams::default()
            },
            ServoParams {
                damping: f64::INFINITY,
                ..ServoParams::default()
            },
            ServoParams {
                bandwidth_hz: -5.0,
                damping: -1.0,
                ..ServoParams::default()
            },
            ServoParams {
                damping: -1.0,
                ..ServoParams::default()
            },
        ] {
            let mut s = ServoModel::new(bad, [0.5; 6]);
            for _ in 0..10_000 {
                s.step(&[1.0; 6], 0.001);
            }
            assert_eq!(s.position(), [0.5; 6]);
            assert!(
                s.position()
                    .iter()
                    .chain(s.velocity().iter())
                    .all(|v| v.is_finite()),
                "{bad:?}"
            );
        }
    }

    #[test]
    fn steady_lag_matches_the_ramp_response() {
        let p = ServoParams::default();
        let mut s = ServoModel::new(p, [0.0; 6]);
        let speed = 2.0;
        let dt = 0.001;
        let mut t = 0.0;
        for _ in 0..1000 {
            t += dt;
            s.step(&[speed * t; 6], dt);
        }
        // Each step holds the setpoint of its end, on average half a step ahead of
        // the continuous ramp, which takes that much off the continuous lag.
        let lag = speed * t - s.position()[0];
        assert!(
            (lag - (p.steady_lag(speed) - speed * dt / 2.0)).abs() < 1e-3 * lag,
            "{lag}"
        );
    }

    /// A cubic setpoint `u(τ) = c0 + c1 τ + c2 τ² + c3 τ³` and its rate.
    fn cubic(c: [f64; 4], t: f64) -> (f64, f64) {
        (
            c[0] + t * (c[1] + t * (c[2] + t * c[3])),
            c[1] + t * (2.0 * c[2] + 3.0 * t * c[3]),
        )
    }

    /// Fine RK4 of the continuous model under a moving setpoint `u(t)`.
    fn rk4_moving(p: &ServoParams, x0: f64, v0: f64, u: impl Fn(f64) -> f64, t: f64) -> (f64, f64) {
        let w = p.natural_frequency();
        let z = p.damping;
        let f = |s: f64, x: f64, v: f64| (v, w * w * (u(s) - x) - 2.0 * z * w * v);
        let steps = 20_000;
        let h = t / steps as f64;
        let (mut x, mut v) = (x0, v0);
        for k in 0..steps {
            let s = k as f64 * h;
            let (k1x, k1v) = f(s, x, v);
            let (k2x, k2v) = f(s + h / 2.0, x + h / 2.0 * k1x, v + h / 2.0 * k1v);
            let (k3x, k3v) = f(s + h / 2.0, x + h / 2.0 * k2x, v + h / 2.0 * k2v);
            let (k4x, k4v) = f(s + h, x + h * k3x, v + h * k3v);
            x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
            v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        }
        (x, v)
    }

    #[test]
    fn step_cubic_is_exact_for_a_cubic_setpoint() {
        for damping in [0.5, 1.0, 2.0] {
            let p = params(damping);
            let c = [0.3, -2.0, 15.0, -120.0];
            for dt in [0.001, 0.01, 0.05] {
                let (u0, m0) = cubic(c, 0.0);
                let (u1, m1) = cubic(c, dt);
                let mut s = ServoModel::new(p, [0.1; 6]);
                s.velocity = [0.7; 6];
                s.step_cubic(&[u0; 6], &[m0; 6], &[u1; 6], &[m1; 6], dt);
                let (x, v) = rk4_moving(&p, 0.1, 0.7, |t| cubic(c, t).0, dt);
                assert!((s.position()[0] - x).abs() < 1e-11, "ζ {damping} dt {dt}");
                assert!((s.velocity()[0] - v).abs() < 1e-8, "ζ {damping} dt {dt}");
            }
        }
    }

    #[test]
    fn step_cubic_with_a_constant_setpoint_is_step() {
        let target = [1.0, -0.5, 0.3, 2.0, -1.0, 0.7];
        let mut a = ServoModel::new(ServoParams::default(), [0.2; 6]);
        let mut b = a;
        for _ in 0..50 {
            a.step(&target, 0.004);
            b.step_cubic(&target, &[0.0; 6], &target, &[0.0; 6], 0.004);
        }
        for i in 0..6 {
            assert!((a.position()[i] - b.position()[i]).abs() < 1e-12);
            assert!((a.velocity()[i] - b.velocity()[i]).abs() < 1e-9);
        }
    }

    #[test]
    fn coarse_cubic_steps_follow_a_smooth_reference_like_fine_steps() {
        // A smooth joint reference, sampled every 10 ms with central-difference
        // rates, against 1 ms steps of the same continuous input.
        let p = ServoParams::default();
        let r = |t: f64| 0.4 * (3.0 * t).sin() + 0.1 * (7.0 * t).cos();
        let (fine_dt, coarse_dt) = (0.001, 0.01);
        let mut fine = ServoModel::new(p, [r(0.0); 6]);
        let mut coarse = fine;
        let mut worst: f64 = 0.0;
        for k in 0..100 {
            let t0 = k as f64 * coarse_dt;
            let rate = |t: f64| (r(t + coarse_dt) - r(t - coarse_dt)) / (2.0 * coarse_dt);
            let (u0, u1) = (r(t0), r(t0 + coarse_dt));
            let (m0, m1) = (rate(t0), rate(t0 + coarse_dt));
            coarse.step_cubic(&[u0; 6], &[m0; 6], &[u1; 6], &[m1; 6], coarse_dt);
            for j in 0..10 {
                let a = t0 + j as f64 * fine_dt;
                let b = a + fine_dt;
                let d = |t: f64| (r(t + 1e-6) - r(t - 1e-6)) / 2e-6;
                fine.step_cubic(&[r(a); 6], &[d(a); 6], &[r(b); 6], &[d(b); 6], fine_dt);
            }
            worst = worst.max((fine.position()[0] - coarse.position()[0]).abs());
        }
        assert!(worst < 2e-5, "{worst}");
    }

    #[test]
    fn step_cubic_refuses_bad_input_like_step() {
        let mut s = ServoModel::new(ServoParams::default(), [0.5; 6]);
        s.step(&[1.0; 6], 0.001);
        let before = s;
        for dt in [0.0, -0.001, f64::NAN] {
            s.step_cubic(&[1.0; 6], &[0.0; 6], &[2.0; 6], &[1.0; 6], dt);
            assert_eq!(s, before);
        }
        let mut to = [2.0; 6];
        to[1] = f64::INFINITY;
        s.step_cubic(&[1.0; 6], &[0.0; 6], &to, &[0.0; 6], 0.001);
        assert_eq!(s.position()[1], before.position()[1]);
        assert_eq!(s.velocity()[1], 0.0);
        let mut frozen = ServoModel::new(
            ServoParams {
                bandwidth_hz: -1.0,
                ..ServoParams::default()
            },
            [0.5; 6],
        );
        frozen.step_cubic(&[1.0; 6], &[3.0; 6], &[2.0; 6], &[3.0; 6], 0.01);
        assert_eq!(frozen.position(), [0.5; 6]);
        assert_eq!(frozen.velocity(), [0.0; 6]);
    }

    #[test]
    fn following_error_detection() {
        let mut s = ServoModel::new(ServoParams::default(), [0.0; 6]);
        assert_eq!(s.following_error_joint(&[0.2; 6]), None);
        let mut sp = [0.0; 6];
        sp[3] = 0.3;
        assert_eq!(s.following_error_joint(&sp), Some(3));
        s.reset_to([0.3; 6]);
        assert_eq!(s.following_error_joint(&[0.3; 6]), None);
        s.hold();
        assert_eq!(s.velocity(), [0.0; 6]);
    }
}
