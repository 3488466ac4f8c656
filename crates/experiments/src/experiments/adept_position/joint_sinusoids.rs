//! `adept-joint-sinusoids` (thesis 4.3.1, Figures 49-52): each AdeptOne joint tracks a
//! sinusoidal desired position with no, standard (4.1) and composite-variable (4.4)
//! friction compensation; joint 3's run continues with a step (Figure 51 B, D, F).
//!
//! # Protocol (per joint `j` and variant)
//! 1. The plant rests at `motion.q0` under its gravity hold; the controller activates there.
//! 2. `motion.lead_in_s` of hold, then `q_des,j = q0_j + A_j·sin(2π(t − t0)/T_j)` for
//!    `motion.cycles` periods (the joint joystick integrates `q_des`; its rate is chosen so
//!    that `q_des` lands on the sinusoid exactly every sample), then `motion.settle_s` at
//!    `q0_j`. The other joints hold `q0`.
//! 3. Joint 3 only: `q_des,3` then steps by `step.size_m` (limited by the controller's 0.2 m/s
//!    joint-3 speed limit: a 0.3 s ramp for 6 cm) and holds for `step.hold_s`. The observers
//!    keep what they learnt during the sinusoid (on the robot the tests followed each other).
//!
//! The variant applies to every joint when `motion.compensate_all_joints` (the thesis's
//! normal setup: only the joint-1 extraction of Appendix C turned the others off), else to
//! the moving joint only. All observers are one-sided here (the "discontinuous" two-sided
//! form is introduced in 4.4.2 for the extraction); `motion.two_sided` overrides per joint.
//!
//! # Metrics
//! * `rms_error.jN.V`, `max_error.jN.V`: RMS and largest `|q_des − q|` of joint N (rad, m
//!   for joint 3) from the start of the sinusoid to the end of the settle, variant V.
//! * `travel.jN.V`: range of joint N's motion over that window (rad, m).
//! * `step_steady_error_m.j3.V`: `|q_target − q3|` averaged over the last
//!   `step.steady_window_s` of the step hold, m; `step_overshoot_m.j3.V`: largest excursion
//!   of q3 beyond the step target in the step direction, m (0 if none);
//!   `step_moved_m.j3.V`: how far joint 3 moved towards the target, m.
//! * `gravity_error_j3_n`: the controller's constant joint-3 compensation minus the true
//!   holding force, N.

use heavylift_control::{Joystick, OperatorInput};
use serde::{Deserialize, Serialize};

use super::{
    four, in_range, invalid, ControllerSettings, ObserverSettings, PlantSettings, Rig, Setup,
    Timing, Variant, N,
};
use crate::experiments::common::plot;
use crate::metrics::{max, mean, rms};
use crate::plot::{Chart, PlotSeries};
use crate::registry::{ExperimentEntry, RunError};
use crate::{ConfigError, ExperimentConfig, Outcome, Plot, Series};

/// The embedded TOML.
pub const TOML: &str = include_str!("../../../../../experiments/adept-joint-sinusoids.toml");

/// Registry entry.
pub const ENTRY: ExperimentEntry = ExperimentEntry {
    name: "adept-joint-sinusoids",
    section: "4.3.1",
    title: "AdeptOne joint sinusoids and joint-3 step with no, standard and composite friction compensation",
    toml: TOML,
    run,
};

