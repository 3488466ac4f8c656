//! `heavylift tune joints|admittance|environment`: the JSON of each command carries its
//! parameters and results, agrees with the library and with closed forms, and every user
//! error is a message on stderr with a non-zero exit (never a panic, nothing on stdout).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use heavylift_tune::admittance::{
    analyze_admittance, thesis_inner_loop_full_scale, AdmittanceParams, InnerLoop,
};
use serde_json::Value;

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_heavylift")
}

fn run(args: &[&str]) -> Output {
    Command::new(bin())
        .args(args)
        .output()
        .expect("heavylift runs")
}

/// Runs a command that must succeed with `--json` and returns its one JSON object.
fn json(args: &[&str]) -> Value {
    let out = run(args);
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        stdout.trim().lines().count(),
        1,
        "exactly one line: {stdout}"
    );
    serde_json::from_str(&stdout).expect("stdout is one JSON object")
}

/// Runs a command that must fail; returns stderr.
fn fails(args: &[&str]) -> String {
    let out = run(args);
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(!out.status.success(), "{args:?} should fail");
    assert!(out.stdout.is_empty(), "{args:?}: nothing on stdout");
    assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    assert!(!stderr.trim().is_empty(), "{args:?}: a message");
    stderr
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("heavylift-tune-test-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

#[test]
fn joints_json_has_gains_bandwidth_damping_and_the_thesis_reference() {
    let v = json(&["tune", "joints", "heavy-lift-light", "--json"]);
    assert_eq!(v["robot"], "heavy-lift-light");
    let p = &v["parameters"];
    assert_eq!(num(&p["structural_resonance_hz"]), 9.0);
    assert!((num(&p["target_bandwidth_hz"]) - 0.9).abs() < 1e-12);
    assert_eq!(num(&p["damping_ratio"]), 0.707);
    let joints = v["joints"].as_array().unwrap();
    assert_eq!(joints.len(), 6);
    for j in joints {
        let g = &j["gains"];
        // the rule: K_D = K_ND/2, K_I = K_D/4, K_P = I ω² for the design ω
        assert!((num(&g["kd"]) - 0.5 * num(&g["knd"])).abs() < 1e-9 * num(&g["knd"]));
        assert!((num(&g["ki"]) - 0.25 * num(&g["kd"])).abs() < 1e-9 * num(&g["kd"]));
        assert!(num(&j["inertia"]) > 0.0);
        assert!((num(&j["bandwidth_hz"]) - 0.9).abs() < 1e-3, "{j}");
        assert!((num(&j["damping_ratio"]) - 0.707).abs() < 1e-3, "{j}");
        assert_eq!(j["damping_reached"], true);
        let r = &j["reference"];
        assert!(r["source"].as_str().unwrap().contains("Table 11"));
        assert!(num(&r["bandwidth_hz"]) > 0.0 && num(&r["damping_ratio"]) > 0.0);
    }
    assert_eq!(v["bandwidth_hz"].as_array().unwrap().len(), 6);
    assert_eq!(v["damping_ratio"].as_array().unwrap().len(), 6);
    // Table 11's joint-1 gains, taken from the reference entry, are the thesis's
    assert_eq!(num(&joints[0]["reference"]["gains"]["kp"]), 62600.0);

    // options change the targets; the Adept defaults to PD (Table 17) at 1 Hz
    let v = json(&[
        "tune",
        "joints",
        "heavy-lift-light",
        "--json",
        "--resonance-hz",
        "5",
        "--points-per-joint",
        "3",
    ]);
    assert!((num(&v["bandwidth_hz"][0]) - 0.5).abs() < 1e-3);
    let v = json(&[
        "tune",
        "joints",
        "adept-one",
        "--json",
        "--bandwidth-hz",
        "1.2",
    ]);
    for j in v["joints"].as_array().unwrap() {
        assert_eq!(num(&j["gains"]["kd"]), 0.0);
        assert_eq!(num(&j["gains"]["ki"]), 0.0);
        assert!((num(&j["bandwidth_hz"]) - 1.2).abs() < 2e-3, "{j}");
        assert!(j["reference"]["source"]
            .as_str()
            .unwrap()
            .contains("Table 17"));
    }
}

#[test]
fn admittance_json_agrees_with_the_library_and_writes_the_bode_plots() {
    let v = json(&["tune", "admittance", "heavy-lift-light", "--json"]);
    for axis in ["translation", "rotation"] {
        let a = &v[axis];
        let ka = num(&v["max_stable_admittance"][axis]);
        assert!(ka > 0.0 && ka == num(&a["max_stable_admittance"]));
        assert!(num(&v["bandwidth_hz"][axis]) > 0.0);
        assert!(v["damping_ratio"][axis].is_number());
        // at the largest admittance the bandwidth sits on the limit
        let limit = num(&a["bandwidth_limit_hz"]);
        assert!(
            (num(&a["bandwidth_at_max_hz"]) / limit - 1.0).abs() < 1e-3,
            "{a}"
        );
        // every parameter is reported
        for k in [
            "robot_mass",
            "payload_mass",
            "robot_damping",
            "structural_resonance_hz",
            "admittance_gain",
        ] {
            assert!(a[k].is_number(), "{axis}.{k}");
        }
        for k in ["kp", "ki", "kd", "knd"] {
            assert!(a["inner_loop"]["gains"][k].is_number());
        }
        assert!(a["mechanics"]["environment_stiffness"].is_number());
        assert!(a["resonances_hz"].is_array());
    }
    // M_R is the Cartesian inertia diagonal (vz, wz) of the payload-less robot
    let axes: Vec<&str> = v["cartesian_inertia_axes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_str().unwrap())
        .collect();
    let ci = &v["cartesian_inertia_without_payload"];
    let iz = axes.iter().position(|a| *a == "vz").unwrap();
    let iw = axes.iter().position(|a| *a == "wz").unwrap();
    assert_eq!(num(&ci[iz][iz]), num(&v["translation"]["robot_mass"]));
    assert_eq!(num(&ci[iw][iw]), num(&v["rotation"]["robot_mass"]));
    // the light payload's M_P from the robot file is Table 15's
    assert_eq!(num(&v["translation"]["payload_mass"]), 156.0);
    assert!((num(&v["rotation"]["payload_mass"]) - 130.0).abs() < 1e-6);

    // with Table 15's M_R and the thesis-implied inner loop the command gives exactly what
    // the library gives for Table 15
    let v = json(&[
        "tune",
        "admittance",
        "heavy-lift-light",
        "--json",
        "--robot-mass",
        "697.1",
        "--inner-loop",
        "thesis",
    ]);
    let lib = analyze_admittance(&AdmittanceParams {
        inner_loop: InnerLoop::Given(thesis_inner_loop_full_scale(36800.0)),
        robot_damping_from_gains: false,
        ..AdmittanceParams::full_scale_translation()
    })
    .unwrap();
    let t = &v["translation"];
    // (serde_json's float parsing is not exact to the last bit)
    let same = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs();
    assert!(same(num(&t["bandwidth_hz"]), lib.bandwidth_hz.unwrap()));
    assert!(same(
        num(&t["max_stable_admittance"]),
        lib.limit.max_stable_admittance
    ));
    assert_eq!(num(&t["robot_damping"]), 36800.0);

    // the Adept: the quill's vertical Cartesian inertia without the payload is the mass it
    // carries (link 4, 1.02 kg), decoupled from the horizontal axes of a SCARA
    let dir = temp_dir("adm");
    let v = json(&[
        "tune",
        "admittance",
        "adept-one",
        "--json",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!((num(&v["translation"]["robot_mass"]) - 1.02).abs() < 1e-9);
    assert!(v["rotation"].is_null() && v["max_stable_admittance"]["rotation"].is_null());
    assert!(v["rotation_note"].as_str().unwrap().contains("Table 18"));
    assert_eq!(num(&v["translation"]["admittance_gain"]), 0.01);
    let svg = std::fs::read_to_string(dir.join("bode_translation.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("Figure 82"));
    assert!(!dir.join("bode_rotation.svg").exists());
    let file: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("tune_admittance.json")).unwrap())
            .unwrap();
    assert_eq!(file, v, "the written JSON is the printed one");
    let dir2 = temp_dir("adm2");
    json(&[
        "tune",
        "admittance",
        "heavy-lift-light",
        "--json",
        "--out",
        dir2.to_str().unwrap(),
    ]);
    for f in [
        "bode_translation.svg",
        "bode_rotation.svg",
        "tune_admittance.json",
    ] {
        assert!(dir2.join(f).exists(), "{f}");
    }
    let _ = std::fs::remove_dir_all(dir);
    let _ = std::fs::remove_dir_all(dir2);
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

#[test]
fn environment_recovers_the_experiments_contact_from_its_csv() {
    let dir = temp_dir("env");
    let out = dir.join("run");
    // a contact other than the default, so nothing can be a remembered number
    let status = Command::new(bin())
        .args([
            "run",
            "environment-step",
            "--set",
            "contact.stiffness_n_per_m=1.2e6",
            "--set",
            "contact.damping_n_s_per_m=3000",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let csv = out.join("environment_step.csv");
    let csv = csv.to_str().unwrap();
    let v = json(&["tune", "environment", csv, "--json"]);
    assert!(
        (num(&v["stiffness_n_per_m"]) / 1.2e6 - 1.0).abs() < 0.1,
        "{v}"
    );
    assert!(
        (num(&v["damping_n_s_per_m"]) / 3000.0 - 1.0).abs() < 0.1,
        "{v}"
    );
    assert!(num(&v["natural_frequency_hz"]) > 0.0 && num(&v["damping_ratio"]) > 0.0);
    assert_eq!(num(&v["parameters"]["payload_mass"]), 0.0);
    assert_eq!(v["columns"]["force"], "contact_force");
    // (B.1): robot mass = k/ω_n² − M_S − M_P
    let w = json(&[
        "tune",
        "environment",
        csv,
        "--json",
        "--payload-mass",
        "156",
        "--sensor-mass",
        "1",
    ]);
    let m = num(&w["oscillating_mass_kg"]);
    assert!(
        (m - num(&w["stiffness_n_per_m"]) / num(&w["natural_frequency_rad_s"]).powi(2)).abs()
            < 1e-9 * m
    );
    assert!((num(&w["robot_mass_kg"]) - (m - 157.0)).abs() < 1e-9 * m);
    // the experiment's own identification is the same computation
    let result: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("result.json")).unwrap()).unwrap();
    assert_eq!(
        num(&result["metrics"]["identified_stiffness_n_per_m"]),
        num(&v["stiffness_n_per_m"])
    );
    // other column names
    let text = std::fs::read_to_string(csv).unwrap().replacen(
        "time,contact_force,position",
        "t_s,f_n,z_m",
        1,
    );
    let renamed = write(&dir, "renamed.csv", &text);
    let r = json(&[
        "tune",
        "environment",
        &renamed,
        "--json",
        "--time-column",
        "t_s",
        "--force-column",
        "f_n",
        "--position-column",
        "z_m",
    ]);
    assert_eq!(num(&r["stiffness_n_per_m"]), num(&v["stiffness_n_per_m"]));
    let e = fails(&["tune", "environment", &renamed]);
    assert!(
        e.contains("missing column `time`") && e.contains("t_s"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn every_user_error_is_a_message_and_a_nonzero_exit() {
    for cmd in ["joints", "admittance"] {
        let e = fails(&["tune", cmd, "no-such-robot", "--json"]);
        assert!(
            e.contains("no-such-robot") && e.contains("not a built-in robot"),
            "{e}"
        );
    }
    // bad numbers
    let e = fails(&[
        "tune",
        "joints",
        "heavy-lift-light",
        "--resonance-hz",
        "abc",
    ]);
    assert!(e.contains("abc") && e.contains("not a number"), "{e}");
    let e = fails(&[
        "tune",
        "joints",
        "heavy-lift-light",
        "--resonance-hz",
        "nan",
    ]);
    assert!(e.contains("not a finite number"), "{e}");
    let e = fails(&[
        "tune",
        "admittance",
        "heavy-lift-light",
        "--ka-translation",
        "-1",
    ]);
    assert!(e.contains("must be > 0"), "{e}");
    let e = fails(&[
        "tune",
        "joints",
        "heavy-lift-light",
        "--points-per-joint",
        "1",
    ]);
    assert!(e.contains("points_per_joint"), "{e}");
    let e = fails(&["tune", "admittance", "heavy-lift-light", "--q", "0,1"]);
    assert!(e.contains("--q") && e.contains("6 values"), "{e}");
    // the mid-range pose has the wrist singular (q5 = 0)
    let e = fails(&[
        "tune",
        "admittance",
        "heavy-lift-light",
        "--q",
        "0,-1.0471975511965979,1.124,1.0035643198967394,0,1.5707963267948966",
    ]);
    assert!(e.contains("singular") || e.contains("degenerate"), "{e}");
    let e = fails(&[
        "tune",
        "admittance",
        "heavy-lift-light",
        "--q",
        "9,0,1,1,0.5,0",
    ]);
    assert!(e.contains("joint limits"), "{e}");
    let e = fails(&[
        "tune",
        "admittance",
        "adept-one",
        "--translation-axis",
        "vz",
        "--rotation-axis",
        "wx",
        "--preset",
        "full-scale",
    ]);
    assert!(e.contains("wx is not a task axis"), "{e}");

    // logs
    let dir = temp_dir("err");
    let e = fails(&["tune", "environment", "/nonexistent/log.csv"]);
    assert!(e.contains("/nonexistent/log.csv"), "{e}");
    let empty = write(&dir, "empty.csv", "");
    assert!(fails(&["tune", "environment", &empty]).contains("no header"));
    let malformed = write(
        &dir,
        "bad.csv",
        "time,contact_force,position\n0,1,2\n0.001,abc,2\n",
    );
    let e = fails(&["tune", "environment", &malformed]);
    assert!(
        e.contains("line 3") && e.contains("contact_force") && e.contains("abc"),
        "{e}"
    );
    let ragged = write(&dir, "ragged.csv", "time,contact_force,position\n0,1\n");
    assert!(fails(&["tune", "environment", &ragged]).contains("2 fields"));
    let mut short = String::from("time,contact_force,position\n");
    for i in 0..5 {
        short.push_str(&format!(
            "{},{},{}\n",
            i as f64 * 1e-3,
            10.0 + i as f64,
            1e-5 * i as f64
        ));
    }
    let short = write(&dir, "short.csv", &short);
    let e = fails(&["tune", "environment", &short, "--json"]);
    assert!(
        e.contains("only 5 samples") && e.contains("at least 20"),
        "{e}"
    );
    let missing = write(&dir, "missing.csv", "time,force,position\n0,1,2\n");
    let e = fails(&["tune", "environment", &missing]);
    assert!(
        e.contains("missing column `contact_force`") && e.contains("force"),
        "{e}"
    );
    // a log without an oscillation (a ramp): says what is missing
    let mut ramp = String::from("time,contact_force,position\n");
    for i in 0..200 {
        let x = 1e-6 * i as f64;
        ramp.push_str(&format!("{},{},{}\n", i as f64 * 1e-3, 1e6 * x, x));
    }
    let ramp = write(&dir, "ramp.csv", &ramp);
    let e = fails(&["tune", "environment", &ramp]);
    assert!(e.contains("oscillation"), "{e}");
    let e = fails(&["tune", "environment", &ramp, "--settle-fraction", "0.95"]);
    assert!(e.contains("settle_fraction"), "{e}");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn sampled_figures_sit_beside_the_continuous_ones_and_follow_the_loop() {
    // full scale: both axes have margins and a finite admittance where the sampled loop goes
    // unstable, although the continuous model never does; the thesis's gain is stable
    let v = json(&["tune", "admittance", "heavy-lift-light", "--json"]);
    assert_eq!(num(&v["sampled"]["period_s"]), 1e-3);
    let crit = |v: &Value, axis: &str| num(&v[axis]["sampled"]["critical_admittance"]);
    for axis in ["translation", "rotation"] {
        let a = &v[axis];
        assert!(a["instability_admittance"].is_null(), "{axis}");
        let s = &a["sampled"];
        assert_eq!(s["stable"], true, "{axis}: {s}");
        assert!(num(&s["gain_margin"]) > 1.0 && num(&s["phase_margin_deg"]) > 0.0);
        // the gain margin is the factor on K_A to the critical admittance
        let ratio = crit(&v, axis) / num(&a["admittance_gain"]);
        assert!(
            (ratio / num(&s["gain_margin"]) - 1.0).abs() < 0.05,
            "{axis}: {s}"
        );
        assert!(crit(&v, axis) > num(&a["max_stable_admittance"]));
    }
    // a computation delay costs phase: the loop goes unstable at a lower admittance (and
    // with 10 ms the Table 13 force loops themselves are unstable: at every K_A)
    let d = json(&[
        "tune",
        "admittance",
        "heavy-lift-light",
        "--json",
        "--delay-samples",
        "2",
    ]);
    assert!(crit(&d, "translation") < crit(&v, "translation"));
    assert!(
        num(&d["translation"]["sampled"]["gain_margin"])
            < num(&v["translation"]["sampled"]["gain_margin"])
    );
    let d = json(&[
        "tune",
        "admittance",
        "heavy-lift-light",
        "--json",
        "--delay-samples",
        "10",
    ]);
    assert_eq!(d["translation"]["sampled"]["stable"], false);
    // the AdeptOne runs at 200 Hz without actuator lag
    let a = json(&["tune", "admittance", "adept-one", "--json"]);
    assert_eq!(num(&a["sampled"]["period_s"]), 5e-3);
    assert_eq!(a["translation"]["sampled"]["actuator_lag_s"], 0.0);
    assert!(crit(&a, "translation") > num(&a["translation"]["admittance_gain"]));
    // joints: the K_P at which each tuned joint goes unstable is above its K_P
    let j = json(&["tune", "joints", "adept-one", "--json"]);
    for joint in j["joints"].as_array().unwrap() {
        let kp = num(&joint["gains"]["kp"]);
        assert!(num(&joint["sampled"]["critical_kp"]) > kp, "{joint}");
        assert!(num(&joint["sampled"]["gain_margin"]) > 1.0);
    }
}
