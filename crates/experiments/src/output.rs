//! Writing an outcome to a folder: CSV series, SVG plots, the JSON summary and the run's
//! configuration. Every file is written to a temporary name in the same folder and renamed,
//! so an interrupted run never leaves a truncated file under a final name.

use std::fs;
use std::io::Write;
use std::path::Path;

use crate::{ExperimentConfig, Outcome};

/// Write `contents` to `path` atomically (temporary file in the same folder, fsync, rename).
pub fn write_atomic(path: &Path, contents: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().unwrap_or_else(|| Path::new("."));
    fs::create_dir_all(dir)?;
    let file_name = path.file_name().and_then(|n| n.to_str()).unwrap_or("out");
    let tmp = dir.join(format!(".{file_name}.tmp-{}", std::process::id()));
    {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(contents)?;
        f.sync_all()?;
    }
    fs::rename(&tmp, path)
}

/// Write every series (`NAME.csv`), plot (`*.svg`), `result.json` and `config.toml` of an
/// outcome into `dir`.
pub fn write_outcome(
    dir: &Path,
    outcome: &Outcome,
    config: &ExperimentConfig,
) -> std::io::Result<()> {
    fs::create_dir_all(dir)?;
    for s in &outcome.series {
        write_atomic(&dir.join(format!("{}.csv", s.name)), s.to_csv().as_bytes())?;
    }
    for p in &outcome.plots {
        write_atomic(&dir.join(&p.file), p.svg.as_bytes())?;
    }
    let json = serde_json::to_string_pretty(&outcome.to_json()).unwrap_or_default();
    write_atomic(&dir.join("result.json"), json.as_bytes())?;
    write_atomic(&dir.join("config.toml"), config.to_toml().as_bytes())?;
    Ok(())
}
