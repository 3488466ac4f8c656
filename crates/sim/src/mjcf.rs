//! MJCF export: the arm, its payload and a scene as a MuJoCo model, so MuJoCo can run what the
//! plant runs (`heavylift model R --mjcf [--scene NAME]`, checked and timed by
//! `tools/mujoco_compare.py`).
//!
//! # The kinematic tree
//! As in [`heavylift_model::urdf`]: body `link{i}` is DH frame `i−1` after the joint motion
//! `Rz(θ)·Tz(d)`; its hinge (or slide) is about its local `z` at its origin, so MuJoCo's `qpos`
//! is heavylift's `q`; the fixed part `Tx(a)·Rx(α)` of each DH row goes into the next body's
//! placement and into the link's inertial (`fullinertia` about the centre of mass, rotated into
//! the body's axes). The AdeptOne's screw joint 4 is exported as a hinge (MJCF has no screw
//! joint; its pitch is in a comment).
//!
//! # The payload and the gripper
//! Rigid gripper: the payload is a body welded to link 6 (no joint), with the model's payload
//! inertia. Compliant gripper (slot-compliant scene): the payload body sits at the grip frame
//! with three slide and three hinge joints whose `stiffness` and `damping` are Table 15's (the
//! plant's six-axis spring-damper, small-angle: MuJoCo's hinge chain is exact only for small
//! rotations, which is what the gripper sees). The payload's contact geometry (the lugs and the
//! body cylinder of [`crate::scenes::LightPayloadParams`]) is posed where the plant's contact
//! model puts it.
//!
//! # Scenes
//! `arm` (no environment), `flat-wing` (the wing underside 20 µm into the lug tops at
//! [`crate::bench_scenes::SLOT_Q0`]) and `slotted-wing` (the slot of [`crate::bench_scenes::slot_geometry`], as three
//! boxes: the block minus the slot; the 3.18 mm rear chamfer is not modelled). Only
//! payload–environment pairs collide (`contype`/`conaffinity`), as in the plant.
//!
//! # What MuJoCo is given for one simulated second
//! `timestep` = the plant's step, semi-implicit Euler (`integrator="Euler"`, as the plant),
//! `gravcomp="1"` on every body plus `position` actuators with the bench PD's gains (`kp`,
//! `kv`) on every joint: the PD + gravity law of [`crate::bench_scenes`] evaluated every
//! physics step instead of held at 1 kHz. Joint friction is `frictionloss`: constant dry
//! friction per joint at the level of the plant's friction laws at the start state (Tables
//! 23-24 are load- and torque-dependent per actuator; MuJoCo's is constant per joint). Contact
//! is MuJoCo's soft constraint with μ = 0.26, not the plant's penalty springs. The start state
//! is keyframe `start`; `<custom>` carries the scene, the reference and the step.

use std::fmt::Write;

use heavylift_model::friction::FrictionInput;
use heavylift_model::{Inertia, JointKind, Model, Pose};
use nalgebra::{Isometry3, Matrix3, UnitQuaternion, Vector3};

use crate::bench_scenes::{
    payload_in_endpoint, slot_geometry, Scene, SimulatedSecond, FREE_ARM_AMPLITUDE_RAD,
    FREE_ARM_FREQUENCY_HZ,
};
use crate::payload::PrimitiveShape;
use crate::scenes::LightPayloadParams;
use crate::{Gripper, PlantParams};

/// The environments [`to_mjcf`] can add.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MjcfScene {
    /// The arm and payload alone.
    Arm,
    /// The flat wing underside just touching the lug tops.
    FlatWing,
    /// The slotted wing with the lugs in the slot (the slot bench scenes).
    SlottedWing,
}

impl MjcfScene {
    /// The scene of a CLI name: `arm`, `flat-wing`, `slotted-wing`.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "arm" => Some(Self::Arm),
            "flat-wing" => Some(Self::FlatWing),
            "slotted-wing" => Some(Self::SlottedWing),
            _ => None,
        }
    }
}

fn v3(v: &Vector3<f64>) -> String {
    format!("{:.12e} {:.12e} {:.12e}", v[0], v[1], v[2])
}

