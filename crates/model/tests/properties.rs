//! Cross-checks of the model algorithms against each other and against finite differences.

mod common;

use common::{robots, Rng};
use heavylift_model::{crba, forward_dynamics, forward_kinematics, jacobians, rnea, Data};
use nalgebra::{DMatrix, DVector, Vector3};

fn g() -> Vector3<f64> {
    Vector3::new(0.0, 0.0, -9.81)
}

#[test]
fn jacobians_match_finite_differences() {
    let mut rng = Rng(7);
    for model in robots() {
        let n = model.dof();
        let mut data = Data::new(&model);
        let mut d2 = Data::new(&model);
        for _ in 0..20 {
            let q = rng.config(&model);
            jacobians(&model, &mut data, &q).unwrap();
            for j in 0..n {
                let h = 1e-6;
                let mut qp = q.clone();
                let mut qm = q.clone();
                qp[j] += h;
                qm[j] -= h;
                forward_kinematics(&model, &mut d2, &qp).unwrap();
                let (pp, rp) = (
                    d2.endpoint.translation.vector,
                    *d2.endpoint.rotation.matrix(),
                );
                forward_kinematics(&model, &mut d2, &qm).unwrap();
                let (pm, rm) = (
                    d2.endpoint.translation.vector,
                    *d2.endpoint.rotation.matrix(),
                );
                let v = (pp - pm) / (2.0 * h);
                // angular velocity from dR Rᵀ (skew)
                let dr = (rp - rm) / (2.0 * h);
                let w_skew = dr * data.endpoint.rotation.matrix().transpose();
                let w = Vector3::new(w_skew[(2, 1)], w_skew[(0, 2)], w_skew[(1, 0)]);
                for k in 0..3 {
                    assert!(
                        (data.jacobian_base[(k, j)] - v[k]).abs() < 1e-6,
                        "{} J_v[{k},{j}]",
                        model.name
                    );
                    assert!(
                        (data.jacobian_base[(k + 3, j)] - w[k]).abs() < 1e-6,
                        "{} J_w[{k},{j}]",
                        model.name
                    );
                }
                // endpoint-frame Jacobian is the base one rotated into the endpoint frame
                let re = data.endpoint.rotation.matrix();
                let ve = re.transpose() * v;
                for k in 0..3 {
                    assert!((data.jacobian_endpoint[(k, j)] - ve[k]).abs() < 1e-6);
                }
            }
        }
    }
}

#[test]
fn mass_matrix_symmetric_positive_definite() {
    let mut rng = Rng(11);
    for model in robots() {
        let mut data = Data::new(&model);
        for _ in 0..200 {
            let q = rng.config(&model);
            crba(&model, &mut data, &q).unwrap();
            let m = &data.mass_matrix;
            assert!((m - m.transpose()).amax() < 1e-9 * m.amax());
            let eig = m.clone().symmetric_eigenvalues();
            assert!(eig.min() > 0.0, "{}: M not PD at {q:?}: {eig}", model.name);
            for i in 0..model.dof() {
                assert_eq!(data.effective_inertia[i], m[(i, i)]);
            }
        }
    }
}

#[test]
fn rnea_equals_mass_matrix_times_qdd_plus_bias() {
    let mut rng = Rng(13);
    for model in robots() {
        let n = model.dof();
        let mut data = Data::new(&model);
        for _ in 0..50 {
            let q = rng.config(&model);
            let qd = rng.vector(n, 0.5);
            let qdd = rng.vector(n, 1.0);
            rnea(&model, &mut data, &q, &qd, &vec![0.0; n], &g()).unwrap();
            let bias = data.tau.clone();
            rnea(&model, &mut data, &q, &qd, &qdd, &g()).unwrap();
            let full = data.tau.clone();
            crba(&model, &mut data, &q).unwrap();
            let pred = &data.mass_matrix * DVector::from_vec(qdd.clone()) + bias;
            assert!(
                (full - &pred).amax() < 1e-9 * pred.amax().max(1.0),
                "{}",
                model.name
            );
        }
    }
}

#[test]
fn forward_dynamics_inverts_rnea() {
    let mut rng = Rng(17);
    for model in robots() {
        let n = model.dof();
        let mut data = Data::new(&model);
        for _ in 0..50 {
            let q = rng.config(&model);
            let qd = rng.vector(n, 0.5);
            let qdd = rng.vector(n, 1.0);
            rnea(&model, &mut data, &q, &qd, &qdd, &g()).unwrap();
            let tau: Vec<f64> = data.tau.iter().copied().collect();
            forward_dynamics(&model, &mut data, &q, &qd, &tau, &g()).unwrap();
            for i in 0..n {
                assert!(
                    (data.qdd[i] - qdd[i]).abs() < 1e-8,
                    "{} joint {i}",
                    model.name
                );
            }
        }
    }
}

