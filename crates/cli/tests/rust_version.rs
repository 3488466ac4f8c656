//! The workspace's `rust-version` is true: no package in the lock file (the dependencies
//! `cargo build` compiles) declares a newer `rust_version` than the workspace does, and the
//! README states the same version. `cargo metadata` reads the lock file and each package's
//! manifest from the local registry cache (`--offline`: the build already fetched them), for
//! this machine's target.

use std::path::Path;
use std::process::Command;

/// `1.85` and `1.85.0` alike: (major, minor, patch).
fn version(s: &str) -> Vec<u64> {
    let mut v: Vec<u64> = s
        .split('.')
        .map(|x| x.parse().expect("numeric version"))
        .collect();
    v.resize(3, 0);
    v
}

#[test]
fn no_dependency_needs_a_newer_rust_than_the_workspace_declares() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    // This machine's target only: the lock file also lists other platforms' crates (r-efi
    // for UEFI, ...) that a build here never downloads, so `--offline` could not read them.
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let vv = Command::new(rustc)
        .arg("-vV")
        .output()
        .expect("rustc -vV runs");
    let vv = String::from_utf8_lossy(&vv.stdout).into_owned();
    let host = vv
        .lines()
        .find_map(|l| l.strip_prefix("host: "))
        .expect("rustc -vV names the host");
    let out = Command::new(cargo)
        .args(["metadata", "--format-version", "1", "--offline", "--locked"])
        .args(["--filter-platform", host])
        .current_dir(&root)
        .output()
        .expect("cargo metadata runs");
    assert!(
        out.status.success(),
        "cargo metadata: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let packages = meta["packages"].as_array().unwrap();
    let ours = packages
        .iter()
        .find(|p| p["name"] == "heavylift")
        .and_then(|p| p["rust_version"].as_str())
        .expect("the heavylift package declares rust-version");
    let declared = version(ours);
    let mut needs: Vec<(Vec<u64>, String)> = packages
        .iter()
        .filter_map(|p| {
            let rv = p["rust_version"].as_str()?;
            Some((
                version(rv),
                format!(
                    "{} {} ({rv})",
                    p["name"].as_str().unwrap_or("?"),
                    p["version"].as_str().unwrap_or("?")
                ),
            ))
        })
        .collect();
    needs.sort();
    let newest = needs.last().expect("some package declares a rust_version");
    let too_new: Vec<&String> = needs
        .iter()
        .filter(|(v, _)| *v > declared)
        .map(|(_, n)| n)
        .collect();
    assert!(
        too_new.is_empty(),
        "the workspace declares rust-version {ours} but these need newer: {too_new:?}"
    );
    // Kept tight, not just sufficient: the declared version is what the newest needs.
    assert_eq!(
        declared[..2],
        newest.0[..2],
        "rust-version {ours} is higher than any package needs (the newest requirement: {})",
        newest.1
    );
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let minor = format!("{}.{}", declared[0], declared[1]);
    assert!(
        readme.contains(&format!("Rust toolchain ({minor} or newer)")),
        "README should state the toolchain: Rust {minor} or newer"
    );
}
