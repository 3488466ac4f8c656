//! The README, the docs and the crate docs refer only to files in the repository: no
//! reference to the development notes outside it (`ARCHITECTURE.md`, `shared/`), and every
//! path they name under `crates/`, `docs/`, `tools/` or `robots/` exists.

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The repository's text files a reader follows references from.
fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        if p.is_dir() {
            if name != "target" && !name.starts_with('.') {
                files(&p, out);
            }
        } else if [".rs", ".md", ".toml", ".sh", ".py"]
            .iter()
            .any(|x| name.ends_with(x))
        {
            out.push(p);
        }
    }
}

#[test]
fn docs_name_only_files_in_the_repository() {
    let root = root();
    let mut all = Vec::new();
    files(&root, &mut all);
    all.push(root.join(".ci/run"));
    assert!(all.len() > 50, "{} files", all.len());
    let mut problems = Vec::new();
    for f in &all {
        let text = std::fs::read_to_string(f).unwrap();
        let rel = f.strip_prefix(&root).unwrap().display().to_string();
        if rel == "crates/cli/tests/docs_refs.rs" {
            continue;
        }
        for bad in ["ARCHITECTURE.md", "/work/shared", "../shared/"] {
            if text.contains(bad) {
                problems.push(format!("{rel}: refers to `{bad}` (outside the repository)"));
            }
        }
        // `shared/...` as a relative path (the workplace's folder beside the repository); an
        // absolute path such as a cluster volume's `/shared/out` is an example, not a file.
        for (i, _) in text.match_indices("shared/") {
            let before = text[..i].chars().last();
            if !before.is_some_and(|c| c.is_alphanumeric() || "/._-".contains(c)) {
                problems.push(format!(
                    "{rel}: refers to `shared/` (outside the repository)"
                ));
            }
        }
        for prefix in ["crates/", "docs/", "tools/", "robots/"] {
            for (i, _) in text.match_indices(prefix) {
                // A path starts the word (not `heavylift/crates/...` or `../crates/`).
                let before = text[..i].chars().last();
                if before.is_some_and(|c| c.is_alphanumeric() || "/._-".contains(c)) {
                    continue;
                }
                let path: String = text[i..]
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || "/._-".contains(*c))
                    .collect();
                let path = path.trim_end_matches(['.', '/']);
                let tail = &text[i + path.len()..];
                // Globs and templates (`robots/*.toml`, `{a,b}.rs`) are not single files.
                if path == prefix.trim_end_matches('/')
                    || tail.starts_with(['*', '{'])
                    || path.contains("NAME")
                {
                    continue;
                }
                if !root.join(path).exists() {
                    problems.push(format!("{rel}: `{path}` does not exist"));
                }
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
