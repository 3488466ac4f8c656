//! The resolved-rate helpers of the law stage: joystick joint rates, the Cartesian step
//! through `J_task⁻¹` with speed limits, joint limits and software bands (a uniform factor
//! that keeps the joystick's direction, or insertion mode's slide along a limit,
//! `limit_projection.rs`), so `q_des` never leaves its limits and nothing winds up.

use super::Controller;
use crate::limit_projection::{project, RateBounds};
use crate::mode::{Joystick, OperatorInput, Refusal, MAX_JOINTS};

impl Controller {
    /// Desired joint rates of position mode from the joystick.
    pub(super) fn position_motion(
        &mut self,
        input: &OperatorInput,
        dt: f64,
        qdv: &mut [f64; MAX_JOINTS],
    ) {
        let n = self.n;
        match input.joystick {
            Joystick::None => {}
            Joystick::Joint(v) => {
                qdv[..n].copy_from_slice(&v[..n]);
                let s = self.speed_scale(qdv);
                if s < 1.0 {
                    self.status.speed_limited = true;
                    for x in qdv[..n].iter_mut() {
                        *x *= s;
                    }
                }
                // Clip each joint at its limit (independently: a joint command), never
                // moving a joint further out than it is.
                for j in 0..n {
                    let x = self.q_des[j];
                    let step = qdv[j] * dt;
                    let clipped = if step > 0.0 && x + step > self.q_hi[j] {
                        (self.q_hi[j] - x).max(0.0)
                    } else if step < 0.0 && x + step < self.q_lo[j] {
                        (self.q_lo[j] - x).min(0.0)
                    } else {
                        step
                    };
                    if clipped != step {
                        self.status.joint_limit_active = true;
                        qdv[j] = clipped / dt;
                    }
                }
            }
            Joystick::Cartesian(x) => {
                if self.singular {
                    self.status.cartesian_refused = Some(Refusal::NearSingularity {
                        measure: self.measure,
                    });
                    return;
                }
                // Per-axis speed limits: scale the whole twist.
                let mut s: f64 = 1.0;
                for (v, lim) in x.iter().zip(&self.config.cartesian_speed_limit) {
                    if v.abs() > *lim {
                        s = s.min(lim / v.abs());
                    }
                }
                if s < 1.0 {
                    self.status.speed_limited = true;
                }
                let xs = x.map(|v| v * s);
                self.status.desired_twist = xs;
                self.cartesian_step(false, &xs, dt, qdv, false);
            }
        }
    }

    /// Resolved-rate step for a twist (base frame or endpoint frame), with joint speed
    /// limits, and joint limits and software bands applied as one factor (`slide` false:
    /// the joystick's direction is kept) or by [`crate::limit_projection`] (`slide` true,
    /// insertion mode: only the motion toward a limit or band is stopped).
    pub(super) fn cartesian_step(
        &mut self,
        endpoint_frame: bool,
        x: &[f64; 6],
        dt: f64,
        qdv: &mut [f64; MAX_JOINTS],
        slide: bool,
    ) {
        let n = self.n;
        let mut v = [0.0; MAX_JOINTS];
        if !self.resolve(endpoint_frame, x, &mut v) {
            self.status.cartesian_refused = Some(Refusal::JacobianSingular);
            return;
        }
        let s_speed = self.speed_scale(&v);
        if s_speed < 1.0 {
            self.status.speed_limited = true;
            for x in v[..n].iter_mut() {
                *x *= s_speed;
            }
        }
        if slide {
            self.slide_on_limits(endpoint_frame, x, dt, &mut v);
            qdv[..n].copy_from_slice(&v[..n]);
            return;
        }
        let (s_lim, refusal) = self.limit_scale(&v, dt);
        if s_lim < 1.0 {
            self.status.joint_limit_active = true;
            if let Some(r) = refusal {
                self.status.cartesian_refused = Some(r);
            }
        }
        for j in 0..n {
            qdv[j] = v[j] * s_lim;
        }
    }