/// The sinusoids.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Motion {
    /// Start and centre configuration, rad (m for joint 3). Default (0, 1.0, 0.1, 0).
    pub q0: Vec<f64>,
    /// Sinusoid amplitude per joint, rad (m). Range (0, 2]. Default (0.5, 0.5, 0.08, 1.0):
    /// joint 3's 8 cm lets the first downward swing build the 6.3 cm of PD error that breaks
    /// it free once (so the observers, starting from 0, see motion), while the uncompensated
    /// joint still sticks against more than 6 cm of error (4.3.1).
    pub amplitude: Vec<f64>,
    /// Sinusoid period per joint, s. Range [1, 120]. Default 10 for each joint.
    pub period_s: Vec<f64>,
    /// Number of periods. Range [0.5, 20]. Default 2.
    pub cycles: f64,
    /// Hold before the sinusoid, s. Range [0, 10]. Default 1.
    pub lead_in_s: f64,
    /// Hold at q0 after the sinusoid, s. Range [0, 30]. Default 2.
    pub settle_s: f64,
    /// Apply the variant to every joint (true) or to the moving joint only. Default true.
    pub compensate_all_joints: bool,
    /// Two-sided observers (4.4.2) per joint. Default false for every joint.
    pub two_sided: Vec<bool>,
}

impl Default for Motion {
    fn default() -> Self {
        Self {
            q0: vec![0.0, 1.0, 0.1, 0.0],
            amplitude: vec![0.5, 0.5, 0.08, 1.0],
            period_s: vec![10.0; N],
            cycles: 2.0,
            lead_in_s: 1.0,
            settle_s: 2.0,
            compensate_all_joints: true,
            two_sided: vec![false; N],
        }
    }
}

/// Joint 3's step (Figure 51 B, D, F).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepTest {
    /// Step of q_des,3 from q0_3, m (positive lowers the quill). Range [−0.09, 0.09], ≠ 0.
    /// Default 0.06 (the "6 cm" of 4.3.1).
    pub size_m: f64,
    /// Hold after the step, s. Range [1, 60]. Default 8.
    pub hold_s: f64,
    /// Final window over which the steady error is averaged, s. Range (0, hold_s]. Default 0.5.
    pub steady_window_s: f64,
}

impl Default for StepTest {
    fn default() -> Self {
        Self {
            size_m: 0.06,
            hold_s: 8.0,
            steady_window_s: 0.5,
        }
    }
}

/// Check limits.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Checks {
    /// Joint 3 without compensation "stalls": its largest error is at least this, m
    /// (4.3.1: 6 cm of error does not break it free). Default 0.05.
    pub j3_stall_min_error_m: f64,
}

impl Default for Checks {
    fn default() -> Self {
        Self {
            j3_stall_min_error_m: 0.05,
        }
    }
}

/// Every parameter of `adept-joint-sinusoids`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// Seed (the runs are deterministic and use no randomness; kept for the convention).
    pub seed: u64,
    /// Robot file: built-in name or path. Default `adept-one`.
    pub robot: String,
    /// Timing.
    pub timing: Timing,
    /// Plant friction settings.
    pub plant: PlantSettings,
    /// Controller settings.
    pub controller: ControllerSettings,
    /// Observer gains.
    pub observer: ObserverSettings,
    /// The sinusoids.
    pub motion: Motion,
    /// Joint 3's step.
    pub step: StepTest,
    /// Check limits.
    pub checks: Checks,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            seed: 1,
            robot: "adept-one".into(),
            timing: Timing::default(),
            plant: PlantSettings::default(),
            controller: ControllerSettings::default(),
            observer: ObserverSettings::default(),
            motion: Motion::default(),
            step: StepTest::default(),
            checks: Checks::default(),
        }
    }
}

impl Params {
    /// Checks every field that does not need the robot.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.timing.validate()?;
        self.plant.validate()?;
        self.controller.validate()?;
        self.observer.validate()?;
        let m = &self.motion;
        four("motion.q0", &m.q0, -10.0, 10.0)?;
        four("motion.amplitude", &m.amplitude, 1e-6, 2.0)?;
        four("motion.period_s", &m.period_s, 1.0, 120.0)?;
        in_range("motion.cycles", m.cycles, 0.5, 20.0)?;
        in_range("motion.lead_in_s", m.lead_in_s, 0.0, 10.0)?;
        in_range("motion.settle_s", m.settle_s, 0.0, 30.0)?;
        if m.two_sided.len() != N {
            return Err(invalid("motion.two_sided", "needs 4 values"));
        }
        let s = &self.step;
        in_range("step.size_m", s.size_m, -0.09, 0.09)?;
        if s.size_m == 0.0 {
            return Err(invalid("step.size_m", "must not be 0"));
        }
        in_range("step.hold_s", s.hold_s, 1.0, 60.0)?;
        in_range("step.steady_window_s", s.steady_window_s, 1e-3, s.hold_s)?;
        in_range(
            "checks.j3_stall_min_error_m",
            self.checks.j3_stall_min_error_m,
            0.0,
            1.0,
        )
    }
}

