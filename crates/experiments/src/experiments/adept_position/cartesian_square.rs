//! `adept-cartesian-square` (thesis 4.3.2, Figures 53-55, Table 6): a clockwise square
//! velocity input in the horizontal (base X-Y) plane, resolved-rate position mode, with no,
//! standard and composite-variable friction compensation.
//!
//! # Protocol (per variant)
//! The plant rests at `square.q0`. A warm-up ([`Warmup`]: joints 1 and 2 follow sinusoids
//! about `q0`, then hold) lets the observers learn before the square, as on the robot, whose
//! tests followed one another with the observers running; the joints then rest wherever their
//! friction stops them near `q0` (that offset from the desired path counts as tracking error,
//! as it would on the robot). After `square.lead_in_s` the Cartesian joystick commands
//! `square.speed_m_s` along +Y, +X, −Y, −X in turn (clockwise seen from above, base +Z up),
//! `side_m / speed_m_s` seconds each, then nothing for `square.settle_s`. The base-frame
//! twist `(vx, vy, 0, 0, 0, 0)` keeps the endpoint height and yaw: joints 1 and 2 draw the
//! square, joint 4 counter-rotates to hold the yaw and joint 3 makes up the screw's lift (both
//! tiny). The variant's law acts on every joint.
//!
//! # Tracking error
//! "Measured perpendicular to the desired path" (4.3.2): for each sample the distance, in the
//! horizontal plane, from the true endpoint (contact sensor centre, plant model) to the
//! desired path, the polyline of the controller's desired endpoint (`q_des` through the
//! kinematics) searched `error.window_back_s` back and `error.window_ahead_s` ahead
//! ([`crate::metrics::perpendicular_tracking_error`]); along-path lag does not count. Max and
//! mean are over the whole input plus the settle.
//!
//! # Metrics
//! `max_tracking_error_m.V`, `mean_tracking_error_m.V` (V in none, standard, composite), m;
//! `first_corner_error_m.V`: the largest error within `error.corner_window_s` after the first
//! corner (where the thesis saw the standard law's peak, "6-7 s"); `square_side_m`,
//! `min_abs_q2_rad.V` (how close joint 2 came to the extended singularity).

use heavylift_control::{Joystick, OperatorInput};
use heavylift_model::{forward_kinematics, Data};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::{
    four, in_range, invalid, ControllerSettings, ObserverSettings, PlantSettings, Rig, Setup,
    Timing, Variant, N,
};
use crate::experiments::common::plot;
use crate::metrics::{max, mean, perpendicular_tracking_error};
use crate::plot::{Chart, PlotSeries};
use crate::registry::{ExperimentEntry, RunError};
use crate::{ConfigError, ExperimentConfig, Outcome, Plot, Series};

/// The embedded TOML.
pub const TOML: &str = include_str!("../../../../../experiments/adept-cartesian-square.toml");

/// Registry entry.
pub const ENTRY: ExperimentEntry = ExperimentEntry {
    name: "adept-cartesian-square",
    section: "4.3.2",
    title: "AdeptOne clockwise square in the horizontal plane: tracking error with no, standard and composite friction compensation",
    toml: TOML,
    run,
};

/// The square input.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Square {
    /// Start configuration (a corner of the square), rad (m joint 3). Default
    /// (−0.6, 1.6, 0.1, 0).
    pub q0: Vec<f64>,
    /// Side length, m. Range (0, 0.4]. Default 0.15.
    pub side_m: f64,
    /// Commanded endpoint speed, m/s. Range (0, 0.1] (the Cartesian speed limit). Default
    /// 0.025.
    pub speed_m_s: f64,
    /// Hold before the input, s. Range [0, 10]. Default 1.
    pub lead_in_s: f64,
    /// Hold after the input, s. Range [0, 30]. Default 3.
    pub settle_s: f64,
}

impl Default for Square {
    fn default() -> Self {
        Self {
            q0: vec![-0.6, 1.6, 0.1, 0.0],
            side_m: 0.15,
            speed_m_s: 0.025,
            lead_in_s: 1.0,
            settle_s: 3.0,
        }
    }
}

/// The warm-up before the square: joints 1 and 2 follow sinusoids about `square.q0`, then
/// hold, so that the observers start the square with learnt estimates (the thesis's robot ran
/// its tests one after the other with the observers on: the composite law can act "before the
/// manipulator begins to move" at the first corner only with an estimate to apply, 4.3.2).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Warmup {
    /// Length of the sinusoids, s (0: no warm-up, the observers start from 0). Range [0, 120].
    /// Default 12.
    pub duration_s: f64,
    /// Amplitude of the joint 1 and 2 sinusoids, rad. Range [0, 1]. Default 0.3.
    pub amplitude_rad: f64,
    /// Period of the sinusoids, s. Range [1, 60]. Default 6 (0.31 rad/s peak: the observers'
    /// convergence rate kμ|q̇|^(μ−1) is 0.8 1/s there, 12 s ≈ e^−10).
    pub period_s: f64,
    /// Hold at `square.q0` after the sinusoids, s (the joints come to rest). Range [0, 30].
    /// Default 3.
    pub rest_s: f64,
}