fn quat(r: &Matrix3<f64>) -> String {
    let q = UnitQuaternion::from_matrix(r);
    format!("{:.15e} {:.15e} {:.15e} {:.15e}", q.w, q.i, q.j, q.k)
}

fn pos_quat(p: &Pose) -> String {
    format!(
        "pos=\"{}\" quat=\"{}\"",
        v3(&p.translation.vector),
        quat(p.rotation.matrix())
    )
}

fn iso_pose(p: &Isometry3<f64>) -> Pose {
    Pose::from_parts(p.translation, p.rotation.to_rotation_matrix())
}

fn inertial(out: &mut String, indent: &str, body: &Inertia, frame: &Pose) {
    if body.mass <= 0.0 {
        return;
    }
    // MJCF takes either `quat` or `fullinertia`: the tensor about the centre of mass in the
    // body's own axes, `R·I·Rᵀ`.
    let pos = frame * nalgebra::Point3::from(body.com);
    let r = frame.rotation.matrix();
    let i = r * body.inertia_com * r.transpose();
    let _ = writeln!(
        out,
        "{indent}<inertial pos=\"{}\" mass=\"{:.12e}\" fullinertia=\"{:.12e} {:.12e} {:.12e} {:.12e} {:.12e} {:.12e}\"/>",
        v3(&pos.coords),
        body.mass,
        i[(0, 0)],
        i[(1, 1)],
        i[(2, 2)],
        i[(0, 1)],
        i[(0, 2)],
        i[(1, 2)]
    );
}

/// The bench scene an MJCF scene runs (for the start state, gains and friction levels).
fn bench_scene(scene: MjcfScene, gripper: &Gripper) -> Scene {
    match (scene, gripper) {
        (MjcfScene::Arm, _) => Scene::FreeArm,
        (_, Gripper::Compliant(_)) => Scene::SlotCompliant,
        _ => Scene::SlotRigid,
    }
}

