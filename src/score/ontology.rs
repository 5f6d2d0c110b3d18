//! The score's ontology (phases, attribute groups, values, definitions), read from
//! `data/ontology.json`: the single source the performer, the model and the app all read.

use serde::{Deserialize, Serialize};

use crate::motion::clip::Label;

/// The ontology shipped with fallgen.
pub const ONTOLOGY_JSON: &str = include_str!("../../data/ontology.json");

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Ontology {
    pub name: String,
    pub description: String,
    pub phases: Vec<Phase>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Phase {
    pub name: String,
    pub description: String,
    pub groups: Vec<Group>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Group {
    pub name: String,
    pub description: String,
    pub values: Vec<Value>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Value {
    pub name: String,
    /// How the UI writes it, where that differs from `name` ("let go").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    pub description: String,
}

impl Value {
    pub fn display(&self) -> &str {
        self.label.as_deref().unwrap_or(&self.name)
    }
}

/// One value chosen for every group of every phase, in the ontology's order.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct LabelSet {
    /// `choices[phase][group]` is an index into that group's values.
    pub choices: Vec<Vec<usize>>,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum OntologyError {
    #[error("ontology: {0}")]
    Invalid(String),
    #[error("no phase named '{0}'")]
    Phase(String),
    #[error("phase '{phase}' has no attribute group '{group}'")]
    Group { phase: String, group: String },
    #[error("'{value}' is not a value of {phase}.{group} (one of: {allowed})")]
    Value { phase: String, group: String, value: String, allowed: String },
}

impl Ontology {
    /// The ontology in `data/ontology.json`.
    pub fn falls() -> Ontology {
        Ontology::from_json(ONTOLOGY_JSON).expect("data/ontology.json is checked by the tests")
    }

    pub fn from_json(text: &str) -> Result<Ontology, OntologyError> {
        let o: Ontology = serde_json::from_str(text).map_err(|e| OntologyError::Invalid(e.to_string()))?;
        o.validate()?;
        Ok(o)
    }

    /// Most phases, groups a phase and values a group an ontology may have: a score a person
    /// reads, not a file's claim to be trusted.
    pub const MAX_PHASES: usize = 8;
    pub const MAX_GROUPS: usize = 8;
    pub const MAX_VALUES: usize = 32;

    /// Checks what an ontology from a file (the data's, or a weights file's) must hold: phases,
    /// groups and values named once each, within the limits, in names a link can carry
    /// (letters, digits, `_` and `-`).
    pub fn validate(&self) -> Result<(), OntologyError> {
        let o = self;
        if o.phases.is_empty() {
            return Err(OntologyError::Invalid("no phases".into()));
        }
        if o.phases.len() > Self::MAX_PHASES {
            return Err(OntologyError::Invalid(format!(
                "{} phases; at most {}",
                o.phases.len(),
                Self::MAX_PHASES
            )));
        }
        let names = o.phases.iter().flat_map(|p| {
            std::iter::once(&p.name).chain(
                p.groups
                    .iter()
                    .flat_map(|g| std::iter::once(&g.name).chain(g.values.iter().map(|v| &v.name))),
            )
        });
        for n in names {
            if n.is_empty()
                || n.len() > 40
                || !n.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
            {
                return Err(OntologyError::Invalid(format!(
                    "the name '{n}' is not 1 to 40 letters, digits, '_' or '-' (a link carries it)"
                )));
            }
        }
        for p in &o.phases {
            if p.groups.len() > Self::MAX_GROUPS || p.groups.iter().any(|g| g.values.len() > Self::MAX_VALUES)
            {
                return Err(OntologyError::Invalid(format!(
                    "phase '{}' has more than {} groups or a group of more than {} values",
                    p.name,
                    Self::MAX_GROUPS,
                    Self::MAX_VALUES
                )));
            }
        }
        let mut seen = std::collections::HashSet::new();
        for p in &o.phases {
            if !seen.insert(p.name.as_str()) {
                return Err(OntologyError::Invalid(format!("phase '{}' appears twice", p.name)));
            }
            let mut groups = std::collections::HashSet::new();
            for g in &p.groups {
                if !groups.insert(g.name.as_str()) || g.values.is_empty() {
                    return Err(OntologyError::Invalid(format!(
                        "group '{}.{}' repeats or is empty",
                        p.name, g.name
                    )));
                }
                let mut values = std::collections::HashSet::new();
                if !g.values.iter().all(|v| values.insert(v.name.as_str())) {
                    return Err(OntologyError::Invalid(format!(
                        "group '{}.{}' repeats a value",
                        p.name, g.name
                    )));
                }
            }
        }
        Ok(())
    }

    pub fn phase_index(&self, name: &str) -> Option<usize> {
        self.phases.iter().position(|p| p.name == name)
    }

    /// Every (phase, group) pair, in order.
    pub fn groups(&self) -> impl Iterator<Item = (usize, usize, &Group)> {
        self.phases
            .iter()
            .enumerate()
            .flat_map(|(p, ph)| ph.groups.iter().enumerate().map(move |(g, gr)| (p, g, gr)))
    }

    /// The value index of `phase.group = value`.
    pub fn find(
        &self,
        phase: &str,
        group: &str,
        value: &str,
    ) -> Result<(usize, usize, usize), OntologyError> {
        let p = self.phase_index(phase).ok_or_else(|| OntologyError::Phase(phase.into()))?;
        let g = self.phases[p]
            .groups
            .iter()
            .position(|g| g.name == group)
            .ok_or_else(|| OntologyError::Group { phase: phase.into(), group: group.into() })?;
        let gr = &self.phases[p].groups[g];
        let v = gr.values.iter().position(|v| v.name == value).ok_or_else(|| OntologyError::Value {
            phase: phase.into(),
            group: group.into(),
            value: value.into(),
            allowed: gr.values.iter().map(|v| v.name.as_str()).collect::<Vec<_>>().join(", "),
        })?;
        Ok((p, g, v))
    }

    /// The first value of every group.
    pub fn default_labels(&self) -> LabelSet {
        LabelSet { choices: self.phases.iter().map(|p| vec![0; p.groups.len()]).collect() }
    }

    /// A uniformly random choice in every group, `pick(n)` giving an index below n.
    pub fn random_labels(&self, mut pick: impl FnMut(usize) -> usize) -> LabelSet {
        LabelSet {
            choices: self
                .phases
                .iter()
                .map(|p| p.groups.iter().map(|g| pick(g.values.len())).collect())
                .collect(),
        }
    }

    /// The value chosen for `phase.group` in `labels`.
    pub fn value<'a>(&'a self, labels: &LabelSet, phase: &str, group: &str) -> Option<&'a str> {
        let p = self.phase_index(phase)?;
        let g = self.phases[p].groups.iter().position(|g| g.name == group)?;
        let v = *labels.choices.get(p)?.get(g)?;
        self.phases[p].groups[g].values.get(v).map(|v| v.name.as_str())
    }

    /// The labels of one phase as (group, value) pairs.
    pub fn phase_labels(&self, labels: &LabelSet, phase: usize) -> Vec<Label> {
        self.phases[phase]
            .groups
            .iter()
            .zip(&labels.choices[phase])
            .map(|(g, &v)| Label { group: g.name.clone(), value: g.values[v].name.clone() })
            .collect()
    }

    /// Checks that `labels` has one in-range choice per group.
    pub fn check(&self, labels: &LabelSet) -> Result<(), OntologyError> {
        if labels.choices.len() != self.phases.len() {
            return Err(OntologyError::Invalid(format!(
                "{} phases labelled, the ontology has {}",
                labels.choices.len(),
                self.phases.len()
            )));
        }
        for (p, ph) in self.phases.iter().enumerate() {
            if labels.choices[p].len() != ph.groups.len() {
                return Err(OntologyError::Invalid(format!("phase '{}': wrong number of groups", ph.name)));
            }
            for (g, &v) in labels.choices[p].iter().enumerate() {
                if v >= ph.groups[g].values.len() {
                    return Err(OntologyError::Invalid(format!(
                        "{}.{}: value {v} out of range",
                        ph.name, ph.groups[g].name
                    )));
                }
            }
        }
        Ok(())
    }

    /// `impact=head.shot&glitch=stumble.fast&fall=release.back.extended`: one value per group,
    /// groups in ontology order, joined by dots.
    /// A label set from one value per group, phase after phase (`groups()` order).
    pub fn unflatten(&self, flat: &[usize]) -> LabelSet {
        let mut it = flat.iter().copied();
        LabelSet {
            choices: self
                .phases
                .iter()
                .map(|p| p.groups.iter().map(|_| it.next().unwrap_or(0)).collect())
                .collect(),
        }
    }

    pub fn describe(&self, labels: &LabelSet) -> String {
        self.phases
            .iter()
            .enumerate()
            .map(|(p, ph)| {
                let vals: Vec<&str> = ph
                    .groups
                    .iter()
                    .zip(&labels.choices[p])
                    .map(|(g, &v)| g.values[v].name.as_str())
                    .collect();
                format!("{}={}", ph.name, vals.join("."))
            })
            .collect::<Vec<_>>()
            .join("&")
    }
}

impl Ontology {
    /// Reads the form [`Ontology::describe`] writes. Every phase and group must be given.
    pub fn parse(&self, text: &str) -> Result<LabelSet, OntologyError> {
        let mut labels = self.default_labels();
        let mut given = vec![false; self.phases.len()];
        for part in text.split('&').filter(|p| !p.is_empty()) {
            let (phase, values) = part
                .split_once('=')
                .ok_or_else(|| OntologyError::Invalid(format!("'{part}' is not phase=value.value")))?;
            let p = self.phase_index(phase).ok_or_else(|| OntologyError::Phase(phase.into()))?;
            let vals: Vec<&str> = values.split('.').collect();
            let groups = &self.phases[p].groups;
            if vals.len() != groups.len() {
                return Err(OntologyError::Invalid(format!(
                    "{phase}: {} values given, its groups are {}",
                    vals.len(),
                    groups.iter().map(|g| g.name.as_str()).collect::<Vec<_>>().join(".")
                )));
            }
            for (g, v) in vals.iter().enumerate() {
                labels.choices[p][g] = self.find(phase, &groups[g].name, v)?.2;
            }
            given[p] = true;
        }
        if let Some(p) = given.iter().position(|g| !g) {
            return Err(OntologyError::Invalid(format!("phase '{}' is not labelled", self.phases[p].name)));
        }
        Ok(labels)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_ontology_holds_the_paper_score_and_the_extra_controls() {
        let o = Ontology::falls();
        let names: Vec<&str> = o.phases.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names, ["impact", "glitch", "fall"]);
        let values = |p: &str, g: &str| -> Vec<String> {
            let (pi, gi, _) = o
                .find(
                    p,
                    g,
                    &o.phases[o.phase_index(p).unwrap()].groups.iter().find(|x| x.name == g).unwrap().values
                        [0]
                    .name,
                )
                .unwrap();
            o.phases[pi].groups[gi].values.iter().map(|v| v.name.clone()).collect()
        };
        assert_eq!(values("impact", "location"), ["head", "torso", "arms", "legs"]);
        // The decoders' onset gates (vae::model) hold the skeleton's areas in this order.
        assert_eq!(values("impact", "location"), crate::motion::skeleton::AREAS);
        assert_eq!(values("impact", "quality"), ["push", "prick", "shot", "contraction", "explosion"]);
        assert_eq!(
            values("glitch", "glitch"),
            ["shake", "flail", "flash", "stutter", "contort", "stumble", "spin", "freeze"]
        );
        assert_eq!(values("glitch", "glitch_speed"), ["slow", "medium", "fast"]);
        assert_eq!(values("fall", "fall"), ["release", "let_go", "hinge", "surrender", "suspend"]);
        assert_eq!(values("fall", "end_position"), ["back", "front"]);
        assert_eq!(values("fall", "end_shape"), ["extended", "crumpled"]);
        assert!(o.groups().all(|(_, _, g)| g.values.iter().all(|v| !v.description.is_empty())));
    }

    #[test]
    fn labels_describe_check_and_fail_clearly() {
        let o = Ontology::falls();
        let l = o.default_labels();
        o.check(&l).unwrap();
        assert_eq!(o.describe(&l), "impact=head.push&glitch=shake.slow&fall=release.back.extended");
        assert_eq!(o.value(&l, "fall", "end_shape"), Some("extended"));
        let e = o.find("impact", "quality", "poke").unwrap_err().to_string();
        assert!(e.contains("push, prick, shot, contraction, explosion"), "{e}");
        let mut bad = l.clone();
        bad.choices[1][0] = 99;
        assert!(o.check(&bad).is_err());
        assert!(Ontology::from_json("{\"name\":\"x\",\"description\":\"\",\"phases\":[]}").is_err());
        assert!(Ontology::from_json("not json").is_err());
        let text = "impact=legs.explosion&glitch=spin.fast&fall=let_go.front.crumpled";
        assert_eq!(o.describe(&o.parse(text).unwrap()), text);
        assert!(
            o.parse("impact=legs.explosion").unwrap_err().to_string().contains("'glitch' is not labelled")
        );
        assert!(o.parse("impact=legs&glitch=spin.fast&fall=let_go.front.crumpled").is_err());
    }
}