/// One run's record at the control rate.
#[derive(Clone, Debug, Default)]
struct Trace {
    t: Vec<f64>,
    q_des: Vec<f64>,
    q: Vec<f64>,
    estimate: Vec<f64>,
    tau_fc: Vec<f64>,
}

/// The result of one joint/variant run.
#[derive(Clone, Debug, Default)]
struct RunResult {
    trace: Trace,
    /// End of the sinusoid + settle window, s.
    window: (f64, f64),
    /// Step start time (joint 3), s.
    step_t: Option<f64>,
    gravity_error: f64,
}

fn run_one(
    p: &Params,
    setup: &Setup,
    j: usize,
    variant: Variant,
    progress: (f64, f64),
) -> Result<RunResult, RunError> {
    let m = &p.motion;
    let mut variants = [Variant::None; N];
    for (k, v) in variants.iter_mut().enumerate() {
        if m.compensate_all_joints || k == j {
            *v = variant;
        }
    }
    let mut two = [false; N];
    two.copy_from_slice(&m.two_sided);
    let config = setup.controller_config(&p.observer, variants, two);
    let mut rig = Rig::new(setup, &m.q0, config)?;
    let dt = rig.period_s();
    let t0 = m.lead_in_s;
    let t_sine_end = t0 + m.cycles * m.period_s[j];
    let t_settle_end = t_sine_end + m.settle_s;
    let step = j == 2;
    let t_end = if step {
        t_settle_end + p.step.hold_s
    } else {
        t_settle_end
    };
    let steps = (t_end / dt).round() as usize;
    let target = |t: f64| -> f64 {
        if t < t0 || t >= t_sine_end {
            if step && t >= t_settle_end {
                m.q0[j] + p.step.size_m
            } else {
                m.q0[j]
            }
        } else {
            m.q0[j] + m.amplitude[j] * (2.0 * std::f64::consts::PI * (t - t0) / m.period_s[j]).sin()
        }
    };
    let mut tr = Trace::default();
    for i in 0..steps {
        let t = rig.time_s();
        let mut v = [0.0; heavylift_control::MAX_JOINTS];
        v[j] = super::rate_to(target(t + dt), rig.controller.q_des()[j], dt);
        let input = OperatorInput {
            joystick: Joystick::Joint(v),
            ..OperatorInput::default()
        };
        rig.step(&input)?;
        tr.t.push(rig.time_s());
        tr.q_des.push(rig.controller.q_des()[j]);
        tr.q.push(rig.plant.q()[j]);
        tr.estimate.push(rig.controller.observer_estimates()[j]);
        tr.tau_fc.push(rig.controller.telemetry().tau_friction[j]);
        if i % 256 == 0 {
            crate::progress::report(
                progress.0 + (progress.1 - progress.0) * i as f64 / steps as f64,
            );
        }
    }
    Ok(RunResult {
        trace: tr,
        window: (t0, t_settle_end),
        step_t: step.then_some(t_settle_end),
        gravity_error: rig.gravity_error_j3_n,
    })
}

