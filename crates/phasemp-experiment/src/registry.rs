//! The plant and task kinds a run can use: `rollout.kind` and `task.kind`
//! name them. A new plant kind is a file with its builder and a
//! [`PlantKind`] (its builder, its `sweep.csv` columns and its figures),
//! registered with one line: an entry of [`BUILTIN_PLANTS`], or
//! [`Registry::with_kind`] from outside this crate (the tests, the
//! command); [`Registry::with_plant`] registers a builder that holds state
//! of its own (a Python callable) and [`Registry::with_task`] a task.
//!
//! ```
//! use phasemp_experiment::registry::Registry;
//! let registry = Registry::builtin();
//! assert_eq!(registry.plant_kinds(), ["ideal", "arm", "putt", "throw"]);
//! assert_eq!(registry.task_kinds(), ["velocity", "putt", "throw", "measured"]);
//! // The arm's plants share the motors' figure, registered once.
//! let sections: Vec<&str> = registry.figures().iter().map(|f| f.section).collect();
//! assert_eq!(sections, ["energy", "putt", "throw"]);
//! ```

use crate::config::LoadedConfig;
use crate::error::Error;
use crate::plant::{self, BuildPlant, Figure, Plant, PlantContext, SectionFigure, SweepColumn};
use crate::task::{self, Task, TaskContext};
use std::sync::Arc;

/// Builds a plant; may hold state of its own (e.g. a Python callable).
type PlantBuilder = Arc<dyn Fn(&PlantContext) -> Result<Box<dyn Plant>, Error> + Send + Sync>;

/// Builds a task.
type TaskBuilder = Arc<dyn Fn(&TaskContext) -> Result<Box<dyn Task>, Error> + Send + Sync>;

/// A plant kind: its name (`rollout.kind`), its builder, the columns its
/// summary sections give `sweep.csv` and the figures drawn of them.
#[derive(Debug, Clone, Copy)]
pub struct PlantKind {
    /// The name `rollout.kind` chooses it by.
    pub name: &'static str,
    /// Builds the plant.
    pub build: BuildPlant,
    /// Its columns of `sweep.csv`.
    pub columns: &'static [SweepColumn],
    /// Its figures.
    pub figures: &'static [SectionFigure],
}

/// The built-in plant kinds, in order.
pub const BUILTIN_PLANTS: [PlantKind; 4] = [
    PlantKind { name: "ideal", build: plant::ideal::build, columns: &[], figures: &[] },
    PlantKind {
        name: "arm",
        build: plant::arm::build,
        columns: &plant::arm::SWEEP_COLUMNS,
        figures: &[ENERGY],
    },
    PlantKind {
        name: "putt",
        build: plant::putt::build,
        columns: &plant::putt::SWEEP_COLUMNS,
        figures: &[ENERGY, SectionFigure { section: "putt", figure: Figure::Drawing("green") }],
    },
    PlantKind {
        name: "throw",
        build: plant::throw::build,
        columns: &plant::throw::SWEEP_COLUMNS,
        figures: &[ENERGY, SectionFigure { section: "throw", figure: Figure::Drawing("flight") }],
    },
];

/// The arm's motors' figure (`energy.svg`), of every plant on the arm.
const ENERGY: SectionFigure = SectionFigure { section: "energy", figure: Figure::Drawing("energy") };

/// The plant and task kinds, by name, and the columns and figures of their
/// summary sections.
#[derive(Clone)]
pub struct Registry {
    plants: Vec<(String, PlantBuilder)>,
    tasks: Vec<(String, TaskBuilder)>,
    columns: Vec<SweepColumn>,
    figures: Vec<SectionFigure>,
}

impl Registry {
    /// No kinds; [`Registry::builtin`] has the built-in ones.
    pub fn none() -> Self {
        Self { plants: Vec::new(), tasks: Vec::new(), columns: Vec::new(), figures: Vec::new() }
    }