impl Default for Warmup {
    fn default() -> Self {
        Self {
            duration_s: 12.0,
            amplitude_rad: 0.3,
            period_s: 6.0,
            rest_s: 3.0,
        }
    }
}

/// How the tracking error is measured.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ErrorSettings {
    /// Desired samples searched behind the current one, s. Range [0, 60]. Default 3.
    pub window_back_s: f64,
    /// Desired samples searched ahead, s. Range [0, 60]. Default 0.5.
    pub window_ahead_s: f64,
    /// Window after the first corner for `first_corner_error_m`, s. Range (0, 30].
    /// Default 2.
    pub corner_window_s: f64,
}

impl Default for ErrorSettings {
    fn default() -> Self {
        Self {
            window_back_s: 3.0,
            window_ahead_s: 0.5,
            corner_window_s: 2.0,
        }
    }
}

/// Every parameter of `adept-cartesian-square`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// Seed (deterministic runs; kept for the convention).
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
    /// The square.
    pub square: Square,
    /// The warm-up before it.
    pub warmup: Warmup,
    /// Error measurement.
    pub error: ErrorSettings,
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
            square: Square::default(),
            warmup: Warmup::default(),
            error: ErrorSettings::default(),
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
        let s = &self.square;
        four("square.q0", &s.q0, -10.0, 10.0)?;
        in_range("square.side_m", s.side_m, 1e-4, 0.4)?;
        in_range("square.speed_m_s", s.speed_m_s, 1e-4, 0.1)?;
        in_range("square.lead_in_s", s.lead_in_s, 0.0, 10.0)?;
        in_range("square.settle_s", s.settle_s, 0.0, 30.0)?;
        let w = &self.warmup;
        in_range("warmup.duration_s", w.duration_s, 0.0, 120.0)?;
        in_range("warmup.amplitude_rad", w.amplitude_rad, 0.0, 1.0)?;
        in_range("warmup.period_s", w.period_s, 1.0, 60.0)?;
        in_range("warmup.rest_s", w.rest_s, 0.0, 30.0)?;
        let cycles = w.duration_s / w.period_s;
        if (cycles - cycles.round()).abs() > 1e-9 {
            return Err(invalid(
                "warmup.duration_s",
                "must be a whole number of warmup.period_s",
            ));
        }
        let e = &self.error;
        in_range("error.window_back_s", e.window_back_s, 0.0, 60.0)?;
        in_range("error.window_ahead_s", e.window_ahead_s, 0.0, 60.0)?;
        in_range("error.corner_window_s", e.corner_window_s, 1e-3, 30.0)
    }

    fn side_s(&self) -> f64 {
        self.square.side_m / self.square.speed_m_s
    }

    /// Time at which the square's lead-in starts (after the warm-up), s.
    fn square_start_s(&self) -> f64 {
        if self.warmup.duration_s > 0.0 {
            self.warmup.duration_s + self.warmup.rest_s
        } else {
            0.0
        }
    }
}

/// Clockwise seen from above (+Z up): +Y, +X, −Y, −X.
const DIRECTIONS: [[f64; 2]; 4] = [[0.0, 1.0], [1.0, 0.0], [0.0, -1.0], [-1.0, 0.0]];

#[derive(Clone, Debug, Default)]
struct Trace {
    t: Vec<f64>,
    desired: Vec<Vector3<f64>>,
    actual: Vec<Vector3<f64>>,
    q2: Vec<f64>,
}

