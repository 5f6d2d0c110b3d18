use fallgen::performer::ground::foot_point;
fn main() {
    let o = fallgen::ontology::Ontology::falls();
    let bodies = fallgen::dataset::load_bodies(std::path::Path::new("data/bodies")).unwrap();
    let plans = fallgen::dataset::plan(&o, 160, 2024);
    let p = &plans[3];
    let clip = fallgen::dataset::perform_trial(&o, p, &bodies).unwrap();
    let b = &bodies[&p.body];
    for f in 150..160 {
        let a = fallgen::kinematics::forward(&b.rest, &clip.frame(f));
        let (xz, y) = foot_point(&a.positions, 0);
        println!("{f} foot L {xz:?} {y:.3} pelvis {:.3} trans {:?}", a.positions[0].y, clip.trans[f]);
    }
}
