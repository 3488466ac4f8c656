//! The built geometries reproduce every tolerance the thesis states (Table 1, Table 5,
//! sections 4.2.4 and 4.4.5.1), measured through the contact model itself: the free travel of
//! each lug/peg between first contacts, found by bisection.

use heavylift_sim::contact::{ContactModel, ContactParams, PayloadState};
use heavylift_sim::environment::Environment;
use heavylift_sim::payload::PayloadGeometry;
use heavylift_sim::scenes::{
    CornerWallParams, FlatWingParams, LightPayloadParams, PegHoleParams, SlottedWingParams,
    TwoLugRailParams,
};
use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

fn model(env: Environment, payload: PayloadGeometry) -> ContactModel {
    ContactModel::new(env, payload, ContactParams::default()).unwrap()
}

/// Does primitive `prim` touch with a normal mostly along `axis` at payload offset `offset`
/// (mating frame = world)?
fn touches(m: &mut ContactModel, offset: Vector3<f64>, prim: u16, axis: &Vector3<f64>) -> bool {
    let pose = Isometry3::translation(offset.x, offset.y, offset.z);
    m.evaluate(&PayloadState::at_rest(pose), &Point3::origin())
        .unwrap();
    m.contacts()
        .iter()
        .any(|c| c.primitive == prim && c.normal_world.dot(axis).abs() > 0.9)
}

/// Largest `s` in [0, max] such that moving by `s·dir` from `base` gives no contact.
fn free_travel(
    m: &mut ContactModel,
    base: Vector3<f64>,
    dir: Vector3<f64>,
    prim: u16,
    max: f64,
) -> f64 {
    assert!(!touches(m, base, prim, &dir), "in contact at the start");
    assert!(
        touches(m, base + dir * max, prim, &dir),
        "no contact at the end"
    );
    let (mut lo, mut hi) = (0.0, max);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if touches(m, base + dir * mid, prim, &dir) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    lo
}

#[test]
fn slotted_wing_and_light_payload_match_table_1() {
    let wing = SlottedWingParams::default();
    let p = LightPayloadParams::default();
    let mut m = model(
        Environment::new().with(wing.build(Isometry3::identity()).unwrap()),
        p.build().unwrap(),
    );
    // Lug tops 10 mm into the slot.
    let base = Vector3::new(0.0, -p.lug_top_y() + 0.010, 0.0);
    for (prim, clearance) in [(0u16, 3.61e-3), (1, 4.74e-3)] {
        let right = free_travel(&mut m, base, Vector3::x(), prim, 0.01);
        let left = free_travel(&mut m, base, -Vector3::x(), prim, 0.01);
        assert!(
            (right + left - clearance).abs() < 1e-9,
            "lug {prim}: {} mm",
            (right + left) * 1e3
        );
        assert!((right - left).abs() < 1e-9);
    }
    // Pushing up: the lugs bottom out at the slot depth, the body stays clear.
    let up = free_travel(
        &mut m,
        Vector3::new(0.0, -p.lug_top_y() - 0.01, 0.0),
        Vector3::y(),
        0,
        0.06,
    );
    assert!((up - 0.01 - wing.slot_depth_m).abs() < 1e-9);
    assert!(p.lug_height_m > wing.slot_depth_m);
    // Misaligned by 3° (section 3.3.4): a lug top corner first meets the flat underside.
    let mut m2 = model(
        Environment::new().with(wing.build(Isometry3::identity()).unwrap()),
        p.build().unwrap(),
    );
    let pose = Isometry3::from_parts(
        nalgebra::Translation3::new(0.1, -p.lug_top_y() + 1e-4, 0.0),
        UnitQuaternion::from_euler_angles(0.0524, 0.0524, 0.0),
    );
    m2.evaluate(&PayloadState::at_rest(pose), &Point3::origin())
        .unwrap();
    assert!(m2.contacts().iter().all(|c| c.primitive != 2), "body clear");
}

#[test]
fn rear_chamfer_guides_the_rear_lug() {
    let wing = SlottedWingParams {
        rear_chamfer_m: 3.18e-3,
        ..Default::default()
    };
    let p = LightPayloadParams::default();
    let mut m = model(
        Environment::new().with(wing.build(Isometry3::identity()).unwrap()),
        p.build().unwrap(),
    );
    // Rear lug (z = −0.68, inside the chamfered stretch) offset 1.5 mm beyond its free
    // travel: its corner meets the 45° chamfer, not the flat underside.
    let x = 0.5 * 4.74e-3 + 1.5e-3;
    let y = -p.lug_top_y() + 2.5e-3;
    m.evaluate(
        &PayloadState::at_rest(Isometry3::translation(x, y, 0.0)),
        &Point3::origin(),
    )
    .unwrap();
    let rear: Vec<_> = m.contacts().iter().filter(|c| c.primitive == 1).collect();
    assert!(!rear.is_empty());
    let s = 0.5f64.sqrt();
    assert!(rear
        .iter()
        .all(|c| (c.normal_world - Vector3::new(-s, -s, 0.0)).norm() < 1e-9));
    // The front lug (no chamfer there) at the same offset meets only axis-aligned faces.
    assert!(m
        .contacts()
        .iter()
        .filter(|c| c.primitive == 0)
        .all(|c| (c.normal_world.x * c.normal_world.y).abs() < 1e-12));
    assert!(m.contacts().iter().any(|c| c.primitive == 0));
}