fn run_one(
    p: &Params,
    setup: &Setup,
    variant: Variant,
    progress: (f64, f64),
) -> Result<Trace, RunError> {
    let s = &p.square;
    let config = setup.controller_config(&p.observer, [variant; N], [false; N]);
    let mut rig = Rig::new(setup, &s.q0, config)?;
    let dt = rig.period_s();
    let side_s = p.side_s();
    let w = p.warmup;
    let start = p.square_start_s();
    let warm_steps = (start / dt).round() as usize;
    let t_end = start + s.lead_in_s + 4.0 * side_s + s.settle_s;
    let steps = (t_end / dt).round() as usize;
    let mut data = Data::new(&setup.model);
    let mut tr = Trace::default();
    for i in 0..warm_steps {
        let t = rig.time_s();
        let mut v = [0.0; heavylift_control::MAX_JOINTS];
        for j in 0..2 {
            // Joint 1: A·sin(ωt); joint 2: −A·(1 − cos ωt) (a quarter period later, so the
            // two reverse at different times). Both start and end at q0 with whole periods.
            let target = |t: f64| {
                let wt = if t < w.duration_s {
                    2.0 * std::f64::consts::PI * t / w.period_s
                } else {
                    0.0
                };
                let a = w.amplitude_rad;
                s.q0[j]
                    + if j == 0 {
                        a * wt.sin()
                    } else {
                        -a * (1.0 - wt.cos())
                    }
            };
            v[j] = super::rate_to(target(t + dt), rig.controller.q_des()[j], dt);
        }
        rig.step(&OperatorInput {
            joystick: Joystick::Joint(v),
            ..OperatorInput::default()
        })?;
        if i % 256 == 0 {
            crate::progress::report(
                progress.0 + (progress.1 - progress.0) * i as f64 / steps as f64,
            );
        }
    }
    for i in warm_steps..steps {
        // The command of the sample starting at t (whole samples per side: the sides close).
        let k = i as f64 - warm_steps as f64 - (s.lead_in_s / dt).round();
        let per_side = (side_s / dt).round();
        let side = if k < 0.0 {
            None
        } else {
            Some((k / per_side).floor() as usize)
        };
        let mut x = [0.0; 6];
        if let Some(d) = side.and_then(|i| DIRECTIONS.get(i)) {
            x[0] = s.speed_m_s * d[0];
            x[1] = s.speed_m_s * d[1];
        }
        let input = OperatorInput {
            joystick: Joystick::Cartesian(x),
            ..OperatorInput::default()
        };
        rig.step(&input)?;
        if let Some(r) = rig.controller.status().cartesian_refused {
            return Err(RunError::Failed(format!(
                "{}: the Cartesian command was refused at t = {:.3} s ({r:?}); move square.q0",
                variant.name(),
                rig.time_s()
            )));
        }
        let d = rig.controller.desired_endpoint_pose().translation.vector;
        forward_kinematics(&setup.model, &mut data, rig.plant.q())
            .map_err(|e| super::failed("kinematics", e))?;
        let a = data.endpoint.translation.vector;
        tr.t.push(rig.time_s());
        tr.desired.push(Vector3::new(d.x, d.y, 0.0));
        tr.actual.push(Vector3::new(a.x, a.y, 0.0));
        tr.q2.push(rig.plant.q()[1]);
        if i % 256 == 0 {
            crate::progress::report(
                progress.0 + (progress.1 - progress.0) * i as f64 / steps as f64,
            );
        }
    }
    Ok(tr)
}

/// Runs the experiment.
pub fn run(config: &ExperimentConfig) -> Result<Outcome, RunError> {
    let p: Params = config.typed()?;
    p.validate()?;
    let setup = Setup::new(&p.robot, p.timing, p.plant.clone(), p.controller.clone())?;
    if !setup.model.within_limits(&p.square.q0) {
        return Err(invalid("square.q0", "outside the robot's joint limits").into());
    }
    let dt = p.timing.control_period_s;
    let back = (p.error.window_back_s / dt).round() as usize;
    let ahead = (p.error.window_ahead_s / dt).round() as usize;
    let t_corner = p.square_start_s() + p.square.lead_in_s + p.side_s();
    let mut out = Outcome::new("adept-cartesian-square");
    let mut traces = Vec::new();
    for (i, v) in Variant::ALL.into_iter().enumerate() {
        let tr = run_one(&p, &setup, v, (i as f64 / 3.0, (i as f64 + 1.0) / 3.0))?;
        let e = perpendicular_tracking_error(&tr.actual, &tr.desired, back, ahead);
        let from = p.square_start_s() + p.square.lead_in_s - 1e-9;
        let in_run: Vec<f64> =
            tr.t.iter()
                .zip(&e)
                .filter(|(t, _)| **t >= from)
                .map(|(_, e)| *e)
                .collect();
        let corner: Vec<f64> =
            tr.t.iter()
                .zip(&e)
                .filter(|(t, _)| **t >= t_corner && **t <= t_corner + p.error.corner_window_s)
                .map(|(_, e)| *e)
                .collect();
        out.metric(
            format!("max_tracking_error_m.{}", v.name()),
            max(&in_run),
            "m",
        );
        out.metric(
            format!("mean_tracking_error_m.{}", v.name()),
            mean(&in_run),
            "m",
        );
        out.metric(
            format!("first_corner_error_m.{}", v.name()),
            max(&corner),
            "m",
        );
        let q2min = tr.q2.iter().map(|x| x.abs()).fold(f64::INFINITY, f64::min);
        out.metric(format!("min_abs_q2_rad.{}", v.name()), q2min, "rad");
        traces.push((v, tr, e));
    }
    out.metric("square_side_m", p.square.side_m, "m");
    let get = |o: &Outcome, k: &str| {
        o.metrics
            .get(k)
            .and_then(|m| m.as_f64())
            .unwrap_or(f64::NAN)
    };
    for kind in ["mean", "max"] {
        let c = get(&out, &format!("{kind}_tracking_error_m.composite"));
        for other in ["none", "standard"] {
            let o = get(&out, &format!("{kind}_tracking_error_m.{other}"));
            out.check_custom(
                &format!("{kind}_tracking_error_m.composite < {kind}_tracking_error_m.{other}"),
                c,
                "<",
                o,
                c < o,
            );
        }
    }
    let n = get(&out, "mean_tracking_error_m.none");
    let s = get(&out, "mean_tracking_error_m.standard");
    out.check_custom(
        "mean_tracking_error_m.standard < mean_tracking_error_m.none",
        s,
        "<",
        n,
        s < n,
    );
    out.notes.push(format!(
        "tracking error: horizontal distance from the true endpoint to the desired endpoint path \
         (controller q_des through the kinematics), searched {} s back and {} s ahead; thesis Table 6: \
         2.96/0.79 cm (none), 3.16/0.28 cm (standard), 1.50/0.20 cm (composite) max/mean",
        p.error.window_back_s, p.error.window_ahead_s
    ));
    let (series, plots) = outputs(&traces);
    out.series = series;
    out.plots = plots;
    crate::progress::report(1.0);
    Ok(out)
}

