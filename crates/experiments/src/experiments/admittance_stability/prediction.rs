//! The prediction of `admittance-stability`: the sampled-data analysis of `heavylift-tune`
//! (`heavylift_tune::sampled`) on the one-axis model of the same plant and controller
//! (`heavylift_tune::reduction`), built from the very parameters the trials run with.

use heavylift_control::config::{ActuationConfig, ControllerConfig};
use heavylift_control::pid::DerivativeMode;
use heavylift_model::Model;
use heavylift_sim::PlantParams;
use heavylift_tune::joints::PidGains;
use heavylift_tune::reduction::{reduce_translation, AxisReduction, EndpointEnvironment};
use heavylift_tune::sampled::{
    analyze_sampled_admittance, ActuatorGroup, Biquad, ContactPlant, DerivativeOn, RigidChain,
    SampledAdmittance, SampledLoopParams, TorqueLoopGains,
};

use crate::registry::RunError;

/// The one-axis model and its analysis.
#[derive(Clone, Debug, PartialEq)]
pub struct Prediction {
    /// Mass and endpoint gains along the wing normal.
    pub reduction: AxisReduction,
    /// The chain analysed.
    pub chain: RigidChain,
    /// Actuator groups (gains, lag, force loop).
    pub groups: Vec<ActuatorGroup>,
    /// Margins and the critical admittance at the analysed K_A.
    pub analysis: SampledAdmittance,
}

fn failed(what: &str, e: impl std::fmt::Display) -> RunError {
    RunError::Failed(format!("{what}: {e}"))
}

/// The sampled-loop parameters of `config` (period, delay, the structural filter).
pub fn loop_params(
    config: &ControllerConfig,
    period_s: f64,
    delay_samples: usize,
    sensor_filter: Vec<Biquad>,
) -> SampledLoopParams {
    let derivative = match config.joints.first().map(|j| j.pid.derivative_mode) {
        Some(DerivativeMode::OnError) => DerivativeOn::Error,
        _ => DerivativeOn::Reference,
    };
    SampledLoopParams {
        period_s,
        delay_samples,
        sensor_filter,
        derivative,
        ..SampledLoopParams::default()
    }
}

/// Predicts the critical admittance along `normal_base` at `q` for the plant `plant` (its
/// actuator lags and structural mode) pressed on an environment of `environment` (N/m,
/// N·s/m) that lets the endpoint turn about `free` (with its stiffness), under `config`
/// (joint PIDs, force loops), analysed at `admittance` (m/(s·N)).
#[allow(clippy::too_many_arguments)]
pub fn predict(
    model: &Model,
    q: &[f64],
    normal_base: [f64; 3],
    plant: &PlantParams,
    config: &ControllerConfig,
    environment: Option<&EndpointEnvironment>,
    clamped_environment: (f64, f64),
    loop_params: &SampledLoopParams,
    admittance: f64,
) -> Result<Prediction, RunError> {
    let n = model.dof();
    // insertion mode: the joint integrals are off (2.2.1)
    let gains: Vec<PidGains> = config
        .joints
        .iter()
        .take(n)
        .map(|j| PidGains {
            kp: j.pid.kp,
            ki: 0.0,
            kd: j.pid.kd,
            knd: j.pid.knd,
        })
        .collect();
    // groups: joints behind a load-cell loop, by actuator lag; direct drives by lag
    let mut keys: Vec<(bool, f64)> = Vec::new();
    let mut group_of = Vec::with_capacity(n);
    for j in 0..n {
        let key = (config.actuation.is_force_loop_joint(j), plant.actuator_lag_s[j]);
        let g = match keys.iter().position(|k| *k == key) {
            Some(g) => g,
            None => {
                keys.push(key);
                keys.len() - 1
            }
        };
        group_of.push(g);
    }
    let reduction = reduce_translation(model, q, normal_base, &gains, &group_of, keys.len(), environment)
        .map_err(|e| failed("one-axis reduction", e))?;
    let torque_loop = match &config.actuation {
        ActuationConfig::HeavyLift { torque_loops, .. } => Some(TorqueLoopGains {
            kp: torque_loops[0].kp,
            ki: torque_loops[0].ki,
            feedforward: torque_loops[0].feedforward_gain,
        }),
        ActuationConfig::Direct => None,
    };
    let groups: Vec<ActuatorGroup> = keys
        .iter()
        .zip(reduction.group_gains.iter().zip(&reduction.reference_gains))
        .map(|((force_loop, lag), (g, r))| ActuatorGroup {
            gains: *g,
            reference_gains: Some(*r),
            lag_s: *lag,
            torque_loop: if *force_loop { torque_loop } else { None },
        })
        .collect();
    let fm = &plant.flexible_mode;
    // the payload's translation along the axis rides on the structural mode; its rotational
    // inertia along the condensed twist stays with the robot (the mode only translates it)
    let chain = RigidChain {
        robot_mass: reduction.total_mass - reduction.payload_mass,
        payload_mass: reduction.payload_mass,
        structure: fm.enabled.then(|| {
            (
                fm.stiffness(reduction.payload_mass),
                fm.damping(reduction.payload_mass),
            )
        }),
        environment_stiffness: reduction.environment_stiffness.unwrap_or(clamped_environment.0),
        environment_damping: reduction.environment_damping.unwrap_or(clamped_environment.1),
    };
    let cp = ContactPlant::rigid_chain(&chain).map_err(|e| failed("contact plant", e))?;
    let analysis = analyze_sampled_admittance(&cp, &groups, loop_params, admittance)
        .map_err(|e| failed("sampled analysis", e))?;
    Ok(Prediction {
        reduction,
        chain,
        groups,
        analysis,
    })
}

