//! # phasemp-experiment
//!
//! phasemp's application library, shared by the `phasemp` command and the
//! Python package: an experiment from its config to its run directory.
//!
//! - [`config`]: experiment configs (TOML) with located errors;
//! - [`bounds`]: what a config's settings make a run allocate and compute, bounded;
//! - [`trajectory`], [`mcap_io`], [`csv_io`]: trajectory files;
//! - [`demonstration`]: the recording, resampled and fitted;
//! - [`mode`]: what `theta` is;
//! - [`experiment`]: the pipeline: targets, mode, plant and task of a run;
//! - [`checkpoint`]: a run's checkpoint and records, and what a resume checks;
//! - [`files`]: the names of a run's files;
//! - [`plant`]: what executes the trajectories and measures them;
//! - [`task`]: what a run rewards;
//! - [`registry`]: the plant and task kinds, by name;
//! - [`run`]: an experiment with checkpoints, resume and the run directory;
//! - [`rundir`]: the directories phasemp makes: markers, locks, removal;
//! - [`arm`]: the simulated arm: model, executed trajectories, `demo`, `simulate`;
//! - [`summary`]: what a run measured;
//! - [`atomic`]: files and directories that appear whole or not at all;
//! - [`input`]: the files a user names, read only if regular and of a bounded size;
//! - [`digest`]: fingerprints of recordings, model files and run records.
//!
//! Figures are drawn by the front end that has a plotting library (the
//! command does, through [`run::RunOptions::figures`]); this crate writes
//! the data they are drawn from.
//!
//! Errors are [`error::Error`]; the command maps them to its exit codes.

#![warn(missing_docs)]

pub mod arm;
pub mod atomic;
pub mod bounds;
pub mod checkpoint;
pub mod config;
pub mod csv_io;
pub mod demonstration;
pub mod digest;
pub mod error;
pub mod experiment;
pub mod files;
pub mod formats;
pub mod goal;
pub mod input;
pub mod mcap_io;
pub mod mode;
pub mod plant;
pub mod registry;
pub mod run;
pub mod rundir;
pub mod stop;
pub mod summary;
pub mod sweep;
pub mod task;
pub mod trajectory;

#[cfg(test)]
mod layers {
    //! The modules form layers: none imports (through `crate::` paths in
    //! code, not in comments or tests) a module that imports it back.

    use std::collections::{BTreeMap, BTreeSet};
    use std::path::Path;

    /// Each top-level module and the top-level modules its code names.
    fn imports() -> BTreeMap<String, BTreeSet<String>> {
        let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
        let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
        let mut files = vec![src.clone()];
        while let Some(path) = files.pop() {
            if path.is_dir() {
                files.extend(std::fs::read_dir(&path).unwrap().map(|e| e.unwrap().path()));
                continue;
            }
            let relative = path.strip_prefix(&src).unwrap();
            let module =
                relative.iter().next().unwrap().to_str().unwrap().trim_end_matches(".rs").to_string();
            if module == "lib" {
                continue;
            }
            let text = std::fs::read_to_string(&path).unwrap();
            let code = text.split("#[cfg(test)]").next().unwrap();
            let named = graph.entry(module.clone()).or_default();
            for line in code.lines().filter(|l| !l.trim_start().starts_with("//")) {
                for (i, _) in line.match_indices("crate::") {
                    for name in named_modules(&line[i + "crate::".len()..]) {
                        if name != module {
                            named.insert(name);
                        }
                    }
                }
            }
        }
        graph
    }

    /// The top-level modules a path after `crate::` names: `a::b` names
    /// `a`, `{a::b, c}` names `a` and `c` (on one line).
    fn named_modules(path: &str) -> Vec<String> {
        let ident =
            |s: &str| -> String { s.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect() };
        let Some(group) = path.strip_prefix('{') else {
            return vec![ident(path)].into_iter().filter(|n| !n.is_empty()).collect();
        };
        let (mut depth, mut names, mut start) = (0, Vec::new(), 0);
        for (i, c) in group.char_indices() {
            match c {
                '{' => depth += 1,
                '}' if depth == 0 => {
                    names.push(ident(group[start..i].trim()));
                    break;
                }
                '}' => depth -= 1,
                ',' if depth == 0 => {
                    names.push(ident(group[start..i].trim()));
                    start = i + 1;
                }
                _ => {}
            }
        }
        names.into_iter().filter(|n| !n.is_empty()).collect()
    }

    /// A cycle through `start`, if its imports lead back to it.
    fn cycle(graph: &BTreeMap<String, BTreeSet<String>>, start: &str) -> Option<Vec<String>> {
        let mut stack = vec![vec![start.to_string()]];
        let mut seen = BTreeSet::new();
        while let Some(path) = stack.pop() {
            let last = path.last().unwrap();
            for next in graph.get(last).into_iter().flatten() {
                if next == start {
                    return Some([path.clone(), vec![start.to_string()]].concat());
                }
                if seen.insert(next.clone()) {
                    stack.push([path.clone(), vec![next.clone()]].concat());
                }
            }
        }
        None
    }

    #[test]
    fn no_module_imports_one_that_imports_it_back() {
        let graph = imports();
        assert!(graph.contains_key("experiment") && graph["experiment"].contains("plant"), "{graph:?}");
        let cycles: Vec<String> =
            graph.keys().filter_map(|m| cycle(&graph, m)).map(|c| c.join(" -> ")).collect();
        assert!(cycles.is_empty(), "import cycles:\n{}", cycles.join("\n"));
    }

    #[test]
    fn a_cycle_is_found() {
        let graph: BTreeMap<String, BTreeSet<String>> = [("a", "b"), ("b", "c"), ("c", "a"), ("d", "a")]
            .into_iter()
            .fold(BTreeMap::new(), |mut g, (from, to)| {
                g.entry(from.to_string()).or_default().insert(to.to_string());
                g
            });
        assert_eq!(cycle(&graph, "a"), Some(["a", "b", "c", "a"].map(String::from).to_vec()));
        assert_eq!(cycle(&graph, "d"), None);
    }

    #[test]
    fn grouped_imports_name_each_module() {
        assert_eq!(named_modules("plant::Measured;"), ["plant"]);
        assert_eq!(named_modules("{config::{A, B}, plant, task::Task};"), ["config", "plant", "task"]);
    }
}