    /// Insertion mode's limit handling: the joints whose step would leave their limits or
    /// enter a software band are pinned at the bound and the others re-solve the twist
    /// (least squares, rotational rows weighted by the characteristic length); the joint
    /// speed limits are re-applied to the result. Sets the status flags.
    fn slide_on_limits(
        &mut self,
        endpoint_frame: bool,
        x: &[f64; 6],
        dt: f64,
        v: &mut [f64; MAX_JOINTS],
    ) {
        let n = self.n;
        let jac = if endpoint_frame {
            &self.data_des.jacobian_endpoint
        } else {
            &self.data_des.jacobian_base
        };
        let mut a = [[0.0; MAX_JOINTS]; MAX_JOINTS];
        let mut xt = [0.0; MAX_JOINTS];
        let mut w = [1.0; MAX_JOINTS];
        for (r, &row) in self.model.task_rows().iter().enumerate().take(n) {
            for c in 0..n {
                a[r][c] = jac[(row, c)];
            }
            xt[r] = x[row];
            if row >= 3 {
                w[r] = self.model.characteristic_length;
            }
        }
        let mut bounds = RateBounds::free();
        for j in 0..n {
            bounds.limit(j, self.q_des[j], self.q_lo[j], self.q_hi[j], dt);
        }
        let limits = bounds;
        for b in &self.config.cartesian_bands {
            if let Some(&q) = self.q_des.get(b.joint) {
                bounds.band(b.joint, q, b.lower, b.upper, dt);
            }
        }
        let p = project(&a, &xt, &w, n, &bounds, self.config.solve_tolerance, v);
        if p.any() {
            self.status.joint_limit_active = true;
            // A band stopped a joint when it was pinned at a bound the band tightened.
            let by_band = |j: usize| {
                (bounds.hi[j] < limits.hi[j] && v[j] == bounds.hi[j])
                    || (bounds.lo[j] > limits.lo[j] && v[j] == bounds.lo[j])
            };
            if let Some(j) = (0..n).find(|&j| p.pinned[j] && by_band(j)) {
                self.status.cartesian_refused = Some(Refusal::SoftwareBlock { joint: j as u8 });
            }
        }
        let s = self.speed_scale(v);
        if s < 1.0 {
            self.status.speed_limited = true;
            for q in v[..n].iter_mut() {
                *q *= s;
            }
        }
    }

    /// Uniform factor in [0, 1] that keeps every `|qd[j]|` within its speed limit.
    fn speed_scale(&self, qd: &[f64; MAX_JOINTS]) -> f64 {
        let mut s: f64 = 1.0;
        for j in 0..self.n {
            let v = qd[j].abs();
            if v > self.speed[j] {
                s = s.min(self.speed[j] / v);
            }
        }
        s
    }

    /// Uniform factor in [0, 1] that keeps a Cartesian step inside the joint limits and
    /// out of the software bands; the refusal when a band stopped it.
    fn limit_scale(&self, qd: &[f64; MAX_JOINTS], dt: f64) -> (f64, Option<Refusal>) {
        let mut s: f64 = 1.0;
        for j in 0..self.n {
            let step = qd[j] * dt;
            let x = self.q_des[j];
            if step > 0.0 && x + step > self.q_hi[j] {
                s = s.min(((self.q_hi[j] - x) / step).max(0.0));
            } else if step < 0.0 && x + step < self.q_lo[j] {
                s = s.min(((self.q_lo[j] - x) / step).max(0.0));
            }
        }
        let mut refusal = None;
        for b in &self.config.cartesian_bands {
            let j = b.joint;
            let (Some(&x), Some(&v)) = (self.q_des.get(j), qd.get(j)) else {
                continue;
            };
            let step = v * dt;
            let before = s;
            if x <= b.lower && x + step > b.lower {
                s = s.min(((b.lower - x) / step).max(0.0));
            } else if x >= b.upper && x + step < b.upper {
                s = s.min(((b.upper - x) / step).max(0.0));
            } else if x > b.lower && x < b.upper {
                let centre = 0.5 * (b.lower + b.upper);
                if (x - centre) * step <= 0.0 && step != 0.0 {
                    s = 0.0;
                }
            }
            if s < before {
                refusal = Some(Refusal::SoftwareBlock { joint: j as u8 });
            }
        }
        (s, refusal)
    }

    /// Solves `J_task·q̇ = x_task` for the task rows of `jacobian` (base or endpoint).
    fn resolve(&mut self, endpoint_frame: bool, x: &[f64; 6], qd: &mut [f64; MAX_JOINTS]) -> bool {
        let n = self.n;
        let jac = if endpoint_frame {
            &self.data_des.jacobian_endpoint
        } else {
            &self.data_des.jacobian_base
        };
        for (r, &row) in self.model.task_rows().iter().enumerate().take(n) {
            for c in 0..n {
                self.sys.a[r][c] = jac[(row, c)];
            }
            self.sys.b[r] = x[row];
        }
        if !self.sys.solve(n, self.config.solve_tolerance) {
            return false;
        }
        qd[..n].copy_from_slice(&self.sys.b[..n]);
        true
    }
}
