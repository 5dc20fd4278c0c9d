//! `[target]` and `[[target]]`: the points of interest and the velocities wanted there.

use super::{ConfigError, LoadedConfig};
use serde::{Deserialize, Serialize};

/// `[target]`: joint `joint` passing `position` at `ratio` times its
/// original velocity (or at `velocity`), the other joints at their original
/// velocities (or at `velocity`'s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TargetConfig {
    /// Joint of interest, 1-based like the paper. Default 1.
    pub joint: usize,
    /// Position of interest, rad. Default 0.1.
    pub position: f64,
    /// Wanted velocity over the original one. Default 2 when `velocity` is
    /// not given; not both.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ratio: Option<f64>,
    /// The wanted velocity itself, rad/s, instead of `ratio`: one number
    /// (the joint of interest; the others keep their original velocities)
    /// or one number per joint.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity: Option<TargetVelocity>,
    /// Half-width (s) of the window around the crossing in which peak speeds
    /// count as "near" (docs/method.md §3). Default 0.5.
    pub half_window: f64,
    /// What the original crossing velocity is measured on: `recording`
    /// (the default) or `reproduction`.
    pub reference: Reference,
    /// Which crossing of `position` by the joint is meant, from 1 (the
    /// first, the paper's; docs/method.md §2.5). Default 1.
    #[serde(skip_serializing_if = "is_first")]
    pub crossing: usize,
}

fn is_first(n: &usize) -> bool {
    *n == 1
}

impl Default for TargetConfig {
    fn default() -> Self {
        Self {
            joint: 1,
            position: 0.1,
            ratio: Some(DEFAULT_RATIO),
            velocity: None,
            half_window: 0.5,
            reference: Reference::Recording,
            crossing: 1,
        }
    }
}

/// Default `target.ratio`.
pub const DEFAULT_RATIO: f64 = 2.0;

impl TargetConfig {
    /// `ratio` at its default when neither it nor `velocity` is given.
    fn with_default_ratio(mut self) -> Self {
        if self.ratio.is_none() && self.velocity.is_none() {
            self.ratio = Some(DEFAULT_RATIO);
        }
        self
    }
}

/// `target.velocity`: the joint of interest's wanted velocity, or every joint's.
#[derive(Debug, Clone, PartialEq)]
pub enum TargetVelocity {
    /// The joint of interest's, rad/s.
    Joint(f64),
    /// Every joint's, in the demonstration's joint order, rad/s.
    Every(Vec<f64>),
}

impl TargetVelocity {
    /// The values given.
    pub fn values(&self) -> &[f64] {
        match self {
            Self::Joint(v) => std::slice::from_ref(v),
            Self::Every(v) => v,
        }
    }
}

impl Serialize for TargetVelocity {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Self::Joint(v) => v.serialize(s),
            Self::Every(v) => v.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for TargetVelocity {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = TargetVelocity;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a velocity in rad/s or a list of one per joint")
            }
            fn visit_f64<E>(self, v: f64) -> Result<TargetVelocity, E> {
                Ok(TargetVelocity::Joint(v))
            }
            fn visit_i64<E>(self, v: i64) -> Result<TargetVelocity, E> {
                Ok(TargetVelocity::Joint(v as f64))
            }
            fn visit_u64<E>(self, v: u64) -> Result<TargetVelocity, E> {
                Ok(TargetVelocity::Joint(v as f64))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, seq: A) -> Result<TargetVelocity, A::Error> {
                let every = Vec::<f64>::deserialize(serde::de::value::SeqAccessDeserializer::new(seq))?;
                Ok(TargetVelocity::Every(every))
            }
        }
        d.deserialize_any(Visitor)
    }
}

/// The velocity targets of a run, at least one: a `[target]` table in a
/// config is one target and is written back as one table; `[[target]]`
/// tables are several. The run rewards all of them at once
/// (docs/method.md §2.5, several targets).
#[derive(Debug, Clone, PartialEq)]
pub struct Targets(Vec<TargetConfig>);

