//! Torque-loop bandwidth against the joint-loop bandwidth (thesis 2.2.3.1: "approximately ten
//! times the bandwidth of the PID controllers").
//!
//! Models (stated here, used nowhere else):
//! * **Joint loop**: joint 1, Table 11 gains (default `DerivativeMode::OnReference`), on a
//!   rigid inertia `I = K_ND²/(2 K_P)` = 3422 kg·m² (the inertia at which Table 11 gives
//!   ζ = 0.707, see `pid.rs`), no friction. Controller at 1 kHz with zero-order hold; plant
//!   integrated with 20 semi-implicit Euler sub-steps per sample. Closed form: (A.1).
//! * **Torque loop**: Table 13 PI (pure PI, `feedforward_gain = 0`) on an actuator whose
//!   load-cell force follows the command through a first-order lag T_a (motor current loop,
//!   amplifier and drive compliance; the thesis gives no actuator dynamics, so T_a is swept
//!   over 5, 10, 20 and 50 ms; below ≈ 3 ms the
//!   1 kHz sampling dominates — with K_P = 2 the sampled loop is unstable for T_a < 0.91 ms),
//!   blocked output, integrated exactly over each 1 ms sample.
//!   Closed form: the sampled loop `C(z)G(z)/(1 + C(z)G(z))` with
//!   `C(z) = K_P + K_I·dt/(1 − z⁻¹)` and `G(z) = (1 − a)z⁻¹/(1 − a z⁻¹)`, `a = e^(−dt/T_a)`.
//!   Also the continuous ideal actuator (`F = F_cmd`), whose bandwidth is the design value
//!   `K_I/√(1 + 2K_P − K_P²)` = 100 rad/s.
//!
//! Each bandwidth is measured by simulating sinusoids and fitting the steady-state response
//! (projection on sin/cos over whole periods), then bisecting for the −3 dB frequency.

use heavylift_control::pid::{Pid, PidInput, PidParams};
use heavylift_control::torque_loop::{TorqueLoop, TorqueLoopParams};

const DT: f64 = 1e-3;
const INV_SQRT2: f64 = std::f64::consts::FRAC_1_SQRT_2;