/// The MJCF text of heavy-lift-light (or any 6-joint heavy-lift model) in `scene`, with the
/// rigid or compliant `gripper`, at the plant's step `params.physics_dt_s`. Errors name what
/// could not be built. Not real-time.
pub fn to_mjcf(
    model: &Model,
    params: &PlantParams,
    scene: MjcfScene,
    gripper: &Gripper,
) -> Result<String, String> {
    let n = model.dof();
    if n != 6 || !model.name.starts_with("heavy-lift") {
        return Err(format!(
            "MJCF export supports the 6-joint heavy-lift models, not `{}`",
            model.name
        ));
    }
    let params = PlantParams {
        gripper: *gripper,
        ..params.clone()
    };
    // The bench scene gives the start state, the PD gains and the friction levels.
    let bench = bench_scene(scene, gripper);
    let mut sim = SimulatedSecond::with_params(bench, params.clone())?;
    let q_start: Vec<f64> = sim.plant.q().to_vec();
    let friction = joint_friction_levels(&mut sim);
    let (kp, kd) = (sim.pd.kp, sim.pd.kd);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "<!-- generated by heavylift: robot `{}`, scene `{}` (bench scene `{}`), gripper {} -->",
        model.name,
        match scene {
            MjcfScene::Arm => "arm",
            MjcfScene::FlatWing => "flat-wing",
            MjcfScene::SlottedWing => "slotted-wing",
        },
        bench.name(),
        if matches!(gripper, Gripper::Rigid) {
            "rigid"
        } else {
            "compliant"
        }
    );
    let _ = writeln!(out, "<mujoco model=\"{}\">", model.name);
    let _ = writeln!(out, "  <compiler angle=\"radian\" autolimits=\"true\"/>");
    let g = model.gravity;
    let _ = writeln!(
        out,
        "  <option timestep=\"{:e}\" integrator=\"Euler\" gravity=\"{}\"/>",
        params.physics_dt_s,
        v3(&g)
    );
    let _ = writeln!(out, "  <worldbody>");
    let mut prev_fixed = model.base;
    let mut indent = String::from("    ");
    for (i, j) in model.joints.iter().enumerate() {
        let fixed_here = heavylift_model::dh_transform(0.0, 0.0, j.dh.a, j.dh.alpha);
        let origin = prev_fixed * heavylift_model::dh_transform(j.dh.theta, j.dh.d, 0.0, 0.0);
        let _ = writeln!(
            out,
            "{indent}<body name=\"link{}\" {} gravcomp=\"1\">",
            i + 1,
            pos_quat(&origin)
        );
        indent.push_str("  ");
        let (kind, note) = match j.kind {
            JointKind::Revolute => ("hinge", String::new()),
            JointKind::Prismatic => ("slide", String::new()),
            JointKind::Screw { pitch } => (
                "hinge",
                format!("<!-- screw joint: also translates {pitch} m/rad -->"),
            ),
        };
        let _ = writeln!(
            out,
            "{indent}<joint name=\"{}\" type=\"{kind}\" axis=\"0 0 1\" range=\"{:.12e} {:.12e}\" frictionloss=\"{:.6e}\"/>{note}",
            j.name, j.lower, j.upper, friction[i]
        );
        inertial(&mut out, &indent, &j.link, &fixed_here);
        prev_fixed = fixed_here;
    }
    // The payload on link 6 (DH frame 6 is `prev_fixed` in link 6's body frame).
    let contact_in_link6 = model.endpoint.pose_in_last_link * iso_pose(&payload_in_endpoint(model));
    let (payload_frame, geometry_in_payload) = match gripper {
        Gripper::Rigid => (prev_fixed, contact_in_link6),
        Gripper::Compliant(_) => {
            let grip = model.payload_frame.pose_in_last_link;
            (prev_fixed * grip, grip.inverse() * contact_in_link6)
        }
    };
    let _ = writeln!(
        out,
        "{indent}<body name=\"payload\" {} gravcomp=\"1\">",
        pos_quat(&payload_frame)
    );
    let body_indent = format!("{indent}  ");
    if let Gripper::Compliant(gp) = gripper {
        for (k, axis) in ["1 0 0", "0 1 0", "0 0 1"].iter().enumerate() {
            let _ = writeln!(
                out,
                "{body_indent}<joint name=\"grip_t{k}\" type=\"slide\" axis=\"{axis}\" stiffness=\"{:e}\" damping=\"{:e}\"/>",
                gp.stiffness_n_per_m[k], gp.damping_n_s_per_m[k]
            );
        }
        for (k, axis) in ["1 0 0", "0 1 0", "0 0 1"].iter().enumerate() {
            let _ = writeln!(
                out,
                "{body_indent}<joint name=\"grip_r{k}\" type=\"hinge\" axis=\"{axis}\" stiffness=\"{:e}\" damping=\"{:e}\"/>",
                gp.rotational_stiffness_nm_per_rad[k], gp.rotational_damping_nm_s_per_rad[k]
            );
        }
    }
    let payload_inertia_frame = match gripper {
        Gripper::Rigid => Pose::identity(),
        Gripper::Compliant(_) => model.payload_frame.pose_in_last_link.inverse(),
    };
    inertial(
        &mut out,
        &body_indent,
        &model.payload,
        &payload_inertia_frame,
    );
    if scene != MjcfScene::Arm {
        let lugs = LightPayloadParams::default()
            .build()
            .map_err(|e| e.to_string())?;
        for p in lugs.primitives() {
            let pose = geometry_in_payload * iso_pose(&p.pose);
            let (kind, size) = match &p.shape {
                PrimitiveShape::Box { half_extents, .. } => ("box", v3(half_extents)),
                PrimitiveShape::Cylinder {
                    half_height,
                    radius,
                    ..
                } => {
                    // MuJoCo's cylinder is along local z; ours along local y.
                    let to_z = Pose::from_parts(
                        nalgebra::Translation3::identity(),
                        nalgebra::Rotation3::from_axis_angle(
                            &Vector3::x_axis(),
                            -std::f64::consts::FRAC_PI_2,
                        ),
                    );
                    let pose_z = pose * to_z;
                    let _ = writeln!(
                        out,
                        "{body_indent}<geom name=\"{}\" type=\"cylinder\" size=\"{radius:e} {half_height:e}\" {} contype=\"1\" conaffinity=\"0\" friction=\"0.26 0.005 0.0001\" mass=\"0\"/>",
                        p.label,
                        pos_quat(&pose_z)
                    );
                    continue;
                }
                PrimitiveShape::Sphere { radius } => ("sphere", format!("{radius:e}")),
            };
            let _ = writeln!(
                out,
                "{body_indent}<geom name=\"{}\" type=\"{kind}\" size=\"{size}\" {} contype=\"1\" conaffinity=\"0\" friction=\"0.26 0.005 0.0001\" mass=\"0\"/>",
                p.label,
                pos_quat(&pose)
            );
        }
    }
    let _ = writeln!(out, "{indent}</body>");
    for _ in 0..n {
        indent.truncate(indent.len() - 2);
        let _ = writeln!(out, "{indent}</body>");
    }
    // The environment, fixed in the world.
    if scene != MjcfScene::Arm {
        let (wing, _, mating) = slot_geometry(model, &params)?;
        let m = iso_pose(&mating);
        let slot = if scene == MjcfScene::SlottedWing {
            wing.slot_width_m
        } else {
            0.0
        };
        let depth = wing.slot_depth_m;
        let (hc, ht, hl) = (
            0.5 * wing.chord_m,
            0.5 * wing.thickness_m,
            0.5 * wing.length_m,
        );
        let _ = writeln!(out, "    <body name=\"wing\" {}>", pos_quat(&m));
        let mut boxes: Vec<(&str, Vector3<f64>, Vector3<f64>)> = Vec::new();
        if slot > 0.0 {
            // The block minus the slot: two side blocks and the slot ceiling (mating frame:
            // underside at y = 0, material y ≥ 0, slot along z centred on x = 0).
            let side = 0.5 * (hc - 0.5 * slot);
            let xc = 0.5 * slot + side;
            boxes.push((
                "wing-left",
                Vector3::new(-xc, ht, 0.0),
                Vector3::new(side, ht, hl),
            ));
            boxes.push((
                "wing-right",
                Vector3::new(xc, ht, 0.0),
                Vector3::new(side, ht, hl),
            ));
            let hceil = 0.5 * (wing.thickness_m - depth);
            boxes.push((
                "wing-slot-ceiling",
                Vector3::new(0.0, depth + hceil, 0.0),
                Vector3::new(0.5 * slot, hceil, hl),
            ));
        } else {
            // The flat underside at the lug tops (where the slot ceiling is in the slot scene).
            let y0 = wing.slot_depth_m;
            boxes.push((
                "wing",
                Vector3::new(0.0, y0 + ht, 0.0),
                Vector3::new(hc, ht, hl),
            ));
        }
        for (name, c, h) in boxes {
            let _ = writeln!(
                out,
                "      <geom name=\"{name}\" type=\"box\" pos=\"{}\" size=\"{}\" contype=\"0\" conaffinity=\"1\" friction=\"0.26 0.005 0.0001\"/>",
                v3(&c),
                v3(&h)
            );
        }
        let _ = writeln!(out, "    </body>");
    }
    let _ = writeln!(out, "  </worldbody>");
    let _ = writeln!(out, "  <actuator>");
    for (i, j) in model.joints.iter().enumerate() {
        let _ = writeln!(
            out,
            "    <position name=\"pd_{}\" joint=\"{}\" kp=\"{:.9e}\" kv=\"{:.9e}\"/>",
            j.name, j.name, kp[i], kd[i]
        );
    }
    let _ = writeln!(out, "  </actuator>");
    // Start state: the arm joints, then (compliant) the gripper's six at zero deflection.
    let mut qpos: Vec<String> = q_start.iter().map(|v| format!("{v:.15e}")).collect();
    if matches!(gripper, Gripper::Compliant(_)) {
        qpos.extend(vec!["0".to_string(); 6]);
    }
    let ctrl: Vec<String> = (0..n)
        .map(|j| format!("{:.15e}", sim.pd.reference(0.0, j)))
        .collect();
    let _ = writeln!(out, "  <keyframe>");
    let _ = writeln!(
        out,
        "    <key name=\"start\" qpos=\"{}\" ctrl=\"{}\"/>",
        qpos.join(" "),
        ctrl.join(" ")
    );
    let _ = writeln!(out, "  </keyframe>");
    let sinusoid = bench == Scene::FreeArm;
    let _ = writeln!(out, "  <custom>");
    let _ = writeln!(
        out,
        "    <text name=\"bench_scene\" data=\"{}\"/>",
        bench.name()
    );
    let _ = writeln!(
        out,
        "    <numeric name=\"reference_sinusoid\" data=\"{} {FREE_ARM_AMPLITUDE_RAD:e} {FREE_ARM_FREQUENCY_HZ:e}\"/>",
        u8::from(sinusoid)
    );
    // The reference's centre: the sinusoid's (the start pose), or the constant pressing target.
    let q0: Vec<String> = if sinusoid {
        q_start.iter().map(|v| format!("{v:.15e}")).collect()
    } else {
        ctrl.clone()
    };
    let _ = writeln!(
        out,
        "    <numeric name=\"reference_q0\" data=\"{}\"/>",
        q0.join(" ")
    );
    let _ = writeln!(out, "  </custom>");
    let _ = writeln!(out, "</mujoco>");
    Ok(out)
}

