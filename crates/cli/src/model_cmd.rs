//! `heavylift model`: kinematics and dynamics of a robot at one configuration.

use std::process::ExitCode;

use clap::Args;
use heavylift_model::{
    cartesian_inertia, crba, gravity_torques, jacobians, rnea, singularity_measure, Data, Model,
};
use nalgebra::{DMatrix, Vector3};
use serde_json::{json, Value};

/// Arguments of `heavylift model`.
#[derive(Args, Debug)]
#[command(after_help = "Examples:
  heavylift model heavy-lift-light
  heavylift model heavy-lift-light --q 0,-1.2,1.1,0.8,0.5,0.3 --json
  heavylift model adept-one --q 0.3,1.0,0.1,0 --qd 0.1,0,0,0 --qdd 0,0,0,0
  heavylift model heavy-lift-light --urdf")]
pub struct ModelArgs {
    /// Robot: a built-in name (heavy-lift-light, heavy-lift-heavy, adept-one) or a path to a TOML file.
    pub robot: String,
    /// Joint positions, comma separated (rad, or m for prismatic joints). Default: each joint
    /// at 40 % of its range (clear of the wrist singularity that mid-range would hit).
    #[arg(long, allow_hyphen_values = true)]
    pub q: Option<String>,
    /// Joint velocities, comma separated (rad/s, m/s). With --qdd, adds `inverse_dynamics`.
    #[arg(long, allow_hyphen_values = true)]
    pub qd: Option<String>,
    /// Joint accelerations, comma separated (rad/s², m/s²).
    #[arg(long, allow_hyphen_values = true)]
    pub qdd: Option<String>,
    /// Apparent gravity in the base frame, m/s² (default: the robot file's, 0,0,-9.81).
    #[arg(long, allow_hyphen_values = true)]
    pub gravity: Option<String>,
    /// Print one JSON object (otherwise a summary for people).
    #[arg(long, conflicts_with = "urdf")]
    pub json: bool,
    /// Print the URDF of the model (payload as a fixed link) instead.
    #[arg(long)]
    pub urdf: bool,
    /// Print an MJCF (MuJoCo) model instead: the arm, its payload, a scene, the bench PD as
    /// position actuators (heavy-lift models; see `heavylift_sim::mjcf`).
    #[arg(long, conflicts_with_all = ["urdf", "json"])]
    pub mjcf: bool,
    /// With --mjcf: `arm`, `flat-wing` or `slotted-wing`.
    #[arg(long, default_value = "arm", requires = "mjcf")]
    pub scene: String,
    /// With --mjcf: `rigid` or `compliant` (Table 15) gripper.
    #[arg(long, default_value = "rigid", requires = "mjcf")]
    pub gripper: String,
}

fn parse_list(what: &str, s: &str, n: usize) -> Result<Vec<f64>, String> {
    let v: Result<Vec<f64>, _> = s.split(',').map(|x| x.trim().parse::<f64>()).collect();
    let v = v.map_err(|_| format!("--{what}: `{s}` is not a comma-separated list of numbers"))?;
    if v.len() != n {
        return Err(format!("--{what}: expected {n} values, got {}", v.len()));
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err(format!("--{what}: values must be finite"));
    }
    Ok(v)
}

fn matrix_rows(m: &DMatrix<f64>) -> Value {
    json!((0..m.nrows())
        .map(|r| (0..m.ncols()).map(|c| m[(r, c)]).collect::<Vec<_>>())
        .collect::<Vec<_>>())
}

fn pose_rows(p: &heavylift_model::Pose) -> Value {
    let h = p.to_homogeneous();
    json!((0..4)
        .map(|r| (0..4).map(|c| h[(r, c)]).collect::<Vec<_>>())
        .collect::<Vec<_>>())
}

