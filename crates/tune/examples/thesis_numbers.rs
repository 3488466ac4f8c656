//! Prints the numbers of thesis Appendix A/B reproduced by heavylift-tune: Table 11 and
//! Table 17 bandwidth and damping, tuned gains, and the largest stable admittance for the
//! full-scale manipulator (translation, rotation) and the Adept, with the inner-loop gains
//! derived by the joint tuning rule and with the thesis-implied gains.
//!
//! `cargo run -p heavylift-tune --example thesis_numbers`

use heavylift_tune::admittance::{
    analyze_admittance, thesis_inner_loop_adept, thesis_inner_loop_full_scale, AdmittanceParams,
    InnerLoop,
};
use heavylift_tune::joints::{
    analyze_joint_loop, implied_inertia, table11_light_payload, table17_adept,
    thesis_reference_gains, tune_model_joints, JointLoopParams, JointTuningParams,
    ModelTuningParams,
};
use heavylift_tune::lti::DominantOptions;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("== Table 11 (light payload), at the inertia giving ζ = 0.707 and at the model's worst inertia");
    let model = heavylift_model::builtin("heavy-lift-light")?;
    let mt = tune_model_joints(
        &model,
        &ModelTuningParams {
            reference_gains: thesis_reference_gains("heavy-lift-light"),
            ..Default::default()
        },
    )?;
    for (j, g) in table11_light_payload().iter().enumerate() {
        let i = implied_inertia(g, 0.707, &DominantOptions::default())?;
        let a = analyze_joint_loop(&JointLoopParams::new(i, *g))?;
        let m = &mt.joints[j];
        let r = m.reference.as_ref().expect("reference given");
        println!(
            "joint {}: implied I = {:9.2}: bw {:.3} Hz ζ {:.3} | model I = {:9.2}: bw {:.3} Hz ζ {:.3} | tuned at model I: KP {:.0} KI {:.1} KD {:.1} KND {:.1}",
            j + 1,
            i,
            a.bandwidth_hz.unwrap_or(f64::NAN),
            a.damping_ratio,
            m.worst.inertia,
            r.bandwidth_hz.unwrap_or(f64::NAN),
            r.damping_ratio,
            m.tuned.gains.kp,
            m.tuned.gains.ki,
            m.tuned.gains.kd,
            m.tuned.gains.knd
        );
    }
    println!("== Table 17 (Adept PD, D = K_ND, K_D = K_I = 0) at the table's maximum inertias");
    for row in table17_adept() {
        let a = analyze_joint_loop(&JointLoopParams::new(row.inertia_max, row.gains))?;
        let t = heavylift_tune::joints::tune_joint(&JointTuningParams {
            inertia: row.inertia_max,
            target_bandwidth_hz: Some(1.0),
            ..Default::default()
        })?;
        println!(
            "joint {}: I = {:.3}: bw {:.3} Hz ζ {:.3} | rule at 1 Hz: KP {:.2} KI {:.3} KD {:.3} KND {:.3}",
            row.joint,
            row.inertia_max,
            a.bandwidth_hz.unwrap_or(f64::NAN),
            a.damping_ratio,
            t.gains.kp,
            t.gains.ki,
            t.gains.kd,
            t.gains.knd
        );
    }
    println!("== Admittance (A.9): largest K_A with bandwidth ≤ limit");
    let cases = [
        (
            "full scale, translation",
            AdmittanceParams::full_scale_translation(),
            thesis_inner_loop_full_scale(36800.0),
        ),
        (
            "full scale, rotation",
            AdmittanceParams::full_scale_rotation(),
            thesis_inner_loop_full_scale(8270.0),
        ),
        (
            "Adept, payload 1",
            AdmittanceParams::adept_payload1(),
            thesis_inner_loop_adept(),
        ),
        (
            "Adept, payload 2",
            AdmittanceParams::adept_payload2(),
            thesis_inner_loop_adept(),
        ),
    ];
    for (name, p, thesis) in cases {
        for (label, q) in [
            ("derived, B_R = K_ND", p),
            (
                "derived, table B_R",
                AdmittanceParams {
                    robot_damping_from_gains: false,
                    ..p
                },
            ),
            (
                "thesis-implied gains",
                AdmittanceParams {
                    inner_loop: InnerLoop::Given(thesis),
                    ..p
                },
            ),
        ] {
            let a = analyze_admittance(&q)?;
            let g = a.inner_loop.gains;
            println!(
                "{name:24} [{label:20}] KP {:9.1} KD {:8.1} KI {:7.1} B_R {:8.1} | bw at K_A = {:.2e}: {:.3} Hz | limit {:.3} Hz ({}) | max K_A {:.3e} | unstable above {:?}",
                g.kp,
                g.kd,
                g.ki,
                a.robot_damping,
                a.admittance_gain,
                a.bandwidth_hz.unwrap_or(f64::NAN),
                a.limit.bandwidth_limit_hz,
                a.limit.limit_source,
                a.limit.max_stable_admittance,
                a.limit.instability_admittance
            );
        }
    }
    Ok(())
}
