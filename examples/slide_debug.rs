use fallgen::performer::ground::{Stance, foot_point};
fn main() {
    let o = fallgen::ontology::Ontology::falls();
    let dir = std::path::Path::new("/tmp/ds");
    let bodies = fallgen::dataset::load_bodies(std::path::Path::new("data/bodies")).unwrap();
    let m = fallgen::dataset::read_manifest(dir).unwrap();
    let which: usize = std::env::args().nth(1).unwrap().parse().unwrap();
    let t = &m.trials[which];
    let clip = fallgen::dataset::load_trial(&o, dir, t).unwrap();
    let b = &bodies[&t.body];
    let mut st = Stance::new(&b.rest);
    let fks: Vec<_> =
        (0..clip.frame_count()).map(|f| fallgen::kinematics::forward(&b.rest, &clip.frame(f))).collect();
    let bearing: Vec<[bool; 2]> = fks.iter().map(|fk| st.step(&fk.positions)).collect();
    println!("{:?}", t.phases);
    for f in 0..clip.frame_count() - 1 {
        let mut s = String::new();
        let mut big = false;
        for side in 0..2 {
            let (pa, ya) = foot_point(&fks[f].positions, side);
            let (pc, _) = foot_point(&fks[f + 1].positions, side);
            let v = (pc - pa).length() * 30.0;
            let both = bearing[f][side] && bearing[f + 1][side];
            if both && v > 0.3 {
                big = true;
            }
            s += &format!(" {}{:.2}/{:.3}", if both { "*" } else { " " }, v, ya);
        }
        if big || std::env::args().nth(2).is_some() {
            println!("{f:3} pelvis {:.2} {}", fks[f].positions[0].y, s);
        }
    }
}
