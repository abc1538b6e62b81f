//! The jerk-limited online trajectory generator: Ruckig (the `rsruckig` crate)
//! in two roles.
//!
//! - **Tracking** (`Trackig`): every cycle the reference state of the active
//!   goal (position, velocity, acceleration at the *next* sample time) is the
//!   target; Ruckig re-plans a time-optimal, jerk-limited trajectory from the
//!   current setpoint state toward it and steps one period along it. A
//!   reference the limits cannot follow is clamped into the reachable set, so
//!   the output lags instead of breaking a limit; the joint ranges are given to
//!   Ruckig as position limits.
//! - **Braking** (`Ruckig`, velocity interface, target velocity and acceleration
//!   zero, every joint on its own time-optimal profile): the fastest stop within
//!   the limits, for `stop`, `estop`, faults and shutdown alike (what differs is
//!   what the daemon does afterwards). A time-synchronised stop would keep the
//!   path direction, but rsruckig 3.0.1's synchronised velocity interface was
//!   seen to exceed a jerk limit by 46 % (regression test below), and the
//!   stop-within-range check verifies exactly this profile.
//!
//! Both run on stack-allocated six-DoF arrays: no allocation per cycle on the
//! success path. Their error path formats a message string, so the inputs are
//! validated (finite, inside the limits) before they reach Ruckig.

use mimic_shm_types::{Joints, LimitSet, NUM_JOINTS};
use rsruckig::prelude::*;

/// Slack on the joint ranges for the stop check, rad (rounding only).
const POSITION_SLACK: f64 = 1e-9;

/// Commanded state: position, velocity, acceleration per joint.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SetpointState {
    /// rad
    pub position: Joints,
    /// rad/s
    pub velocity: Joints,
    /// rad/s²
    pub acceleration: Joints,
}

impl SetpointState {
    /// At rest at `q`.
    pub fn at_rest(q: Joints) -> Self {
        SetpointState {
            position: q,
            ..Default::default()
        }
    }

    /// True when every velocity and acceleration is exactly zero.
    pub fn is_at_rest(&self) -> bool {
        self.velocity
            .iter()
            .chain(&self.acceleration)
            .all(|&x| x == 0.0)
    }
}

/// Outcome of one generator step. `Copy`, no strings: it is on the cycle path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepStatus {
    /// Still moving toward the target.
    Working,
    /// At the target (tracking) or at rest (braking).
    Reached,
}

/// Ruckig failed (numerically) and there was nothing to fall back on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GeneratorError;

impl core::fmt::Display for GeneratorError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("the trajectory generator found no solution")
    }
}

impl std::error::Error for GeneratorError {}

/// The generator.
#[derive(Debug)]
pub struct MotionGenerator {
    tracker: Trackig<NUM_JOINTS, IgnoreErrorHandler>,
    track_input: InputParameter<NUM_JOINTS>,
    track_output: OutputParameter<NUM_JOINTS>,
    target: TargetState<NUM_JOINTS>,
    brake: Ruckig<NUM_JOINTS, IgnoreErrorHandler>,
    brake_input: InputParameter<NUM_JOINTS>,
    brake_output: OutputParameter<NUM_JOINTS>,
    braking: bool,
    /// The tracker's fallback plan predates the current state (after braking
    /// or following the reference directly).
    tracker_stale: bool,
    probe: Ruckig<NUM_JOINTS, IgnoreErrorHandler>,
    probe_input: InputParameter<NUM_JOINTS>,
    probe_trajectory: Trajectory<NUM_JOINTS>,
    pos_min: Joints,
    pos_max: Joints,
    dt: f64,
    state: SetpointState,
}

/// The generator plans within this fraction of the configured velocity,
/// acceleration and jerk limits, so that rounding and the sub-cycle
/// extrapolation in [`MotionGenerator::track`] can never reach the limits the
/// monitor enforces.
pub const PLANNING_MARGIN: f64 = 0.999;

