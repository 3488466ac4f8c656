//! The sampled-data figures of `heavylift tune joints|admittance` (issue 18): the Appendix A
//! loops with the zero-order hold at the control period, the computation delay, the actuator
//! lag and Table 13 force loops of the plant, and the controller's structural filter on the
//! contact force ([`heavylift_tune::sampled`]); gain and phase margins and the gain at which
//! the sampled loop goes unstable, beside the continuous figures.
//!
//! Where each block comes from (all overridable on the command line):
//! - period: `1 / rate_hz` of the robot's controller configuration
//!   ([`ControllerConfig::for_robot`]: 1 kHz full scale, 200 Hz AdeptOne);
//! - actuator lag: the plant's `actuator_lag_s` ([`PlantParams::for_model`]: 10 ms on the
//!   full-scale linear actuators, 0 on the wrist and the AdeptOne);
//! - force loop: the controller's Table 13 PI loop on the joints it drives through load cells;
//! - derivative: what the controller's K_D acts on (the reference by default);
//! - filter: the structural filter's own coefficients
//!   ([`heavylift_control::structural_filter::Biquad::coefficients`]), off by default as in
//!   the controller.
//!
//! The admittance loop's actuator group is the joint that moves the axis: joint 1 for
//! translation (the linear actuators), the last joint for rotation (the wrist).

use clap::{Args, ValueEnum};
use heavylift_control::config::{ActuationConfig, ControllerConfig};
use heavylift_control::pid::DerivativeMode;
use heavylift_control::structural_filter::{
    Biquad as ControlBiquad, FilterKind, StructuralFilterParams,
};
use heavylift_model::Model;
use heavylift_sim::PlantParams;
use heavylift_tune::admittance::{AdmittanceAnalysis, MechanicalParams};
use heavylift_tune::joints::PidGains;
use heavylift_tune::sampled::{
    analyze_sampled_admittance, analyze_sampled_joint, ActuatorGroup, Biquad, ContactPlant,
    DerivativeOn, SampledLoopParams, TorqueLoopGains,
};
use serde_json::{json, Value};

/// The structural filter of the analysed controller.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum FilterArg {
    /// No filter (the controller's default).
    Off,
    /// The controller's notch at `--filter-hz` (default poles ζ 0.5, zeros ζ 0.05).
    Notch,
    /// The controller's second-order low-pass at `--filter-hz` (ζ 1/√2).
    LowPass,
}

/// Options of the sampled-data analysis.
#[derive(Args, Debug, Clone)]
pub struct SampledArgs {
    /// Control period of the sampled analysis, s (default: the robot's controller rate).
    #[arg(long, value_parser = crate::tune_cmd::positive)]
    pub period: Option<f64>,
    /// Computation delay, whole control periods (0: measured and commanded in the same
    /// instant, as the simulator runs the controller).
    #[arg(long, default_value_t = 0)]
    pub delay_samples: usize,
    /// Actuator lag of every actuator, s (default: the plant's per joint).
    #[arg(long, value_parser = crate::tune_cmd::non_negative)]
    pub actuator_lag: Option<f64>,
    /// Structural filter on the contact force (admittance loop only).
    #[arg(long, value_enum, default_value = "off")]
    pub structural_filter: FilterArg,
    /// Notch centre or low-pass corner, Hz.
    #[arg(long, default_value_t = 7.0, value_parser = crate::tune_cmd::positive)]
    pub filter_hz: f64,
}

/// The blocks of the sampled loops of one robot.
pub struct SampledSetup {
    config: ControllerConfig,
    lag_s: Vec<f64>,
    filter: StructuralFilterParams,
    params: SampledLoopParams,
}

impl SampledSetup {
    /// The blocks for `model` under `args` (see the module documentation).
    pub fn new(model: &Model, args: &SampledArgs) -> Result<Self, String> {
        let mut config = ControllerConfig::for_robot(&model.name)
            .unwrap_or_else(ControllerConfig::heavy_lift_light);
        let period_s = args.period.unwrap_or(1.0 / config.rate_hz);
        let plant = PlantParams::for_model(model);
        let lag_s = match args.actuator_lag {
            Some(l) => vec![l; model.dof()],
            None => plant.actuator_lag_s.clone(),
        };
        let filter = StructuralFilterParams {
            kind: match args.structural_filter {
                FilterArg::Off => FilterKind::Off,
                FilterArg::Notch => FilterKind::Notch,
                FilterArg::LowPass => FilterKind::LowPass,
            },
            frequency_hz: args.filter_hz,
            pole_damping: if args.structural_filter == FilterArg::LowPass {
                std::f64::consts::FRAC_1_SQRT_2
            } else {
                StructuralFilterParams::default().pole_damping
            },
            ..StructuralFilterParams::default()
        };
        config.rate_hz = 1.0 / period_s;
        filter
            .validate(config.rate_hz)
            .map_err(|e| format!("structural filter: {e}"))?;
        config.structural_filter = filter;
        let sensor_filter = if filter.kind == FilterKind::Off {
            Vec::new()
        } else {
            let q = ControlBiquad::coefficients(&filter, period_s);
            vec![Biquad { b: q.b, a: q.a }]
        };
        let derivative = match config.joints.first().map(|j| j.pid.derivative_mode) {
            Some(DerivativeMode::OnError) => DerivativeOn::Error,
            _ => DerivativeOn::Reference,
        };
        let params = SampledLoopParams {
            period_s,
            delay_samples: args.delay_samples,
            sensor_filter,
            derivative,
            ..SampledLoopParams::default()
        };
        params.validate().map_err(|e| e.to_string())?;
        Ok(Self {
            config,
            lag_s,
            filter,
            params,
        })
    }