/// The JSON object of `heavylift model --json`.
pub fn model_json(
    model: &Model,
    q: &[f64],
    qd: Option<&[f64]>,
    qdd: Option<&[f64]>,
    g: &Vector3<f64>,
) -> Result<Value, String> {
    let n = model.dof();
    let mut data = Data::new(model);
    jacobians(model, &mut data, q).map_err(|e| e.to_string())?;
    let sing = singularity_measure(model, &mut data);
    gravity_torques(model, &mut data, q, g).map_err(|e| e.to_string())?;
    crba(model, &mut data, q).map_err(|e| e.to_string())?;
    let mut out = json!({
        "robot": model.name,
        "dof": n,
        "q": q,
        "gravity_base": [g[0], g[1], g[2]],
        "endpoint_pose": pose_rows(&data.endpoint),
        "handle_pose": pose_rows(&data.handle),
        "payload_frame_pose": pose_rows(&data.payload_frame),
        "frames": data.frames.iter().map(pose_rows).collect::<Vec<_>>(),
        "jacobian_base": matrix_rows(&data.jacobian_base),
        "jacobian_endpoint": matrix_rows(&data.jacobian_endpoint),
        "mass_matrix": matrix_rows(&data.mass_matrix),
        "gravity_torque": data.gravity_torque.as_slice(),
        "effective_inertia": data.effective_inertia.as_slice(),
        "singularity_measure": sing,
        "near_singularity": sing < model.singularity_threshold,
        "within_limits": model.within_limits(q),
    });
    if let Some(ci) = cartesian_inertia(model, &mut data, q) {
        out["cartesian_inertia"] = matrix_rows(&ci);
        out["cartesian_inertia_axes"] = json!(model
            .task_rows()
            .iter()
            .map(|&r| ["vx", "vy", "vz", "wx", "wy", "wz"][r])
            .collect::<Vec<_>>());
    }
    if qd.is_some() || qdd.is_some() {
        let zeros = vec![0.0; n];
        let qd = qd.unwrap_or(&zeros);
        let qdd = qdd.unwrap_or(&zeros);
        rnea(model, &mut data, q, qd, qdd, g).map_err(|e| e.to_string())?;
        out["qd"] = json!(qd);
        out["qdd"] = json!(qdd);
        out["inverse_dynamics"] = json!(data.tau.as_slice());
    }
    Ok(out)
}

/// The configuration `model` uses when `--q` is not given: every joint at 40 % of its range
/// from the lower limit. Not mid-range: a symmetric wrist's mid-range is exactly singular
/// (heavy-lift q5 = 0; the AdeptOne's q2 = 0 stretches the arm straight), where the Cartesian
/// inertia does not exist. A test checks it is clear of the singularity threshold for every
/// built-in robot.
pub fn default_configuration(model: &Model) -> Vec<f64> {
    model
        .joints
        .iter()
        .map(|j| j.lower + 0.4 * (j.upper - j.lower))
        .collect()
}