#[derive(Clone, Copy)]
struct C(f64, f64);
impl C {
    fn add(self, o: C) -> C {
        C(self.0 + o.0, self.1 + o.1)
    }
    fn mul(self, o: C) -> C {
        C(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
    }
    fn div(self, o: C) -> C {
        let d = o.0 * o.0 + o.1 * o.1;
        C(
            (self.0 * o.0 + self.1 * o.1) / d,
            (self.1 * o.0 - self.0 * o.1) / d,
        )
    }
    fn abs(self) -> f64 {
        self.0.hypot(self.1)
    }
    fn s(x: f64) -> C {
        C(x, 0.0)
    }
}

/// −3 dB crossing of `gain` in `[lo, hi]` (gain(lo) above, gain(hi) below), by bisection.
fn crossing(gain: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    assert!(gain(lo) > INV_SQRT2 && gain(hi) < INV_SQRT2);
    for _ in 0..30 {
        let mid = (lo * hi).sqrt();
        if gain(mid) > INV_SQRT2 {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi / lo < 1.0005 {
            break;
        }
    }
    (lo * hi).sqrt()
}

/// Amplitude ratio of `y` to a unit sinusoid of frequency `w`, from `samples` taken over
/// whole periods after settling.
fn fit_gain(w: f64, t: &[f64], y: &[f64]) -> f64 {
    let (mut a, mut b) = (0.0, 0.0);
    for (ti, yi) in t.iter().zip(y) {
        a += yi * (w * ti).sin();
        b += yi * (w * ti).cos();
    }
    let n = t.len() as f64;
    (2.0 / n) * a.hypot(b)
}

fn joint_loop_gain_sim(w: f64) -> f64 {
    let p = PidParams::LIGHT_PAYLOAD[0];
    let inertia = p.knd * p.knd / (2.0 * p.kp);
    let mut pid = Pid::new(p).unwrap();
    let amp = 0.01;
    let period = 2.0 * std::f64::consts::PI / w;
    let settle = (4.0 * period / DT).ceil() as usize;
    let measure = ((6.0 * period / DT).round() as usize).max(1);
    let (mut q, mut qd) = (0.0f64, 0.0f64);
    let (mut ts, mut ys) = (Vec::new(), Vec::new());
    for i in 0..settle + measure {
        let t = i as f64 * DT;
        let out = pid.update(
            DT,
            &PidInput {
                q_des: amp * (w * t).sin(),
                qd_des: amp * w * (w * t).cos(),
                q,
                qd,
            },
        );
        let h = DT / 20.0;
        for _ in 0..20 {
            qd += h * out.torque / inertia;
            q += h * qd;
        }
        if i >= settle {
            ts.push(t + DT);
            ys.push(q / amp);
        }
    }
    // Trim to whole periods of the measured span.
    let keep = ((((ts.len() as f64) * DT) / period).floor() * period / DT).round() as usize;
    fit_gain(w, &ts[..keep.max(1)], &ys[..keep.max(1)])
}

fn joint_loop_gain_closed_form(w: f64) -> f64 {
    // (A.1): (K_D s² + K_P s + K_I)/(I s³ + K_ND s² + K_P s + K_I).
    let p = PidParams::LIGHT_PAYLOAD[0];
    let i = p.knd * p.knd / (2.0 * p.kp);
    let s = C(0.0, w);
    let s2 = s.mul(s);
    let s3 = s2.mul(s);
    let num = C::s(p.kd).mul(s2).add(C::s(p.kp).mul(s)).add(C::s(p.ki));
    let den = C::s(i)
        .mul(s3)
        .add(C::s(p.knd).mul(s2))
        .add(C::s(p.kp).mul(s))
        .add(C::s(p.ki));
    num.div(den).abs()
}

fn torque_loop_gain_sim(t_a: f64, w: f64) -> f64 {
    let mut tl = TorqueLoop::new(TorqueLoopParams::default()).unwrap();
    let a = (-DT / t_a).exp();
    let amp = 1000.0;
    let period = 2.0 * std::f64::consts::PI / w;
    let settle = ((10.0 * period).max(0.3) / DT).ceil() as usize;
    let n_periods = (20.0f64).max((0.5 / period).ceil());
    let measure = (n_periods * period / DT).round() as usize;
    let mut f = 0.0;
    let (mut ts, mut ys) = (Vec::new(), Vec::new());
    for i in 0..settle + measure {
        let t = i as f64 * DT;
        let out = tl.update(DT, amp * (w * t).sin(), f);
        f = a * f + (1.0 - a) * out.force_cmd_n;
        if i >= settle {
            ts.push(t + DT);
            ys.push(f / amp);
        }
    }
    let keep = ((((ts.len() as f64) * DT) / period).floor() * period / DT).round() as usize;
    fit_gain(w, &ts[..keep.max(1)], &ys[..keep.max(1)])
}

fn torque_loop_gain_closed_form(t_a: f64, w: f64) -> f64 {
    let p = TorqueLoopParams::default();
    let a = (-DT / t_a).exp();
    let zinv = C((w * DT).cos(), -(w * DT).sin());
    let one = C::s(1.0);
    let c = C::s(p.kp).add(C::s(p.ki * DT).div(one.add(C::s(-1.0).mul(zinv))));
    let g = C::s(1.0 - a).mul(zinv).div(one.add(C::s(-a).mul(zinv)));
    let cg = c.mul(g);
    cg.div(one.add(cg)).abs()
}

#[test]
fn torque_loop_is_about_ten_times_faster_than_the_joint_loop() {
    // Joint loop: simulation against (A.1).
    let bw_joint_cf = crossing(joint_loop_gain_closed_form, 1.0, 30.0);
    let bw_joint = crossing(joint_loop_gain_sim, 1.0, 30.0);
    eprintln!(
        "joint loop −3 dB: simulated {:.3} rad/s ({:.3} Hz), (A.1) {:.3} rad/s",
        bw_joint,
        bw_joint / (2.0 * std::f64::consts::PI),
        bw_joint_cf
    );
    assert!((bw_joint / bw_joint_cf - 1.0).abs() < 0.02);
    // 2.2.1: a decade below the 5-9 Hz structural resonance.
    assert!((0.5..1.0).contains(&(bw_joint / (2.0 * std::f64::consts::PI))));

    // Continuous ideal-actuator design value K_I/√(1 + 2K_P − K_P²) = 100 rad/s.
    let p = TorqueLoopParams::default();
    let ideal = |w: f64| {
        let s = C(0.0, w);
        C::s(p.kp)
            .mul(s)
            .add(C::s(p.ki))
            .div(C::s(1.0 + p.kp).mul(s).add(C::s(p.ki)))
            .abs()
    };
    let bw_ideal = crossing(ideal, 10.0, 2000.0);
    assert!((bw_ideal - p.ki / (1.0 + 2.0 * p.kp - p.kp * p.kp).sqrt()).abs() < 0.1);
    eprintln!(
        "torque loop, ideal actuator: {bw_ideal:.1} rad/s, ratio {:.1}",
        bw_ideal / bw_joint
    );
    assert!(bw_ideal / bw_joint >= 10.0);

    // Sampled loop with actuator lag: simulation against the sampled closed form; the
    // torque loop stays at least a decade faster than the joint loop and well damped.
    for t_a in [0.005, 0.01, 0.02, 0.05] {
        let cf = |w: f64| torque_loop_gain_closed_form(t_a, w);
        let peak = (0..=1500)
            .map(|k| cf(10f64.powf(k as f64 / 500.0)))
            .fold(0.0f64, f64::max);
        let bw_cf = crossing(cf, 10.0, 1000.0);
        let bw = crossing(|w| torque_loop_gain_sim(t_a, w), 10.0, 1000.0);
        let ratio = bw / bw_joint;
        eprintln!(
            "torque loop, T_a = {:>4.0} ms: simulated {bw:.1} rad/s ({:.1} Hz), closed form \
             {bw_cf:.1} rad/s, peak {peak:.3}, ratio to joint loop {ratio:.1}",
            t_a * 1e3,
            bw / (2.0 * std::f64::consts::PI)
        );
        assert!((bw / bw_cf - 1.0).abs() < 0.02);
        assert!(peak < 1.2, "resonant peak {peak}");
        assert!(ratio >= 10.0, "ratio {ratio}");
    }
}
