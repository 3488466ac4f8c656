//! Every malformed robot file gives an error naming the file, the field and the problem.

use heavylift_model::{parse, RobotError};

const GOOD: &str = include_str!("../../../robots/heavy-lift-light.toml");

fn err(text: &str) -> RobotError {
    parse(text, "bad.toml").expect_err("must be rejected")
}

#[test]
fn good_file_parses() {
    assert_eq!(parse(GOOD, "x").unwrap().dof(), 6);
}

#[test]
fn missing_field() {
    let e = err(&GOOD.replacen("mass = 42.034\n", "", 1));
    assert_eq!(e.file, "bad.toml");
    assert!(e.to_string().contains("mass"), "{e}");
}

#[test]
fn negative_mass() {
    let e = err(&GOOD.replacen("mass = 42.034", "mass = -1.0", 1));
    assert_eq!(e.field, "joint[0].link.mass");
    assert!(e.problem.contains("≥ 0"));
}

#[test]
fn non_positive_definite_inertia() {
    let e = err(&GOOD.replacen(
        "xx = 0.907, yy = 0.329, zz = 0.995",
        "xx = -0.907, yy = 0.329, zz = 0.995",
        1,
    ));
    assert_eq!(e.field, "joint[0].link.inertia");
    assert!(e.problem.contains("positive definite"), "{e}");
    let e = err(&GOOD.replacen(
        "xx = 5.016, yy = 1.73, zz = 5.072",
        "xx = 1.0, yy = 1.0, zz = 5.072",
        1,
    ));
    assert_eq!(e.field, "joint[4].link.inertia");
    assert!(e.problem.contains("triangle"), "{e}");
}

#[test]
fn unknown_joint_type() {
    let e = err(&GOOD.replacen("type = \"prismatic\"", "type = \"spherical\"", 1));
    assert_eq!(e.field, "joint[2].type");
    assert!(e.problem.contains("spherical"));
}

#[test]
fn wrong_length() {
    let e = err(&GOOD.replacen("com = [0.092, 0.104, 0.0]", "com = [0.092, 0.104]", 1));
    assert!(
        e.to_string().contains("com") || e.to_string().contains("length"),
        "{e}"
    );
    let e = err(&GOOD.replacen(
        "task_axes = [\"vx\", \"vy\", \"vz\", \"wx\", \"wy\", \"wz\"]",
        "task_axes = [\"vx\", \"vy\"]",
        1,
    ));
    assert_eq!(e.field, "task_axes");
    assert!(e.problem.contains("wrong length"));
}

#[test]
fn bad_limits_and_unknown_keys() {
    let e = err(&GOOD.replacen("lower = 0.921", "lower = 2.0", 1));
    assert_eq!(e.field, "joint[2].lower");
    let e = err(&GOOD.replacen("name = \"base_yaw\"", "name = \"base_yaw\"\ncolour = 3", 1));
    assert!(e.to_string().contains("colour"), "{e}");
    let e = err("this is not toml [");
    assert_eq!(e.field, "(file)");
}

#[test]
fn unknown_robot_name() {
    let e = heavylift_model::load("no-such-robot").unwrap_err();
    assert!(e.problem.contains("heavy-lift-light"));
}