fn fmt_row(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{:>10}", heavylift_experiments::display::sig(*x, 4)))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The human-readable form of the `model --json` object.
fn model_text(out: &Value) -> String {
    let mut s = String::new();
    let nums = |v: &Value| -> Vec<f64> {
        v.as_array()
            .map(|a| a.iter().filter_map(Value::as_f64).collect())
            .unwrap_or_default()
    };
    let matrix = |s: &mut String, title: &str, v: &Value| {
        s.push_str(title);
        s.push('\n');
        for row in v.as_array().into_iter().flatten() {
            s.push_str("  ");
            s.push_str(&fmt_row(&nums(row)));
            s.push('\n');
        }
    };
    s.push_str(&format!(
        "robot {} ({} joints)\n",
        out["robot"].as_str().unwrap_or(""),
        out["dof"]
    ));
    s.push_str(&format!(
        "q (rad, m)                 {}\n",
        fmt_row(&nums(&out["q"]))
    ));
    let pose = &out["endpoint_pose"];
    let p: Vec<f64> = (0..3).filter_map(|r| pose[r][3].as_f64()).collect();
    s.push_str(&format!("endpoint position, base (m) {}\n", fmt_row(&p)));
    s.push_str(&format!(
        "gravity torque (N·m, N)    {}\n",
        fmt_row(&nums(&out["gravity_torque"]))
    ));
    s.push_str(&format!(
        "effective inertia (kg·m², kg) {}\n",
        fmt_row(&nums(&out["effective_inertia"]))
    ));
    if out.get("inverse_dynamics").is_some() {
        s.push_str(&format!(
            "inverse dynamics (N·m, N)  {}\n",
            fmt_row(&nums(&out["inverse_dynamics"]))
        ));
    }
    s.push_str(&format!(
        "singularity measure        {}{}\n",
        heavylift_experiments::display::sig(
            out["singularity_measure"].as_f64().unwrap_or(f64::NAN),
            4
        ),
        if out["near_singularity"] == true {
            "  (near a singularity)"
        } else {
            ""
        }
    ));
    matrix(&mut s, "endpoint pose, base frame (4x4)", pose);
    matrix(&mut s, "mass matrix (kg·m², kg)", &out["mass_matrix"]);
    matrix(
        &mut s,
        "base Jacobian (rows vx vy vz wx wy wz)",
        &out["jacobian_base"],
    );
    if out.get("cartesian_inertia").is_some() {
        matrix(
            &mut s,
            "Cartesian inertia at the endpoint (kg, kg·m)",
            &out["cartesian_inertia"],
        );
    }
    s.push_str("(--json for every field, machine-readable)\n");
    s
}

/// Run `heavylift model`.
pub fn run(args: &ModelArgs) -> Result<ExitCode, String> {
    let model = crate::load_robot(&args.robot)?;
    if args.urdf {
        crate::print_stdout(&heavylift_model::urdf::to_urdf(&model))?;
        return Ok(ExitCode::SUCCESS);
    }
    if args.mjcf {
        use heavylift_sim::mjcf::{to_mjcf, MjcfScene};
        let scene = MjcfScene::from_name(&args.scene).ok_or_else(|| {
            format!(
                "--scene: `{}` is not arm, flat-wing or slotted-wing",
                args.scene
            )
        })?;
        let gripper: heavylift_sim::Gripper = args
            .gripper
            .parse()
            .map_err(|e| format!("--gripper: {e}"))?;
        let params = heavylift_sim::PlantParams::for_model(&model);
        print!("{}", to_mjcf(&model, &params, scene, &gripper)?);
        return Ok(ExitCode::SUCCESS);
    }
    let n = model.dof();
    let q = match &args.q {
        Some(s) => parse_list("q", s, n)?,
        None => {
            let q = default_configuration(&model);
            info!(
                "model: no --q given: using the default configuration (each joint at 40 % of its range): {}",
                q.iter()
                    .map(|x| heavylift_experiments::display::sig(*x, 4))
                    .collect::<Vec<_>>()
                    .join(",")
            );
            q
        }
    };
    let qd = args
        .qd
        .as_deref()
        .map(|s| parse_list("qd", s, n))
        .transpose()?;
    let qdd = args
        .qdd
        .as_deref()
        .map(|s| parse_list("qdd", s, n))
        .transpose()?;
    let g = match &args.gravity {
        Some(s) => Vector3::from_vec(parse_list("gravity", s, 3)?),
        None => model.gravity,
    };
    if !model.within_limits(&q) {
        eprintln!("warning: q is outside the joint limits of {}", model.name);
    }
    let mut out = model_json(&model, &q, qd.as_deref(), qdd.as_deref(), &g)?;
    if out["near_singularity"] == true {
        eprintln!(
            "warning: q is near a singularity of {} (singularity measure {} < threshold {}): the Cartesian inertia is not defined there and is omitted",
            model.name,
            heavylift_experiments::display::sig(out["singularity_measure"].as_f64().unwrap_or(f64::NAN), 3),
            model.singularity_threshold
        );
        if let Some(o) = out.as_object_mut() {
            o.remove("cartesian_inertia");
            o.remove("cartesian_inertia_axes");
        }
    }
    let text = if args.json {
        let mut s = serde_json::to_string(&out).map_err(|e| e.to_string())?;
        s.push('\n');
        s
    } else {
        model_text(&out)
    };
    crate::print_stdout(&text)?;
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_configuration_is_clear_of_singularities_for_every_builtin_robot() {
        for (name, _) in heavylift_model::BUILTIN_ROBOTS {
            let model = heavylift_model::builtin(name).unwrap();
            let q = default_configuration(&model);
            assert!(model.within_limits(&q), "{name}");
            let out = model_json(&model, &q, None, None, &model.gravity).unwrap();
            let m = out["singularity_measure"].as_f64().unwrap();
            assert!(
                m > 2.0 * model.singularity_threshold,
                "{name}: measure {m} at the default configuration"
            );
            assert!(out.get("cartesian_inertia").is_some(), "{name}");
        }
    }
}
