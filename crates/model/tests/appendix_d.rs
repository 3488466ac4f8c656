//! Gravity torques of the heavy-lift manipulator against the thesis's closed form (Appendix D,
//! Z direction), joints 2-6. The closed form's link parameters are read from the same robot
//! file, so this checks the kinematic reading (DH signs, θ2 = q2 + π, d3 = q3) and RNEA, not
//! the (unrecoverable) signs of Table 21's centres of mass.

mod common;

use common::Rng;
use heavylift_model::{builtin, gravity_torques, Data, Model};
use nalgebra::Vector3;

/// Appendix D, "Gravity and ship motion compensation torque in the manipulator Z direction",
/// with the apparent gravity component `gz` (m/s², −9.81 for gravity alone).
fn appendix_d_z(model: &Model, q: &[f64], gz: f64) -> [f64; 6] {
    let b = model.joints.iter().map(|j| j.link).collect::<Vec<_>>();
    let (m2, m3, m4, m5, m6) = (b[1].mass, b[2].mass, b[3].mass, b[4].mass, b[5].mass);
    let mp = model.payload.mass;
    let h = model.payload.com[1];
    let (rx2, rz2) = (b[1].com[0], b[1].com[2]);
    let (rx3, ry3) = (b[2].com[0], b[2].com[1]);
    let (rx4, rz4) = (b[3].com[0], b[3].com[2]);
    let ry5 = b[4].com[1];
    let (rx6, ry6) = (b[5].com[0], b[5].com[1]);
    let a = |i: usize| model.joints[i - 1].dh.a;
    let d5 = model.joints[4].dh.d;
    let d3 = q[2];
    let (s2, c2) = q[1].sin_cos();
    let (s24, c24) = (q[1] + q[3]).sin_cos();
    let (s5, c5) = q[4].sin_cos();
    let (s6, c6) = q[5].sin_cos();
    let (a2, a3, a4, a6) = (a(2), a(3), a(4), a(6));
    let t6 =
        -((a6 + rx6) * (s24 * c5 * s6 - c24 * c6) + ry6 * (s24 * c5 * c6 + c24 * s6)) * m6 * gz
            - (a6 * (s24 * c5 * s6 - c24 * c6) + h * (s24 * c5 * c6 + c24 * s6)) * mp * gz;
    let t5 = -(((a6 + rx6) * c6 - ry6 * s6) * s24 * s5 * m6 * gz
        + (a6 * c6 - h * s6) * s24 * s5 * mp * gz);
    let t4 = ((a4 + rx4) * c24 - rz4 * s24) * m4 * gz
        + (a4 * c24 - (d5 + ry5) * s24) * m5 * gz
        + (a4 * c24 - d5 * s24) * (m6 + mp) * gz
        + ((a6 + rx6) * (c24 * c5 * c6 - s24 * s6) - ry6 * (c24 * c5 * s6 + s24 * c6)) * m6 * gz
        + (a6 * (c24 * c5 * c6 - s24 * s6) - h * (c24 * c5 * s6 + s24 * c6)) * mp * gz;
    let f3 = c2 * (m3 + m4 + m5 + m6 + mp) * gz;
    let t2 = ((a2 + rx2) * c2 - rz2 * s2) * m2 * gz
        + ((a2 + a3 + rx3) * c2 - (d3 + ry3) * s2) * m3 * gz
        + ((a2 + a3) * c2 - d3 * s2) * (m4 + m5 + m6 + mp) * gz
        + t4;
    [0.0, t2, f3, t4, t5, t6]
}

#[test]
fn gravity_torques_match_appendix_d_z_direction() {
    for name in ["heavy-lift-light", "heavy-lift-heavy"] {
        let model = builtin(name).unwrap();
        // Appendix D assumes the payload COM at (0, h, 0); the heavy payload also has an x
        // offset (Table 22), which the closed form omits: compare that robot with it removed.
        let mut payload = model.payload;
        payload.com[0] = 0.0;
        let model = model.with_payload(payload);
        let mut data = Data::new(&model);
        let mut rng = Rng(23);
        for _ in 0..100 {
            let q = rng.config(&model);
            gravity_torques(&model, &mut data, &q, &Vector3::new(0.0, 0.0, -9.81)).unwrap();
            let expect = appendix_d_z(&model, &q, -9.81);
            for j in 1..6 {
                let tol = 1e-9 * expect[j].abs().max(1.0);
                assert!(
                    (data.gravity_torque[j] - expect[j]).abs() < tol,
                    "{name} joint {}: RNEA {} vs App. D {} at q = {q:?}",
                    j + 1,
                    data.gravity_torque[j],
                    expect[j]
                );
            }
        }
    }
}

/// Appendix D's X and Y directions for the prismatic joint 3 (the terms whose OCR survived
/// intact): `F3x = −cos q1 sin q2 ΣM g_x`, `F3y = −sin q1 sin q2 ΣM g_y`. They pin down the
/// orientation of the base frame about Z, which the Z-direction formulas cannot see.
#[test]
fn joint3_gravity_force_matches_appendix_d_x_and_y_directions() {
    let model = builtin("heavy-lift-light").unwrap();
    let mut data = Data::new(&model);
    let m_distal: f64 =
        model.joints[2..].iter().map(|j| j.link.mass).sum::<f64>() + model.payload.mass;
    let mut rng = Rng(29);
    for _ in 0..50 {
        let q = rng.config(&model);
        let (s1, c1) = q[0].sin_cos();
        let s2 = q[1].sin();
        for (g, expect) in [
            (Vector3::new(3.0, 0.0, 0.0), -c1 * s2 * m_distal * 3.0),
            (Vector3::new(0.0, -2.0, 0.0), -s1 * s2 * m_distal * -2.0),
        ] {
            gravity_torques(&model, &mut data, &q, &g).unwrap();
            assert!(
                (data.gravity_torque[2] - expect).abs() < 1e-9 * expect.abs().max(1.0),
                "{} vs {expect}",
                data.gravity_torque[2]
            );
        }
    }
}