fn outputs(traces: &[(Variant, Trace, Vec<f64>)]) -> (Vec<Series>, Vec<Plot>) {
    let mut cols = vec![
        "t_s".to_string(),
        "desired_x_base_m".into(),
        "desired_y_base_m".into(),
    ];
    for (v, _, _) in traces {
        for c in ["x_base_m", "y_base_m", "tracking_error_m", "q2_rad"] {
            cols.push(format!("{}_{c}", v.name()));
        }
    }
    let refs: Vec<&str> = cols.iter().map(|s| s.as_str()).collect();
    let mut s = Series::new("square", &refs);
    let len = traces.iter().map(|t| t.1.t.len()).min().unwrap_or(0);
    for i in 0..len {
        let d = traces[0].1.desired[i];
        let mut row = vec![traces[0].1.t[i], d.x, d.y];
        for (_, tr, e) in traces {
            row.extend([tr.actual[i].x, tr.actual[i].y, e[i], tr.q2[i]]);
        }
        s.push(&row);
    }
    let figure = ["Figure 53", "Figure 54", "Figure 55"];
    let mut plots = Vec::new();
    let mut top = vec![PlotSeries::line(
        "desired",
        traces[0].1.desired.iter().map(|p| (p.x, p.y)).collect(),
    )];
    let mut err = Vec::new();
    for (k, (v, tr, e)) in traces.iter().enumerate() {
        top.push(PlotSeries::line(
            &format!("actual, {} FC ({})", v.name(), figure[k]),
            tr.actual.iter().map(|p| (p.x, p.y)).collect(),
        ));
        err.push(PlotSeries::line(
            &format!("{} FC", v.name()),
            tr.t.iter().zip(e).map(|(t, e)| (*t, 100.0 * e)).collect(),
        ));
    }
    plots.push(plot(
        "square_trace.svg",
        "Figures 53A-55A: top view of the clockwise square, desired and actual endpoint",
        &Chart {
            title: "Figures 53-55: clockwise square, top view".into(),
            x_label: "base X (m)".into(),
            y_label: "base Y (m)".into(),
            series: top,
            equal_aspect: true,
            ..Default::default()
        },
    ));
    plots.push(plot(
        "square_tracking_error.svg",
        "Figures 53B-55B: tracking error perpendicular to the desired path",
        &Chart {
            title: "Figures 53-55: tracking error perpendicular to the path".into(),
            x_label: "time (s)".into(),
            y_label: "tracking error (cm)".into(),
            series: err,
            ..Default::default()
        },
    ));
    (vec![s], plots)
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
        p.square.speed_m_s = 0.5;
        assert_err_names(p.validate(), "square.speed_m_s");
        let mut c = ExperimentConfig::parse(ENTRY.name, TOML).unwrap();
        assert_err_names(c.set("square.sid_m=0.1"), "square.sid_m");
    }
}