fn limits_into(input: &mut InputParameter<NUM_JOINTS>, limits: &LimitSet) {
    for j in 0..NUM_JOINTS {
        input.max_velocity[j] = limits.vel[j] * PLANNING_MARGIN;
        input.max_acceleration[j] = limits.acc[j] * PLANNING_MARGIN;
        input.max_jerk[j] = limits.jerk[j] * PLANNING_MARGIN;
    }
}

impl MotionGenerator {
    /// A generator at rest at `q`, period `dt`, with `limits`. Allocates (once).
    pub fn new(dt: f64, limits: &LimitSet, q: Joints) -> Self {
        let mut track_input = InputParameter::new(None);
        limits_into(&mut track_input, limits);
        track_input.synchronization = Synchronization::None;
        let mut min = DataArrayOrVec::new(None, 0.0);
        let mut max = DataArrayOrVec::new(None, 0.0);
        for j in 0..NUM_JOINTS {
            min[j] = limits.pos_min[j];
            max[j] = limits.pos_max[j];
        }
        track_input.min_position = Some(min);
        track_input.max_position = Some(max);
        let mut brake_input = InputParameter::new(None);
        limits_into(&mut brake_input, limits);
        brake_input.control_interface = ControlInterface::Velocity;
        brake_input.synchronization = Synchronization::None;
        let probe_input = brake_input.clone();
        let mut g = MotionGenerator {
            tracker: Trackig::new(None, dt),
            track_input,
            track_output: OutputParameter::new(None),
            target: TargetState::new(None),
            brake: Ruckig::new(None, dt),
            brake_input,
            brake_output: OutputParameter::new(None),
            braking: false,
            tracker_stale: false,
            probe: Ruckig::new(None, dt),
            probe_input,
            probe_trajectory: Trajectory::new(None),
            pos_min: limits.pos_min,
            pos_max: limits.pos_max,
            dt,
            state: SetpointState::at_rest(q),
        };
        g.reset_to(q);
        g
    }

    /// Restarts at rest at `q` (e.g. the measured joints after a reset).
    pub fn reset_to(&mut self, q: Joints) {
        self.state = SetpointState::at_rest(q);
        self.tracker.reset();
        self.braking = false;
    }

    /// The commanded state after the last step.
    pub fn state(&self) -> &SetpointState {
        &self.state
    }

    /// Overwrites the commanded state (to roll back a step the limit monitor
    /// refused). Tracking and braking continue from it.
    pub fn restore(&mut self, state: SetpointState) {
        self.state = state;
        self.tracker.reset();
        self.braking = false;
    }

    fn load_current(input: &mut InputParameter<NUM_JOINTS>, s: &SetpointState) {
        for j in 0..NUM_JOINTS {
            input.current_position[j] = s.position[j];
            input.current_velocity[j] = s.velocity[j];
            input.current_acceleration[j] = s.acceleration[j];
        }
    }

    fn store_output(state: &mut SetpointState, out: &OutputParameter<NUM_JOINTS>) {
        for j in 0..NUM_JOINTS {
            state.position[j] = out.new_position[j];
            state.velocity[j] = out.new_velocity[j];
            state.acceleration[j] = out.new_acceleration[j];
        }
    }

    /// A cheap, conservative test that makes the Ruckig probe unnecessary:
    /// per joint, an upper bound on the braking distance (bring the
    /// acceleration to `-A` at jerk `J`, gaining at most `a²/2J` of speed on
    /// the way, then brake at `A`, then release) is less than half the room
    /// left before the range end the joint moves toward.
    fn clearly_stoppable(&self, state: &SetpointState) -> bool {
        let lim_a = &self.probe_input.max_acceleration;
        let lim_j = &self.probe_input.max_jerk;
        (0..NUM_JOINTS).all(|j| {
            let (p, v, a) = (state.position[j], state.velocity[j], state.acceleration[j]);
            let (amax, jmax) = (lim_a[j], lim_j[j]);
            // Mirror so that the joint moves (or accelerates) toward +.
            let (v, a, room) = if v > 0.0 || (v == 0.0 && a >= 0.0) {
                (v, a, self.pos_max[j] - p)
            } else {
                (-v, -a, p - self.pos_min[j])
            };
            let v_peak = v + a.max(0.0).powi(2) / (2.0 * jmax);
            let ramp = (a.max(-amax) + amax) / jmax + amax / jmax;
            let bound = v_peak * ramp + v_peak * v_peak / (2.0 * amax);
            2.0 * bound < room
        })
    }