/// Dry-friction level of each joint at the scene's state: each actuator's friction law at rest
/// under the hold torques, mapped to the joints through the transmission (`Σ_k |G_kj|·F_k`).
fn joint_friction_levels(sim: &mut SimulatedSecond) -> Vec<f64> {
    let n = sim.plant.model().dof();
    let hold = sim.plant.hold_torques();
    let q2 = sim.plant.q().get(1).copied().unwrap_or(0.0);
    let shaft = sim.plant.params().actuation.shaft_rad_per_m();
    let heavy = matches!(
        sim.plant.params().actuation,
        crate::ActuationParams::HeavyLift { .. }
    );
    let friction = sim.plant.params().friction.clone();
    let g = sim.plant.transmission_rows().clone();
    let mut out = vec![0.0; n];
    if !friction.enabled {
        return out;
    }
    for k in 0..n {
        let input = FrictionInput {
            velocity: 0.0,
            motor_torque: hold[k],
            load_force: if heavy && k < 3 { shaft * hold[k] } else { 0.0 },
            q2,
        };
        let level = friction.laws[k].magnitude(&input) * friction.scale[k];
        for (j, o) in out.iter_mut().enumerate() {
            *o += g[(k, j)].abs() * level;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each scene exports, names every joint and actuator once, and the compliant gripper adds
    /// its six joints; a non-heavy-lift model is refused.
    #[test]
    fn scenes_export() {
        let model = heavylift_model::builtin("heavy-lift-light").unwrap();
        let params = PlantParams::for_model(&model);
        for (scene, gripper) in [
            (MjcfScene::Arm, Gripper::Rigid),
            (MjcfScene::FlatWing, Gripper::Rigid),
            (MjcfScene::SlottedWing, Gripper::Rigid),
            (MjcfScene::SlottedWing, Gripper::compliant()),
        ] {
            let xml = to_mjcf(&model, &params, scene, &gripper).unwrap();
            for j in &model.joints {
                assert_eq!(xml.matches(&format!("joint=\"{}\"", j.name)).count(), 1);
            }
            let grip_joints = xml.matches("name=\"grip_").count();
            assert_eq!(grip_joints, if gripper == Gripper::Rigid { 0 } else { 6 });
            assert_eq!(
                xml.contains("wing-slot-ceiling"),
                scene == MjcfScene::SlottedWing
            );
            assert!(xml.contains("frictionloss"));
        }
        let adept = heavylift_model::builtin("adept-one").unwrap();
        let adept_params = PlantParams::for_model(&adept);
        assert!(to_mjcf(&adept, &adept_params, MjcfScene::Arm, &Gripper::Rigid).is_err());
    }
}
