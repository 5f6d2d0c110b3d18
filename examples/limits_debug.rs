fn main() {
    let o = fallgen::ontology::Ontology::falls();
    let bodies = fallgen::dataset::load_bodies(std::path::Path::new("data/bodies")).unwrap();
    let plans = fallgen::dataset::plan(&o, 160, 2024);
    let mut counts = [0usize; 24];
    let mut worst_jump = (0.0f32, 0, 0, 0);
    for (i, p) in plans.iter().enumerate() {
        let clip = fallgen::dataset::perform_trial(&o, p, &bodies).unwrap();
        for (f, r) in clip.rotations.iter().enumerate() {
            for j in 1..24 {
                if !fallgen::skeleton::within_limits(j, r[j]) {
                    counts[j] += 1;
                    if counts[j] < 2 {
                        println!(
                            "trial {i} frame {f} {} aa {:?}",
                            fallgen::skeleton::JOINT_NAMES[j],
                            fallgen::rotation::quat_to_axis_angle(r[j])
                        );
                    }
                }
            }
        }
        let b = &bodies[&p.body];
        let mut tj = (0.0f32, 0, 0);
        for f in 0..clip.frame_count() - 1 {
            let a = fallgen::kinematics::forward(&b.rest, &clip.frame(f));
            let c = fallgen::kinematics::forward(&b.rest, &clip.frame(f + 1));
            for j in 0..24 {
                let d = (c.positions[j] - a.positions[j]).length();
                if d > tj.0 {
                    tj = (d, f, j);
                }
            }
        }
        if tj.0 > 0.25 {
            let ph = clip.phase_at(tj.1).map(|p| p.phase.clone()).unwrap_or_default();
            println!(
                "jump {:.2} trial {i} frame {} joint {} in {ph} labels {}",
                tj.0,
                tj.1,
                fallgen::skeleton::JOINT_NAMES[tj.2],
                o.describe(&p.labels)
            );
        }
        for f in 0..clip.frame_count() - 1 {
            let a = fallgen::kinematics::forward(&b.rest, &clip.frame(f));
            let c = fallgen::kinematics::forward(&b.rest, &clip.frame(f + 1));
            for j in 0..24 {
                let d = (c.positions[j] - a.positions[j]).length();
                if d > worst_jump.0 {
                    worst_jump = (d, i, f, j);
                }
            }
        }
    }
    for j in 0..24 {
        if counts[j] > 0 {
            println!("{} {}", fallgen::skeleton::JOINT_NAMES[j], counts[j]);
        }
    }
    let (d, i, f, j) = worst_jump;
    println!(
        "worst jump {d:.3} trial {i} frame {f} joint {} phases {:?} labels {}",
        fallgen::skeleton::JOINT_NAMES[j],
        fallgen::dataset::perform_trial(&o, &plans[i], &bodies)
            .unwrap()
            .phases
            .iter()
            .map(|p| (p.start, p.end))
            .collect::<Vec<_>>(),
        o.describe(&plans[i].labels)
    );
}
