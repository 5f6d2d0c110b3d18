//! A preset: everything that makes the fall on screen (labels, body, phase durations, seeds,
//! temperature, camera, playback speed), and its human-readable form in a URL fragment, e.g.
//! `#impact=head.shot&glitch=stumble&fall=release&body=female&seed=7.3.12`.

use crate::motion::body::BodyKind;
use crate::score::ontology::{LabelSet, Ontology};

/// The camera part of a preset: orbit angles in degrees and distance in metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraPreset {
    pub yaw: f32,
    pub pitch: f32,
    pub distance: f32,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Preset {
    pub labels: LabelSet,
    pub body: BodyKind,
    /// Seconds of each phase; `None`: the data's typical length for its labels.
    pub durations: Vec<Option<f32>>,
    /// One seed per phase.
    pub seeds: Vec<u64>,
    /// Scales the latent noise: 0 is the typical fall for the labels, 1 as trained.
    pub temperature: f32,
    pub camera: Option<CameraPreset>,
    pub speed: f32,
    /// Candidates drawn per phase, the one the critic reads best kept (1: plain sampling).
    pub pick: usize,
    /// The fall seen in a mirror (left and right swapped): `mirror=1` in a link.
    pub mirror: bool,
    /// The model the fall needs when it is not the shipped one: a person's own, by its id
    /// (`model=own-1a2b3c4d`).
    pub model: Option<String>,
}

/// Whether `id` can name a model in a link: 1 to 40 lower-case letters, digits and `-`.
pub fn is_model_id(id: &str) -> bool {
    !id.is_empty()
        && id.len() <= 40
        && id.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-')
}

/// Most candidates a phase may draw (each costs one more decoder run).
pub const MAX_PICK: usize = 8;

/// What a preset may ask for (the model's limits and the view's). A link's number past a
/// limit is brought to it, and the notice says what was asked and what is used.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Shortest and longest phase, seconds.
    pub duration: (f32, f32),
    pub temperature: (f32, f32),
    pub speed: (f32, f32),
    /// The camera's pitch, degrees, and its distance, metres.
    pub pitch: (f32, f32),
    pub distance: (f32, f32),
}

impl Default for Limits {
    fn default() -> Self {
        let (lo, hi) = crate::figures::camera::PITCH_RANGE;
        Limits {
            duration: (0.2, 6.0),
            temperature: (0.0, 2.0),
            speed: (0.1, 4.0),
            // Whole degrees inside the orbit's range, so a link's pitch reads back as written.
            pitch: (lo.to_degrees().ceil(), hi.to_degrees().floor()),
            distance: crate::figures::camera::DISTANCE_RANGE,
        }
    }
}

/// A number as a link writes it: two decimals, so that the preset holds what its link says.
fn link_number(x: f32) -> f32 {
    (x * 100.0).round() / 100.0
}

/// A number of a link: refused (`None`, named) when it is not a finite number, brought into
/// `range` when it is past it (named: what was asked, what is used), to two decimals.
fn ranged(what: &str, value: &str, range: (f32, f32), unit: &str, notices: &mut Vec<String>) -> Option<f32> {
    let (lo, hi) = (trim_number(range.0), trim_number(range.1));
    match value.parse::<f32>() {
        Ok(x) if x.is_finite() => {
            let used = link_number(x).clamp(range.0, range.1);
            if used != link_number(x) {
                notices.push(format!(
                    "{what} '{value}' is past the limit ({lo} to {hi}{unit}): {}{unit} is used",
                    trim_number(used)
                ));
            }
            Some(used)
        }
        _ => {
            notices.push(format!("{what} '{value}' is not a number ({lo} to {hi}{unit}): it is left out"));
            None
        }
    }
}