#[test]
fn gravity_torque_is_gradient_of_potential_energy() {
    let mut rng = Rng(19);
    for model in robots() {
        let n = model.dof();
        let mut data = Data::new(&model);
        for _ in 0..20 {
            let q = rng.config(&model);
            heavylift_model::gravity_torques(&model, &mut data, &q, &g()).unwrap();
            let gt = data.gravity_torque.clone();
            for j in 0..n {
                let h = 1e-6;
                let mut qp = q.clone();
                qp[j] += h;
                let mut qm = q.clone();
                qm[j] -= h;
                let dv = (potential(&model, &mut data, &qp) - potential(&model, &mut data, &qm))
                    / (2.0 * h);
                assert!(
                    (gt[j] - dv).abs() < 1e-5 * gt.amax().max(1.0),
                    "{} j{j}: {} vs {}",
                    model.name,
                    gt[j],
                    dv
                );
            }
        }
    }
}

fn potential(model: &heavylift_model::Model, data: &mut Data, q: &[f64]) -> f64 {
    forward_kinematics(model, data, q).unwrap();
    model
        .bodies()
        .iter()
        .enumerate()
        .map(|(i, b)| {
            let c = data.frames[i + 1] * nalgebra::Point3::from(b.com);
            -b.mass * g().dot(&c.coords)
        })
        .sum()
}

fn energy(model: &heavylift_model::Model, data: &mut Data, q: &[f64], qd: &[f64]) -> f64 {
    crba(model, data, q).unwrap();
    let v = DVector::from_column_slice(qd);
    0.5 * (v.transpose() * &data.mass_matrix * &v)[0] + potential(model, data, q)
}

#[test]
fn energy_conserved_in_unactuated_frictionless_motion() {
    // RK4 at 0.5 ms over 10 s, limits ignored (pure rigid-body dynamics).
    for model in robots() {
        let n = model.dof();
        let mut data = Data::new(&model);
        let mut q: Vec<f64> = model
            .joints
            .iter()
            .map(|j| 0.5 * (j.lower + j.upper))
            .collect();
        let mut qd = vec![0.05; n];
        let e0 = energy(&model, &mut data, &q, &qd);
        let dt = 5e-4;
        let tau = vec![0.0; n];
        let acc = |q: &[f64], qd: &[f64], data: &mut Data| -> Vec<f64> {
            forward_dynamics(&model, data, q, qd, &tau, &g()).unwrap();
            data.qdd.iter().copied().collect()
        };
        let mut scale = e0.abs();
        for _ in 0..20_000 {
            let add = |a: &[f64], b: &[f64], s: f64| -> Vec<f64> {
                a.iter().zip(b).map(|(x, y)| x + s * y).collect()
            };
            let k1v = qd.clone();
            let k1a = acc(&q, &qd, &mut data);
            let q2 = add(&q, &k1v, dt / 2.0);
            let v2 = add(&qd, &k1a, dt / 2.0);
            let k2a = acc(&q2, &v2, &mut data);
            let q3 = add(&q, &v2, dt / 2.0);
            let v3 = add(&qd, &k2a, dt / 2.0);
            let k3a = acc(&q3, &v3, &mut data);
            let q4 = add(&q, &v3, dt);
            let v4 = add(&qd, &k3a, dt);
            let k4a = acc(&q4, &v4, &mut data);
            for i in 0..n {
                q[i] += dt / 6.0 * (k1v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
                qd[i] += dt / 6.0 * (k1a[i] + 2.0 * k2a[i] + 2.0 * k3a[i] + k4a[i]);
            }
            let ke = {
                crba(&model, &mut data, &q).unwrap();
                let v = DVector::from_column_slice(&qd);
                0.5 * (v.transpose() * &data.mass_matrix * &v)[0]
            };
            scale = scale.max(ke);
        }
        let e1 = energy(&model, &mut data, &q, &qd);
        // relative to the largest kinetic energy reached (the energy scale of the motion)
        let rel = (e1 - e0).abs() / scale.max(1e-9);
        assert!(
            rel < 1e-6,
            "{}: relative energy drift {rel:e} (E0 {e0}, E1 {e1})",
            model.name
        );
    }
}

#[test]
fn dimension_errors_do_not_panic() {
    let model = heavylift_model::builtin("heavy-lift-light").unwrap();
    let mut data = Data::new(&model);
    assert!(forward_kinematics(&model, &mut data, &[0.0; 3]).is_err());
    assert!(rnea(&model, &mut data, &[0.0; 6], &[0.0; 5], &[0.0; 6], &g()).is_err());
    let nan = [f64::NAN; 6];
    assert!(forward_dynamics(&model, &mut data, &nan, &[0.0; 6], &[0.0; 6], &g()).is_err());
    let _ = DMatrix::<f64>::zeros(1, 1);
}
