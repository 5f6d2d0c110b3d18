//! The evaluation table: a row per model (over its training seeds) and per diagnostic, as
//! Markdown (docs/eval.md), SVG bars (docs/eval.svg) and JSON (docs/eval.json).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::metrics::Interval;
use super::plausibility::{self, PlausibilitySummary};

/// One row of the table. For a model trained with several seeds, each interval's mean is the
/// mean over seeds, its ± the mean of the seeds' sampling intervals, and `range` the lowest
/// and highest seed's mean.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Row {
    pub name: String,
    pub fid: Interval,
    /// All heads right at once.
    pub accuracy: Interval,
    pub head_accuracy: Vec<Interval>,
    pub diversity: Interval,
    pub multimodality: Interval,
    pub plausibility: PlausibilitySummary,
    /// Share of falls whose label signature passes (`dataset::check`), per signature
    /// (the first repetition's falls).
    #[serde(default)]
    pub signatures: BTreeMap<String, f32>,
    /// Share of falls whose skin went more than 2 cm below the floor before settling.
    #[serde(default)]
    pub below_floor_before_settling: f32,
    /// Training seeds behind the row (empty for real data).
    #[serde(default)]
    pub seeds: Vec<u64>,
    /// Lowest and highest seed mean of FID, all-heads accuracy and diversity.
    #[serde(default)]
    pub range: Option<SeedRange>,
    /// A diagnostic row (not one of the compared models' plain sampling).
    #[serde(default)]
    pub diagnostic: bool,
}

#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct SeedRange {
    pub fid: (f32, f32),
    pub accuracy: (f32, f32),
    pub diversity: (f32, f32),
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Table {
    pub heads: Vec<String>,
    pub repetitions: usize,
    pub generated_per_repetition: usize,
    pub rows: Vec<Row>,
}

/// A model's rows over its training seeds: means over seeds, the seeds' mean sampling
/// interval, and the range of the seed means.
pub(super) fn combine_seeds(name: &str, rows: Vec<Row>) -> Row {
    if rows.len() == 1 {
        let mut r = rows.into_iter().next().expect("one row");
        r.name = name.to_string();
        return r;
    }
    let n = rows.len().max(1) as f32;
    let avg = |f: &dyn Fn(&Row) -> Interval| Interval {
        mean: rows.iter().map(|r| f(r).mean).sum::<f32>() / n,
        ci95: rows.iter().map(|r| f(r).ci95).sum::<f32>() / n,
    };
    let span = |f: &dyn Fn(&Row) -> f32| {
        rows.iter().map(f).fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), x| (lo.min(x), hi.max(x)))
    };
    let heads = rows.first().map_or(0, |r| r.head_accuracy.len());
    let mut signatures: BTreeMap<String, f32> = BTreeMap::new();
    for r in &rows {
        for (k, v) in &r.signatures {
            *signatures.entry(k.clone()).or_default() += v / n;
        }
    }
    Row {
        name: name.to_string(),
        fid: avg(&|r| r.fid),
        accuracy: avg(&|r| r.accuracy),
        head_accuracy: (0..heads).map(|h| avg(&|r| r.head_accuracy[h])).collect(),
        diversity: avg(&|r| r.diversity),
        multimodality: avg(&|r| r.multimodality),
        plausibility: plausibility::mean_of(&rows.iter().map(|r| r.plausibility.clone()).collect::<Vec<_>>()),
        signatures,
        below_floor_before_settling: rows.iter().map(|r| r.below_floor_before_settling).sum::<f32>() / n,
        seeds: rows.iter().flat_map(|r| r.seeds.clone()).collect(),
        range: Some(SeedRange {
            fid: span(&|r| r.fid.mean),
            accuracy: span(&|r| r.accuracy.mean),
            diversity: span(&|r| r.diversity.mean),
        }),
        diagnostic: false,
    }
}

impl Table {
    /// This table with `newer`'s rows in place of its rows of the same name; those it lacks
    /// go at the end, in `newer`'s order (a model new to the table is the last of its list).
    pub fn with_rows_of(mut self, newer: Table) -> Table {
        for row in newer.rows {
            match self.rows.iter_mut().find(|r| r.name == row.name) {
                Some(old) => *old = row,
                None => self.rows.push(row),
            }
        }
        self
    }

    /// The table as a picture: FID, all-heads accuracy and diversity per row, with intervals.
    pub fn svg(&self) -> String {
        let names: Vec<&str> = self.rows.iter().map(|r| r.name.as_str()).collect();
        let col = |f: &dyn Fn(&Row) -> Interval| self.rows.iter().map(f).map(|i| (i.mean, i.ci95)).collect();
        crate::figures::plot::bar_panels(
            &format!("fallgen evaluation ({} repetitions, recognizer features)", self.repetitions),
            &names,
            &[
                ("FID (lower is better)", col(&|r| r.fid)),
                ("accuracy, all heads (higher)", col(&|r| r.accuracy)),
                ("diversity (near real)", col(&|r| r.diversity)),
                ("multimodality (near real)", col(&|r| r.multimodality)),
            ],
        )
    }