    /// Joint `j`'s actuator with these gains: its lag and, if it has one, its force loop.
    fn group(&self, j: usize, gains: PidGains) -> ActuatorGroup {
        let torque_loop = match &self.config.actuation {
            ActuationConfig::HeavyLift { torque_loops, .. }
                if self.config.actuation.is_force_loop_joint(j) =>
            {
                let t = &torque_loops[j.min(2)];
                Some(TorqueLoopGains {
                    kp: t.kp,
                    ki: t.ki,
                    feedforward: t.feedforward_gain,
                })
            }
            _ => None,
        };
        ActuatorGroup {
            gains,
            lag_s: self.lag_s.get(j).copied().unwrap_or(0.0),
            torque_loop,
        }
    }

    /// The blocks as JSON (what the figures were computed with).
    pub fn json(&self) -> Value {
        json!({
            "period_s": self.params.period_s,
            "delay_samples": self.params.delay_samples,
            "actuator_lag_s": self.lag_s,
            "derivative": format!("{:?}", self.params.derivative),
            "structural_filter": serde_json::to_value(self.filter).unwrap_or(Value::Null),
            "source": "heavylift_tune::sampled; period from the controller configuration, lags from the plant, Table 13 force loops on the load-cell joints",
        })
    }

    /// The sampled admittance loop of one axis of `an` (translation: joint 1's actuator;
    /// rotation: the last joint's).
    pub fn admittance(&self, an: &AdmittanceAnalysis, rotation: bool) -> Value {
        let j = if rotation {
            self.lag_s.len().saturating_sub(1)
        } else {
            0
        };
        // the controller's K_ND is in the controller: the chain's own robot damping is 0
        let mechanics = MechanicalParams {
            robot_damping: 0.0,
            ..an.inner_loop.mechanics
        };
        let gains = PidGains {
            ki: 0.0, // insertion mode: the joint integrals are off (2.2.1)
            ..an.inner_loop.gains
        };
        let group = self.group(j, gains);
        let result = ContactPlant::from_mechanics(&mechanics).and_then(|plant| {
            analyze_sampled_admittance(&plant, &[group], &self.params, an.admittance_gain)
        });
        match result {
            Ok(s) => json!({
                "actuator_joint": j + 1,
                "actuator_lag_s": group.lag_s,
                "force_loop": group.torque_loop.is_some(),
                "stable": s.margins.stable,
                "gain_margin": s.margins.gain_margin,
                "gain_margin_db": s.margins.gain_margin_db,
                "phase_crossover_hz": s.margins.phase_crossover_hz,
                "phase_margin_deg": s.margins.phase_margin_deg,
                "gain_crossover_hz": s.margins.gain_crossover_hz,
                "critical_admittance": s.critical_admittance,
                "unstable_mode_hz": s.unstable_mode_hz,
                "order": s.order,
            }),
            Err(e) => json!({"error": e.to_string()}),
        }
    }

    /// The sampled loop of joint `j` (0-based) with `gains` at `inertia`.
    pub fn joint(&self, j: usize, inertia: f64, gains: PidGains) -> Value {
        let group = self.group(j, gains);
        match analyze_sampled_joint(inertia, &group, &self.params) {
            Ok(s) => json!({
                "actuator_lag_s": group.lag_s,
                "force_loop": group.torque_loop.is_some(),
                "stable": s.margins.stable,
                "gain_margin": s.margins.gain_margin,
                "gain_margin_db": s.margins.gain_margin_db,
                "phase_margin_deg": s.margins.phase_margin_deg,
                "gain_crossover_hz": s.margins.gain_crossover_hz,
                "critical_gain_factor": s.margins.critical_gain,
                "critical_kp": s.critical_kp,
            }),
            Err(e) => json!({"error": e.to_string()}),
        }
    }
}

/// One line of sampled figures for the text output.
pub fn line(s: &Value, critical_key: &str, label: &str) -> String {
    if let Some(e) = s["error"].as_str() {
        return format!("sampled analysis failed: {e}");
    }
    let f = |x: &Value| {
        x.as_f64()
            .map(|v| format!("{v:.3}"))
            .unwrap_or_else(|| "none".into())
    };
    if s["stable"] == false {
        return format!(
            "sampled: UNSTABLE at these gains (the loop with its delay, lags and force loops; \
             smallest unstable {label} found {})",
            s[critical_key]
                .as_f64()
                .map(|v| format!("{v:.3e}"))
                .unwrap_or_else(|| "?".into())
        );
    }
    let mut crit = s[critical_key]
        .as_f64()
        .map(|v| format!("{v:.3e}"))
        .unwrap_or_else(|| "none found".into());
    if let Some(hz) = s["unstable_mode_hz"].as_f64() {
        crit.push_str(&format!(" (oscillating at {hz:.1} Hz)"));
    }
    format!(
        "sampled: stable {}, gain margin {} ({} dB), phase margin {}° at {} Hz, unstable at {label} {crit}",
        s["stable"],
        f(&s["gain_margin"]),
        f(&s["gain_margin_db"]),
        f(&s["phase_margin_deg"]),
        f(&s["gain_crossover_hz"]),
    )
}

/// The blocks of [`SampledSetup::json`] in one line of text.
pub fn setup_line(v: &Value) -> String {
    let filter = &v["structural_filter"];
    format!(
        "sampled loop: period {} s, delay {} samples, actuator lag {} s, structural filter {}{}",
        v["period_s"],
        v["delay_samples"],
        v["actuator_lag_s"],
        filter["kind"].as_str().unwrap_or("?"),
        if filter["kind"] == "off" {
            String::new()
        } else {
            format!(" at {} Hz", filter["frequency_hz"])
        }
    )
}