    /// True when the fastest stop from `state` stays inside the joint ranges.
    /// Every state the tracker commits must pass this, so that braking (which
    /// follows exactly this profile) can never leave a range.
    fn can_stop_within_range(&mut self, state: &SetpointState) -> bool {
        if self.clearly_stoppable(state) {
            return true;
        }
        Self::load_current(&mut self.probe_input, state);
        match self
            .probe
            .calculate(&self.probe_input, &mut self.probe_trajectory)
        {
            Ok(RuckigResult::Working) => {
                let extrema = self.probe_trajectory.get_position_extrema();
                (0..NUM_JOINTS).all(|j| {
                    extrema[j].min >= self.pos_min[j] - POSITION_SLACK
                        && extrema[j].max <= self.pos_max[j] + POSITION_SLACK
                })
            }
            _ => false,
        }
    }

    /// Trackig never samples past the end of its plan: a target reachable in
    /// less than one period is sampled at the moment it is reached. The loop
    /// treats every sample as one period later, so without this the stream
    /// would be the reference itself, time-warped, and an acceleration step
    /// in the reference (a waypoint of a C1 path) would become a jerk of
    /// `Δa / dt`. Continuing the reached state with zero jerk (exactly what
    /// Ruckig does for a joint whose profile ended early) for the rest of the
    /// period makes the stream the samples of one continuous, jerk-limited
    /// trajectory, which is what the limit monitor checks.
    fn extrapolate_rest_of_cycle(&mut self) {
        let tau = self.dt - self.track_output.time;
        if tau <= 0.0 {
            return;
        }
        let s = &mut self.state;
        for j in 0..NUM_JOINTS {
            let (v, a) = (s.velocity[j], s.acceleration[j]);
            s.position[j] += v * tau + 0.5 * a * tau * tau;
            s.velocity[j] = v + a * tau;
        }
    }

    /// Commits the reference state itself, when the caller has checked that
    /// its finite differences keep the limits (the reference is feasible from
    /// here: Ruckig would only add lag). Refuses, changing nothing, if the
    /// fastest stop from it would leave a joint range. `Reached` when it is at
    /// rest.
    pub fn follow(
        &mut self,
        position: &Joints,
        velocity: &Joints,
        acceleration: &Joints,
    ) -> Option<StepStatus> {
        let candidate = SetpointState {
            position: *position,
            velocity: *velocity,
            acceleration: *acceleration,
        };
        if !self.can_stop_within_range(&candidate) {
            return None;
        }
        self.state = candidate;
        self.braking = false;
        self.tracker_stale = true;
        Some(if candidate.is_at_rest() {
            StepStatus::Reached
        } else {
            StepStatus::Working
        })
    }

