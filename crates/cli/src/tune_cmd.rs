//! `heavylift tune`: the Appendix A/B tuning analyses of `heavylift-tune` from a robot file or
//! a recorded log.
//!
//! - `tune joints ROBOT`: worst-case effective inertia of each joint over its limits, gains
//!   for ζ = 0.707 and a bandwidth a decade below the structural resonance (A.1), and the
//!   thesis's own gains (Table 11, Table 17) analysed at the same inertias.
//! - `tune admittance ROBOT`: the robot-sensor-gripper-payload-environment model (A.3-A.9),
//!   translational and rotational: the bandwidth of the closed loop at a given `K_A` and the
//!   largest `K_A` whose bandwidth stays below a tenth of every resonance. `M_R` is the
//!   diagonal of the robot's Cartesian inertia (without its payload) at a documented
//!   configuration ([`default_configuration`]); the rest defaults to Table 15 (full scale) or
//!   Table 18 (Adept). `--out DIR` writes the Bode plots (Figures 78, 82) and the JSON.
//! - `tune environment CSV`: environment stiffness, natural frequency, damping and robot
//!   mass from a force step log (Appendix B, Figures 79-81, B.1).
//!
//! `--json` prints exactly one JSON object with every parameter used and the results. Every
//! error (unknown robot, unreadable or malformed log, bad number) is returned as a message;
//! nothing here panics on user input.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, Subcommand, ValueEnum};
use heavylift_model::{cartesian_inertia, forward_kinematics, Data, Inertia, Model};
use heavylift_tune::admittance::{
    admittance_bode, analyze_admittance, thesis_inner_loop_adept, thesis_inner_loop_full_scale,
    AdmittanceAnalysis, AdmittanceParams, Axis, InnerLoop, MechanicalParams,
};
use heavylift_tune::environment::{
    identify_environment, read_step_log_csv, CsvColumns, EnvironmentIdParams,
};
use heavylift_tune::joints::{
    thesis_reference_gains, tune_model_joints, InertiaScanParams, JointTuningParams,
    ModelTuningParams, PidGains,
};
use heavylift_tune::lti::FrequencyGrid;
use heavylift_tune::plot::write_bode_svg;
use serde_json::{json, Value};

use crate::tune_sampled::{self, SampledArgs, SampledSetup};

/// Arguments of `heavylift tune`.
#[derive(Args, Debug)]
pub struct TuneArgs {
    /// The analysis.
    #[command(subcommand)]
    pub command: TuneCommand,
}

/// The three analyses.
#[derive(Subcommand, Debug)]
pub enum TuneCommand {
    /// Joint PID gains from the robot's worst-case inertias (Appendix A, 'Joint Controller
    /// Tuning', A.1), with the thesis's Table 11 / Table 17 gains analysed alongside.
    Joints(JointsArgs),
    /// Stable admittance gains from the 6th-order robot-sensor-payload-environment model
    /// (Appendix A, 'Admittance Law Tuning', A.3-A.9), translational and rotational.
    Admittance(AdmittanceArgs),
    /// Environment stiffness, damping and robot mass from a recorded force step (Appendix B,
    /// Figures 79-81, B.1).
    Environment(EnvironmentArgs),
}

/// A finite floating-point number (clap value parser).
fn finite(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(format!("`{s}` is not a finite number")),
        Err(_) => Err(format!("`{s}` is not a number")),
    }
}

/// A finite number > 0.
pub(crate) fn positive(s: &str) -> Result<f64, String> {
    let v = finite(s)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(format!("`{s}` must be > 0"))
    }
}

/// A finite number ≥ 0.
pub(crate) fn non_negative(s: &str) -> Result<f64, String> {
    let v = finite(s)?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(format!("`{s}` must be ≥ 0"))
    }
}