impl Default for Targets {
    fn default() -> Self {
        Self(vec![TargetConfig::default()])
    }
}

impl Targets {
    /// The first target: the one the summary's `target`, the progress line
    /// and a single-target figure describe.
    pub fn first(&self) -> &TargetConfig {
        &self.0[0]
    }

    /// Every target, in config order.
    pub fn all(&self) -> &[TargetConfig] {
        &self.0
    }

    /// The dotted key of field `field` of target `index` (0-based) as errors
    /// name it: `target.ratio` for a single table, `target[2].ratio` (from 1)
    /// in a list.
    pub fn key(&self, index: usize, field: &str) -> String {
        if self.0.len() == 1 { format!("target.{field}") } else { format!("target[{}].{field}", index + 1) }
    }
}

impl Serialize for Targets {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self.0.as_slice() {
            [one] => one.serialize(s),
            many => many.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for Targets {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = Targets;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a [target] table or [[target]] tables")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<Targets, A::Error> {
                let one = TargetConfig::deserialize(serde::de::value::MapAccessDeserializer::new(map))?;
                Ok(Targets(vec![one.with_default_ratio()]))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, seq: A) -> Result<Targets, A::Error> {
                let many =
                    Vec::<TargetConfig>::deserialize(serde::de::value::SeqAccessDeserializer::new(seq))?;
                if many.is_empty() {
                    return Err(serde::de::Error::invalid_length(0, &"at least one target"));
                }
                Ok(Targets(many.into_iter().map(TargetConfig::with_default_ratio).collect()))
            }
        }
        d.deserialize_any(Visitor)
    }
}

/// The trajectory whose crossing velocity `target.ratio` multiplies
/// (docs/method.md §2.5), and which a run's `original` metrics describe.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reference {
    /// The demonstration as recorded, at its own rate: "twice as fast" is
    /// twice what was demonstrated, whatever the plant.
    #[default]
    Recording,
    /// The fitted primitive's reproduction of the demonstration (the
    /// optimizer's starting point) at the primitive's step.
    Reproduction,
}

impl LoadedConfig {
    pub(super) fn check_targets(&self) -> Result<(), ConfigError> {
        let targets = &self.config.target;
        for (i, t) in targets.all().iter().enumerate() {
            let key = |field| targets.key(i, field);
            self.require(
                t.joint >= 1,
                &key("joint"),
                "is 0, expected a 1-based joint number (1 = the first joint)",
            )?;
            self.require(t.position.is_finite(), &key("position"), "expected a finite number (rad)")?;
            self.require(
                t.crossing >= 1,
                &key("crossing"),
                "is 0, expected which crossing of the position is meant, from 1 (the first)",
            )?;
            match (t.ratio, &t.velocity) {
                (Some(ratio), None) => self.positive(&key("ratio"), ratio)?,
                (None, Some(v)) => self.require(
                    !v.values().is_empty() && v.values().iter().all(|x| x.is_finite()),
                    &key("velocity"),
                    "expected finite velocities (rad/s)",
                )?,
                (Some(_), Some(_)) => {
                    let message =
                        "is given with velocity: give the wanted velocity as a ratio or in rad/s, not both";
                    return Err(self.error_at(&key("ratio"), message));
                }
                (None, None) => return Err(self.error_at(&key("ratio"), "expected a ratio or a velocity")),
            }
            self.positive(&key("half_window"), t.half_window)?;
            let same = targets.all()[..i]
                .iter()
                .position(|o| o.joint == t.joint && o.position == t.position && o.crossing == t.crossing);
            if let Some(j) = same {
                let message = format!(
                    "the same joint and position as target[{}]: one crossing cannot have two velocities",
                    j + 1
                );
                return Err(self.error_at(&key("position"), message));
            }
        }
        Ok(())
    }
}