    /// One tracking step toward the reference state at the next sample time.
    /// The caller guarantees finite inputs.
    pub fn track(
        &mut self,
        position: &Joints,
        velocity: &Joints,
        acceleration: &Joints,
    ) -> Result<StepStatus, GeneratorError> {
        if core::mem::take(&mut self.braking) | core::mem::take(&mut self.tracker_stale) {
            // The tracker's fallback plan predates the current state: forget it.
            self.tracker.reset();
        }
        Self::load_current(&mut self.track_input, &self.state);
        for j in 0..NUM_JOINTS {
            self.target.position[j] = position[j];
            self.target.velocity[j] = velocity[j];
            self.target.acceleration[j] = acceleration[j];
        }
        let result = self
            .tracker
            .update(&self.target, &self.track_input, &mut self.track_output);
        let previous = self.state;
        let status = match result {
            Ok(RuckigResult::Working) | Ok(RuckigResult::Finished) => {
                Self::store_output(&mut self.state, &self.track_output);
                self.extrapolate_rest_of_cycle();
                result
            }
            _ => return Err(GeneratorError),
        };
        let candidate = self.state;
        if !self.can_stop_within_range(&candidate) {
            // Following the reference would make a joint range unavoidable:
            // brake this cycle instead (the previous state passed this check,
            // so its fastest stop stays inside every range).
            self.state = previous;
            self.tracker.reset();
            self.brake()?;
            return Ok(StepStatus::Working);
        }
        match status {
            Ok(RuckigResult::Working) => Ok(StepStatus::Working),
            _ => {
                let at_target = (0..NUM_JOINTS).all(|j| {
                    (self.state.position[j] - position[j]).abs() <= 1e-9
                        && (self.state.velocity[j] - velocity[j]).abs() <= 1e-9
                });
                if at_target && velocity.iter().all(|&v| v == 0.0) {
                    // Land exactly on the target at rest: the residual is below
                    // 1e-9 rad, far inside every limit over one period.
                    self.state = SetpointState::at_rest(*position);
                    Ok(StepStatus::Reached)
                } else {
                    Ok(StepStatus::Working)
                }
            }
        }
    }