/// Arguments of `heavylift tune joints`.
#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
pub struct JointsArgs {
    /// Robot: a built-in name (heavy-lift-light, heavy-lift-heavy, adept-one) or a TOML path.
    pub robot: String,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Lowest structural resonance, Hz. Default: 9 (heavy-lift-light), 5 (heavy-lift-heavy;
    /// Appendix A: "5 Hz to 9 Hz, depending on the payload"), 10 (adept-one: its loops are
    /// tuned to 1 Hz, 4.2), 9 otherwise.
    #[arg(long, value_parser = positive)]
    pub resonance_hz: Option<f64>,
    /// Target closed-loop bandwidth, Hz (default: a tenth of the resonance).
    #[arg(long, value_parser = positive)]
    pub bandwidth_hz: Option<f64>,
    /// Target damping ratio of the dominant poles.
    #[arg(long, default_value_t = 0.707, value_parser = positive)]
    pub damping_ratio: f64,
    /// K_D / K_ND (default 0.5, Appendix A "roughly half"; adept-one 0: Table 17 is PD).
    #[arg(long, value_parser = non_negative)]
    pub kd_over_knd: Option<f64>,
    /// K_I / K_D, 1/s² (default 0.25, "K_I = K_D/4"; adept-one 0: Table 17 is PD).
    #[arg(long, value_parser = non_negative)]
    pub ki_over_kd: Option<f64>,
    /// Grid points per joint of the worst-inertia scan (2-30).
    #[arg(long, default_value_t = InertiaScanParams::default().points_per_joint)]
    pub points_per_joint: usize,
    /// Coordinate-ascent sweeps refining each joint's worst configuration (0-10).
    #[arg(long, default_value_t = InertiaScanParams::default().refine_sweeps)]
    pub refine_sweeps: usize,
    /// The sampled-data analysis (control period, delay, actuator lag).
    #[command(flatten)]
    pub sampled: SampledArgs,
}

/// Per-robot defaults of the joint tuning (see the `JointsArgs` docs).
fn joint_defaults(robot: &str) -> (f64, f64, f64) {
    match robot {
        "heavy-lift-heavy" => (5.0, 0.5, 0.25),
        "adept-one" => (10.0, 0.0, 0.0),
        _ => (9.0, 0.5, 0.25),
    }
}

fn gains_json(g: &PidGains) -> Value {
    json!({"kp": g.kp, "ki": g.ki, "kd": g.kd, "knd": g.knd})
}

fn run_joints(a: &JointsArgs) -> Result<Value, String> {
    let model = crate::load_robot(&a.robot)?;
    let (res, kd_knd, ki_kd) = joint_defaults(&model.name);
    let tuning = JointTuningParams {
        structural_resonance_hz: a.resonance_hz.unwrap_or(res),
        target_bandwidth_hz: a.bandwidth_hz,
        damping_ratio: a.damping_ratio,
        kd_over_knd: a.kd_over_knd.unwrap_or(kd_knd),
        ki_over_kd: a.ki_over_kd.unwrap_or(ki_kd),
        ..JointTuningParams::default()
    };
    let reference = thesis_reference_gains(&model.name);
    let reference_source = match model.name.as_str() {
        "heavy-lift-light" => Some("thesis Table 11 (light payload)"),
        "adept-one" => Some("thesis Table 17 (D gain read as K_ND, K_D = K_I = 0)"),
        _ => None,
    };
    let params = ModelTuningParams {
        scan: InertiaScanParams {
            points_per_joint: a.points_per_joint,
            refine_sweeps: a.refine_sweeps,
        },
        tuning,
        reference_gains: reference,
    };
    let t = tune_model_joints(&model, &params).map_err(|e| e.to_string())?;
    let setup = SampledSetup::new(&model, &a.sampled)?;
    let joints: Vec<Value> = t
        .joints
        .iter()
        .map(|j| {
            let an = &j.tuned.analysis;
            json!({
                "joint": j.worst.joint + 1,
                "name": j.worst.name,
                "inertia": j.worst.inertia,
                "inertia_unit": j.worst.unit,
                "worst_configuration": j.worst.configuration,
                "target_bandwidth_hz": j.tuned.target_bandwidth_hz,
                "gains": gains_json(&j.tuned.gains),
                "bandwidth_hz": an.bandwidth_hz,
                "damping_ratio": an.damping_ratio,
                "natural_frequency_hz": an.natural_frequency_hz,
                "stable": an.stable,
                "damping_reached": j.tuned.damping_reached,
                "bandwidth_reached": j.tuned.bandwidth_reached,
                "note": j.tuned.note,
                "sampled": setup.joint(j.worst.joint, j.worst.inertia, j.tuned.gains),
                "reference": j.reference.as_ref().map(|r| json!({
                    "source": reference_source,
                    "gains": gains_json(&r.params.gains),
                    "bandwidth_hz": r.bandwidth_hz,
                    "damping_ratio": r.damping_ratio,
                    "natural_frequency_hz": r.natural_frequency_hz,
                    "stable": r.stable,
                    "sampled": setup.joint(j.worst.joint, j.worst.inertia, r.params.gains),
                })),
            })
        })
        .collect();
    Ok(json!({
        "command": "tune joints",
        "robot": model.name,
        "robot_argument": a.robot,
        "parameters": {
            "structural_resonance_hz": params.tuning.structural_resonance_hz,
            "bandwidth_fraction": params.tuning.bandwidth_fraction,
            "target_bandwidth_hz": params.tuning.target_hz(),
            "damping_ratio": params.tuning.damping_ratio,
            "kd_over_knd": params.tuning.kd_over_knd,
            "ki_over_kd": params.tuning.ki_over_kd,
            "damping_tolerance": params.tuning.damping_tolerance,
            "bandwidth_tolerance": params.tuning.bandwidth_tolerance,
            "scan": {
                "points_per_joint": params.scan.points_per_joint,
                "refine_sweeps": params.scan.refine_sweeps,
                "ranges": t.scan.ranges,
                "evaluations": t.scan.evaluations,
            },
            "reference_gains_source": reference_source,
            "sampled": setup.json(),
        },
        "joints": joints,
        "bandwidth_hz": t.joints.iter().map(|j| j.tuned.analysis.bandwidth_hz).collect::<Vec<_>>(),
        "damping_ratio": t.joints.iter().map(|j| j.tuned.analysis.damping_ratio).collect::<Vec<_>>(),
        "analysis": serde_json::to_value(&t).map_err(|e| e.to_string())?,
    }))
}

fn print_joints(v: &Value) {
    println!(
        "{}: structural resonance {} Hz, target bandwidth {:.3} Hz, ζ {}",
        v["robot"].as_str().unwrap_or("?"),
        v["parameters"]["structural_resonance_hz"],
        v["parameters"]["target_bandwidth_hz"]
            .as_f64()
            .unwrap_or(f64::NAN),
        v["parameters"]["damping_ratio"]
    );
    println!("{}", tune_sampled::setup_line(&v["parameters"]["sampled"]));
    let f = |x: &Value| x.as_f64().unwrap_or(f64::NAN);
    for j in v["joints"].as_array().into_iter().flatten() {
        let g = &j["gains"];
        println!(
            "joint {} {:<14} I = {:10.3} {:<7} KP {:10.1} KI {:9.2} KD {:9.2} KND {:9.2} | bw {:.3} Hz ζ {:.3}{}",
            j["joint"],
            j["name"].as_str().unwrap_or(""),
            f(&j["inertia"]),
            j["inertia_unit"].as_str().unwrap_or(""),
            f(&g["kp"]),
            f(&g["ki"]),
            f(&g["kd"]),
            f(&g["knd"]),
            f(&j["bandwidth_hz"]),
            f(&j["damping_ratio"]),
            match j["note"].as_str() {
                Some(n) if !n.is_empty() => format!(" ({n})"),
                _ => String::new(),
            }
        );
        println!(
            "        {}",
            tune_sampled::line(&j["sampled"], "critical_kp", "K_P")
        );
        if j["reference"].is_object() {
            let r = &j["reference"];
            println!(
                "        thesis gains at this inertia: bw {:.3} Hz ζ {:.3}",
                f(&r["bandwidth_hz"]),
                f(&r["damping_ratio"])
            );
            println!(
                "        thesis gains {}",
                tune_sampled::line(&r["sampled"], "critical_kp", "K_P")
            );
        }
    }
}

/// Parameter presets of the admittance analysis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Preset {
    /// Table 15 (full-scale manipulator, light payload), translation and rotation columns.
    FullScale,
    /// Table 18, payload 1 (Adept, single peg), translation only.
    AdeptPayload1,
    /// Table 18, payload 2 (Adept, two-lug mock-up), translation only.
    AdeptPayload2,
}

