//! Robot description files (TOML): schema, parsing, validation and the built-in robots.
//!
//! The built-in descriptions live in the repository's `robots/` folder and are embedded in
//! the binary; [`load`] accepts a built-in name or a path to a file of the same schema.
//! A malformed file gives a [`RobotError`] naming the file, the field and the problem.
//!
//! Schema (every length in m, angle in rad, mass in kg, inertia in kg·m²):
//!
//! ```toml
//! name = "my-robot"
//! description = "free text, sources"
//! characteristic_length = 1.0      # m, scales translational rows of the singularity measure
//! singularity_threshold = 0.05     # below this measure Cartesian commands are refused
//! gravity = [0.0, 0.0, -9.81]      # default apparent gravity, base frame, m/s²
//! task_axes = ["vx", "vy", "vz", "wx", "wy", "wz"]   # one per joint
//!
//! [[joint]]
//! name = "j1"
//! type = "revolute"                # revolute | prismatic | screw (with `pitch`, m/rad)
//! a = 0.1; alpha = 1.5707963267948966; d = 0.0; theta = 0.0   # standard DH row
//! lower = -3.14; upper = 3.14      # position limits, rad or m
//! velocity_limit = 1.0             # rad/s or m/s
//! effort_limit = 1000.0            # N·m or N
//! actuator_rating = 150000.0       # optional: rating of the actuator of this index, N (a
//!                                  # linear actuator) or N·m (a direct drive; default
//!                                  # effort_limit)
//! [joint.link]                     # link mass properties in this joint's DH frame
//! mass = 10.0
//! com = [0.0, 0.0, 0.0]
//! inertia = { xx = 1.0, yy = 1.0, zz = 1.0, xy = 0.0, yz = 0.0, xz = 0.0 }  # about the COM
//!
//! [payload]                        # same fields as a link, in the last link's frame
//! [endpoint]                       # payload contact sensor: translation (m), rpy (rad)
//! [handle]                         # user force handle
//! [payload_frame]                  # payload frame (reporting)
//! ```

use std::path::Path;

use nalgebra::{Matrix3, Rotation3, SymmetricEigen, Translation3, Vector3};
use serde::{Deserialize, Serialize};

use crate::model::{AttachedFrame, DhRow, Inertia, Joint, JointKind, Model};
use crate::Pose;

/// The built-in robot descriptions: (name, TOML text).
pub const BUILTIN_ROBOTS: &[(&str, &str)] = &[
    (
        "heavy-lift-light",
        include_str!("../../../robots/heavy-lift-light.toml"),
    ),
    (
        "heavy-lift-heavy",
        include_str!("../../../robots/heavy-lift-heavy.toml"),
    ),
    ("adept-one", include_str!("../../../robots/adept-one.toml")),
];

/// A problem with a robot description.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: {field}: {problem}")]
pub struct RobotError {
    /// The file (path or built-in name).
    pub file: String,
    /// The dotted field path (`joint[2].link.mass`), or `(file)` for syntax errors.
    pub field: String,
    /// What is wrong.
    pub problem: String,
}

/// The inertia tensor entries of a file (about the centre of mass), kg·m².
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InertiaFile {
    /// `I_xx`, kg·m².
    pub xx: f64,
    /// `I_yy`, kg·m².
    pub yy: f64,
    /// `I_zz`, kg·m².
    pub zz: f64,
    /// `I_xy` (tensor element), kg·m².
    #[serde(default)]
    pub xy: f64,
    /// `I_yz` (tensor element), kg·m².
    #[serde(default)]
    pub yz: f64,
    /// `I_xz` (tensor element), kg·m².
    #[serde(default)]
    pub xz: f64,
}

/// Mass properties of a body in a file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyFile {
    /// Mass, kg, ≥ 0.
    pub mass: f64,
    /// Centre of mass in the body frame, m.
    pub com: [f64; 3],
    /// Inertia about the centre of mass, body-frame axes.
    pub inertia: InertiaFile,
}