/// The prediction of the linearised whole-arm loop (`heavylift_tune::arm_loop`): critical
/// admittance of endpoint channel `axis` at `q`.
#[allow(clippy::too_many_arguments)]
pub fn predict_arm(
    model: &Model,
    q: &[f64],
    axis: usize,
    plant: &PlantParams,
    config: &ControllerConfig,
    environment: &EndpointEnvironment,
    loop_params: &SampledLoopParams,
    admittance: f64,
) -> Result<SampledAdmittance, RunError> {
    use heavylift_tune::arm_loop::{analyze_arm_admittance, ArmJoint, ArmLoopParams, StructureMode};
    let n = model.dof();
    let torque_loop = match &config.actuation {
        ActuationConfig::HeavyLift { torque_loops, .. } => Some(TorqueLoopGains {
            kp: torque_loops[0].kp,
            ki: torque_loops[0].ki,
            feedforward: torque_loops[0].feedforward_gain,
        }),
        ActuationConfig::Direct => None,
    };
    let joints: Vec<ArmJoint> = (0..n)
        .map(|j| {
            let pid = &config.joints[j].pid;
            ArmJoint {
                gains: PidGains {
                    kp: pid.kp,
                    ki: 0.0,
                    kd: pid.kd,
                    knd: pid.knd,
                },
                lag_s: plant.actuator_lag_s[j],
                torque_loop: if config.actuation.is_force_loop_joint(j) {
                    torque_loop
                } else {
                    None
                },
            }
        })
        .collect();
    let fm = &plant.flexible_mode;
    let structure = fm.enabled.then(|| StructureMode {
        direction_base: fm.direction_base,
        stiffness: fm.stiffness(model.payload.mass),
        damping: fm.damping(model.payload.mass),
    });
    let a = &config.admittance;
    let adm = [
        a.translational[0],
        a.translational[1],
        a.translational[2],
        a.rotational[0],
        a.rotational[1],
        a.rotational[2],
    ];
    let params = ArmLoopParams::at(
        model,
        q,
        environment.clone(),
        structure,
        joints,
        adm,
        axis,
        loop_params.clone(),
    )
    .map_err(|e| failed("arm loop", e))?;
    if std::env::var("AS_POLES").is_ok() {
        for k in [7.2e-5, 8e-4, 1.25e-3] {
            eprintln!("poles at {k}: {}", debug_poles(&params, k));
        }
    }
    analyze_arm_admittance(&params, admittance).map_err(|e| failed("arm loop analysis", e))
}

/// Debug: slowest and least damped closed-loop poles of the arm loop at `ka`.
pub fn debug_poles(p: &heavylift_tune::arm_loop::ArmLoopParams, ka: f64) -> String {
    let l = heavylift_tune::arm_loop::arm_open_loop(p).unwrap();
    let a = l.closed_loop_matrix(ka);
    let ev = heavylift_tune::lti::eigenvalues(&a).unwrap();
    let t = p.sampled.period_s;
    let mut v: Vec<(f64, f64, f64)> = ev
        .iter()
        .filter(|z| z.im >= 0.0 && z.norm() > 1e-6)
        .map(|z| {
            let s = z.ln() / t;
            (s.re, s.im / (2.0 * std::f64::consts::PI), -s.re / s.norm())
        })
        .collect();
    v.retain(|x| x.1 > 1.0 && x.1 < 60.0);
    v.sort_by(|a, b| a.1.total_cmp(&b.1));
    v.iter().take(12).map(|(re, f, zeta)| format!("σ {re:.3}/s f {f:.2} Hz ζ {zeta:.4}")).collect::<Vec<_>>().join("; ")
}