/// Translational axis of the analysis (base frame).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum TranslationAxis {
    /// Base x.
    Vx,
    /// Base y.
    Vy,
    /// Base z (vertical: the insertion direction of the wing and of the Adept's hole).
    Vz,
}

/// Rotational axis of the analysis (base frame).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum RotationAxis {
    /// About base x.
    Wx,
    /// About base y.
    Wy,
    /// About base z (vertical: yaw of the level payload).
    Wz,
}

/// Where the inner position loop's endpoint gains come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum InnerLoopSource {
    /// Tuned by the joint rule (A.1) for I = M_R, ζ = 0.707, bandwidth a tenth of the
    /// structural resonance (Appendix A: "tuned ... as before").
    Derived,
    /// The gains the thesis's tables imply (Table 11 joint 1 scaled to K_ND = B_R of Table
    /// 15; Table 17 joint 3 for the Adept), with B_R from the table.
    Thesis,
}

/// Arguments of `heavylift tune admittance`.
#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
pub struct AdmittanceArgs {
    /// Robot: a built-in name (heavy-lift-light, heavy-lift-heavy, adept-one) or a TOML path.
    pub robot: String,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Write the Bode plots (bode_translation.svg, bode_rotation.svg; Figures 78, 82) and
    /// tune_admittance.json to this folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Configuration at which M_R is the Cartesian inertia, comma separated joint values
    /// (rad, m). Default: heavy-lift-*: 0,-60°,1.124 m,60°,30°,180° (payload level, lugs up,
    /// under the wing; wrist 30° off its singularity); adept-one: 0,90°,0.1 m,0 (elbow bent);
    /// other robots: the middle of every joint range.
    #[arg(long, allow_hyphen_values = true)]
    pub q: Option<String>,
    /// Parameter table for everything but M_R (default: adept-payload1 for adept-one,
    /// full-scale otherwise).
    #[arg(long, value_enum)]
    pub preset: Option<Preset>,
    /// Translational axis (base frame) whose Cartesian-inertia diagonal is M_R.
    #[arg(long, value_enum, default_value = "vz")]
    pub translation_axis: TranslationAxis,
    /// Rotational axis (base frame) whose Cartesian-inertia diagonal is M_R (rotation).
    #[arg(long, value_enum, default_value = "wz")]
    pub rotation_axis: RotationAxis,
    /// Inner position loop gains.
    #[arg(long, value_enum, default_value = "derived")]
    pub inner_loop: InnerLoopSource,
    /// K_A analysed for translation, m/s/N (default: the thesis's 7.2e-5 full scale, 0.01
    /// Adept).
    #[arg(long, value_parser = positive)]
    pub ka_translation: Option<f64>,
    /// K_A analysed for rotation, rad/s/(N·m) (default: the thesis's 30e-5).
    #[arg(long, value_parser = positive)]
    pub ka_rotation: Option<f64>,
    /// Override M_R (translation), kg.
    #[arg(long, value_parser = positive)]
    pub robot_mass: Option<f64>,
    /// Override M_R (rotation), kg·m².
    #[arg(long, value_parser = positive)]
    pub robot_inertia: Option<f64>,
    /// Override M_P (translation), kg (default: the robot file's payload for full-scale,
    /// Table 18 for the Adept presets).
    #[arg(long, value_parser = positive)]
    pub payload_mass: Option<f64>,
    /// Override M_P (rotation), kg·m² (default: the robot file's payload inertia about the
    /// rotation axis at its centre of mass).
    #[arg(long, value_parser = positive)]
    pub payload_inertia: Option<f64>,
    /// Override M_S (both axes), kg or kg·m².
    #[arg(long, value_parser = positive)]
    pub sensor_mass: Option<f64>,
    /// Override K_P/E (translation), N/m.
    #[arg(long, value_parser = non_negative)]
    pub environment_stiffness: Option<f64>,
    /// Override B_P/E (translation), N·s/m.
    #[arg(long, value_parser = non_negative)]
    pub environment_damping: Option<f64>,
    /// Override K_P/E (rotation), N·m/rad.
    #[arg(long, value_parser = non_negative)]
    pub environment_stiffness_rotation: Option<f64>,
    /// Override B_P/E (rotation), N·m·s/rad.
    #[arg(long, value_parser = non_negative)]
    pub environment_damping_rotation: Option<f64>,
    /// Lowest structural resonance, Hz (default 9 full scale, 5 heavy-lift-heavy, 10 Adept).
    #[arg(long, value_parser = positive)]
    pub resonance_hz: Option<f64>,
    /// Bandwidth limit as a fraction of the lowest resonance (default 0.1).
    #[arg(long, value_parser = positive)]
    pub bandwidth_fraction: Option<f64>,
    /// The sampled-data analysis (control period, delay, actuator lag, structural filter).
    #[command(flatten)]
    pub sampled: SampledArgs,
}

