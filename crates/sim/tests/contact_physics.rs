//! Physics invariants of the penalty contact, shown with a single free rigid body
//! (tests/common). The same properties are to be re-tested on the full plant.

mod common;

use std::collections::HashSet;

use common::{cube_inertia, sphere_inertia, RigidBody, G};
use heavylift_sim::contact::{ContactModel, ContactParams};
use heavylift_sim::environment::{ConvexShape, Environment, Solid};
use heavylift_sim::payload::{BoxFaces, PayloadGeometry, SamplingParams};
use heavylift_sim::scenes::TippingWallParams;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

const HALF: f64 = 0.05;

/// Plate with its top at world z = 0.
fn plate() -> Environment {
    Environment::new().with(Solid::new(
        "plate",
        ConvexShape::cuboid(2.0, 2.0, 0.05),
        Isometry3::translation(0.0, 0.0, -0.05),
        Isometry3::identity(),
    ))
}

/// A 10 cm cube sampled on a 3×3 grid per face (26 points).
fn cube() -> PayloadGeometry {
    let mut g = PayloadGeometry::new();
    g.add_box(
        "cube",
        Vector3::new(HALF, HALF, HALF),
        Isometry3::identity(),
        BoxFaces::ALL,
        &SamplingParams {
            max_spacing_m: HALF,
            circle_points: 16,
        },
    )
    .unwrap();
    g
}

fn sphere(radius: f64) -> PayloadGeometry {
    let mut g = PayloadGeometry::new();
    g.add_sphere("ball", radius, Isometry3::identity()).unwrap();
    g
}

/// Drop a tilted, spinning, sliding cube onto the plate: the total energy (kinetic +
/// gravitational + stored in the contact springs) never exceeds its initial value plus the
/// one source a penalty method has by construction: the elastic energy ½·k·δ² with which a
/// contact *appears* at the end of the step in which it first penetrates (no force acted
/// during that step). That allowance is booked exactly from the reported depths and is shown
/// to be tiny. Friction, anchor resets, damping clipping and feature switches must not add
/// anything beyond it.
#[test]
fn energy_never_grows_with_friction_and_contact() {
    let params = ContactParams::default();
    let mut contact = ContactModel::new(plate(), cube(), params).unwrap();
    let m = 8.0;
    let mut body = RigidBody::new(
        m,
        cube_inertia(m, 2.0 * HALF),
        Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 0.12),
            UnitQuaternion::from_euler_angles(0.25, 0.15, 0.0),
        ),
    );
    body.velocity = Vector3::new(0.4, -0.2, 0.0);
    body.omega = Vector3::new(0.0, 0.0, 3.0);
    let dt = 1e-5;
    let e0 = body.mechanical_energy();
    let mut allowance = 0.0;
    let mut onset_reported = 0.0;
    let mut prev: HashSet<(u32, u16)> = HashSet::new();
    let mut max_excess = f64::NEG_INFINITY;
    let mut slid = false;
    let mut touched = false;
    for _ in 0..80_000 {
        let out = body.step_with_contact(&mut contact, &Vector3::zeros(), dt);
        let mut now = HashSet::new();
        for c in contact.contacts() {
            if !prev.contains(&(c.sample, c.solid)) {
                allowance += 0.5 * params.stiffness_n_per_m * c.depth_m * c.depth_m;
            }
            now.insert((c.sample, c.solid));
            slid |= c.sliding;
        }
        touched |= out.contact_count > 0;
        onset_reported += out.onset_energy_j;
        prev = now;
        // Energy after the step: the body's (already integrated) plus the springs' stored
        // energy computed at the start-of-step configuration the forces came from.
        let e = body.mechanical_energy() + out.stored_energy_j;
        max_excess = max_excess.max(e - (e0 + allowance));
    }
    eprintln!(
        "energy: e0 {e0:.6} J, onset allowance {allowance:.3e} J, max excess {max_excess:.3e} J, final {:.6} J",
        body.mechanical_energy()
    );
    assert!(
        touched && slid,
        "the scenario must exercise contact and sliding"
    );
    // The model's own booking of the onset energy agrees with the independent one here.
    assert!((onset_reported - allowance).abs() < 1e-12 * e0);
    assert!(
        allowance < 1e-4 * e0,
        "onset allowance {allowance} J must be negligible vs {e0} J"
    );
    assert!(
        max_excess <= 1e-9 * e0,
        "energy grew by {max_excess} J above initial + onset allowance"
    );
    // It came to rest on a face: all translational and rotational energy dissipated.
    assert!(body.kinetic_energy() < 1e-6, "ke {}", body.kinetic_energy());
    let rest = m * G * HALF;
    assert!((body.mechanical_energy() - rest).abs() < 1e-3 * rest);
}