/// A frame fixed to the last link, in the last link's DH frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameFile {
    /// Origin, m.
    #[serde(default)]
    pub translation: [f64; 3],
    /// Orientation as roll-pitch-yaw (rotations about fixed x, y, z), rad.
    #[serde(default)]
    pub rpy: [f64; 3],
}

/// One joint of a file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointFile {
    /// Joint name.
    pub name: String,
    /// `revolute`, `prismatic` or `screw`.
    #[serde(rename = "type")]
    pub kind: String,
    /// Screw pitch, m/rad (screw joints only).
    #[serde(default)]
    pub pitch: Option<f64>,
    /// DH `a`, m.
    pub a: f64,
    /// DH `α`, rad.
    pub alpha: f64,
    /// DH `d`, m.
    pub d: f64,
    /// DH `θ` offset, rad.
    pub theta: f64,
    /// Lower limit, rad or m.
    pub lower: f64,
    /// Upper limit, rad or m.
    pub upper: f64,
    /// Velocity limit, rad/s or m/s (> 0).
    pub velocity_limit: f64,
    /// Effort limit, N·m or N (> 0).
    pub effort_limit: f64,
    /// Rating of the actuator with this joint's index (> 0): N for a linear actuator (the
    /// heavy-lift actuators 0-2), N·m motor torque for a direct drive. Optional; a direct
    /// drive defaults to `effort_limit`. Commands are clamped to it by the controller and
    /// the plant.
    #[serde(default)]
    pub actuator_rating: Option<f64>,
    /// Link mass properties in this joint's DH frame.
    pub link: BodyFile,
}

/// A whole robot file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotFile {
    /// Robot name.
    pub name: String,
    /// Description and sources.
    #[serde(default)]
    pub description: String,
    /// Characteristic length of the singularity measure, m (> 0).
    pub characteristic_length: f64,
    /// Singularity threshold (≥ 0).
    pub singularity_threshold: f64,
    /// Default apparent gravity, base frame, m/s².
    pub gravity: [f64; 3],
    /// Task axes, one per joint, from `vx vy vz wx wy wz`.
    pub task_axes: Vec<String>,
    /// Joints, base to tip.
    pub joint: Vec<JointFile>,
    /// Payload in the last link frame.
    pub payload: BodyFile,
    /// Payload contact sensor (the endpoint).
    pub endpoint: FrameFile,
    /// User force handle.
    pub handle: FrameFile,
    /// Payload frame.
    pub payload_frame: FrameFile,
}

/// Parse and validate a robot description from TOML text; `file` names it in errors.
pub fn parse(text: &str, file: &str) -> Result<Model, RobotError> {
    let raw: RobotFile = toml::from_str(text).map_err(|e| RobotError {
        file: file.to_string(),
        field: "(file)".to_string(),
        problem: e.to_string().trim().replace('\n', " "),
    })?;
    from_file(&raw, file)
}

/// Load a robot by built-in name or by path to a TOML file.
pub fn load(name_or_path: &str) -> Result<Model, RobotError> {
    if let Some((_, text)) = BUILTIN_ROBOTS.iter().find(|(n, _)| *n == name_or_path) {
        return parse(text, name_or_path);
    }
    let path = Path::new(name_or_path);
    if path.exists() {
        let text = std::fs::read_to_string(path).map_err(|e| RobotError {
            file: name_or_path.to_string(),
            field: "(file)".to_string(),
            problem: format!("cannot read: {e}"),
        })?;
        return parse(&text, name_or_path);
    }
    let names: Vec<&str> = BUILTIN_ROBOTS.iter().map(|(n, _)| *n).collect();
    Err(RobotError {
        file: name_or_path.to_string(),
        field: "(robot)".to_string(),
        problem: format!(
            "not a built-in robot ({}) nor an existing file",
            names.join(", ")
        ),
    })
}

/// A built-in robot by name (`heavy-lift-light`, `heavy-lift-heavy`, `adept-one`).
pub fn builtin(name: &str) -> Result<Model, RobotError> {
    match BUILTIN_ROBOTS.iter().find(|(n, _)| *n == name) {
        Some((_, text)) => parse(text, name),
        None => Err(RobotError {
            file: name.to_string(),
            field: "(robot)".to_string(),
            problem: "not a built-in robot".to_string(),
        }),
    }
}

