//! Commands of the evaluation: the recognizer, the table, the loss curves.

use std::path::PathBuf;

use anyhow::Context;
use clap::Subcommand;
use fallgen::eval::{self, RecognizerWeights};
use fallgen::score::ontology::Ontology;
use fallgen::vae::weights::with_ext;

use crate::args::{self, Critic, Data, Dataset};
use crate::say;

#[derive(Subcommand)]
pub enum Command {
    /// Train the evaluation's recognizer (ST-GCN, one head per attribute group) on the
    /// training split; prints its held-out accuracy per head.
    TrainRecognizer {
        #[arg(long, default_value = fallgen::vae::weights::RECOGNIZER)]
        out: PathBuf,
        #[arg(long)]
        epochs: Option<usize>,
        #[command(flatten)]
        data: Data,
    },
    /// The shipped recognizer on the held-out real trials: each head's accuracy and confusion
    /// matrix (which values it takes for which).
    Recognize {
        #[arg(long, default_value = fallgen::vae::weights::RECOGNIZER)]
        weights: PathBuf,
        #[command(flatten)]
        dataset: Dataset,
    },
    /// The evaluation table (Real, ACTOR baseline, ours by addition and by concatenation) from
    /// the shipped weights: writes OUT.md, OUT.svg and OUT.json.
    Eval {
        #[arg(long, default_value = "docs/eval")]
        out: PathBuf,
        #[arg(long, default_value_t = 20)]
        repetitions: usize,
        #[arg(long, default_value = "weights")]
        weights: PathBuf,
        /// Also a row of the concatenation model drawing this many candidates a phase and
        /// keeping the one the critic reads best (1: no such row).
        #[arg(long, default_value_t = 4)]
        best_of: usize,
        /// Evaluate only these models of the table (weights names, e.g. concat-critic-alone;
        /// repeatable) and the real rows, and put their rows into the table already in
        /// OUT.json in place of their old ones: each model's falls are drawn from streams of
        /// its own, so its rows are what a whole run would give.
        #[arg(long)]
        only: Vec<String>,
        #[command(flatten)]
        critic: Critic,
        #[command(flatten)]
        data: Data,
    },
    /// Draw the loss curves of one or more training logs (CSV) as an SVG chart.
    PlotLosses {
        #[arg(required = true)]
        logs: Vec<PathBuf>,
        #[arg(long, default_value = "docs/losses.svg")]
        out: PathBuf,
    },
}

pub fn run(command: Command) -> anyhow::Result<()> {
    let o = Ontology::falls();
    match command {
        Command::TrainRecognizer { out, epochs, data } => {
            let bodies = data.bodies.load_all()?;
            let mut t = eval::RecognizerTraining::default();
            if let Some(e) = epochs {
                t.epochs = e;
            }
            let total = t.epochs;
            let w = eval::train_recognizer(&o, data.dir(), &bodies, &t, &mut |epoch, loss, acc| {
                eprintln!("epoch {epoch:>3}/{total}  loss {loss:.4}  training accuracy {acc:.3}");
            })?;
            w.write(&out)?;
            for (h, a) in w.meta.heads.iter().zip(&w.meta.held_out_accuracy) {
                say!("{h:<24} held-out accuracy {a:.3}");
            }
            say!("trained in {:.0} s: {}.bin", w.meta.training_seconds, out.display());
        }
        Command::Recognize { weights, dataset: Dataset { dir } } => {
            let rec = RecognizerWeights::read(&weights)?;
            let h = eval::held_out(&o, &dir, &rec.model, rec.meta.training.fps)?;
            for (((name, a), m), (_, _, g)) in
                rec.meta.heads.iter().zip(&h.accuracy).zip(&h.confusion).zip(o.groups())
            {
                say!("{name}: held-out accuracy {a:.3} (rows: true value, columns: predicted)");
                let w = g.values.iter().map(|v| v.name.len()).max().unwrap_or(4).max(4);
                let cells = |row: Vec<String>| row.join(" ");
                say!("  {:w$} {}", "", cells(g.values.iter().map(|v| format!("{:>5.5}", v.name)).collect()));
                for (v, row) in g.values.iter().zip(m) {
                    say!("  {:w$} {}", v.name, cells(row.iter().map(|c| format!("{c:>5}")).collect()));
                }
            }
            say!("misread trials:");
            for m in &h.misreads {
                say!(
                    "  {} {}: {} read as {} ({})",
                    m.trial,
                    rec.meta.heads[m.head],
                    m.truth,
                    m.predicted,
                    m.labels
                );
            }
        }
        Command::Eval { out, repetitions, weights, best_of, only, critic, data } => {
            let bodies = data.bodies.load_all()?;
            let rec = RecognizerWeights::read(&weights.join("recognizer"))?;
            let device = burn::prelude::Device::flex();
            for name in &only {
                if !eval::models::TABLE.iter().any(|(_, file, _)| file == name) {
                    let names: Vec<&str> = eval::models::TABLE.iter().map(|(_, f, _)| *f).collect();
                    anyhow::bail!("--only {name}: not a model of the table ({})", names.join(", "));
                }
            }
            // The table the rows go into, read before anything is evaluated.
            let earlier = if only.is_empty() {
                None
            } else {
                let path = with_ext(&out, "json");
                let text = fallgen::error::read_to_string(&path)?;
                let t: eval::table::Table = serde_json::from_str(&text)
                    .with_context(|| format!("{}: not an evaluation table", path.display()))?;
                if t.repetitions != repetitions.max(1) {
                    anyhow::bail!(
                        "{} has {} repetitions, this run {repetitions}: its rows would not compare",
                        path.display(),
                        t.repetitions
                    );
                }
                Some(t)
            };
            let loaded = eval::models::load_only(&weights, &only, &device)?;
            let critic = if best_of > 1 {
                Some(fallgen::vae::critic::CriticWeights::read(&critic.critic, &device)?)
            } else {
                None
            };
            let models: Vec<eval::ModelRows> =
                loaded.iter().map(|m| m.rows(critic.as_ref().map(|c| (best_of, &c.model)))).collect();
            let started = std::time::Instant::now();
            let table = eval::Evaluation {
                o: &o,
                dir: data.dir(),
                bodies: &bodies,
                recognizer: &rec,
                repetitions,
                seed: 2024,
            }
            .run(&models, &mut |what| {
                eprintln!("evaluating {what} ({:.0} s)", started.elapsed().as_secs_f32());
            })?;
            let table = match earlier {
                Some(t) => t.with_rows_of(table),
                None => table,
            };
            let md = table.markdown();
            args::write(&with_ext(&out, "md"), &md)?;
            args::write(&with_ext(&out, "svg"), table.svg())?;
            args::write(&with_ext(&out, "json"), serde_json::to_string_pretty(&table)?)?;
            say!("{md}");
            say!("evaluated in {:.0} s: {}.md", started.elapsed().as_secs_f32(), out.display());
        }
        Command::PlotLosses { logs, out } => {
            let mut series = Vec::new();
            for log in &logs {
                let name = log.display().to_string();
                let text = fallgen::error::read_to_string(log)?;
                let stem = log.file_stem().and_then(|s| s.to_str()).unwrap_or("log");
                for mut s in fallgen::figures::plot::csv_series(&name, &text, &["steps_per_s"])? {
                    if logs.len() > 1 {
                        s.name = format!("{stem} {}", s.name);
                    }
                    series.push(s);
                }
            }
            args::write(
                &out,
                fallgen::figures::plot::log_chart("training losses (log scale)", "epoch", &series),
            )?;
            say!("wrote {}", out.display());
        }
    }
    Ok(())
}
