//! One closed-loop trial of `admittance-stability`: the payload pressed on the flat wing at
//! one contact admittance, run window by window until the oscillation criterion decides.

use heavylift_control::config::ControllerConfig;
use heavylift_control::mode::{Mode, OperatorInput};
use heavylift_control::Controller;
use heavylift_model::io::{Commands, Hardware, Measurements, Wrench as IoWrench};
use heavylift_model::{jacobians, Data, Model};
use heavylift_sim::{ContactModel, Environment, Plant, PlantParams};
use heavylift_tune::arm_loop::ContactSpring;
use nalgebra::{Isometry3, Vector3};

use super::{CriterionParams, StabilityParams};
use crate::registry::RunError;
use crate::rig::{failed, solve_ik, to_isometry};

/// A scene built once per variant: the plant at its start state and the controller
/// configuration (cloned for every trial).
#[derive(Clone, Debug)]
pub struct Scene {
    /// The true robot.
    pub model: Model,
    /// The plant at the start state, motor torques preset to hold gravity.
    pub plant: Plant,
    /// Controller configuration with every setting of the variant but the contact
    /// admittance.
    pub config: ControllerConfig,
    /// The wing normal (payload +Y), endpoint frame.
    pub normal_in_endpoint: Vector3<f64>,
    /// The endpoint axis (0, 1, 2) closest to the wing normal: the admittance channel under
    /// test.
    pub normal_axis: usize,
    /// The wing normal, base frame, at the reference pose.
    pub normal_base: Vector3<f64>,
}

/// Result of one trial.
#[derive(Clone, Debug, PartialEq)]
pub struct Trial {
    /// Contact admittance along the wing normal, m/(s·N).
    pub admittance: f64,
    /// Oscillation amplitude (half the peak-to-peak of the detrended normal force) of each
    /// evaluation window, N.
    pub amplitudes_n: Vec<f64>,
    /// The criterion's verdict.
    pub unstable: bool,
    /// Why (for the notes): "growing", "limit cycle", "contact lost", "decaying", ...
    pub reason: &'static str,
    /// Simulated time, s.
    pub simulated_s: f64,
    /// Mean normal contact force over the last window, N.
    pub mean_force_n: f64,
    /// Frequency of the oscillation in the last window, Hz ([`oscillation_hz`]; NaN when
    /// no window was evaluated).
    pub frequency_hz: f64,
    /// Normal contact force at every control sample from the start, N.
    pub force_n: Vec<f64>,
    /// The state at the end of the trial: where the loop is linearised.
    pub operating_point: Option<OperatingPoint>,
}

/// Joint positions and active contact springs at the end of a trial.
#[derive(Clone, Debug, PartialEq)]
pub struct OperatingPoint {
    /// Joint positions, rad (m).
    pub q: Vec<f64>,
    /// Every active contact point as springs and dampers at the endpoint (tangential ones
    /// only while it sticks).
    pub contacts: Vec<ContactSpring>,
}

/// The plant's contact state as springs at the endpoint.
fn operating_point(plant: &mut Plant) -> Option<OperatingPoint> {
    let e = plant.endpoint_pose().translation.vector;
    let cm = plant.contact_model()?;
    let p = cm.params();
    let pts = cm.payload().points();
    let contacts = cm
        .contacts()
        .iter()
        .map(|c| {
            let w = pts.get(c.sample as usize).map_or(1.0, |s| s.weight);
            let stick = if c.sliding { 0.0 } else { w };
            ContactSpring {
                position_base: c.point_world.coords - e,
                normal_base: c.normal_world,
                normal: (w * p.stiffness_n_per_m, w * p.damping_n_s_per_m),
                tangential: (
                    stick * p.tangential_stiffness_n_per_m,
                    stick * p.tangential_damping_n_s_per_m,
                ),
            }
        })
        .collect();
    Some(OperatingPoint {
        q: plant.q().to_vec(),
        contacts,
    })
}

impl Trial {
    /// The amplitude of the last evaluated window, N.
    pub fn last_amplitude_n(&self) -> f64 {
        self.amplitudes_n.last().copied().unwrap_or(f64::NAN)
    }
}