/// The documented configuration at which `tune admittance` takes M_R, and why.
///
/// - heavy-lift-*: `[0, −60°, 1.124 m, 60°, 30°, 180°]`, the press pose of the
///   `environment-step` experiment: arm at mid reach, payload level with its lugs up under
///   the wing (insertion along base z), wrist 30° away from its singularity (the mid-range
///   pose has q5 = 0, a wrist singularity where the Cartesian inertia is unbounded).
/// - adept-one: `[0, 90°, 0.1 m, 0]`, elbow bent 90° (mid-range has the arm straight, a
///   singularity), quill at mid stroke.
/// - other robots: the middle of every joint range.
pub fn default_configuration(model: &Model) -> (Vec<f64>, String) {
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_3, FRAC_PI_6, PI};
    match (model.name.as_str(), model.dof()) {
        (n, 6) if n.starts_with("heavy-lift") => (
            vec![0.0, -FRAC_PI_3, 1.124, FRAC_PI_3, FRAC_PI_6, PI],
            "heavy-lift press pose: arm at mid reach, payload level (lugs up), wrist 30° off its singularity"
                .into(),
        ),
        ("adept-one", 4) => (
            vec![0.0, FRAC_PI_2, 0.1, 0.0],
            "adept-one: elbow at 90°, quill at mid stroke".into(),
        ),
        _ => (
            model
                .joints
                .iter()
                .map(|j| 0.5 * (j.lower + j.upper))
                .collect(),
            "middle of every joint range".into(),
        ),
    }
}

fn parse_q(s: &str, n: usize) -> Result<Vec<f64>, String> {
    let v: Result<Vec<f64>, _> = s.split(',').map(|x| x.trim().parse::<f64>()).collect();
    let v = v.map_err(|_| format!("--q: `{s}` is not a comma-separated list of numbers"))?;
    if v.len() != n {
        return Err(format!("--q: expected {n} values, got {}", v.len()));
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err("--q: values must be finite".into());
    }
    Ok(v)
}

const FULL_SCALE_RULE: &str =
    "derived: joint rule (A.1) at I = M_R, ζ 0.707, bandwidth = fraction × resonance, K_D = K_ND/2, K_I = K_D/4; B_R := K_ND";
const ADEPT_RULE: &str =
    "derived: joint rule (A.1) at I = M_R, ζ 0.707, bandwidth = fraction × resonance, PD (K_D = K_I = 0, as Table 17); B_R := K_ND";

/// Table values and their source for one axis.
struct AxisDefaults {
    mechanics: MechanicalParams,
    admittance_gain: f64,
    structural_resonance_hz: f64,
    thesis_inner: PidGains,
    /// Tuning rule of the derived inner loop.
    rule: JointTuningParams,
    rule_source: &'static str,
    thesis: Value,
}

fn axis_json(
    a: &AdmittanceAnalysis,
    axis_name: &str,
    robot_mass_source: &str,
    payload_source: &str,
    inner_source: &str,
    thesis: &Value,
    sampled: Value,
) -> Value {
    let (mass_unit, k_unit, b_unit, ka_unit) = match a.params.axis {
        Axis::Translation => ("kg", "N/m", "N*s/m", "m/s/N"),
        Axis::Rotation => ("kg*m^2", "N*m/rad", "N*m*s/rad", "rad/s/(N*m)"),
    };
    let m = &a.inner_loop.mechanics;
    json!({
        "axis": axis_name,
        "units": {"mass": mass_unit, "stiffness": k_unit, "damping": b_unit, "admittance": ka_unit},
        "robot_mass": m.robot_mass,
        "robot_mass_source": robot_mass_source,
        "payload_mass": m.payload_mass,
        "payload_mass_source": payload_source,
        "mechanics": serde_json::to_value(m).unwrap_or(Value::Null),
        "robot_damping": a.robot_damping,
        "robot_damping_from_gains": a.params.robot_damping_from_gains,
        "inner_loop": {
            "source": inner_source,
            "inertia": a.params.inner_loop_inertia.unwrap_or(m.robot_mass),
            "gains": gains_json(&a.inner_loop.gains),
            "bandwidth_hz": a.inner_loop.endpoint_loop.bandwidth_hz,
            "damping_ratio": a.inner_loop.endpoint_loop.damping_ratio,
            "note": a.inner_loop.tuning.as_ref().map(|t| t.note.clone()),
        },
        "structural_resonance_hz": a.params.structural_resonance_hz,
        "bandwidth_fraction": a.params.bandwidth_fraction,
        "modes": a.modes,
        "resonances_hz": a.resonances_hz,
        "bandwidth_limit_hz": a.limit.bandwidth_limit_hz,
        "limit_source": a.limit.limit_source,
        "admittance_gain": a.admittance_gain,
        "stable": a.stable,
        "bandwidth_hz": a.bandwidth_hz,
        "damping_ratio": a.damping_ratio,
        "max_stable_admittance": a.limit.max_stable_admittance,
        "bandwidth_at_max_hz": a.limit.bandwidth_at_max_hz,
        "instability_admittance": a.limit.instability_admittance,
        "sampled": sampled,
        "thesis": thesis,
    })
}

