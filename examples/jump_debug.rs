fn main() {
    let o = fallgen::ontology::Ontology::falls();
    let bodies = fallgen::dataset::load_bodies(std::path::Path::new("data/bodies")).unwrap();
    let plans = fallgen::dataset::plan(&o, 160, 2024);
    let i: usize = std::env::args().nth(1).unwrap().parse().unwrap();
    let f0: usize = std::env::args().nth(2).unwrap().parse().unwrap();
    let p = &plans[i];
    let clip = fallgen::dataset::perform_trial(&o, p, &bodies).unwrap();
    let b = &bodies[&p.body];
    for f in f0 - 3..f0 + 3 {
        let a = fallgen::kinematics::forward(&b.rest, &clip.frame(f));
        println!(
            "{f} lhand {:?} rhand {:?} pelvis {:?} lsh {:?}",
            a.positions[22],
            a.positions[23],
            a.positions[0],
            fallgen::rotation::quat_to_axis_angle(clip.rotations[f][16])
        );
    }
}
