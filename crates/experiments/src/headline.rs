//! Headline metrics: the few figures of each experiment a reader should see first, declared
//! in the experiment's TOML and shown in the report's headline table and the README's
//! results table (both generated from here, so they cannot disagree):
//!
//! ```toml
//! [[headline]]
//! metric = "steady_contact_force_n"   # a metric the run records
//! label = "steady contact force"      # a few words
//! display = "mm"                      # optional display unit (mm, cm, cm², deg, %, ms)
//! ```
//!
//! The thesis's value is the `[[thesis.values]]` entry of the same metric; the status is
//! that of the checks that name the metric.

use serde::{Deserialize, Serialize};

use crate::display;
use crate::thesis::thesis_section;
use crate::{ExperimentConfig, ExperimentEntry, MetricValue, Outcome};

/// One `[[headline]]` entry of an experiment's TOML.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Headline {
    /// The metric, by its dotted name.
    pub metric: String,
    /// What it is, in a few words.
    pub label: String,
    /// Unit to show it in instead of the metric's own ([`display::conversion`]).
    #[serde(default)]
    pub display: Option<String>,
}

/// The `[[headline]]` entries of a configuration (empty when there are none).
pub fn headlines(config: &ExperimentConfig) -> Result<Vec<Headline>, String> {
    match config.table.get("headline") {
        None => Ok(Vec::new()),
        Some(v) => Vec::<Headline>::deserialize(v.clone())
            .map_err(|e| format!("{}: [[headline]]: {e}", config.name)),
    }
}

/// What the checks on a headline metric say.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Status {
    /// Every check that names the metric passed.
    Pass,
    /// A check that names the metric failed.
    Fail,
    /// No check names the metric.
    NotChecked,
    /// The run did not record the metric, or the experiment errored.
    Missing,
}

impl Status {
    /// The word shown in tables.
    pub fn word(self) -> &'static str {
        match self {
            Status::Pass => "pass",
            Status::Fail => "FAIL",
            Status::NotChecked => "not checked",
            Status::Missing => "missing",
        }
    }
}

/// One row of the headline table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// Experiment name.
    pub experiment: String,
    /// Thesis section.
    pub section: String,
    /// The headline's label.
    pub label: String,
    /// The metric.
    pub metric: String,
    /// heavylift's value with its unit (`—` when not recorded).
    pub value: String,
    /// The thesis's value with its unit, or its qualitative statement (empty when none).
    pub thesis: String,
    /// Where in the thesis.
    pub source: String,
    /// Checks on the metric.
    pub status: Status,
}

/// Whether check `name` is about `metric`: the metric appears in it as a whole token.
fn names_metric(check: &str, metric: &str) -> bool {
    check
        .split(|c: char| c.is_whitespace() || "|()<>=!,".contains(c))
        .any(|t| t == metric)
}

/// The headline rows of one experiment. `outcome` is `None` when the run errored (or has
/// not run): the rows then show the declared figures with no values.
pub fn rows(
    entry: &ExperimentEntry,
    config: &ExperimentConfig,
    outcome: Option<&Outcome>,
) -> Result<Vec<Row>, String> {
    let thesis = thesis_section(config).map_err(|e| format!("{}: [thesis]: {e}", entry.name))?;
    let mut out = Vec::new();
    for h in headlines(config)? {
        let recorded = outcome.and_then(|o| Some((o.metrics.get(&h.metric)?, o.unit(&h.metric)?)));
        let metric_unit = recorded.map(|(_, u)| u);
        let value = match recorded {
            Some((v, u)) => {
                let (v, u) = display::convert(*v, u, h.display.as_deref());
                display::with_unit(&v, &u)
            }
            None => "—".into(),
        };
        let tv = thesis.values.iter().find(|t| t.metric == h.metric);
        let thesis_text = match tv {
            Some(t) => match (t.value, &t.text) {
                (Some(x), _) => {
                    // Show the thesis's number in the headline's display unit when it is in
                    // the metric's own unit.
                    // Without a run (`outcome` None) the metric's unit is taken to be the
                    // thesis's, so the table's thesis column is the same either way.
                    let conv = match (metric_unit.or(Some(t.unit.as_str())), h.display.as_deref()) {
                        (Some(mu), Some(d)) if mu == t.unit => {
                            display::conversion(mu, d).map(|k| (k, d))
                        }
                        _ => None,
                    };
                    let (x, u) = match conv {
                        Some((k, d)) => (x * k, d.to_string()),
                        None => (x, t.unit.clone()),
                    };
                    display::with_unit(&MetricValue::Number(x), &u)
                }
                (None, Some(text)) => text.clone(),
                (None, None) => String::new(),
            },
            None => String::new(),
        };
        let status = match (outcome, recorded) {
            (Some(o), Some(_)) => {
                let related: Vec<bool> = o
                    .checks
                    .iter()
                    .filter(|c| names_metric(&c.name, &h.metric))
                    .map(|c| c.pass)
                    .collect();
                if related.is_empty() {
                    Status::NotChecked
                } else if related.iter().all(|p| *p) {
                    Status::Pass
                } else {
                    Status::Fail
                }
            }
            _ => Status::Missing,
        };
        out.push(Row {
            experiment: entry.name.to_string(),
            section: entry.section.to_string(),
            label: h.label.clone(),
            metric: h.metric.clone(),
            value,
            thesis: thesis_text,
            source: tv.map(|t| t.source.clone()).unwrap_or_default(),
            status,
        });
    }
    Ok(out)
}