fn settled_cube(m: f64, dt: f64) -> (ContactModel, RigidBody) {
    let mut contact = ContactModel::new(plate(), cube(), ContactParams::default()).unwrap();
    let mut body = RigidBody::new(
        m,
        cube_inertia(m, 2.0 * HALF),
        Isometry3::translation(0.0, 0.0, HALF + 1e-4),
    );
    for _ in 0..(0.3 / dt) as usize {
        body.step_with_contact(&mut contact, &Vector3::zeros(), dt);
    }
    (contact, body)
}

#[test]
fn tangential_force_below_static_limit_does_not_creep() {
    let (m, dt) = (20.0, 1e-4);
    let (mut contact, mut body) = settled_cube(m, dt);
    let f = Vector3::new(0.8 * 0.31 * m * G, 0.0, 0.0);
    // Let the elastic (tangential spring) deflection settle, then watch for 2 s.
    for _ in 0..(0.5 / dt) as usize {
        body.step_with_contact(&mut contact, &f, dt);
    }
    let x0 = body.pose.translation.vector;
    let mut friction = Vector3::zeros();
    for _ in 0..(2.0 / dt) as usize {
        let out = body.step_with_contact(&mut contact, &f, dt);
        assert_eq!(out.sliding_count, 0);
        friction = contact
            .contacts()
            .iter()
            .map(|c| c.friction_force_world)
            .sum();
    }
    let creep = (body.pose.translation.vector - x0).norm();
    eprintln!(
        "stick: creep {creep:.3e} m over 2 s, friction {} N vs applied {} N",
        friction.x, f.x
    );
    assert!(creep < 1e-6, "creep {creep} m over 2 s");
    assert!((friction.x + f.x).abs() < 1e-3 * f.x, "friction {friction}");
}

#[test]
fn sliding_friction_is_dynamic_coefficient_times_normal_force() {
    let (m, dt) = (20.0, 1e-4);
    let (mut contact, mut body) = settled_cube(m, dt);
    let f = Vector3::new(1.5 * 0.31 * m * G, 0.0, 0.0);
    for _ in 0..(0.2 / dt) as usize {
        body.step_with_contact(&mut contact, &f, dt);
    }
    let (t0, v0) = (0.0, body.velocity.x);
    let n_steps = (0.8 / dt) as usize;
    let mut worst = 0.0f64;
    for _ in 0..n_steps {
        let out = body.step_with_contact(&mut contact, &f, dt);
        assert_eq!(out.sliding_count, out.contact_count, "all contacts slide");
        let fr: Vector3<f64> = contact
            .contacts()
            .iter()
            .map(|c| c.friction_force_world)
            .sum();
        let ratio = fr.norm() / (0.26 * out.total_normal_force_n);
        worst = worst.max((ratio - 1.0).abs());
    }
    eprintln!("slide: worst |F_t/(μd N) − 1| = {worst:.3e}");
    assert!(worst < 0.02, "friction/(μd N) off by {worst}");
    // Kinematic check: a = (F − μd m g)/m.
    let a = (body.velocity.x - v0) / (0.8 - t0);
    let expected = (f.x - 0.26 * m * G) / m;
    eprintln!("slide: a {a:.6} vs (F − μd m g)/m {expected:.6} m/s²");
    assert!(
        ((a - expected) / expected).abs() < 0.02,
        "a {a} vs {expected}"
    );
}

#[test]
fn steady_normal_force_equals_applied_and_penetration_is_f_over_k() {
    let (m, dt, r) = (20.0, 1e-4, 0.05);
    let k = ContactParams::default().stiffness_n_per_m;
    // Sphere: one contact point.
    let mut contact = ContactModel::new(plate(), sphere(r), ContactParams::default()).unwrap();
    let mut body = RigidBody::new(m, sphere_inertia(m, r), Isometry3::translation(0.0, 0.0, r));
    let push = Vector3::new(0.0, 0.0, -500.0);
    let mut out = None;
    for _ in 0..(1.0 / dt) as usize {
        out = Some(body.step_with_contact(&mut contact, &push, dt));
    }
    let out = out.unwrap();
    let load = 500.0 + m * G;
    assert!((out.total_normal_force_n - load).abs() < 5e-3 * load);
    assert!((out.wrench_world.force.z - load).abs() < 5e-3 * load);
    let penetration = r - body.pose.translation.vector.z;
    eprintln!(
        "press sphere: N {} vs {load} N, penetration {penetration:.6e} vs F/k {:.6e} m",
        out.total_normal_force_n,
        load / k
    );
    assert!(
        (penetration - load / k).abs() < 5e-3 * load / k,
        "{penetration} vs {}",
        load / k
    );
    // Cube: nine bottom points share the load; penetration = F / Σk.
    let (mut contact, mut body) = settled_cube(m, dt);
    let mut out = None;
    for _ in 0..(1.0 / dt) as usize {
        out = Some(body.step_with_contact(&mut contact, &push, dt));
    }
    let out = out.unwrap();
    assert_eq!(out.contact_count, 9);
    assert!((out.total_normal_force_n - load).abs() < 5e-3 * load);
    let penetration = HALF - body.pose.translation.vector.z;
    let expected = load / out.normal_stiffness_n_per_m;
    eprintln!(
        "press cube: N {} vs {load} N, penetration {penetration:.6e} vs F/Σk {expected:.6e} m",
        out.total_normal_force_n
    );
    assert!((penetration - expected).abs() < 5e-3 * expected);
}