/// Cartesian inertia of the payload-less robot at `q` and the index of each task axis.
fn robot_cartesian_inertia(
    model: &Model,
    q: &[f64],
) -> Result<(nalgebra::DMatrix<f64>, Vec<usize>), String> {
    let bare = model.with_payload(Inertia::zero());
    let mut data = Data::new(&bare);
    let ci = cartesian_inertia(&bare, &mut data, q).ok_or_else(|| {
        format!(
            "the Cartesian inertia of {} is singular at q = {q:?}; choose another --q",
            model.name
        )
    })?;
    if ci.iter().any(|v| !v.is_finite()) || ci.diagonal().iter().any(|v| *v <= 0.0) {
        return Err(format!(
            "the Cartesian inertia of {} is degenerate at q = {q:?} (near a singularity); \
             choose another --q",
            model.name
        ));
    }
    Ok((ci, bare.task_rows().to_vec()))
}

fn run_admittance(a: &AdmittanceArgs) -> Result<Value, String> {
    let model = crate::load_robot(&a.robot)?;
    let (q, q_source) = match &a.q {
        Some(s) => (parse_q(s, model.dof())?, "--q".to_string()),
        None => default_configuration(&model),
    };
    if !model.within_limits(&q) {
        return Err(format!(
            "configuration {q:?} is outside the joint limits of {}",
            model.name
        ));
    }
    let (ci, rows) = robot_cartesian_inertia(&model, &q)?;
    let axis_names = ["vx", "vy", "vz", "wx", "wy", "wz"];
    let t_row = a.translation_axis as usize;
    let r_row = 3 + a.rotation_axis as usize;
    let diag = |row: usize| rows.iter().position(|&r| r == row).map(|i| ci[(i, i)]);

    let preset = a.preset.unwrap_or(if model.name == "adept-one" {
        Preset::AdeptPayload1
    } else {
        Preset::FullScale
    });
    // Payload inertia about the rotation axis at its COM, base frame.
    let mut data = Data::new(&model);
    forward_kinematics(&model, &mut data, &q).map_err(|e| e.to_string())?;
    let last = data.frames[model.dof()].rotation;
    let i_base = last.matrix() * model.payload.inertia_com * last.matrix().transpose();
    let payload_rot_file = i_base[(r_row - 3, r_row - 3)];
    let default_res = if model.name == "heavy-lift-heavy" {
        5.0
    } else {
        9.0
    };
    let (trans, rot): (AxisDefaults, Option<AxisDefaults>) = match preset {
        Preset::FullScale => {
            let t = AdmittanceParams::full_scale_translation();
            let r = AdmittanceParams::full_scale_rotation();
            (
                AxisDefaults {
                    mechanics: MechanicalParams {
                        payload_mass: model.payload.mass,
                        ..t.mechanics
                    },
                    admittance_gain: t.admittance_gain,
                    structural_resonance_hz: default_res,
                    thesis_inner: thesis_inner_loop_full_scale(t.mechanics.robot_damping),
                    rule: JointTuningParams::default(),
                    rule_source: FULL_SCALE_RULE,
                    thesis: json!({"source": "Table 15, A.9 text", "robot_mass": 697.1,
                        "admittance_gain": 7.2e-5, "bandwidth_hz": 0.9}),
                },
                Some(AxisDefaults {
                    mechanics: MechanicalParams {
                        payload_mass: payload_rot_file,
                        ..r.mechanics
                    },
                    admittance_gain: r.admittance_gain,
                    structural_resonance_hz: default_res,
                    thesis_inner: thesis_inner_loop_full_scale(r.mechanics.robot_damping),
                    rule: JointTuningParams::default(),
                    rule_source: FULL_SCALE_RULE,
                    thesis: json!({"source": "Table 15, A.9 text", "robot_mass": 239.8,
                        "admittance_gain": 30e-5, "bandwidth_hz": 0.9}),
                }),
            )
        }
        Preset::AdeptPayload1 | Preset::AdeptPayload2 => {
            let t = if preset == Preset::AdeptPayload1 {
                AdmittanceParams::adept_payload1()
            } else {
                AdmittanceParams::adept_payload2()
            };
            (
                AxisDefaults {
                    mechanics: t.mechanics,
                    admittance_gain: t.admittance_gain,
                    structural_resonance_hz: t.structural_resonance_hz,
                    thesis_inner: thesis_inner_loop_adept(),
                    rule: JointTuningParams {
                        kd_over_knd: 0.0,
                        ki_over_kd: 0.0,
                        ..JointTuningParams::default()
                    },
                    rule_source: ADEPT_RULE,
                    thesis: json!({"source": "Table 18, Appendix B text, Figure 82",
                        "robot_mass": 86.0, "admittance_gain": 0.01,
                        "stable_admittance_range": [0.01, 0.02]}),
                },
                None,
            )
        }
    };
    let payload_source = match preset {
        Preset::FullScale => "robot file payload",
        _ => "Table 18",
    };
    let build = |d: &AxisDefaults,
                 axis: Axis,
                 row: usize,
                 mass_override: Option<f64>,
                 payload_override: Option<f64>,
                 k_override: Option<f64>,
                 b_override: Option<f64>,
                 ka_override: Option<f64>|
     -> Result<(AdmittanceParams, String, String, String), String> {
        let (robot_mass, mass_source) = match mass_override {
            Some(m) => (m, "--robot-mass / --robot-inertia".to_string()),
            None => (
                diag(row).ok_or_else(|| {
                    format!(
                        "{} is not a task axis of {} (task axes: {})",
                        axis_names[row],
                        model.name,
                        rows.iter()
                            .map(|&r| axis_names[r])
                            .collect::<Vec<_>>()
                            .join(", ")
                    )
                })?,
                format!(
                    "cartesian_inertia {} diagonal (robot without its payload) at the configuration",
                    axis_names[row]
                ),
            ),
        };
        let (payload_mass, payload_src) = match payload_override {
            Some(m) => (m, "command line".to_string()),
            None => (d.mechanics.payload_mass, payload_source.to_string()),
        };
        let mechanics = MechanicalParams {
            robot_mass,
            payload_mass,
            sensor_mass: a.sensor_mass.unwrap_or(d.mechanics.sensor_mass),
            environment_stiffness: k_override.unwrap_or(d.mechanics.environment_stiffness),
            environment_damping: b_override.unwrap_or(d.mechanics.environment_damping),
            ..d.mechanics
        };
        let (inner_loop, from_gains, inner_src) = match a.inner_loop {
            InnerLoopSource::Derived => {
                (InnerLoop::Derived(d.rule), true, d.rule_source.to_string())
            }
            InnerLoopSource::Thesis => (
                InnerLoop::Given(d.thesis_inner),
                false,
                "thesis-implied gains, B_R from the table".to_string(),
            ),
        };
        let p = AdmittanceParams {
            axis,
            mechanics,
            inner_loop,
            inner_loop_inertia: None,
            robot_damping_from_gains: from_gains,
            structural_resonance_hz: a.resonance_hz.unwrap_or(d.structural_resonance_hz),
            bandwidth_fraction: a.bandwidth_fraction.unwrap_or(0.1),
            admittance_gain: ka_override.unwrap_or(d.admittance_gain),
            ..AdmittanceParams::default()
        };
        p.validate().map_err(|e| e.to_string())?;
        Ok((p, mass_source, payload_src, inner_src))
    };
    let (tp, t_mass_src, t_pay_src, t_inner_src) = build(
        &trans,
        Axis::Translation,
        t_row,
        a.robot_mass,
        a.payload_mass,
        a.environment_stiffness,
        a.environment_damping,
        a.ka_translation,
    )?;
    let t_an = analyze_admittance(&tp).map_err(|e| format!("translation: {e}"))?;
    let rot_result = match &rot {
        Some(d) => {
            let (rp, m_src, p_src, i_src) = build(
                d,
                Axis::Rotation,
                r_row,
                a.robot_inertia,
                a.payload_inertia,
                a.environment_stiffness_rotation,
                a.environment_damping_rotation,
                a.ka_rotation,
            )?;
            let p_src = if a.payload_inertia.is_none() && preset == Preset::FullScale {
                format!(
                    "robot file payload inertia about {} at its centre of mass",
                    axis_names[r_row]
                )
            } else {
                p_src
            };
            let an = analyze_admittance(&rp).map_err(|e| format!("rotation: {e}"))?;
            Some((an, m_src, p_src, i_src, d.thesis.clone()))
        }
        None => None,
    };
    let setup = SampledSetup::new(&model, &a.sampled)?;
    let translation = axis_json(
        &t_an,
        axis_names[t_row],
        &t_mass_src,
        &t_pay_src,
        &t_inner_src,
        &trans.thesis,
        setup.admittance(&t_an, false),
    );
    let rotation = rot_result.as_ref().map(|(an, m, p, i, th)| {
        axis_json(
            an,
            axis_names[r_row],
            m,
            p,
            i,
            th,
            setup.admittance(an, true),
        )
    });
    let mut files = Vec::new();
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir).map_err(|e| format!("creating {}: {e}", dir.display()))?;
        let grid = FrequencyGrid {
            f_min_hz: 0.01,
            f_max_hz: 1000.0,
            points: 600,
        };
        let figure = if preset == Preset::FullScale {
            "Figure 78"
        } else {
            "Figure 82"
        };
        let mut plots: Vec<(&AdmittanceAnalysis, &str)> = vec![(&t_an, "translation")];
        if let Some((an, ..)) = &rot_result {
            plots.push((an, "rotation"));
        }
        for (an, label) in plots {
            let bode = admittance_bode(&an.params, an.admittance_gain, &grid)
                .map_err(|e| format!("Bode data ({label}): {e}"))?;
            let path = dir.join(format!("bode_{label}.svg"));
            let title = format!(
                "{}: contact force response G(s), {label}, K_A = {:.3e} (cf. {figure})",
                model.name, an.admittance_gain
            );
            write_bode_svg(&path, &bode, &title, &an.bode_markers()).map_err(|e| e.to_string())?;
            files.push(path.display().to_string());
        }
        files.push(dir.join("tune_admittance.json").display().to_string());
    }
    let opt = |f: &dyn Fn(&AdmittanceAnalysis) -> Value| {
        rot_result.as_ref().map(|r| f(&r.0)).unwrap_or(Value::Null)
    };
    let out = json!({
        "command": "tune admittance",
        "robot": model.name,
        "robot_argument": a.robot,
        "preset": format!("{preset:?}"),
        "configuration": {"q": q, "source": q_source},
        "sampled": setup.json(),
        "cartesian_inertia_axes": rows.iter().map(|&r| axis_names[r]).collect::<Vec<_>>(),
        "cartesian_inertia_without_payload": (0..ci.nrows())
            .map(|r| (0..ci.ncols()).map(|c| ci[(r, c)]).collect::<Vec<_>>())
            .collect::<Vec<_>>(),
        "translation": translation,
        "rotation": rotation,
        "rotation_note": if rot_result.is_none() {
            Value::from("Table 18 gives translational parameters only: no rotational analysis for this preset")
        } else {
            Value::Null
        },
        "bandwidth_hz": {"translation": t_an.bandwidth_hz, "rotation": opt(&|x| json!(x.bandwidth_hz))},
        "damping_ratio": {"translation": t_an.damping_ratio, "rotation": opt(&|x| json!(x.damping_ratio))},
        "max_stable_admittance": {
            "translation": t_an.limit.max_stable_admittance,
            "rotation": opt(&|x| json!(x.limit.max_stable_admittance)),
        },
        "files": files,
        "analysis": {
            "translation": serde_json::to_value(&t_an).map_err(|e| e.to_string())?,
            "rotation": rot_result.as_ref().map(|r| serde_json::to_value(&r.0)).transpose().map_err(|e| e.to_string())?,
        },
    });
    if let Some(dir) = &a.out {
        let text = serde_json::to_string_pretty(&out).map_err(|e| e.to_string())?;
        heavylift_experiments::output::write_atomic(
            &dir.join("tune_admittance.json"),
            text.as_bytes(),
        )
        .map_err(|e| format!("writing {}: {e}", dir.display()))?;
    }
    Ok(out)
}

