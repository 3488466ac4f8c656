//! The AdeptOne link model reproduces the effective inertias of Table 17 (payload 2).

mod common;

use common::Rng;
use heavylift_model::{builtin, crba, Data};

#[test]
fn adept_effective_inertias_match_table_17() {
    let model = builtin("adept-one").unwrap();
    let mut data = Data::new(&model);
    let mut rng = Rng(5);
    for _ in 0..100 {
        let q = rng.config(&model);
        crba(&model, &mut data, &q).unwrap();
        let e = &data.effective_inertia;
        let expect1 = 6.23 + 1.69 * q[1].cos();
        assert!(
            (e[0] - expect1).abs() < 1e-9,
            "I_eff1 {} vs {expect1}",
            e[0]
        );
        assert!((e[1] - 1.48).abs() < 1e-9, "I_eff2 {}", e[1]);
        // joint 3 (prismatic) and the screw pitch of joint 4 add pitch² m to I_eff4
        assert!((e[2] - 3.85).abs() < 1e-9, "I_eff3 {}", e[2]);
        let pitch = match model.joints[3].kind {
            heavylift_model::JointKind::Screw { pitch } => pitch,
            _ => 0.0,
        };
        let expect4 = 0.161 + pitch * pitch * 3.85;
        assert!(
            (e[3] - expect4).abs() < 1e-9,
            "I_eff4 {} vs {expect4}",
            e[3]
        );
        assert!((e[3] - 0.161).abs() < 1e-4);
    }
}

#[test]
fn singularities_are_detected() {
    use heavylift_model::{jacobians, singularity_measure};
    let light = builtin("heavy-lift-light").unwrap();
    let mut d = Data::new(&light);
    let mut q = [0.0, -1.2, 1.1, 0.8, 0.5, 0.3];
    jacobians(&light, &mut d, &q).unwrap();
    let away = singularity_measure(&light, &mut d);
    assert!(
        away > light.singularity_threshold,
        "measure {away} at q5 = 0.5"
    );
    for q5 in [0.0, std::f64::consts::PI] {
        q[4] = q5;
        jacobians(&light, &mut d, &q).unwrap();
        let at = singularity_measure(&light, &mut d);
        assert!(at < 1e-9, "joint 5 at {q5}: measure {at}");
    }
    q[4] = 0.01;
    jacobians(&light, &mut d, &q).unwrap();
    assert!(singularity_measure(&light, &mut d) < light.singularity_threshold);

    let adept = builtin("adept-one").unwrap();
    let mut d = Data::new(&adept);
    jacobians(&adept, &mut d, &[0.3, 1.2, 0.1, 0.0]).unwrap();
    assert!(singularity_measure(&adept, &mut d) > adept.singularity_threshold);
    jacobians(&adept, &mut d, &[0.3, 0.0, 0.1, 0.0]).unwrap();
    assert!(singularity_measure(&adept, &mut d) < 1e-12);
}