/// The first line of the generated block in the README.
pub const README_BEGIN: &str =
    "<!-- headline:begin (generated by `heavylift report`; do not edit by hand) -->";
/// The last line of the generated block in the README.
pub const README_END: &str = "<!-- headline:end -->";

fn md_cell(s: &str) -> String {
    s.replace('|', "\\|")
}

/// The headline table as Markdown, between [`README_BEGIN`] and [`README_END`]: the block
/// the README shows and `heavylift report --readme` rewrites.
pub fn markdown(rows: &[Row]) -> String {
    let mut s = String::new();
    s.push_str(README_BEGIN);
    s.push('\n');
    s.push_str("| experiment (thesis) | figure | heavylift | thesis | status |\n");
    s.push_str("|---|---|---|---|---|\n");
    let mut last = "";
    for r in rows {
        let exp = if r.experiment != last {
            format!("{} ({})", r.experiment, r.section)
        } else {
            String::new()
        };
        last = &r.experiment;
        let thesis = match (r.thesis.is_empty(), r.source.is_empty()) {
            (true, _) => "—".to_string(),
            (false, true) => r.thesis.clone(),
            (false, false) => format!("{} ({})", r.thesis, r.source),
        };
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} |\n",
            md_cell(&exp),
            md_cell(&r.label),
            md_cell(&r.value),
            md_cell(&thesis),
            r.status.word()
        ));
    }
    s.push_str(README_END);
    s.push('\n');
    s
}

/// `text` with its block between [`README_BEGIN`] and [`README_END`] replaced by `block`
/// (from [`markdown`]); an error when the markers are missing.
pub fn replace_block(text: &str, block: &str) -> Result<String, String> {
    let begin = text
        .find(README_BEGIN)
        .ok_or("no `<!-- headline:begin` marker")?;
    let end = text[begin..]
        .find(README_END)
        .map(|i| begin + i + README_END.len())
        .ok_or("no `<!-- headline:end -->` marker after the begin marker")?;
    let end = if text[end..].starts_with('\n') {
        end + 1
    } else {
        end
    };
    Ok(format!("{}{}{}", &text[..begin], block, &text[end..]))
}

/// The block between the markers in `text`, markers included.
pub fn block(text: &str) -> Option<&str> {
    let begin = text.find(README_BEGIN)?;
    let end = begin + text[begin..].find(README_END)? + README_END.len();
    let end = if text[end..].starts_with('\n') {
        end + 1
    } else {
        end
    };
    Some(&text[begin..end])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_names_match_whole_metric_tokens_only() {
        assert!(names_metric("steady_error_pct < 5", "steady_error_pct"));
        assert!(names_metric(
            "|breakaway_error_pct.j1| < 3",
            "breakaway_error_pct.j1"
        ));
        assert!(!names_metric("steady_error_pct.k1 < 5", "steady_error_pct"));
    }

    #[test]
    fn the_readme_block_is_replaced_between_its_markers() {
        let text = format!("intro\n{README_BEGIN}\nold\n{README_END}\ntail\n");
        let new = format!("{README_BEGIN}\nnew\n{README_END}\n");
        let out = replace_block(&text, &new).unwrap();
        assert_eq!(out, format!("intro\n{new}tail\n"));
        assert_eq!(block(&out), Some(new.as_str()));
        assert!(replace_block("no markers", &new).is_err());
    }
}