    /// The built-in kinds: the plants `ideal`, `arm`, `putt` and `throw`,
    /// the tasks `velocity`, `putt`, `throw` and `measured`.
    pub fn builtin() -> Self {
        BUILTIN_PLANTS
            .iter()
            .fold(Self::none(), Self::with_kind)
            .with_task("velocity", task::velocity::build)
            .with_task("putt", task::putt::build)
            .with_task("throw", task::throw::build)
            .with_task(task::measured::KIND, task::measured::build)
    }

    /// These kinds and the plant kind `kind` (replacing one of its name),
    /// with its columns after theirs (a header already there is not added
    /// again) and its figures (a section that has one keeps it).
    pub fn with_kind(self, kind: &PlantKind) -> Self {
        let mut registry = self.with_plant(kind.name, kind.build);
        for column in kind.columns {
            if !registry.columns.iter().any(|c| c.header == column.header) {
                registry.columns.push(*column);
            }
        }
        for figure in kind.figures {
            if !registry.figures.iter().any(|f| f.section == figure.section) {
                registry.figures.push(*figure);
            }
        }
        registry
    }

    /// These kinds and the plant `kind` (replacing one of that name),
    /// built by `build`, with no columns or figures of its own.
    pub fn with_plant(
        mut self,
        kind: &str,
        build: impl Fn(&PlantContext) -> Result<Box<dyn Plant>, Error> + Send + Sync + 'static,
    ) -> Self {
        self.plants.retain(|(k, _)| k != kind);
        self.plants.push((kind.to_string(), Arc::new(build)));
        self
    }

    /// These kinds and the task `kind` (replacing one of that name), built
    /// by `build`.
    pub fn with_task(
        mut self,
        kind: &str,
        build: impl Fn(&TaskContext) -> Result<Box<dyn Task>, Error> + Send + Sync + 'static,
    ) -> Self {
        self.tasks.retain(|(k, _)| k != kind);
        self.tasks.push((kind.to_string(), Arc::new(build)));
        self
    }

    /// The columns the kinds' summary sections give `sweep.csv`.
    pub fn sweep_columns(&self) -> &[SweepColumn] {
        &self.columns
    }

    /// The figures of the kinds' summary sections, one per section.
    pub fn figures(&self) -> &[SectionFigure] {
        &self.figures
    }

    /// The plant kind names.
    pub fn plant_kinds(&self) -> Vec<&str> {
        self.plants.iter().map(|(k, _)| k.as_str()).collect()
    }

    /// The task kind names.
    pub fn task_kinds(&self) -> Vec<&str> {
        self.tasks.iter().map(|(k, _)| k.as_str()).collect()
    }

    /// Builds the plant `rollout.kind` names; an unknown kind is a config
    /// error listing the known ones.
    pub fn build_plant(&self, context: &PlantContext) -> Result<Box<dyn Plant>, Error> {
        let build = find(&self.plants, context.loaded, "rollout.kind", &context.loaded.config.rollout.kind)?;
        build(context)
    }

    /// Builds the task `task.kind` names, with the energy term when
    /// `task.energy_weight > 0`; an unknown kind is a config error listing
    /// the known ones.
    pub fn build_task(&self, context: &TaskContext) -> Result<Box<dyn Task>, Error> {
        let build = find(&self.tasks, context.loaded, "task.kind", &context.loaded.config.task.kind)?;
        task::with_energy(context, build(context)?)
    }
}

/// The builder of `kind` among `kinds`; an error at `key` listing the
/// known ones when there is none.
fn find<'a, B>(
    kinds: &'a [(String, B)],
    loaded: &LoadedConfig,
    key: &str,
    kind: &str,
) -> Result<&'a B, Error> {
    match kinds.iter().find(|(k, _)| k == kind) {
        Some((_, build)) => Ok(build),
        None => {
            let known = kinds.iter().map(|(k, _)| format!("\"{k}\"")).collect::<Vec<_>>().join(", ");
            Err(loaded.error_at(key, format!("is \"{kind}\", expected one of {known}")).into())
        }
    }
}

impl Default for Registry {
    fn default() -> Self {
        Self::builtin()
    }
}

impl std::fmt::Debug for Registry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Registry")
            .field("plants", &self.plant_kinds())
            .field("tasks", &self.task_kinds())
            .finish()
    }
}