fn print_admittance(v: &Value) {
    let f = |x: &Value| x.as_f64().unwrap_or(f64::NAN);
    println!(
        "{} at q = {} ({})",
        v["robot"].as_str().unwrap_or("?"),
        v["configuration"]["q"],
        v["configuration"]["source"].as_str().unwrap_or("")
    );
    for key in ["translation", "rotation"] {
        let a = &v[key];
        if !a.is_object() {
            if let Some(n) = v["rotation_note"].as_str() {
                println!("{key}: {n}");
            }
            continue;
        }
        let u = &a["units"];
        let g = &a["inner_loop"]["gains"];
        println!(
            "{key} ({}): M_R {:.2} {} ({}), M_P {:.2}, inner loop KP {:.1} KI {:.2} KD {:.2} KND {:.2}",
            a["axis"].as_str().unwrap_or(""),
            f(&a["robot_mass"]),
            u["mass"].as_str().unwrap_or(""),
            a["robot_mass_source"].as_str().unwrap_or(""),
            f(&a["payload_mass"]),
            f(&g["kp"]),
            f(&g["ki"]),
            f(&g["kd"]),
            f(&g["knd"]),
        );
        println!(
            "  K_A {:.3e} {}: bandwidth {:.3} Hz, ζ {:.3}, stable {} | limit {:.3} Hz ({}) | max stable K_A {:.3e}",
            f(&a["admittance_gain"]),
            u["admittance"].as_str().unwrap_or(""),
            f(&a["bandwidth_hz"]),
            f(&a["damping_ratio"]),
            a["stable"],
            f(&a["bandwidth_limit_hz"]),
            a["limit_source"].as_str().unwrap_or(""),
            f(&a["max_stable_admittance"]),
        );
        println!(
            "  continuous model unstable at K_A {} | {}",
            a["instability_admittance"]
                .as_f64()
                .map(|x| format!("{x:.3e}"))
                .unwrap_or_else(|| "none (stable at every K_A)".into()),
            tune_sampled::line(&a["sampled"], "critical_admittance", "K_A"),
        );
    }
    println!("{}", tune_sampled::setup_line(&v["sampled"]));
    for file in v["files"].as_array().into_iter().flatten() {
        println!("wrote {}", file.as_str().unwrap_or(""));
    }
}

