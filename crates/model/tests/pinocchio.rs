//! Cross-check against an independent implementation: Pinocchio's values for the URDF that
//! heavylift exports (fixture written by `tools/pinocchio_reference.py`), at 1e-9.

use heavylift_model::{builtin, crba, gravity_torques, jacobians, rnea, Data, JointKind, Model};
use nalgebra::{DMatrix, Vector3};
use serde_json::Value;

const FIXTURE: &str = include_str!("fixtures/pinocchio_reference.json");

fn vec_of(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn mat_of(v: &Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = v.as_array().unwrap().iter().map(vec_of).collect();
    DMatrix::from_fn(rows.len(), rows[0].len(), |r, c| rows[r][c])
}

fn close(a: f64, b: f64, what: &str, robot: &str) {
    let tol = 1e-9 * b.abs().max(1.0);
    assert!(
        (a - b).abs() <= tol,
        "{robot} {what}: heavylift {a} vs pinocchio {b}"
    );
}

fn screwless(model: Model) -> Model {
    let mut m = model;
    for j in &mut m.joints {
        if let JointKind::Screw { .. } = j.kind {
            j.kind = JointKind::Revolute;
        }
    }
    m.rebuild();
    m
}

#[test]
fn matches_pinocchio_reference() {
    let fixture: Value = serde_json::from_str(FIXTURE).unwrap();
    let robots = fixture["robots"].as_object().unwrap();
    assert_eq!(robots.len(), 3);
    for (name, cases) in robots {
        let model = screwless(builtin(name).unwrap());
        let mut data = Data::new(&model);
        let g = Vector3::new(0.0, 0.0, -9.81);
        let cases = cases.as_array().unwrap();
        assert_eq!(cases.len(), 50);
        for case in cases {
            let q = vec_of(&case["q"]);
            let qd = vec_of(&case["qd"]);
            let qdd = vec_of(&case["qdd"]);
            crba(&model, &mut data, &q).unwrap();
            let m_ref = mat_of(&case["mass_matrix"]);
            for (a, b) in data.mass_matrix.iter().zip(m_ref.iter()) {
                close(*a, *b, "mass matrix", name);
            }
            gravity_torques(&model, &mut data, &q, &g).unwrap();
            for (a, b) in data
                .gravity_torque
                .iter()
                .zip(vec_of(&case["gravity_torque"]))
            {
                close(*a, b, "gravity torque", name);
            }
            rnea(&model, &mut data, &q, &qd, &qdd, &g).unwrap();
            for (a, b) in data.tau.iter().zip(vec_of(&case["inverse_dynamics"])) {
                close(*a, b, "inverse dynamics", name);
            }
            jacobians(&model, &mut data, &q).unwrap();
            for (a, b) in data
                .jacobian_base
                .iter()
                .zip(mat_of(&case["jacobian_base"]).iter())
            {
                close(*a, *b, "jacobian_base", name);
            }
            for (a, b) in data
                .jacobian_endpoint
                .iter()
                .zip(mat_of(&case["jacobian_endpoint"]).iter())
            {
                close(*a, *b, "jacobian_endpoint", name);
            }
        }
    }
}
