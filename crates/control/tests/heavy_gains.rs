//! `PidParams::HEAVY_PAYLOAD` is what the Appendix A method gives on `heavy-lift-heavy`:
//! worst-case CRBA effective inertias over the joint limits, (A.1) tuned to ζ = 0.707 and
//! 0.9 Hz with K_D = K_ND/2, K_I = K_D/4 (`heavylift-tune`), rounded to four digits.
//! Also checks the method against Table 11 on the light payload: the same rule gives gains
//! within a factor of about 1.5 of the thesis's (the thesis's tuning inertias are not known;
//! Table 11 implies 63-3423 kg·m², the model's worst case is 60-2990).

use heavylift_control::pid::PidParams;
use heavylift_model::builtin;
use heavylift_tune::joints::{tune_model_joints, JointTuningParams, ModelTuningParams};

fn tuned(robot: &str) -> Vec<heavylift_tune::joints::PidGains> {
    let model = builtin(robot).unwrap();
    let t = tune_model_joints(
        &model,
        &ModelTuningParams {
            tuning: JointTuningParams {
                target_bandwidth_hz: Some(0.9),
                ..JointTuningParams::with_inertia(1.0)
            },
            ..ModelTuningParams::default()
        },
    )
    .unwrap();
    for j in &t.joints {
        assert!(
            j.tuned.damping_reached && j.tuned.bandwidth_reached,
            "{}",
            j.tuned.note
        );
    }
    t.joints.iter().map(|j| j.tuned.gains).collect()
}

#[test]
fn heavy_payload_gains_follow_appendix_a() {
    let g = tuned("heavy-lift-heavy");
    for (j, (p, t)) in PidParams::HEAVY_PAYLOAD.iter().zip(&g).enumerate() {
        for (name, a, b) in [
            ("kp", p.kp, t.kp),
            ("ki", p.ki, t.ki),
            ("kd", p.kd, t.kd),
            ("knd", p.knd, t.knd),
        ] {
            // Four significant digits: relative rounding error ≤ 5e-4.
            assert!(
                (a - b).abs() <= 5e-4 * b.abs(),
                "joint {} {name}: {a} vs {b}",
                j + 1
            );
        }
        assert!((p.kd - 0.5 * p.knd).abs() <= 1e-3 * p.knd);
        assert!((p.ki - 0.25 * p.kd).abs() <= 1e-3 * p.kd);
        // Heavier payload → larger gains than Table 11 on every joint.
        assert!(p.kp > PidParams::LIGHT_PAYLOAD[j].kp, "joint {}", j + 1);
    }
}

#[test]
fn the_method_is_close_to_table_11_on_the_light_payload() {
    let g = tuned("heavy-lift-light");
    for (j, (p, t)) in PidParams::LIGHT_PAYLOAD.iter().zip(&g).enumerate() {
        let r = t.kp / p.kp;
        assert!(
            (0.6..1.6).contains(&r),
            "joint {}: tuned/Table 11 = {r}",
            j + 1
        );
    }
}