/// Arguments of `heavylift tune environment`.
#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
pub struct EnvironmentArgs {
    /// The recorded log: CSV with a header line (e.g. `environment_step.csv` of `heavylift run
    /// environment-step --out DIR`).
    pub csv: PathBuf,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Time column, s.
    #[arg(long, default_value = "time")]
    pub time_column: String,
    /// Contact force column, N (N·m for a rotational axis).
    #[arg(long, default_value = "contact_force")]
    pub force_column: String,
    /// Position column along the pressing axis, m (rad).
    #[arg(long, default_value = "position")]
    pub position_column: String,
    /// Payload mass M_P subtracted in (B.1), kg.
    #[arg(long, default_value_t = 0.0, value_parser = non_negative)]
    pub payload_mass: f64,
    /// Sensor mass M_S subtracted in (B.1), kg.
    #[arg(long, default_value_t = 0.0, value_parser = non_negative)]
    pub sensor_mass: f64,
    /// Ignore the oscillation before this time, s (default: from the force step, found
    /// automatically).
    #[arg(long, allow_hyphen_values = true, value_parser = finite)]
    pub start_time: Option<f64>,
    /// Samples with |F| ≥ this fraction of max |F| are in contact (stiffness fit).
    #[arg(long, default_value_t = EnvironmentIdParams::default().contact_fraction, value_parser = non_negative)]
    pub contact_fraction: f64,
    /// Trailing fraction of the log taken as settled.
    #[arg(long, default_value_t = EnvironmentIdParams::default().settle_fraction, value_parser = positive)]
    pub settle_fraction: f64,
    /// Extrema below this fraction of the first end the decay analysis.
    #[arg(long, default_value_t = EnvironmentIdParams::default().peak_fraction, value_parser = non_negative)]
    pub peak_fraction: f64,
    /// Fewest oscillation extrema (half-cycles) needed.
    #[arg(long, default_value_t = EnvironmentIdParams::default().min_peaks)]
    pub min_peaks: usize,
    /// Fewest samples accepted.
    #[arg(long, default_value_t = EnvironmentIdParams::default().min_samples)]
    pub min_samples: usize,
}