#[test]
fn same_inputs_give_bit_identical_trajectories() {
    let run = || {
        let (m, dt) = (20.0, 1e-4);
        let (mut contact, mut body) = settled_cube(m, dt);
        body.omega = Vector3::new(0.3, -0.2, 1.0);
        let f = Vector3::new(90.0, 40.0, -30.0);
        let mut trace = Vec::new();
        for _ in 0..5000 {
            let out = body.step_with_contact(&mut contact, &f, dt);
            let p = body.pose;
            trace.extend(
                p.translation
                    .vector
                    .iter()
                    .chain(p.rotation.coords.iter())
                    .chain(out.wrench_world.torque.iter())
                    .map(|x| x.to_bits()),
            );
        }
        trace
    };
    assert_eq!(run(), run());
}

#[test]
fn tipping_mount_holds_below_threshold_and_yields_above() {
    let dt = 1e-4;
    let run = |push: f64| {
        let wall = TippingWallParams::default()
            .build(Isometry3::translation(0.2, 0.0, 0.0))
            .unwrap();
        let mut contact = ContactModel::new(
            Environment::new().with(wall),
            sphere(0.02),
            ContactParams::default(),
        )
        .unwrap();
        // Weightless sphere pushed along +x into the wall face at x = 0.2 (gravity cancelled
        // by an equal upward force).
        let m = 1.0;
        let mut body = RigidBody::new(
            m,
            sphere_inertia(m, 0.02),
            Isometry3::translation(0.18, 0.0, 0.0),
        );
        // Quasi-static ramp to `push` over 0.3 s, then hold for 0.5 s.
        let n = (0.8 / dt) as usize;
        let mut at_half = None;
        for i in 0..n {
            let s = (i as f64 * dt / 0.3).min(1.0);
            let f = Vector3::new(push * s, 0.0, m * G);
            body.step_with_contact(&mut contact, &f, dt);
            if i == (0.55 / dt) as usize {
                at_half = contact.mount_state(0).copied();
            }
        }
        (at_half.unwrap(), *contact.mount_state(0).unwrap())
    };
    let (before, held) = run(80.0);
    assert!(!held.sliding);
    // Elastic only: x = F / k_mount, and it does not move while held.
    assert!((held.displacement_m - 80.0 / 2.7e6).abs() < 1e-3 * 80.0 / 2.7e6);
    assert!((held.displacement_m - before.displacement_m).abs() < 1e-12);
    assert!(held.anchor_m == 0.0, "never slipped");
    let (_, yielded) = run(150.0);
    assert!(
        yielded.displacement_m > 0.9 * TippingWallParams::default().mount.max_travel_m,
        "mount moved only {} m",
        yielded.displacement_m
    );
}

/// `ContactOutput::max_stable_dt` is the real limit: a 1 kg sphere resting on the plate (one
/// contact, limit 2m/c = 4e-4 s here) settles at 0.8× the limit; at 1.2× the explicit damper
/// overshoots every step and, since the normal force is clipped at 0, the body chatters on the
/// plate for ever instead of settling.
#[test]
fn reported_stability_limit_separates_stable_from_unstable_steps() {
    let r = 0.02;
    let run = |factor: f64| {
        let mut contact = ContactModel::new(plate(), sphere(r), ContactParams::default()).unwrap();
        let m = 1.0;
        let mut body = RigidBody::new(
            m,
            sphere_inertia(m, r),
            Isometry3::translation(0.0, 0.0, r - 1e-5),
        );
        let probe = contact.evaluate(&body.state(), &body.com()).unwrap();
        let limit = probe.max_stable_dt(m);
        assert!((limit - 2.0 * m / 5e3).abs() < 1e-12, "{limit}");
        let dt = factor * limit;
        // Largest speed over the last 500 of 3000 steps.
        let mut late_peak = 0.0f64;
        for i in 0..3000 {
            body.step_with_contact(&mut contact, &Vector3::zeros(), dt);
            if i >= 2500 {
                late_peak = late_peak.max(body.velocity.norm());
            }
        }
        late_peak
    };
    let stable = run(0.8);
    let unstable = run(1.2);
    eprintln!("stability: 0.8x limit late speed {stable:.2e} m/s, 1.2x {unstable:.2e} m/s");
    assert!(stable < 1e-9, "stable run still moving at {stable} m/s");
    assert!(unstable > 1e-3, "unstable run settled ({unstable} m/s)");
}