    /// One braking step; `Reached` once at rest (then it holds).
    pub fn brake(&mut self) -> Result<StepStatus, GeneratorError> {
        if self.state.is_at_rest() {
            self.braking = true;
            return Ok(StepStatus::Reached);
        }
        if !self.braking {
            Self::load_current(&mut self.brake_input, &self.state);
            for j in 0..NUM_JOINTS {
                self.brake_input.target_velocity[j] = 0.0;
                self.brake_input.target_acceleration[j] = 0.0;
            }
            self.braking = true;
        }
        let result = self.brake.update(&self.brake_input, &mut self.brake_output);
        match result {
            Ok(RuckigResult::Working) => {
                Self::store_output(&mut self.state, &self.brake_output);
                self.brake_output.pass_to_input(&mut self.brake_input);
                Ok(StepStatus::Working)
            }
            Ok(RuckigResult::Finished) => {
                Self::store_output(&mut self.state, &self.brake_output);
                self.state.velocity = [0.0; NUM_JOINTS];
                self.state.acceleration = [0.0; NUM_JOINTS];
                Ok(StepStatus::Reached)
            }
            _ => Err(GeneratorError),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> LimitSet {
        LimitSet {
            pos_min: [-3.0; 6],
            pos_max: [3.0; 6],
            vel: [1.0; 6],
            acc: [4.0; 6],
            jerk: [40.0; 6],
        }
    }

    #[test]
    fn tracking_a_fixed_target_reaches_it_exactly_at_rest() {
        let mut g = MotionGenerator::new(0.001, &limits(), [0.0; 6]);
        let target = [0.5, -0.2, 0.1, 0.0, 1.0, -1.0];
        let mut steps = 0;
        while g.track(&target, &[0.0; 6], &[0.0; 6]).unwrap() == StepStatus::Working {
            steps += 1;
            assert!(steps < 10_000);
        }
        assert_eq!(g.state().position, target);
        assert!(g.state().is_at_rest());
    }

    /// Regression: braking from a state at the acceleration limit once broke
    /// the jerk limit by 46 % (rsruckig's time-synchronised velocity
    /// interface); the state is the one the seeded 1000-goal test hit.
    #[test]
    fn braking_from_the_acceleration_limit_keeps_the_jerk_limit() {
        let d = mimic_config::MotionLimits::default();
        let limits = LimitSet {
            pos_min: mimic_sim::JointLimits::default().min,
            pos_max: mimic_sim::JointLimits::default().max,
            vel: d.vel,
            acc: d.acc,
            jerk: d.jerk,
        };
        let state = SetpointState {
            position: [
                -0.0161790030831517,
                0.8620612572400757,
                2.061317384815587,
                0.17201920966228815,
                0.44660158153137497,
                0.30780778243177337,
            ],
            velocity: [
                -1.0120281343081852,
                0.6545992492937561,
                0.3063569229136684,
                0.27430006518219807,
                0.4562702616224242,
                0.7656780306441082,
            ],
            acceleration: [
                1.499999999999991,
                0.8146291119589621,
                -6.0,
                -8.0,
                8.0,
                -4.847877262371995,
            ],
        };
        {
            let mut g = MotionGenerator::new(0.001, &limits, state.position);
            g.restore(state);
            // Positions one and two periods back, on the state's own parabola.
            let back = |k: f64| -> Joints {
                let t = -k * 0.001;
                core::array::from_fn(|j| {
                    state.position[j] + state.velocity[j] * t + 0.5 * state.acceleration[j] * t * t
                })
            };
            let mut stream = vec![back(2.0), back(1.0), state.position];
            while g.brake().unwrap() == StepStatus::Working {
                stream.push(g.state().position);
                assert!(stream.len() < 5_000);
            }
            for w in stream.windows(4) {
                #[allow(clippy::needless_range_loop)]
                for j in 0..NUM_JOINTS {
                    let dt = 0.001;
                    let v = |a: usize, b: usize| (w[b][j] - w[a][j]) / dt;
                    let acc = (v(2, 3) - v(1, 2)) / dt;
                    let jerk = (acc - (v(1, 2) - v(0, 1)) / dt) / dt;
                    assert!(v(2, 3).abs() <= limits.vel[j] * (1.0 + 1e-6), "v j{j}");
                    assert!(acc.abs() <= limits.acc[j] * (1.0 + 1e-6), "a j{j}: {acc}");
                    assert!(
                        jerk.abs() <= limits.jerk[j] * (1.0 + 1e-6) + 1e-3,
                        "jerk j{j}: {jerk}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_cheap_stop_test_never_contradicts_the_probe() {
        // Seeded states all over the range: whenever the cheap bound says
        // "clearly stoppable", the exact Ruckig probe must agree.
        let mut g = MotionGenerator::new(0.001, &limits(), [0.0; 6]);
        let mut seed = 0x1234_5678_u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let (mut cheap, mut total) = (0, 0);
        for _ in 0..20_000 {
            let state = SetpointState {
                position: core::array::from_fn(|_| 2.9 * next()),
                velocity: core::array::from_fn(|_| next()),
                acceleration: core::array::from_fn(|_| 4.0 * next()),
            };
            total += 1;
            if g.clearly_stoppable(&state) {
                cheap += 1;
                g.probe_input
                    .current_position
                    .copy_from_slice(&state.position);
                MotionGenerator::load_current(&mut g.probe_input, &state);
                let r = g
                    .probe
                    .calculate(&g.probe_input, &mut g.probe_trajectory)
                    .unwrap();
                assert_eq!(r, RuckigResult::Working);
                let e = g.probe_trajectory.get_position_extrema();
                for j in 0..6 {
                    assert!(e[j].min >= -3.0 && e[j].max <= 3.0, "{state:?}");
                }
            }
        }
        assert!(
            cheap > total / 10,
            "the cheap test should decide often ({cheap} of {total})"
        );
    }

    #[test]
    fn braking_comes_to_rest_and_holds() {
        let mut g = MotionGenerator::new(0.001, &limits(), [0.0; 6]);
        for _ in 0..300 {
            g.track(&[2.0; 6], &[0.0; 6], &[0.0; 6]).unwrap();
        }
        assert!(g.state().velocity[0] > 0.5);
        let mut steps = 0;
        while g.brake().unwrap() == StepStatus::Working {
            steps += 1;
            assert!(steps < 10_000);
        }
        assert!(g.state().is_at_rest());
        let p = g.state().position;
        assert_eq!(g.brake().unwrap(), StepStatus::Reached);
        assert_eq!(g.state().position, p);
    }
}