fn window_errors(r: &RunResult) -> (Vec<f64>, Vec<f64>) {
    let tr = &r.trace;
    let mut e = Vec::new();
    let mut q = Vec::new();
    for i in 0..tr.t.len() {
        if tr.t[i] >= r.window.0 && tr.t[i] <= r.window.1 + 1e-9 {
            e.push((tr.q_des[i] - tr.q[i]).abs());
            q.push(tr.q[i]);
        }
    }
    (e, q)
}

/// Runs the experiment.
pub fn run(config: &ExperimentConfig) -> Result<Outcome, RunError> {
    let p: Params = config.typed()?;
    p.validate()?;
    let setup = Setup::new(&p.robot, p.timing, p.plant.clone(), p.controller.clone())?;
    if !setup.model.within_limits(&p.motion.q0) {
        return Err(invalid("motion.q0", "outside the robot's joint limits").into());
    }
    for j in 0..N {
        let (lo, hi) = (
            p.motion.q0[j] - p.motion.amplitude[j],
            p.motion.q0[j] + p.motion.amplitude[j],
        );
        let jl = &setup.model.joints[j];
        if lo < jl.lower || hi > jl.upper {
            return Err(invalid(
                &format!("motion.amplitude[{j}]"),
                format!(
                    "q0 ± amplitude = [{lo}, {hi}] leaves the joint range [{}, {}]",
                    jl.lower, jl.upper
                ),
            )
            .into());
        }
    }
    let target3 = p.motion.q0[2] + p.step.size_m;
    let jl3 = &setup.model.joints[2];
    if target3 < jl3.lower || target3 > jl3.upper {
        return Err(invalid("step.size_m", "the step target leaves joint 3's range").into());
    }
    let mut out = Outcome::new("adept-joint-sinusoids");
    let mut results: Vec<Vec<RunResult>> = Vec::new();
    let total = (N * Variant::ALL.len()) as f64;
    let mut done = 0.0;
    for j in 0..N {
        let mut per = Vec::new();
        for v in Variant::ALL {
            let r = run_one(&p, &setup, j, v, (done / total, (done + 1.0) / total))?;
            done += 1.0;
            let (e, q) = window_errors(&r);
            let name = format!("j{}.{}", j + 1, v.name());
            let joint_unit = if setup.model.joints[j].is_angular() {
                "rad"
            } else {
                "m"
            };
            out.metric(format!("rms_error.{name}"), rms(&e), joint_unit);
            out.metric(format!("max_error.{name}"), max(&e), joint_unit);
            out.metric(
                format!("travel.{name}"),
                max(&q) - crate::metrics::min(&q),
                joint_unit,
            );
            if let Some(ts) = r.step_t {
                let tr = &r.trace;
                let dir = p.step.size_m.signum();
                let t_end = tr.t.last().copied().unwrap_or(ts);
                let mut steady = Vec::new();
                let mut over: f64 = 0.0;
                let mut q_at_step = f64::NAN;
                for i in 0..tr.t.len() {
                    if tr.t[i] >= ts && q_at_step.is_nan() {
                        q_at_step = tr.q[i];
                    }
                    if tr.t[i] >= ts {
                        over = over.max((tr.q[i] - target3) * dir);
                    }
                    if tr.t[i] >= t_end - p.step.steady_window_s {
                        steady.push((target3 - tr.q[i]).abs());
                    }
                }
                let q_last = tr.q.last().copied().unwrap_or(f64::NAN);
                out.metric(
                    format!("step_steady_error_m.j3.{}", v.name()),
                    mean(&steady),
                    "m",
                );
                out.metric(
                    format!("step_overshoot_m.j3.{}", v.name()),
                    over.max(0.0),
                    "m",
                );
                out.metric(
                    format!("step_moved_m.j3.{}", v.name()),
                    (q_last - q_at_step) * dir,
                    "m",
                );
            }
            out.metric("gravity_error_j3_n", r.gravity_error, "N");
            per.push(r);
        }
        results.push(per);
    }
    checks(&mut out, &p);
    notes(&mut out);
    let (series, plots) = outputs(&results);
    out.series = series;
    out.plots = plots;
    crate::progress::report(1.0);
    Ok(out)
}

