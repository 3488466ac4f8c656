//! The prediction of `admittance-stability`: the sampled-data analysis of the whole arm
//! (`heavylift_tune::arm_loop`), built from the very parameters the trials run with — the
//! robot file, the controller configuration (joint PIDs, Table 13 force loops, admittances,
//! the structural filter's coefficients), the plant (actuator lags, the structural mode) —
//! and linearised at the operating point of the thesis-gain trial: its joint positions and
//! the contact points active at its end (normal springs, and tangential ones where the
//! friction sticks). Nothing is fitted to the trials.

use heavylift_control::config::{ActuationConfig, ControllerConfig};
use heavylift_control::pid::DerivativeMode;
use heavylift_control::structural_filter::{Biquad as ControlBiquad, FilterKind};
use heavylift_model::Model;
use heavylift_sim::PlantParams;
use heavylift_tune::arm_loop::{
    analyze_arm_admittance, ArmJoint, ArmLoopParams, EndpointEnvironment, StructureMode,
};
use heavylift_tune::joints::PidGains;
use heavylift_tune::sampled::{
    Biquad, DerivativeOn, SampledAdmittance, SampledLoopParams, TorqueLoopGains,
};

use super::trial::OperatingPoint;
use crate::registry::RunError;
use crate::rig::failed;

/// The sampled-loop parameters of `config`: its period, the computation delay, the
/// structural filter's coefficients (the controller's own, `Biquad::coefficients`), the
/// derivative mode.
pub fn loop_params(config: &ControllerConfig, delay_samples: usize) -> SampledLoopParams {
    let period_s = 1.0 / config.rate_hz;
    let f = &config.structural_filter;
    let sensor_filter = if f.kind == FilterKind::Off {
        Vec::new()
    } else {
        let q = ControlBiquad::coefficients(f, period_s);
        vec![Biquad { b: q.b, a: q.a }]
    };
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

/// The critical admittance of endpoint channel `axis` (0..3: translation x, y, z) for the
/// plant `plant` under `config`, linearised at `op`, analysed at `admittance` (m/(s·N)).
pub fn predict(
    model: &Model,
    op: &OperatingPoint,
    axis: usize,
    plant: &PlantParams,
    config: &ControllerConfig,
    admittance: f64,
) -> Result<SampledAdmittance, RunError> {
    let n = model.dof();
    if config.structural_filter.kind != FilterKind::Off
        && !(config.structural_filter.forces && config.structural_filter.torques)
    {
        return Err(RunError::Failed(
            "the prediction filters all six wrench components: structural_filter.forces and \
             .torques must both be on"
                .into(),
        ));
    }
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
                // insertion mode: the joint integrals are off (2.2.1)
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
        &op.q,
        EndpointEnvironment::from_points(&op.contacts),
        structure,
        joints,
        adm,
        axis,
        loop_params(config, 0),
    )
    .map_err(|e| failed("arm loop", e))?;
    analyze_arm_admittance(&params, admittance).map_err(|e| failed("arm loop analysis", e))
}
