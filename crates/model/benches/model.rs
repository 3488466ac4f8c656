//! Benchmarks of the model algorithms on heavy-lift-light (target: each under 1 µs median).

use divan::{black_box, Bencher};
use heavylift_model::{builtin, crba, forward_dynamics, forward_kinematics, jacobians, rnea, Data};
use nalgebra::Vector3;

fn main() {
    divan::main();
}

const Q: [f64; 6] = [0.1, -1.2, 1.1, 0.8, 0.5, 0.3];
const QD: [f64; 6] = [0.1, -0.05, 0.02, 0.1, -0.2, 0.3];
const QDD: [f64; 6] = [0.5, -0.2, 0.1, 0.3, 0.2, -0.4];

fn setup() -> (heavylift_model::Model, Data) {
    let model = builtin("heavy-lift-light").unwrap();
    let data = Data::new(&model);
    (model, data)
}

#[divan::bench]
fn forward_kinematics_6dof(b: Bencher) {
    let (model, mut data) = setup();
    b.bench_local(|| forward_kinematics(&model, &mut data, black_box(&Q)).unwrap());
}

#[divan::bench]
fn jacobians_base_and_endpoint(b: Bencher) {
    let (model, mut data) = setup();
    b.bench_local(|| jacobians(&model, &mut data, black_box(&Q)).unwrap());
}

#[divan::bench]
fn rnea_6dof(b: Bencher) {
    let (model, mut data) = setup();
    let g = Vector3::new(0.0, 0.0, -9.81);
    b.bench_local(|| {
        rnea(
            &model,
            &mut data,
            black_box(&Q),
            black_box(&QD),
            black_box(&QDD),
            &g,
        )
        .unwrap()
    });
}

#[divan::bench]
fn crba_6dof(b: Bencher) {
    let (model, mut data) = setup();
    b.bench_local(|| crba(&model, &mut data, black_box(&Q)).unwrap());
}

#[divan::bench]
fn forward_dynamics_6dof(b: Bencher) {
    let (model, mut data) = setup();
    let g = Vector3::new(0.0, 0.0, -9.81);
    let tau = [100.0, -14000.0, -2900.0, -5000.0, -400.0, -2500.0];
    b.bench_local(|| {
        forward_dynamics(
            &model,
            &mut data,
            black_box(&Q),
            black_box(&QD),
            black_box(&tau),
            &g,
        )
        .unwrap()
    });
}