fn checks(out: &mut Outcome, p: &Params) {
    // 4.3.1, joint 3: "a joint error of 6 cm is insufficient to break the joint free".
    out.check("max_error.j3.none", ">", p.checks.j3_stall_min_error_m);
    // 4.3.1: compensation reduces the error of joints 2 and 3 (Figures 50, 51).
    for j in [2, 3] {
        for v in ["standard", "composite"] {
            let a = out
                .metrics
                .get(&format!("rms_error.j{j}.{v}"))
                .and_then(|m| m.as_f64());
            let b = out
                .metrics
                .get(&format!("rms_error.j{j}.none"))
                .and_then(|m| m.as_f64());
            if let (Some(a), Some(b)) = (a, b) {
                out.check_custom(
                    &format!("rms_error.j{j}.{v} < rms_error.j{j}.none"),
                    a,
                    "<",
                    b,
                    a < b,
                );
            }
        }
    }
    // Figure 51 B/F: the composite law moves joint 3 to the step target, no compensation
    // leaves it stuck.
    let get = |k: &str| {
        out.metrics
            .get(k)
            .and_then(|m| m.as_f64())
            .unwrap_or(f64::NAN)
    };
    let (c, n) = (
        get("step_steady_error_m.j3.composite"),
        get("step_steady_error_m.j3.none"),
    );
    out.check_custom(
        "step_steady_error_m.j3.composite < step_steady_error_m.j3.none",
        c,
        "<",
        n,
        c < n,
    );
}

fn notes(out: &mut Outcome) {
    let get = |k: &str| {
        out.metrics
            .get(k)
            .and_then(|m| m.as_f64())
            .unwrap_or(f64::NAN)
    };
    let mut notes = vec![
        "errors are q_des - q of the moving joint over the sinusoid and the settle after it. Table 17's D \
         gain acts as natural damping on the measured velocity (ControllerConfig::adept_one, K_D = 0), so \
         a moving reference is tracked with a lag of K_ND/K_P = 0.22-0.24 s of its velocity: that lag, not \
         friction, is most of the error of joints 1 and 4"
            .to_string(),
        "the plant's velocity is exact and a stuck joint is exactly at rest, so the standard law (4.1, \
         sgn of the measured velocity) applies nothing to a stuck joint: only the PD (and the gravity \
         error) can break it free"
            .to_string(),
    ];
    let (c4, s4) = (get("rms_error.j4.composite"), get("rms_error.j4.standard"));
    if c4 <= s4 {
        notes.push(format!(
            "not reproduced: the thesis found the composite law slightly worse than the standard one on \
             joint 4 (chattering at stops, Figure 52); here composite {c4:.5} rad vs standard {s4:.5} rad rms \
             (noise-free velocity: nothing makes the composite law chatter)"
        ));
    }
    let moved = get("step_moved_m.j3.standard");
    if moved.abs() < 1e-3 {
        notes.push(format!(
            "not reproduced: the thesis's standard law moved joint 3 on the step (Figure 51D, with \
             overshoot); here the joint rests stuck before the step (moved {moved:.4} m), sgn(0) = 0, and the \
             PD error alone (160 N/m x step + gravity error) stays below the 14.4 N breakaway. On the robot, \
             velocity noise or transmission compliance presumably gave the law a non-zero sign"
        ));
    }
    out.notes.extend(notes);
}

