//! The evaluation: the shipped recognizer reproduces the held-out accuracy its file reports
//! and reads the data far above chance, and a short run of the table gives finite numbers
//! in every cell.

use std::path::Path;

use fallgen::eval::{Evaluation, RecognizerWeights, held_out};
use fallgen::ontology::Ontology;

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
    let table = Evaluation { o: &o, dir: &dir, bodies: &bodies, recognizer: &rec, repetitions: 2, seed: 1 }
        .run(&[("concat".to_string(), &w)], &mut |_| {})
        .unwrap();
    assert_eq!(table.rows.len(), 2);
    for r in &table.rows {
        assert!(r.fid.mean.is_finite() && r.fid.mean >= 0.0);
        assert!((0.0..=1.0).contains(&r.accuracy.mean));
        assert!(r.diversity.mean > 0.0 && r.multimodality.mean > 0.0);
        assert_eq!(r.head_accuracy.len(), 7);
        let p = &r.plausibility;
        assert!(p.jerk.is_finite() && p.foot_slide.is_finite() && p.boundary_jump.is_finite());
    }
    // The generated falls are settled on the floor.
    assert!(table.rows[1].plausibility.floor_depth < 0.02);
    let md = table.markdown();
    assert!(md.contains("| concat |") && md.contains("FID"));
    assert!(table.svg().starts_with("<svg"));
}