    /// The table as Markdown: the recognizer metrics, per-head accuracy, plausibility, the
    /// label signatures. Diagnostic rows are in italics.
    pub fn markdown(&self) -> String {
        let iv = |i: &Interval, d: usize| {
            if i.ci95 > 0.0 {
                format!("{:.*} ± {:.*}", d, i.mean, d, i.ci95)
            } else {
                format!("{:.*}", d, i.mean)
            }
        };
        let span = |r: (f32, f32), d: usize| format!(" [{:.*}–{:.*}]", d, r.0, d, r.1);
        let name = |r: &Row| {
            let seeds = if r.seeds.len() > 1 {
                format!(" (seeds {})", r.seeds.iter().map(ToString::to_string).collect::<Vec<_>>().join(", "))
            } else if r.seeds.len() == 1 {
                format!(" (seed {})", r.seeds[0])
            } else {
                String::new()
            };
            if r.diagnostic { format!("*{}{seeds}*", r.name) } else { format!("{}{seeds}", r.name) }
        };
        let mut s = String::new();
        s += "| | FID ↓ | Accuracy, all heads ↑ | Diversity → | Multimodality → |\n|---|---|---|---|---|\n";
        for r in &self.rows {
            let (fr, ar, dr) = r.range.map_or((String::new(), String::new(), String::new()), |x| {
                (span(x.fid, 1), span(x.accuracy, 3), span(x.diversity, 2))
            });
            s += &format!(
                "| {} | {}{fr} | {}{ar} | {}{dr} | {} |\n",
                name(r),
                iv(&r.fid, 2),
                iv(&r.accuracy, 3),
                iv(&r.diversity, 2),
                iv(&r.multimodality, 2)
            );
        }
        s += "\nPer-head accuracy ↑\n\n| |";
        for h in &self.heads {
            s += &format!(" {h} |");
        }
        s += "\n|---|";
        s += &"---|".repeat(self.heads.len());
        s += "\n";
        for r in &self.rows {
            s += &format!("| {} |", name(r));
            for a in &r.head_accuracy {
                s += &format!(" {} |", iv(a, 2));
            }
            s += "\n";
        }
        s += "\nPlausibility (means over clips; for the models, the first repetition's falls)\n\n";
        s += "| | floor depth (m) ↓ | self-penetration (m) ↓ | foot slide (m/s) ↓ | frames beyond joint limits ↓ | jerk (m/s³) | boundary jump (× typical step) ↓ | ends lying still ↑ | > 2 cm below the floor before settling ↓ |\n|---|---|---|---|---|---|---|---|---|\n";
        for r in &self.rows {
            let p = &r.plausibility;
            s += &format!(
                "| {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.1} | {:.2} | {:.2} | {:.2} |\n",
                name(r),
                p.floor_depth,
                p.self_depth,
                p.foot_slide,
                p.limit_frames,
                p.jerk,
                p.boundary_jump,
                p.ends_lying_still,
                r.below_floor_before_settling
            );
        }
        let keys: Vec<&String> = {
            let mut k: Vec<&String> = self.rows.iter().flat_map(|r| r.signatures.keys()).collect();
            k.sort();
            k.dedup();
            k
        };
        if !keys.is_empty() {
            s += "\nLabel signatures (`dataset check`'s measures, read at the models' 15 fps): share of falls asked for that value whose signature passes ↑\n\n| |";
            for k in &keys {
                s += &format!(" {k} |");
            }
            s += "\n|---|";
            s += &"---|".repeat(keys.len());
            s += "\n";
            for r in &self.rows {
                s += &format!("| {} |", name(r));
                for k in &keys {
                    s += &r.signatures.get(*k).map_or(" – |".to_string(), |v| format!(" {v:.2} |"));
                }
                s += "\n";
            }
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(rows: &[(&str, f32)]) -> Table {
        let i = |mean| Interval { mean, ci95: 0.0 };
        Table {
            heads: Vec::new(),
            repetitions: 20,
            generated_per_repetition: 1,
            rows: rows
                .iter()
                .map(|&(name, fid)| Row {
                    name: name.into(),
                    fid: i(fid),
                    accuracy: i(0.0),
                    head_accuracy: Vec::new(),
                    diversity: i(0.0),
                    multimodality: i(0.0),
                    plausibility: Default::default(),
                    signatures: BTreeMap::new(),
                    below_floor_before_settling: 0.0,
                    seeds: Vec::new(),
                    range: None,
                    diagnostic: false,
                })
                .collect(),
        }
    }

    /// A partial run's rows replace their namesakes where they stand; the others stay.
    #[test]
    fn a_partial_run_replaces_its_rows_and_adds_new_ones_at_the_end() {
        let old = table(&[("Real", 1.0), ("A", 2.0), ("A, best of 4", 3.0), ("B", 4.0)]);
        let newer = table(&[("Real", 1.0), ("A", 20.0), ("A, best of 4", 30.0), ("C", 5.0)]);
        let got: Vec<(String, f32)> =
            old.with_rows_of(newer).rows.into_iter().map(|r| (r.name, r.fid.mean)).collect();
        let want = [("Real", 1.0), ("A", 20.0), ("A, best of 4", 30.0), ("B", 4.0), ("C", 5.0)];
        assert_eq!(got, want.map(|(n, f)| (n.to_string(), f)));
    }
}
