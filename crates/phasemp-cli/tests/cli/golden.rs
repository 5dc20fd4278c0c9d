//! The shipped experiments against their committed outputs
//! (`tests/golden/<experiment>/`): every file of each run directory, byte
//! for byte, so that a change that is meant to keep the results (a
//! refactoring, a speed-up) shows at once when it does not.
//!
//! Every shipped experiment is here. The arm and putt experiments run at
//! fewer iterations than shipped (the physics costs ~0.2 s of CPU a
//! rollout); everything else is the shipped config.
//! After a change that is meant to change results, bless the new outputs
//! and review their diff:
//! `PHASEMP_BLESS=1 cargo test -p phasemp-cli --test cli golden`.

use crate::helpers::*;
use phasemp_experiment::digest::digest;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The shipped experiments and the iterations the test runs them at.
pub const SHIPPED: [(&str, Option<usize>); 23] = [
    ("v_a_multi_phase", None),
    ("v_a_multi_phase_cmaes", None),
    ("v_a_multi_phase_shape", None),
    ("v_a_multi_phase_start", None),
    ("v_a_two_targets", None),
    ("v_a_uniform_phase", None),
    ("v_a_shape_only", None),
    ("v_b_half", Some(2)),
    ("v_b_double", Some(8)),
    ("v_b_double_convex", Some(2)),
    ("v_b_double_energy", Some(2)),
    ("putt_1_5m_multi_phase", Some(2)),
    ("putt_1_5m_shape_only", Some(1)),
    ("putt_1_5m_uniform_phase", Some(1)),
    ("putt_2_5m_multi_phase", Some(1)),
    ("putt_3_5m_multi_phase", Some(1)),
    ("putt_3_5m_multi_phase_shape", Some(1)),
    ("putt_3_5m_shape_only", Some(1)),
    ("putt_3_5m_uniform_phase", Some(1)),
    ("throw_0_3m_multi_phase", Some(1)),
    ("throw_0_3m_uniform_phase", Some(1)),
    ("throw_0_4m_multi_phase", Some(1)),
    ("throw_0_4m_uniform_phase", Some(1)),
];

pub fn repo() -> PathBuf {
    std::fs::canonicalize(Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")).unwrap()
}

/// The run directories of the shipped experiments, run once per test binary.
pub fn shipped_runs() -> &'static BTreeMap<&'static str, PathBuf> {
    static RUNS: OnceLock<(Tmp, BTreeMap<&'static str, PathBuf>)> = OnceLock::new();
    &RUNS
        .get_or_init(|| {
            let t = Tmp::new();
            let experiments = t.path("experiments");
            std::fs::create_dir(&experiments).unwrap();
            // The configs find `../data` next to their copies, as they do in the repository.
            std::os::unix::fs::symlink(repo().join("data"), t.path("data")).unwrap();
            let runs = SHIPPED
                .iter()
                .map(|&(name, iterations)| {
                    let text =
                        std::fs::read_to_string(repo().join("experiments").join(format!("{name}.toml")))
                            .unwrap();
                    let text = match iterations {
                        Some(n) => {
                            let line = text.lines().find(|l| l.starts_with("iterations = ")).unwrap();
                            text.replacen(line, &format!("iterations = {n}"), 1)
                        }
                        None => text,
                    };
                    let config = experiments.join(format!("{name}.toml"));
                    std::fs::write(&config, text).unwrap();
                    let out = t.path(&format!("runs/{name}"));
                    phasemp(&["optimize", "--config", s(&config), "--out", s(&out), "--quiet"]).success();
                    (name, out)
                })
                .collect();
            (t, runs)
        })
        .1
}

/// A run directory's files, text with the machine's paths replaced by
/// `<repo>`, so that the outputs compare across checkouts.
fn normalized_files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let root = repo().to_str().unwrap().to_string();
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let path = e.unwrap().path();
            let name = path.file_name().unwrap().to_str().unwrap().to_string();
            let bytes = std::fs::read(&path).unwrap();
            let bytes = match String::from_utf8(bytes) {
                Ok(text) if !name.ends_with(".mcap") => text.replace(&root, "<repo>").into_bytes(),
                Ok(text) => text.into_bytes(),
                Err(e) => e.into_bytes(),
            };
            (name, bytes)
        })
        .collect()
}

/// `name digest bytes`, one file a line.
fn digests(files: &BTreeMap<String, Vec<u8>>) -> String {
    files.iter().map(|(name, bytes)| format!("{name} {} {}\n", digest(bytes), bytes.len())).collect()
}

/// Files kept whole beside the digests, to show what changed.
const KEPT: [&str; 2] = ["summary.json", "history.csv"];

#[test]
fn shipped_experiments_reproduce_their_committed_outputs() {
    let bless = std::env::var_os("PHASEMP_BLESS").is_some();
    let mut differ = Vec::new();
    for (name, dir) in shipped_runs() {
        let golden = repo().join("tests/golden").join(name);
        let files = normalized_files(dir);
        if bless {
            let _ = std::fs::remove_dir_all(&golden);
            std::fs::create_dir_all(&golden).unwrap();
            std::fs::write(golden.join("digests.txt"), digests(&files)).unwrap();
            for kept in KEPT {
                std::fs::write(golden.join(kept), &files[kept]).unwrap();
            }
            continue;
        }
        let expected = std::fs::read_to_string(golden.join("digests.txt")).unwrap_or_default();
        for kept in KEPT {
            let want = std::fs::read(golden.join(kept)).unwrap_or_default();
            if files.get(kept) != Some(&want) {
                differ.push(format!("{name}/{kept} differs from {}", golden.join(kept).display()));
            }
        }
        if digests(&files) != expected {
            differ.push(format!("{name}: file digests differ:\n{}\nexpected:\n{expected}", digests(&files)));
        }
    }
    assert!(differ.is_empty(), "{}", differ.join("\n"));
}