/// Pose from translation and roll-pitch-yaw.
pub fn pose_from_xyz_rpy(t: [f64; 3], rpy: [f64; 3]) -> Pose {
    Pose::from_parts(
        Translation3::new(t[0], t[1], t[2]),
        Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

fn body(b: &BodyFile, file: &str, field: &str) -> Result<Inertia, RobotError> {
    let err = |f: &str, p: String| RobotError {
        file: file.to_string(),
        field: format!("{field}.{f}"),
        problem: p,
    };
    if !b.mass.is_finite() || b.mass < 0.0 {
        return Err(err(
            "mass",
            format!("must be finite and ≥ 0, got {}", b.mass),
        ));
    }
    if b.com.iter().any(|v| !v.is_finite()) {
        return Err(err("com", "must be finite".into()));
    }
    let i = &b.inertia;
    let m = Matrix3::new(i.xx, i.xy, i.xz, i.xy, i.yy, i.yz, i.xz, i.yz, i.zz);
    if m.iter().any(|v| !v.is_finite()) {
        return Err(err("inertia", "must be finite".into()));
    }
    let eig = SymmetricEigen::new(m).eigenvalues;
    let all_zero = m.iter().all(|v| *v == 0.0);
    if !all_zero {
        let tol = 1e-12 * eig.amax().max(1.0);
        if eig.iter().any(|&e| e <= 0.0) {
            return Err(err(
                "inertia",
                format!(
                    "not positive definite (principal moments {:.4}, {:.4}, {:.4} kg·m²)",
                    eig[0], eig[1], eig[2]
                ),
            ));
        }
        let (a, bb, c) = (eig[0], eig[1], eig[2]);
        if a + bb < c - tol || a + c < bb - tol || bb + c < a - tol {
            return Err(err(
                "inertia",
                format!("principal moments {a:.4}, {bb:.4}, {c:.4} violate the triangle inequality (not a physical body)"),
            ));
        }
    } else if b.mass > 0.0 {
        // A point mass is allowed.
    }
    Ok(Inertia {
        mass: b.mass,
        com: Vector3::from(b.com),
        inertia_com: m,
    })
}

fn frame(f: &FrameFile, file: &str, field: &str) -> Result<AttachedFrame, RobotError> {
    if f.translation
        .iter()
        .chain(f.rpy.iter())
        .any(|v| !v.is_finite())
    {
        return Err(RobotError {
            file: file.into(),
            field: field.into(),
            problem: "translation and rpy must be finite".into(),
        });
    }
    Ok(AttachedFrame {
        pose_in_last_link: pose_from_xyz_rpy(f.translation, f.rpy),
    })
}

/// Validate a parsed file and build the [`Model`].
pub fn from_file(raw: &RobotFile, file: &str) -> Result<Model, RobotError> {
    let err = |field: String, problem: String| RobotError {
        file: file.to_string(),
        field,
        problem,
    };
    if raw.joint.is_empty() {
        return Err(err("joint".into(), "at least one joint is required".into()));
    }
    if raw.joint.len() > 16 {
        return Err(err(
            "joint".into(),
            format!("at most 16 joints, got {}", raw.joint.len()),
        ));
    }
    let mut joints = Vec::with_capacity(raw.joint.len());
    for (k, j) in raw.joint.iter().enumerate() {
        let f = |s: &str| format!("joint[{k}].{s}");
        let kind = match (j.kind.as_str(), j.pitch) {
            ("revolute", None) => JointKind::Revolute,
            ("prismatic", None) => JointKind::Prismatic,
            ("screw", Some(p)) if p.is_finite() => JointKind::Screw { pitch: p },
            ("screw", _) => {
                return Err(err(
                    f("pitch"),
                    "a screw joint needs a finite `pitch` (m/rad)".into(),
                ))
            }
            ("revolute" | "prismatic", Some(_)) => {
                return Err(err(f("pitch"), "only a screw joint has a pitch".into()))
            }
            (other, _) => {
                return Err(err(
                    f("type"),
                    format!("unknown joint type `{other}` (expected revolute, prismatic or screw)"),
                ))
            }
        };
        for (name, v) in [
            ("a", j.a),
            ("alpha", j.alpha),
            ("d", j.d),
            ("theta", j.theta),
        ] {
            if !v.is_finite() {
                return Err(err(f(name), "must be finite".into()));
            }
        }
        if !(j.lower.is_finite() && j.upper.is_finite()) || j.lower >= j.upper {
            return Err(err(
                f("lower"),
                format!("need finite lower < upper, got {} .. {}", j.lower, j.upper),
            ));
        }
        if !(j.velocity_limit.is_finite() && j.velocity_limit > 0.0) {
            return Err(err(f("velocity_limit"), "must be finite and > 0".into()));
        }
        if !(j.effort_limit.is_finite() && j.effort_limit > 0.0) {
            return Err(err(f("effort_limit"), "must be finite and > 0".into()));
        }
        if let Some(r) = j.actuator_rating {
            if !(r.is_finite() && r > 0.0) {
                return Err(err(f("actuator_rating"), "must be finite and > 0".into()));
            }
        }
        if joints.iter().any(|o: &Joint| o.name == j.name) {
            return Err(err(f("name"), format!("duplicate joint name `{}`", j.name)));
        }
        joints.push(Joint {
            name: j.name.clone(),
            kind,
            dh: DhRow {
                a: j.a,
                alpha: j.alpha,
                d: j.d,
                theta: j.theta,
            },
            lower: j.lower,
            upper: j.upper,
            velocity_limit: j.velocity_limit,
            effort_limit: j.effort_limit,
            actuator_rating: j.actuator_rating,
            link: body(&j.link, file, &f("link"))?,
        });
    }
    let n = joints.len();
    let mut task_axes = [false; 6];
    if raw.task_axes.len() != n {
        return Err(err(
            "task_axes".into(),
            format!(
                "wrong length: {} axes for {} joints",
                raw.task_axes.len(),
                n
            ),
        ));
    }
    for a in &raw.task_axes {
        let idx = match a.as_str() {
            "vx" => 0,
            "vy" => 1,
            "vz" => 2,
            "wx" => 3,
            "wy" => 4,
            "wz" => 5,
            other => {
                return Err(err(
                    "task_axes".into(),
                    format!("unknown axis `{other}` (vx vy vz wx wy wz)"),
                ))
            }
        };
        if task_axes[idx] {
            return Err(err("task_axes".into(), format!("axis `{a}` repeated")));
        }
        task_axes[idx] = true;
    }
    if !(raw.characteristic_length.is_finite() && raw.characteristic_length > 0.0) {
        return Err(err(
            "characteristic_length".into(),
            "must be finite and > 0".into(),
        ));
    }
    if !(raw.singularity_threshold.is_finite() && raw.singularity_threshold >= 0.0) {
        return Err(err(
            "singularity_threshold".into(),
            "must be finite and ≥ 0".into(),
        ));
    }
    if raw.gravity.iter().any(|v| !v.is_finite()) {
        return Err(err("gravity".into(), "must be finite".into()));
    }
    let mut model = Model {
        name: raw.name.clone(),
        description: raw.description.clone(),
        joints,
        payload: body(&raw.payload, file, "payload")?,
        endpoint: frame(&raw.endpoint, file, "endpoint")?,
        handle: frame(&raw.handle, file, "handle")?,
        payload_frame: frame(&raw.payload_frame, file, "payload_frame")?,
        base: Pose::identity(),
        task_axes,
        characteristic_length: raw.characteristic_length,
        singularity_threshold: raw.singularity_threshold,
        gravity: Vector3::from(raw.gravity),
        bodies: Vec::new(),
        task_rows: Vec::new(),
        alpha_sin_cos: Vec::new(),
    };
    model.rebuild();
    Ok(model)
}