/// Decodes `%xx` escapes (browsers escape some characters in fragments); bad escapes stay.
fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let hex = |c: u8| (c as char).to_digit(16);
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%'
            && i + 2 < b.len()
            && let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2]))
        {
            out.push((h * 16 + l) as u8);
            i += 3;
            continue;
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

fn trim_number(x: f32) -> String {
    let s = format!("{x:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s.is_empty() || s == "-" { "0".into() } else { s.to_string() }
}

impl Preset {
    /// The preset a first visit starts from.
    pub fn default_for(o: &Ontology) -> Preset {
        Preset {
            labels: o.default_labels(),
            body: BodyKind::Male,
            durations: vec![None; o.phases.len()],
            seeds: (1..=o.phases.len() as u64).collect(),
            temperature: 1.0,
            camera: None,
            speed: 1.0,
            pick: 1,
            mirror: false,
            model: None,
        }
    }

    /// Reads a URL fragment (with or without its `#`) over `base`: each part that is
    /// understood applies, each that is not is left out and named in the returned notices.
    pub fn parse_over(base: &Preset, o: &Ontology, limits: &Limits, fragment: &str) -> (Preset, Vec<String>) {
        let mut p = base.clone();
        let mut notices = Vec::new();
        let text = fragment.strip_prefix('#').unwrap_or(fragment);
        // Each key's value as given, to name a key given twice (the last one counts).
        let mut given: Vec<(String, String)> = Vec::new();
        for part in text.split('&').map(percent_decode).filter(|s| !s.trim().is_empty()) {
            let Some((key, value)) = part.split_once('=') else {
                notices.push(format!("'{part}' is not key=value"));
                continue;
            };
            let (key, value) = (key.trim(), value.trim());
            match given.iter_mut().find(|(k, _)| k == key) {
                Some((_, before)) => {
                    notices.push(format!(
                        "{key} is given twice ('{before}', then '{value}'): the second applies over the first"
                    ));
                    *before = value.to_string();
                }
                None => given.push((key.to_string(), value.to_string())),
            }
            if let Some(ph) = o.phase_index(key) {
                p.apply_phase(o, ph, value, &mut notices);
                continue;
            }
            match key {
                "body" => match BodyKind::from_name(value) {
                    Some(b) => p.body = b,
                    None => notices.push(format!("body '{value}': the bodies are male and female")),
                },
                "seed" => {
                    for (i, s) in value.split('.').enumerate() {
                        match (s.parse::<u64>(), i < p.seeds.len()) {
                            (Ok(n), true) => p.seeds[i] = n,
                            (Ok(_), false) => {
                                notices.push(format!(
                                    "seed '{value}': one seed a phase, {} phases",
                                    p.seeds.len()
                                ));
                                break;
                            }
                            (Err(_), _) => notices.push(format!("seed '{s}' is not a whole number")),
                        }
                    }
                }
                "dur" => {
                    for (i, s) in value.split(',').enumerate() {
                        if i >= p.durations.len() {
                            notices.push(format!(
                                "dur '{value}': one duration a phase, {} phases",
                                p.durations.len()
                            ));
                            break;
                        }
                        if s == "auto" || s.is_empty() {
                            p.durations[i] = None;
                            continue;
                        }
                        let what = format!("dur for the {} phase", o.phases[i].name);
                        if let Some(d) = ranged(&what, s, limits.duration, " s", &mut notices) {
                            p.durations[i] = Some(d);
                        }
                    }
                }
                "temp" => {
                    if let Some(t) = ranged("temp", value, limits.temperature, "", &mut notices) {
                        p.temperature = t;
                    }
                }
                "pick" => match value.parse::<u64>() {
                    Ok(k) => {
                        p.pick = (k as usize).clamp(1, MAX_PICK);
                        if p.pick as u64 != k {
                            notices.push(format!(
                                "pick '{value}' is past the limit (1 to {MAX_PICK} candidates a phase): {} is used",
                                p.pick
                            ));
                        }
                    }
                    Err(_) => notices.push(format!(
                        "pick '{value}' is not a whole number (1 to {MAX_PICK} candidates a phase): it is left out"
                    )),
                },
                "model" => match value {
                    "" | "shipped" => p.model = None,
                    v if is_model_id(v) => p.model = Some(v.to_string()),
                    _ => notices.push(format!("model '{value}' is not a model's id (own-1a2b3c4d)")),
                },
                "mirror" => match value {
                    "1" | "true" => p.mirror = true,
                    "0" | "false" => p.mirror = false,
                    _ => notices.push(format!("mirror '{value}': 1 mirrors the fall, 0 does not")),
                },
                "speed" => {
                    if let Some(s) = ranged("speed", value, limits.speed, "x", &mut notices) {
                        p.speed = s;
                    }
                }
                "cam" => {
                    let v: Vec<&str> = value.split(',').collect();
                    let yaw = v.first().and_then(|s| s.parse::<f32>().ok()).filter(|x| x.is_finite());
                    match (v.len(), yaw) {
                        (3, Some(yaw)) => {
                            let mut cam = Vec::new();
                            for (what, s, range, unit) in [
                                ("cam pitch", v[1], limits.pitch, " degrees"),
                                ("cam distance", v[2], limits.distance, " m"),
                            ] {
                                cam.extend(ranged(what, s, range, unit, &mut notices));
                            }
                            if let [pitch, distance] = cam[..] {
                                // Yaw goes round: any angle is one.
                                let yaw = link_number(yaw).rem_euclid(360.0);
                                p.camera = Some(CameraPreset { yaw, pitch, distance });
                            }
                        }
                        _ => notices.push(format!(
                            "cam '{value}': yaw,pitch,distance (degrees, degrees, metres): it is left out"
                        )),
                    }
                }
                _ => notices.push(format!("'{key}' is not part of a preset")),
            }
        }
        (p, notices)
    }

    /// `impact=head.shot`: the words fill the phase's groups; each word is looked up in every
    /// group of the phase, so the order does not matter and groups not named keep their value.
    fn apply_phase(&mut self, o: &Ontology, ph: usize, value: &str, notices: &mut Vec<String>) {
        let phase = &o.phases[ph];
        for word in value.split('.').filter(|w| !w.is_empty()) {
            let hit = phase
                .groups
                .iter()
                .enumerate()
                .find_map(|(g, group)| group.values.iter().position(|v| v.name == word).map(|v| (g, v)));
            match hit {
                Some((g, v)) => self.labels.choices[ph][g] = v,
                None => notices.push(format!(
                    "{}: '{word}' is not one of its values ({})",
                    phase.name,
                    phase
                        .groups
                        .iter()
                        .flat_map(|g| g.values.iter().map(|v| v.name.as_str()))
                        .collect::<Vec<_>>()
                        .join(", ")
                )),
            }
        }
    }

    /// The fragment (without `#`) that gives this preset back.
    pub fn fragment(&self, o: &Ontology) -> String {
        // The words as the ontology writes a label set; the rest after them.
        let mut parts = vec![o.describe(&self.labels)];
        parts.push(format!("body={}", self.body.name()));
        parts.push(format!(
            "seed={}",
            self.seeds.iter().map(ToString::to_string).collect::<Vec<_>>().join(".")
        ));
        if self.durations.iter().any(Option::is_some) {
            let d: Vec<String> =
                self.durations.iter().map(|d| d.map_or("auto".into(), trim_number)).collect();
            parts.push(format!("dur={}", d.join(",")));
        }
        if self.temperature != 1.0 {
            parts.push(format!("temp={}", trim_number(self.temperature)));
        }
        if self.pick != 1 {
            parts.push(format!("pick={}", self.pick));
        }
        if self.mirror {
            parts.push("mirror=1".into());
        }
        if let Some(m) = &self.model {
            parts.push(format!("model={m}"));
        }
        if let Some(c) = self.camera {
            parts.push(format!(
                "cam={},{},{}",
                trim_number(c.yaw),
                trim_number(c.pitch),
                trim_number(c.distance)
            ));
        }
        if self.speed != 1.0 {
            parts.push(format!("speed={}", trim_number(self.speed)));
        }
        parts.join("&")
    }

    /// A file name for the fall (without extension) that leads back to its link: the words of
    /// each phase, the seeds, and what else changes the motion, e.g.
    /// `fall_head-shot_stumble-fast_release-face_down-crumpled_seed-7.3.12`.
    pub fn file_stem(&self, o: &Ontology) -> String {
        let mut parts = vec!["fall".to_string()];
        for (ph, phase) in o.phases.iter().enumerate() {
            let words: Vec<&str> = phase
                .groups
                .iter()
                .zip(&self.labels.choices[ph])
                .filter_map(|(g, &v)| g.values.get(v).map(|x| x.name.as_str()))
                .collect();
            parts.push(words.join("-"));
        }
        parts.push(format!(
            "seed-{}",
            self.seeds.iter().map(ToString::to_string).collect::<Vec<_>>().join(".")
        ));
        if self.durations.iter().any(Option::is_some) {
            let d: Vec<String> =
                self.durations.iter().map(|d| d.map_or("auto".into(), trim_number)).collect();
            parts.push(format!("dur-{}", d.join(",")));
        }
        if self.temperature != 1.0 {
            parts.push(format!("temp-{}", trim_number(self.temperature)));
        }
        if self.pick != 1 {
            parts.push(format!("pick-{}", self.pick));
        }
        if self.mirror {
            parts.push("mirrored".into());
        }
        let stem = parts.join("_");
        // Only what every file system takes.
        stem.chars().map(|c| if c.is_ascii_alphanumeric() || "._,-".contains(c) { c } else { '_' }).collect()
    }

    /// Frames of each phase at `fps` (`None`: the data's typical length).
    pub fn frames(&self, fps: f32) -> Vec<Option<usize>> {
        self.durations.iter().map(|d| d.map(|s| (s * fps).round().max(1.0) as usize)).collect()
    }

    /// The first phase whose inputs differ between two presets (the phases from there on must
    /// be generated again), or `None` when the motion is the same.
    pub fn first_changed_phase(&self, other: &Preset) -> Option<usize> {
        (0..self.seeds.len())
            .find(|&p| {
                self.labels.choices[p] != other.labels.choices[p]
                    || self.seeds[p] != other.seeds[p]
                    || self.durations[p] != other.durations[p]
            })
            .or((self.temperature != other.temperature || self.pick != other.pick).then_some(0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fragment over the default preset, with the default limits.
    fn over_default(o: &Ontology, text: &str) -> (Preset, Vec<String>) {
        Preset::parse_over(&Preset::default_for(o), o, &Limits::default(), text)
    }

    #[test]
    fn a_full_preset_round_trips_through_its_fragment() {
        let o = Ontology::falls();
        let text = "impact=legs.shot&glitch=spin.fast&fall=hinge.front.crumpled&body=female&seed=7.3.12\
                    &dur=0.8,auto,2.5&temp=0.7&cam=30,15,4.5&speed=0.5&mirror=1&model=own-1a2b3c4d";
        let (p, notices) = over_default(&o, text);
        assert!(notices.is_empty(), "{notices:?}");
        assert!(p.mirror);
        assert_eq!(p.model.as_deref(), Some("own-1a2b3c4d"));
        assert_eq!(
            p.file_stem(&o),
            "fall_legs-shot_spin-fast_hinge-front-crumpled_seed-7.3.12_dur-0.8,auto,2.5_temp-0.7_mirrored"
        );
        assert_eq!(p.body, BodyKind::Female);
        assert_eq!(p.seeds, [7, 3, 12]);
        assert_eq!(p.durations, [Some(0.8), None, Some(2.5)]);
        assert_eq!(p.camera, Some(CameraPreset { yaw: 30.0, pitch: 15.0, distance: 4.5 }));
        assert_eq!(o.describe(&p.labels), "impact=legs.shot&glitch=spin.fast&fall=hinge.front.crumpled");
        let again = over_default(&o, &p.fragment(&o));
        assert_eq!(again, (p, vec![]));
    }

    /// A key given twice is named with both values; the second applies over the first.
    #[test]
    fn a_word_given_twice_is_named() {
        let o = Ontology::falls();
        let (p, notices) = over_default(&o, "#impact=head.shot&impact=torso.push&seed=1.2.3&seed=4");
        assert_eq!(notices.len(), 2, "{notices:?}");
        assert!(
            notices[0].contains("impact")
                && notices[0].contains("'head.shot'")
                && notices[0].contains("'torso.push'")
        );
        assert!(notices[1].contains("seed") && notices[1].contains("'1.2.3'") && notices[1].contains("'4'"));
        assert_eq!(o.value(&p.labels, "impact", "location"), Some("torso"));
        assert_eq!(o.value(&p.labels, "impact", "quality"), Some("push"));
        assert_eq!(p.seeds, [4, 2, 3]);
    }

    #[test]
    fn short_forms_fill_what_they_name_and_keep_the_rest() {
        let o = Ontology::falls();
        let base = Preset::default_for(&o);
        let (p, notices) = over_default(&o, "#impact=head.shot&glitch=stumble&fall=release");
        assert!(notices.is_empty(), "{notices:?}");
        assert_eq!(o.value(&p.labels, "glitch", "glitch"), Some("stumble"));
        assert_eq!(
            o.value(&p.labels, "glitch", "glitch_speed"),
            o.value(&base.labels, "glitch", "glitch_speed")
        );
        // Any order.
        let (q, _) = over_default(&o, "glitch=fast.spin");
        assert_eq!(o.value(&q.labels, "glitch", "glitch"), Some("spin"));
        assert_eq!(o.value(&q.labels, "glitch", "glitch_speed"), Some("fast"));
    }

    #[test]
    fn broken_parts_are_named_and_the_rest_still_applies() {
        let o = Ontology::falls();
        let base = Preset::default_for(&o);
        let text =
            "impact=head.wobble&body=robot&seed=7.x&dur=abc,1&temp=hot&zoom=3&garbage&fall=hinge&speed=2";
        let (p, notices) = over_default(&o, text);
        let all = notices.join("\n");
        for bad in ["wobble", "robot", "'x'", "abc", "hot", "zoom", "garbage"] {
            assert!(all.contains(bad), "no notice names {bad}: {all}");
        }
        assert_eq!(o.value(&p.labels, "fall", "fall"), Some("hinge"));
        assert_eq!(o.value(&p.labels, "impact", "location"), Some("head"));
        assert_eq!(p.seeds[0], 7);
        assert_eq!(p.durations[1], Some(1.0));
        assert_eq!(p.durations[0], None);
        assert_eq!(p.speed, 2.0);
        assert_eq!(p.body, base.body);
        assert_eq!(p.temperature, base.temperature);
    }

    /// A number past its limit is brought to it, and the notice says what was asked and what
    /// is used.
    #[test]
    fn numbers_past_a_limit_are_brought_to_it_and_named() {
        let o = Ontology::falls();
        let l = Limits::default();
        let (p, notices) = over_default(&o, "dur=99,0.01,2&temp=7&speed=0&pick=40&cam=400,170,1000");
        assert_eq!(p.durations, [Some(l.duration.1), Some(l.duration.0), Some(2.0)]);
        assert_eq!((p.temperature, p.speed, p.pick), (l.temperature.1, l.speed.0, MAX_PICK));
        assert_eq!(p.camera, Some(CameraPreset { yaw: 40.0, pitch: l.pitch.1, distance: l.distance.1 }));
        let asked_used = [
            ("'99'", "6 s is used"),
            ("'0.01'", "0.2 s is used"),
            ("'7'", "2 is used"),
            ("'0'", "0.1x is used"),
            ("'40'", "8 is used"),
            ("'170'", "degrees is used"),
            ("'1000'", "25 m is used"),
        ];
        assert_eq!(notices.len(), asked_used.len(), "{notices:?}");
        for ((asked, used), n) in asked_used.iter().zip(&notices) {
            assert!(n.contains(asked) && n.contains(used), "{n}: wants {asked} and {used}");
        }
        // What was used writes a link that reads back without a notice.
        assert_eq!(over_default(&o, &p.fragment(&o)), (p, vec![]));
    }

    #[test]
    fn escapes_are_decoded_and_the_changed_phase_is_found() {
        let o = Ontology::falls();
        let base = Preset::default_for(&o);
        let (p, n) = over_default(&o, "glitch%3Dspin&body=%66emale");
        assert!(n.is_empty(), "{n:?}");
        assert_eq!(p.body, BodyKind::Female);
        assert_eq!(base.first_changed_phase(&p), Some(1));
        assert_eq!(base.first_changed_phase(&base.clone()), None);
        let mut t = base.clone();
        t.temperature = 0.5;
        assert_eq!(base.first_changed_phase(&t), Some(0));
    }
}
