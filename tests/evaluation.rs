//! The evaluation: the shipped recognizer reproduces the held-out accuracy its file reports
//! and reads the data far above chance, and a short run of the table gives finite numbers
//! in every cell.

use std::path::Path;

use fallgen::eval::{Evaluation, ModelRows, RecognizerWeights, SeedModel, held_out};
use fallgen::score::ontology::Ontology;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn the_recognizer_reproduces_its_held_out_accuracy() {
    let o = Ontology::falls();
    let dir = root().join("data/dataset");
    let rec = RecognizerWeights::read(&root().join("weights/recognizer")).unwrap();
    let per = held_out(&o, &dir, &rec.model, rec.meta.training.fps).unwrap().accuracy;
    assert_eq!(per.len(), rec.meta.heads.len());
    for ((h, got), want) in rec.meta.heads.iter().zip(&per).zip(&rec.meta.held_out_accuracy) {
        assert!((got - want).abs() < 1e-6, "{h}: {got} now, {want} recorded");
    }
    // Far above chance on every head.
    for ((h, a), (_, _, g)) in rec.meta.heads.iter().zip(&per).zip(o.groups()) {
        let chance = 1.0 / g.values.len() as f32;
        assert!(*a > chance + 0.3, "{h}: {a} (chance {chance})");
    }
}

#[test]
fn a_short_evaluation_fills_every_cell() {
    let o = Ontology::falls();
    let dir = root().join("data/dataset");
    let bodies = fallgen::dataset::load_bodies(&root().join("data/bodies")).unwrap();
    let rec = RecognizerWeights::read(&root().join("weights/recognizer")).unwrap();
    let w =
        fallgen::vae::weights::Weights::read(&root().join("weights/concat"), &burn::prelude::Device::flex())
            .unwrap();
    let models = [ModelRows {
        name: "concat".to_string(),
        seeds: vec![SeedModel { seed: 7, weights: &w, vae: None }],
        diagnostics: false,
        best_of: None,
    }];
    let table = Evaluation { o: &o, dir: &dir, bodies: &bodies, recognizer: &rec, repetitions: 2, seed: 1 }
        .run(&models, &mut |_| {})
        .unwrap();
    // Real, real smoothed, the model.
    assert_eq!(table.rows.len(), 3);
    for r in &table.rows {
        assert!(r.fid.mean.is_finite() && r.fid.mean >= 0.0);
        assert!((0.0..=1.0).contains(&r.accuracy.mean));
        assert!(r.diversity.mean > 0.0 && r.multimodality.mean > 0.0);
        assert_eq!(r.head_accuracy.len(), 7);
        let p = &r.plausibility;
        assert!(p.jerk.is_finite() && p.foot_slide.is_finite() && p.boundary_jump.is_finite());
    }
    // The generated falls are settled on the floor.
    assert!(table.rows[2].plausibility.floor_depth < 0.02);
    // The real trials pass their own signatures (the dataset check demands it at 30 fps; at
    // the models' 15 fps nearly all still do), and the table reports them for the model too.
    let real = &table.rows[0].signatures;
    assert!(real.len() >= 14, "{real:?}");
    assert!(real.values().all(|&v| v >= 0.75), "{real:?}");
    assert!(!table.rows[2].signatures.is_empty());
    let md = table.markdown();
    assert!(md.contains("| concat (seed 7) |") && md.contains("FID") && md.contains("Label signatures"));
    assert!(table.svg().starts_with("<svg"));
}
