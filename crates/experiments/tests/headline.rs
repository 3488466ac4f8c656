//! The README's results table is the report's headline table: the same experiments, figures
//! and thesis values in the same order (values and status come from a run: `.ci/run`
//! compares them with the report it makes; here the fast plant experiment is run and its
//! rows compared whole). Every experiment declares 1-4 headline figures.

use std::path::Path;

use heavylift_experiments::headline::{self, Status};
use heavylift_experiments::{registry, run_experiment, ExperimentConfig};

fn readme() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../README.md"))
        .expect("README.md")
}

/// The table rows of a generated block, as cells.
fn cells(block: &str) -> Vec<Vec<String>> {
    block
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| experiment (thesis)"))
        .map(|l| {
            l.trim_matches('|')
                .split(" | ")
                .map(|c| c.trim().to_string())
                .collect()
        })
        .collect()
}

const REGENERATE: &str = "regenerate it: cargo run --release -- report --readme README.md";

#[test]
fn every_experiment_declares_its_headline_figures() {
    for e in registry() {
        let c = ExperimentConfig::parse(e.name, e.toml).unwrap();
        let h = headline::headlines(&c).unwrap();
        assert!(
            (1..=4).contains(&h.len()),
            "{}: {} [[headline]] entries (1-4)",
            e.name,
            h.len()
        );
        for x in &h {
            assert!(!x.label.is_empty() && !x.metric.is_empty(), "{}", e.name);
        }
    }
}

#[test]
fn the_readme_table_has_every_declared_figure_with_its_thesis_value() {
    let text = readme();
    let block = headline::block(&text).expect("README has the generated headline block");
    let readme_rows = cells(block);
    let mut expected = Vec::new();
    for e in registry() {
        let c = ExperimentConfig::parse(e.name, e.toml).unwrap();
        expected.extend(headline::rows(e, &c, None).unwrap());
    }
    let declared = cells(&headline::markdown(&expected));
    assert_eq!(
        readme_rows.len(),
        declared.len(),
        "README has {} headline rows, the experiments declare {}: {REGENERATE}",
        readme_rows.len(),
        declared.len()
    );
    for (r, d) in readme_rows.iter().zip(&declared) {
        // experiment, figure, thesis (heavylift's value and the status come from a run).
        for i in [0, 1, 3] {
            assert_eq!(
                r[i], d[i],
                "README row {r:?} vs declared {d:?}: {REGENERATE}"
            );
        }
        assert_ne!(r[2], "—", "{r:?}: a headline figure the run did not record");
        assert_ne!(r[4], "missing", "{r:?}");
    }
}

#[test]
fn the_readme_rows_of_a_fast_experiment_are_its_run() {
    let name = "plant-contact-press";
    let (config, outcome) = run_experiment(name, &[]).unwrap();
    let entry = heavylift_experiments::find(name).unwrap();
    let rows = headline::rows(entry, &config, Some(&outcome)).unwrap();
    assert!(rows.iter().all(|r| r.status != Status::Missing), "{rows:?}");
    let fresh = cells(&headline::markdown(&rows));
    let text = readme();
    let readme_rows = cells(headline::block(&text).unwrap());
    let mine: Vec<&Vec<String>> = readme_rows
        .iter()
        .skip_while(|r| !r[0].starts_with(name))
        .take(fresh.len())
        .collect();
    assert_eq!(
        mine.len(),
        fresh.len(),
        "{name} not in the README table: {REGENERATE}"
    );
    for (r, f) in mine.iter().zip(&fresh) {
        assert_eq!(*r, f, "{REGENERATE}");
    }
}