fn run_environment(a: &EnvironmentArgs) -> Result<Value, String> {
    let columns = CsvColumns {
        time: a.time_column.clone(),
        force: a.force_column.clone(),
        position: a.position_column.clone(),
    };
    let params = EnvironmentIdParams {
        sensor_mass: a.sensor_mass,
        payload_mass: a.payload_mass,
        contact_fraction: a.contact_fraction,
        settle_fraction: a.settle_fraction,
        peak_fraction: a.peak_fraction,
        min_peaks: a.min_peaks,
        min_samples: a.min_samples,
        start_time: a.start_time,
    };
    params.validate().map_err(|e| e.to_string())?;
    let log = read_step_log_csv(Path::new(&a.csv), &columns)
        .map_err(|e| format!("{}: {e}", a.csv.display()))?;
    let r = identify_environment(&log.as_log(), &params)
        .map_err(|e| format!("{}: {e}", a.csv.display()))?;
    Ok(json!({
        "command": "tune environment",
        "file": a.csv.display().to_string(),
        "columns": {"time": columns.time, "force": columns.force, "position": columns.position},
        "parameters": serde_json::to_value(params).map_err(|e| e.to_string())?,
        "samples": r.samples,
        "contact_samples": r.contact_samples,
        "stiffness_n_per_m": r.stiffness,
        "press_direction": r.press_direction,
        "stiffness_fit_r2": r.stiffness_fit_r2,
        "regression_damping_n_s_per_m": r.regression_damping,
        "steady_force_n": r.steady_force,
        "peaks": r.peaks,
        "damped_frequency_hz": r.damped_frequency_hz,
        "decay_rate_per_s": r.decay_rate,
        "log_decrement": r.log_decrement,
        "natural_frequency_hz": r.natural_frequency_hz,
        "natural_frequency_rad_s": r.natural_frequency_rad_s,
        "damping_ratio": r.damping_ratio,
        "oscillating_mass_kg": r.oscillating_mass,
        "robot_mass_kg": r.robot_mass,
        "damping_n_s_per_m": r.environment_damping,
        "note": r.note,
    }))
}

fn print_environment(v: &Value) {
    let f = |k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    println!("{}", v["file"].as_str().unwrap_or(""));
    println!(
        "stiffness           {:.6e} N/m (fit r² {:.5}, {} contact samples)",
        f("stiffness_n_per_m"),
        f("stiffness_fit_r2"),
        v["contact_samples"]
    );
    println!(
        "natural frequency   {:.4} Hz (damped {:.4} Hz, {} peaks)",
        f("natural_frequency_hz"),
        f("damped_frequency_hz"),
        v["peaks"].as_array().map(|p| p.len()).unwrap_or(0)
    );
    println!(
        "damping ratio       {:.4} (decay {:.4} 1/s, log decrement {:.4})",
        f("damping_ratio"),
        f("decay_rate_per_s"),
        f("log_decrement")
    );
    println!("damping             {:.6e} N·s/m", f("damping_n_s_per_m"));
    println!(
        "robot mass (B.1)    {:.4} kg (oscillating mass {:.4} kg)",
        f("robot_mass_kg"),
        f("oscillating_mass_kg")
    );
    if let Some(n) = v["note"].as_str().filter(|n| !n.is_empty()) {
        println!("note: {n}");
    }
}

/// Run `heavylift tune`.
pub fn run(args: &TuneArgs) -> Result<ExitCode, String> {
    let (value, json_out, print): (Value, bool, fn(&Value)) = match &args.command {
        TuneCommand::Joints(a) => (run_joints(a)?, a.json, print_joints),
        TuneCommand::Admittance(a) => (run_admittance(a)?, a.json, print_admittance),
        TuneCommand::Environment(a) => (run_environment(a)?, a.json, print_environment),
    };
    if json_out {
        println!(
            "{}",
            serde_json::to_string(&value).map_err(|e| e.to_string())?
        );
    } else {
        print(&value);
    }
    Ok(ExitCode::SUCCESS)
}