/// Builds the scene of one variant (`plant` carries its friction and structural mode,
/// `config` its structural filter).
pub fn build_scene(
    p: &StabilityParams,
    model: &Model,
    plant_params: PlantParams,
    config: ControllerConfig,
) -> Result<Scene, RunError> {
    let payload_in_endpoint = to_isometry(&model.endpoint.pose_in_last_link).inverse()
        * to_isometry(&model.payload_frame.pose_in_last_link);
    let mut data = Data::new(model);
    jacobians(model, &mut data, &p.pose.q_ref).map_err(|e| failed("kinematics at q_ref", e))?;
    let payload_ref = to_isometry(&data.endpoint) * payload_in_endpoint;
    // the wing's underside touches the lug tops at q_ref (payload +Y up)
    let mating = payload_ref * Isometry3::translation(0.0, p.payload.lug_top_y(), 0.0);
    let start_payload = payload_ref * Isometry3::translation(0.0, -p.pose.gap_m, 0.0);
    let start_endpoint = start_payload * payload_in_endpoint.inverse();
    let q0 = solve_ik(model, &p.pose.q_ref, &start_endpoint)
        .map_err(|e| failed("inverse kinematics of the start pose", e))?;
    let wing = p
        .wing
        .build(mating)
        .map_err(|e| failed("wing", e.to_string()))?;
    let mut geometry = p
        .payload
        .build()
        .map_err(|e| failed("payload", e.to_string()))?;
    for lug in 0..2 {
        geometry
            .set_primitive_weight(lug, p.contact_weights.lug_point_weight)
            .map_err(|e| failed("contact_weights.lug_point_weight", e.to_string()))?;
    }
    let normal_base = payload_ref.rotation * Vector3::y();
    let contact = ContactModel::new(Environment::new().with(wing), geometry, p.contact)
        .map_err(|e| failed("contact", e.to_string()))?;
    let mut plant = Plant::new(
        model.clone(),
        plant_params,
        Some(contact),
        payload_in_endpoint,
    )
    .map_err(|e| failed("plant", e))?;
    plant
        .set_state(&q0, &vec![0.0; model.dof()])
        .map_err(|e| failed("initial state", e))?;
    let hold = plant.hold_torques();
    plant.preset_motor_torques(hold.as_slice());
    let n_e = payload_in_endpoint.rotation * Vector3::y();
    Ok(Scene {
        model: model.clone(),
        plant,
        config,
        normal_in_endpoint: n_e,
        normal_axis: (0..3)
            .max_by(|a, b| n_e[*a].abs().total_cmp(&n_e[*b].abs()))
            .unwrap_or(1),
        normal_base,
    })
}

/// Detrended half peak-to-peak of `f` (a least-squares line removed), N.
pub fn amplitude(f: &[f64]) -> f64 {
    let n = f.len();
    if n < 3 {
        return 0.0;
    }
    let nf = n as f64;
    let xm = (nf - 1.0) / 2.0;
    let ym = f.iter().sum::<f64>() / nf;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (i, y) in f.iter().enumerate() {
        let dx = i as f64 - xm;
        sxy += dx * (y - ym);
        sxx += dx * dx;
    }
    let slope = sxy / sxx;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (i, y) in f.iter().enumerate() {
        let r = y - ym - slope * (i as f64 - xm);
        lo = lo.min(r);
        hi = hi.max(r);
    }
    0.5 * (hi - lo)
}

/// Frequency of the oscillation in `f` sampled every `dt_s`, Hz: the sign changes of the
/// detrended signal over twice its duration (NaN for fewer than 3 samples).
pub fn oscillation_hz(f: &[f64], dt_s: f64) -> f64 {
    let n = f.len();
    if n < 3 {
        return f64::NAN;
    }
    let nf = n as f64;
    let xm = (nf - 1.0) / 2.0;
    let ym = f.iter().sum::<f64>() / nf;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (i, y) in f.iter().enumerate() {
        let dx = i as f64 - xm;
        sxy += dx * (y - ym);
        sxx += dx * dx;
    }
    let slope = sxy / sxx;
    let r = |i: usize| f[i] - ym - slope * (i as f64 - xm);
    let crossings = (1..n).filter(|&i| (r(i) > 0.0) != (r(i - 1) > 0.0)).count();
    crossings as f64 / (2.0 * nf * dt_s)
}