fn outputs(results: &[Vec<RunResult>]) -> (Vec<Series>, Vec<Plot>) {
    let mut series = Vec::new();
    let mut plots = Vec::new();
    let unit = |j: usize| if j == 2 { "m" } else { "rad" };
    let figure = ["Figure 49", "Figure 50", "Figure 51", "Figure 52"];
    for (j, per) in results.iter().enumerate() {
        let u = unit(j);
        let mut cols: Vec<String> = vec!["t_s".into(), format!("q_des_j{}_{u}", j + 1)];
        for v in Variant::ALL {
            cols.push(format!("q_j{}_{}_{u}", j + 1, v.name()));
            cols.push(format!("error_j{}_{}_{u}", j + 1, v.name()));
            cols.push(format!("estimate_j{}_{}", j + 1, v.name()));
            cols.push(format!("tau_fc_j{}_{}", j + 1, v.name()));
        }
        let refs: Vec<&str> = cols.iter().map(|s| s.as_str()).collect();
        let mut s = Series::new(&format!("sinusoid_j{}", j + 1), &refs);
        let len = per.iter().map(|r| r.trace.t.len()).min().unwrap_or(0);
        for i in 0..len {
            let mut row = vec![per[0].trace.t[i], per[0].trace.q_des[i]];
            for r in per {
                let tr = &r.trace;
                row.extend([tr.q[i], tr.q_des[i] - tr.q[i], tr.estimate[i], tr.tau_fc[i]]);
            }
            s.push(&row);
        }
        let t: Vec<f64> = per[0].trace.t.clone();
        let zip =
            |a: &[f64], b: &[f64]| a.iter().copied().zip(b.iter().copied()).collect::<Vec<_>>();
        let mut traj = vec![PlotSeries::line("desired", zip(&t, &per[0].trace.q_des))];
        let mut err = Vec::new();
        for (r, v) in per.iter().zip(Variant::ALL) {
            traj.push(PlotSeries::line(
                &format!("actual, {} FC", v.name()),
                zip(&t, &r.trace.q),
            ));
            let e: Vec<f64> = r
                .trace
                .q_des
                .iter()
                .zip(&r.trace.q)
                .map(|(a, b)| a - b)
                .collect();
            err.push(PlotSeries::line(&format!("{} FC", v.name()), zip(&t, &e)));
        }
        let what = if j == 2 {
            "sinusoid and step"
        } else {
            "sinusoid"
        };
        plots.push(plot(&format!("sinusoid_j{}.svg", j + 1), &format!("{}: joint {} {what} tracking with no, standard and composite friction compensation", figure[j], j + 1), &Chart {
                title: format!("{}: joint {} {what} tracking", figure[j], j + 1),
                x_label: "time (s)".into(),
                y_label: format!("joint {} position ({u})", j + 1),
                series: traj,
                ..Default::default()
            }));
        plots.push(plot(
            &format!("sinusoid_error_j{}.svg", j + 1),
            &format!("{} (detail): joint {} error q_des - q", figure[j], j + 1),
            &Chart {
                title: format!("{}: joint {} tracking error", figure[j], j + 1),
                x_label: "time (s)".into(),
                y_label: format!("q_des - q ({u})"),
                series: err,
                hlines: if j == 2 {
                    vec![("step target".into(), 0.0)]
                } else {
                    Vec::new()
                },
                ..Default::default()
            },
        ));
        series.push(s);
    }
    (series, plots)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiments::common::testing::{assert_err_names, assert_toml_is_default};

    #[test]
    fn embedded_toml_matches_the_defaults() {
        assert_toml_is_default::<Params>(ENTRY.name, TOML, Params::validate);
    }

    #[test]
    fn validation_names_the_key() {
        let mut p = Params::default();
        p.motion.amplitude.pop();
        assert_err_names(p.validate(), "motion.amplitude");
        let mut p = Params::default();
        p.step.size_m = 0.0;
        assert_err_names(p.validate(), "step.size_m");
        let mut c = ExperimentConfig::parse(ENTRY.name, TOML).unwrap();
        c.set("motion.amplitude=[0.5, 0.5, 0.2, 1.0]").unwrap();
        let e = run(&c).unwrap_err().to_string();
        assert!(e.contains("motion.amplitude[2]"), "{e}");
    }
}