#[test]
fn peg_and_chamfered_hole_match_section_4_4_5_1() {
    let p = PegHoleParams::default();
    let mut m = model(
        Environment::new().with(p.build_hole(Isometry3::identity()).unwrap()),
        p.build_peg().unwrap(),
    );
    // Tip 10 mm into the bore: diametral clearance 0.3 mm, in x and along the diagonal.
    let base = Vector3::new(0.0, -p.peg_length_m + 0.010, 0.0);
    for dir in [Vector3::x(), Vector3::new(1.0, 0.0, 1.0).normalize()] {
        let a = free_travel(&mut m, base, dir, 0, 0.002);
        let b = free_travel(&mut m, base, -dir, 0, 0.002);
        assert!((a + b - 3e-4).abs() < 1e-9, "{} mm", (a + b) * 1e3);
    }
    // 2 mm off-centre, tip 1.5 mm below the surface: the rim sits on the 45° chamfer.
    let off = Vector3::new(-0.002, -p.peg_length_m + 0.0015, 0.0);
    m.evaluate(
        &PayloadState::at_rest(Isometry3::translation(off.x, off.y, off.z)),
        &Point3::origin(),
    )
    .unwrap();
    assert!(!m.contacts().is_empty());
    assert!(m
        .contacts()
        .iter()
        .all(|c| (c.normal_world.y + 0.5f64.sqrt()).abs() < 1e-9 && c.normal_world.x > 0.0));
    // Bottom of the hole.
    let down = free_travel(&mut m, base, Vector3::y(), 0, 0.02);
    assert!((down + 0.010 - p.hole_depth_m).abs() < 1e-9);
}

#[test]
fn two_lug_rail_matches_table_5() {
    let p = TwoLugRailParams::default();
    let mut m = model(
        Environment::new().with(p.build_rail(Isometry3::identity()).unwrap()),
        p.build_payload().unwrap(),
    );
    let depth = 0.010;
    // Fully forward: both lugs touch their front walls together.
    let fwd = Vector3::new(0.0, -p.lug_top_y() + depth, 0.0);
    for prim in [0u16, 1] {
        let forward = free_travel(&mut m, fwd - Vector3::z() * 0.005, Vector3::z(), prim, 0.01);
        assert!((forward - 0.005).abs() < 1e-9);
    }
    // Z tolerance (backward travel from fully forward): 10.64 mm front, 34.59 mm rear.
    for (prim, tol) in [(0u16, 0.01064), (1, 0.03459)] {
        let back = free_travel(&mut m, fwd, -Vector3::z(), prim, tol + 0.003);
        assert!((back - tol).abs() < 1e-9, "lug {prim}: {} mm", back * 1e3);
    }
    // X clearance 1.36 mm each lug.
    let mid = fwd - Vector3::z() * 0.005;
    for prim in [0u16, 1] {
        let a = free_travel(&mut m, mid, Vector3::x(), prim, 0.005);
        let b = free_travel(&mut m, mid, -Vector3::x(), prim, 0.005);
        assert!(
            (a + b - 1.36e-3).abs() < 1e-9,
            "lug {prim}: {} mm",
            (a + b) * 1e3
        );
    }
    // Rear chamfer 2 mm: the rear lug 1 mm beyond its free travel at 1.5 mm depth meets the
    // 45° face.
    let x = 0.5 * 1.36e-3 + 1.0e-3;
    m.evaluate(
        &PayloadState::at_rest(Isometry3::translation(x, -p.lug_top_y() + 1.5e-3, -0.005)),
        &Point3::origin(),
    )
    .unwrap();
    let s = 0.5f64.sqrt();
    assert!(m
        .contacts()
        .iter()
        .filter(|c| c.primitive == 1)
        .all(|c| (c.normal_world - Vector3::new(-s, -s, 0.0)).norm() < 1e-9));
    assert!(m.contacts().iter().any(|c| c.primitive == 1));
}

#[test]
fn flat_wing_press_and_corner_normals() {
    let p = LightPayloadParams::default();
    let mut m = model(
        Environment::new().with(
            FlatWingParams::default()
                .build(Isometry3::identity())
                .unwrap(),
        ),
        p.build().unwrap(),
    );
    let out = m
        .evaluate(
            &PayloadState::at_rest(Isometry3::translation(0.0, -p.lug_top_y() + 1e-5, 0.0)),
            &Point3::origin(),
        )
        .unwrap();
    // Both lug tops (3 × 4 samples each) press; the force on the payload points out of the
    // wing (−y), its magnitude is Σk·δ.
    assert_eq!(out.contact_count, 24);
    assert!((out.wrench_world.force - Vector3::new(0.0, -24.0 * 2.7e6 * 1e-5, 0.0)).norm() < 1e-6);
    assert!(out.wrench_world.torque.norm() < 1e-6, "symmetric press");

    // Concave corner: a peg pushed into the corner along (1, 1) touches both walls.
    let env = CornerWallParams::default()
        .build(Isometry3::identity())
        .unwrap();
    let mut g = PayloadGeometry::new();
    g.add_sphere("ball", 0.01, Isometry3::identity()).unwrap();
    let mut m = model(env, g);
    m.evaluate(
        &PayloadState::at_rest(Isometry3::translation(-0.0099, -0.0099, 0.0)),
        &Point3::origin(),
    )
    .unwrap();
    let n: Vec<_> = m
        .contacts()
        .iter()
        .map(|c| (c.solid, c.normal_world))
        .collect();
    assert_eq!(n.len(), 2);
    assert!(n
        .iter()
        .any(|(s, v)| *s == 0 && (v + Vector3::x()).norm() < 1e-12));
    assert!(n
        .iter()
        .any(|(s, v)| *s == 1 && (v + Vector3::y()).norm() < 1e-12));
}