/// The criterion on the window amplitudes so far: `Some(verdict, reason)` once decided.
/// `last` is true after the last window (then it always decides).
pub fn decide(c: &CriterionParams, amps: &[f64], last: bool) -> Option<(bool, &'static str)> {
    let a = *amps.last()?;
    // the first window is the impact's ringing: only the reference of the next one
    if amps.len() >= 2 && a > c.limit_cycle_n {
        return Some((true, "oscillation above the limit-cycle threshold"));
    }
    if amps.len() >= 2 {
        let prev = amps[amps.len() - 2];
        if a > c.growth_floor_n && a > c.sustain_ratio * prev {
            return Some((
                true,
                if a > prev {
                    "growing oscillation"
                } else {
                    "sustained oscillation"
                },
            ));
        }
        if a < c.quiet_n && prev < c.quiet_n {
            return Some((false, "quiet"));
        }
    }
    if last {
        return Some((false, "decaying or below the floor"));
    }
    None
}

/// Runs one trial at contact admittance `ka` (m/(s·N)) along the wing normal.
pub fn run_trial(p: &StabilityParams, scene: &Scene, ka: f64) -> Result<Trial, RunError> {
    let model = &scene.model;
    let mut plant = scene.plant.clone();
    let mut config = scene.config.clone();
    let n_e = scene.normal_in_endpoint;
    // The wing normal is an endpoint axis (the payload is level, lugs up): K_A on it, the
    // others as configured.
    config.admittance.translational[scene.normal_axis] = ka;
    let load_cells = config.actuation.load_cells();
    let mut ctrl =
        Controller::configure(model.clone(), config).map_err(|e| failed("controller", e))?;
    let mut meas = Measurements::new(model, load_cells);
    let mut cmd = Commands::new(model);
    plant.read(&mut meas);
    ctrl.activate(&meas)
        .map_err(|e| failed("controller activation", e))?;
    let t = &p.timing;
    let substeps = (t.control_period_s / t.physics_dt_s).round().max(1.0) as usize;
    let dt = t.control_period_s;
    let c = &p.criterion;
    let per_window = (c.window_s / dt).round().max(3.0) as usize;
    let mut window: Vec<f64> = Vec::with_capacity(per_window);
    let mut amps = Vec::new();
    let mut first_contact: Option<f64> = None;
    let mut mean_force = f64::NAN;
    let mut frequency = f64::NAN;
    let mut history = Vec::with_capacity((t.max_duration_s / dt) as usize + 1);
    let max_samples = (t.max_duration_s / dt).round() as usize;
    for k in 0..max_samples {
        let time = plant.time_s();
        let ramp = crate::experiments::insertion::params::ramp(time, p.push.start_s, p.push.ramp_s);
        plant.set_handle_wrench(IoWrench {
            force: Vector3::y() * p.push.force_n * ramp,
            torque: Vector3::zeros(),
        });
        plant.read(&mut meas);
        let input = OperatorInput {
            mode: Mode::Insertion,
            tare: k < 2,
            ..OperatorInput::default()
        };
        let status = *ctrl.update(time, dt, &meas, &input, &mut cmd);
        if let Some(f) = status.fault {
            return Err(RunError::Failed(format!(
                "K_A = {ka:.3e}: controller fault at t = {time:.3} s: {f:?}"
            )));
        }
        plant.write(&cmd);
        for _ in 0..substeps {
            if let Err(e) = plant.step() {
                // a diverged plant is the extreme of an unstable loop
                return Ok(Trial {
                    admittance: ka,
                    amplitudes_n: amps,
                    unstable: true,
                    reason: if matches!(e, heavylift_sim::plant::StepError::NonFinite) {
                        "plant diverged"
                    } else {
                        "plant step failed"
                    },
                    simulated_s: plant.time_s(),
                    mean_force_n: mean_force,
                    frequency_hz: frequency,
                    force_n: history,
                    operating_point: None,
                });
            }
        }
        let endpoint = to_isometry(&plant.endpoint_pose());
        let normal = plant
            .last_contact()
            .map(|o| -o.wrench_in_frame(&endpoint).force.dot(&n_e))
            .unwrap_or(0.0);
        let now = plant.time_s();
        history.push(normal);
        if first_contact.is_none() && normal > 0.0 {
            first_contact = Some(now);
        }
        let Some(t0) = first_contact else {
            continue;
        };
        if now < t0 + c.settle_s {
            continue;
        }
        window.push(normal);
        if window.len() == per_window {
            mean_force = window.iter().sum::<f64>() / window.len() as f64;
            let lost = window.iter().any(|f| *f < c.contact_lost_n);
            amps.push(amplitude(&window));
            frequency = oscillation_hz(&window, dt);
            window.clear();
            if lost {
                return Ok(Trial {
                    admittance: ka,
                    amplitudes_n: amps,
                    unstable: true,
                    reason: "contact lost",
                    simulated_s: now,
                    mean_force_n: mean_force,
                    frequency_hz: frequency,
                    force_n: history,
                    operating_point: None,
                });
            }
            let last = amps.len() >= c.windows;
            if let Some((unstable, reason)) = decide(c, &amps, last) {
                let op = operating_point(&mut plant);
                return Ok(Trial {
                    operating_point: op,
                    admittance: ka,
                    amplitudes_n: amps,
                    unstable,
                    reason,
                    simulated_s: now,
                    mean_force_n: mean_force,
                    frequency_hz: frequency,
                    force_n: history,
                });
            }
        }
    }
    Err(RunError::Failed(format!(
        "K_A = {ka:.3e}: undecided after timing.max_duration_s = {} s (first contact {:?})",
        t.max_duration_s, first_contact
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn criterion() -> CriterionParams {
        CriterionParams {
            settle_s: 0.5,
            window_s: 0.5,
            windows: 4,
            limit_cycle_n: 25.0,
            sustain_ratio: 0.9,
            growth_floor_n: 5.0,
            quiet_n: 0.05,
            contact_lost_n: 1.0,
        }
    }

    #[test]
    fn amplitude_removes_the_trend() {
        let ramp: Vec<f64> = (0..100).map(|i| 3.0 * i as f64).collect();
        assert!(amplitude(&ramp) < 1e-9);
        let sine: Vec<f64> = (0..1000)
            .map(|i| 100.0 + 0.5 * i as f64 + 2.0 * (i as f64 * 0.1).sin())
            .collect();
        assert!(
            (amplitude(&sine) - 2.0).abs() < 0.15,
            "{}",
            amplitude(&sine)
        );
    }

    #[test]
    fn oscillation_frequency_of_a_sine_on_a_ramp() {
        let dt = 1e-3;
        let f: Vec<f64> = (0..500)
            .map(|i| {
                let t = i as f64 * dt;
                500.0 + 80.0 * t + 3.0 * (std::f64::consts::TAU * 12.0 * t + 0.3).sin()
            })
            .collect();
        let hz = oscillation_hz(&f, dt);
        // 12 periods in 0.5 s: 24 sign changes ± 1 at the ends
        assert!((hz - 12.0).abs() <= 1.0, "{hz}");
    }

    #[test]
    fn criterion_verdicts() {
        let c = criterion();
        // the first window (the impact's ringing) is only a reference
        assert_eq!(decide(&c, &[40.0], false), None);
        // a large oscillation after it
        assert_eq!(decide(&c, &[40.0, 30.0], false).map(|d| d.0), Some(true));
        // a friction-held limit cycle above the floor: sustained, unstable
        assert_eq!(
            decide(&c, &[20.0, 13.4, 13.2], false),
            Some((true, "sustained oscillation"))
        );
        assert_eq!(
            decide(&c, &[2.0, 6.0], false),
            Some((true, "growing oscillation"))
        );
        // the open structural mode's ring-down (0.64 per window) is stable
        assert_eq!(decide(&c, &[25.0, 16.0, 10.2], false), None);
        assert_eq!(
            decide(&c, &[25.0, 16.0, 10.2, 6.5], true),
            Some((false, "decaying or below the floor"))
        );
        // a wobble below the floor never counts, however it varies
        assert_eq!(decide(&c, &[1.0, 4.0, 4.5], false), None);
        assert_eq!(
            decide(&c, &[1.0, 0.01, 0.02], false),
            Some((false, "quiet"))
        );
    }
}
