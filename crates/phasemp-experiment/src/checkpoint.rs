//! A run's checkpoint file format: the optimizer's state after each
//! iteration, the records of the iterations, and what a resume checks
//! (docs/method.md §5).

use crate::atomic::{self, Durability, IoError};
use crate::digest::{self, continue_digest};
use crate::error::Error;
use crate::files::{CHECKPOINT, RECORDS};
use crate::plant::Flags;
use phasemp_core::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A warm start as a run records it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WarmRecord {
    /// What the warm start found.
    #[serde(flatten)]
    pub result: WarmStartResult,
    /// Arm rollouts: how many of the warm start's rollouts the tracker
    /// flagged, by cause.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flags: Option<Flags>,
    /// A plant's goal (`plant::WarmGoal`): how the planned velocity was
    /// derived and the secant steps on the measured quantity that
    /// followed the correction (their rollouts are in `rollouts`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal: Option<GoalRecord>,
}

/// The secant steps of a warm start towards a plant's goal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GoalRecord {
    /// How the plant derived the crossing velocity planned for.
    pub estimate: serde_json::Value,
    /// The value of the measured quantity wanted.
    pub wanted: f64,
    /// Each step: the planned velocity's scale and what the rollout
    /// measured there (`null`: nothing), in order; the first is the
    /// corrected plan itself.
    pub steps: Vec<GoalStep>,
    /// The step whose `theta` the optimizer starts from (0-based).
    pub chosen: usize,
    /// The secant steps of the offset that steers the plant's second
    /// quantity to 0 (the putt's aim), after the steps above.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steer: Option<SteerRecord>,
}

/// The secant steps of a one-joint shape offset around the target
/// (`shape.around_target`) on a quantity the plant wants at 0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SteerRecord {
    /// Each step: the offset's weight and what the rollout measured; the
    /// first is the chosen goal step's (weight 0).
    pub steps: Vec<SteerStep>,
    /// The step whose weight the optimizer starts from (0-based).
    pub chosen: usize,
}

/// One step of the steering offset.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SteerStep {
    /// The offset's weight, rad.
    pub offset: f64,
    /// What the rollout measured.
    pub measured: Option<f64>,
}

/// One step towards a plant's goal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GoalStep {
    /// The planned velocity over the estimate's.
    pub scale: f64,
    /// What the rollout measured.
    pub measured: Option<f64>,
}

/// How [`Checkpoint::append`] saves an iteration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Save {
    /// The record only: a resume repeats the iteration.
    RecordOnly,
    /// The record and the checkpoint, replaced atomically (safe against a
    /// killed process, not against a machine crash).
    Checkpoint,
    /// Both, fsynced.
    Durable,
}

/// One completed iteration as a run records it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// What the driver reported.
    pub report: IterationReport,
    /// The policy mean after the update.
    pub mean: Vec<f64>,
    /// How many of this iteration's rollouts (samples and policy mean) the
    /// plant flagged, by cause (plants that flag rollouts).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flags: Option<Flags>,
}

/// The resumable state of a run after every iteration: `checkpoint.json`
/// (written whole and atomically; its size does not grow with the
/// iterations) and `records.jsonl`, one line a completed iteration,
/// appended. The checkpoint holds the running digest of the record lines
/// it covers, so a resume finds exactly its records (a line appended just
/// before a kill, not yet covered, is dropped).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(try_from = "CheckpointFile")]
pub struct Checkpoint {
    /// Format version.
    pub format: u32,
    /// The resolved config the run started with (its `config.toml`), which
    /// a resume must find unchanged.
    pub config: String,
    /// [`Demonstration::digest`] of the demonstration the run started with.
    pub demonstration: String,
    /// Arm rollouts: [`crate::arm::file_digest`] of the model file the run
    /// started with.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    /// `optimizer.init = "convex"`: the warm start the optimizer started from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warm_start: Option<WarmRecord>,
    /// The optimizer, random generator included: `"rwr": {...}` or
    /// `"cmaes": {...}` in the file.
    #[serde(flatten)]
    pub optimizer: Optimizer,
    /// FNV-1a digest of the first `optimizer.iteration()` lines of
    /// `records.jsonl`, continued line by line.
    pub records_digest: String,
    /// The finished rollouts of the iteration the optimizer is at (asked
    /// for, not told yet), saved after each by a run whose rollouts run
    /// one at a time; empty between iterations.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub rollouts: Vec<SavedRollout>,
    /// Every completed iteration (in `records.jsonl`).
    #[serde(skip)]
    pub records: Vec<Record>,
}

/// One finished rollout of an iteration in progress, as the checkpoint
/// holds it: what the iteration's record and the optimizer's tell need
/// from it, so that a resumed run does not execute it again.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SavedRollout {
    /// Its place in the iteration (0-based: the samples in the order asked,
    /// then the policy mean).
    pub index: usize,
    /// [`theta_digest`] of the `theta` it executed, which the resumed
    /// optimizer's ask must give again.
    pub theta: String,
    /// How the task scored it.
    pub outcome: Outcome,
    /// What the plant flagged in it, by cause (plants that flag rollouts).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flags: Option<Flags>,
}

/// The FNV-1a digest of `theta`'s bits (little-endian), which tells a
/// rollout's `theta` apart from any other, to the last bit.
pub fn theta_digest(theta: &[f64]) -> String {
    let bytes: Vec<u8> = theta.iter().flat_map(|v| v.to_bits().to_le_bytes()).collect();
    digest::digest(&bytes)
}

/// `checkpoint.json` as written, before the optimizer is told apart: one
/// of `rwr` and `cmaes`. (Serde's `flatten` cannot read it back: the
/// generator's 128-bit counters do not pass through its buffer.)
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CheckpointFile {
    format: u32,
    config: String,
    demonstration: String,
    #[serde(default)]
    model: Option<String>,
    #[serde(default)]
    warm_start: Option<WarmRecord>,
    #[serde(default)]
    rwr: Option<Rwr>,
    #[serde(default)]
    cmaes: Option<Cmaes>,
    records_digest: String,
    #[serde(default)]
    rollouts: Vec<SavedRollout>,
}

impl TryFrom<CheckpointFile> for Checkpoint {
    type Error = String;

    fn try_from(f: CheckpointFile) -> Result<Self, String> {
        let optimizer = match (f.rwr, f.cmaes) {
            (Some(rwr), None) => Optimizer::Rwr(rwr),
            (None, Some(cmaes)) => Optimizer::Cmaes(cmaes),
            (rwr, _) => {
                let what = if rwr.is_some() { "both an rwr and a cmaes state" } else { "no optimizer state" };
                return Err(format!("it holds {what}, expected one"));
            }
        };
        Ok(Self {
            format: f.format,
            config: f.config,
            demonstration: f.demonstration,
            model: f.model,
            warm_start: f.warm_start,
            optimizer,
            records_digest: f.records_digest,
            rollouts: f.rollouts,
            records: Vec::new(),
        })
    }
}

/// Format version of checkpoints.
pub const FORMAT: u32 = 3;

impl Checkpoint {
    /// The digest of no records.
    pub fn no_records() -> String {
        digest::digest(b"")
    }

    /// Reads the checkpoint in `dir` and its records, dropping a record
    /// line the checkpoint does not cover yet (appended before a kill);
    /// a checkpoint whose digest the run's marker does not record (one
    /// edited or replaced) is refused.
    pub fn recover(dir: &Path) -> Result<Self, Error> {
        let path = dir.join(CHECKPOINT);
        let text = crate::input::read_text(&path)
            .map_err(|e| IoError::new(&path, "cannot read the checkpoint", e))?;
        crate::rundir::verify_checkpoint(dir, &path, text.as_bytes())?;
        #[derive(Deserialize)]
        struct Format {
            format: u32,
        }
        let format: Format = serde_json::from_str(&text)
            .map_err(|e| Error::run_file(&path, format!("not a usable checkpoint: {e}")))?;
        if format.format != FORMAT {
            let message = format!("checkpoint format {} is not {FORMAT}; start a new run", format.format);
            return Err(Error::run_file(&path, message));
        }
        let mut c: Checkpoint = serde_json::from_str(&text)
            .map_err(|e| Error::run_file(&path, format!("not a usable checkpoint: {e}")))?;
        let (records, covered) = read_records(dir, c.optimizer.iteration(), &c.records_digest)?;
        let history = records.iter().map(|r| r.report.stats.clone()).collect();
        c.optimizer = c.optimizer.with_history(history).map_err(|e| Error::run_file(&path, e.to_string()))?;
        let file = dir.join(RECORDS);
        let length = std::fs::metadata(&file).map_err(|e| IoError::new(&file, "cannot read", e))?.len();
        if length > covered {
            let f = std::fs::OpenOptions::new()
                .write(true)
                .open(&file)
                .map_err(|e| IoError::new(&file, "cannot open", e))?;
            f.set_len(covered).map_err(|e| IoError::new(&file, "cannot truncate", e))?;
        }
        c.records = records;
        Ok(c)
    }

    /// Appends `record` to `records.jsonl` in `dir` and, unless `save` is
    /// [`Save::RecordOnly`], writes the checkpoint with `optimizer` after
    /// it; both fsynced if it is [`Save::Durable`].
    /// A record the checkpoint does not cover yet is dropped on resume and
    /// its iteration run again. (The checkpoint's own optimizer is left as
    /// it is: the caller holds the current one.)
    pub fn append(
        &mut self,
        dir: &Path,
        record: Record,
        optimizer: &Optimizer,
        save: Save,
    ) -> Result<(), Error> {
        let mut line = serde_json::to_string(&record).expect("records serialize");
        line.push('\n');
        let file = dir.join(RECORDS);
        let io = |e| IoError::new(&file, "cannot append to", e);
        let mut f = std::fs::OpenOptions::new().append(true).create(true).open(&file).map_err(io)?;
        std::io::Write::write_all(&mut f, line.as_bytes()).map_err(io)?;
        let durability = if save == Save::Durable {
            f.sync_data().map_err(io)?;
            Durability::Synced
        } else {
            Durability::Unsynced
        };
        self.records_digest = continue_digest(&self.records_digest, line.as_bytes());
        self.records.push(record);
        if save == Save::RecordOnly {
            return Ok(());
        }
        self.write_with(optimizer, dir, durability)
    }

    /// Writes the checkpoint into `dir`, atomically, with `durability`
    /// (see [`atomic::Durability`]); an empty `records.jsonl` beside it
    /// if there is none yet.
    pub fn write(&self, dir: &Path, durability: Durability) -> Result<(), Error> {
        self.write_with(&self.optimizer, dir, durability)
    }

    /// [`Checkpoint::write`] with `optimizer`, saved without its history
    /// (the records hold it): the file's size does not grow.
    pub(crate) fn write_with(
        &self,
        optimizer: &Optimizer,
        dir: &Path,
        durability: Durability,
    ) -> Result<(), Error> {
        let records = dir.join(RECORDS);
        if !records.exists() {
            atomic::write_bytes_with(&records, durability, b"")?;
        }
        #[derive(Serialize)]
        struct File<'a> {
            format: u32,
            config: &'a str,
            demonstration: &'a str,
            #[serde(skip_serializing_if = "Option::is_none")]
            model: &'a Option<String>,
            #[serde(skip_serializing_if = "Option::is_none")]
            warm_start: &'a Option<WarmRecord>,
            #[serde(flatten)]
            optimizer: phasemp_core::optimizer::Lean<'a>,
            records_digest: &'a str,
            #[serde(skip_serializing_if = "<[SavedRollout]>::is_empty")]
            rollouts: &'a [SavedRollout],
        }
        let file = File {
            format: self.format,
            config: &self.config,
            demonstration: &self.demonstration,
            model: &self.model,
            warm_start: &self.warm_start,
            optimizer: optimizer.lean(),
            records_digest: &self.records_digest,
            rollouts: &self.rollouts,
        };
        let json = serde_json::to_vec(&file).expect("checkpoints serialize");
        // The marker first: until the new file replaces the old, both are the run's.
        crate::rundir::record_checkpoint(dir, &json, durability)?;
        let path = dir.join(CHECKPOINT);
        Ok(atomic::write_bytes_with(&path, durability, &json)?)
    }
}

/// The first `n` records of `dir/records.jsonl`, checked against `digest`,
/// and the byte length they take.
fn read_records(dir: &Path, n: usize, digest: &str) -> Result<(Vec<Record>, u64), Error> {
    let file = dir.join(RECORDS);
    let text = crate::input::read_text(&file)
        .map_err(|e| IoError::new(&file, "cannot read the run's records", e))?;
    let mut records = Vec::with_capacity(n);
    let mut covered = 0usize;
    let mut running = Checkpoint::no_records();
    for line in text.split_inclusive('\n').take(n) {
        if !line.ends_with('\n') {
            break;
        }
        let record: Record = serde_json::from_str(line)
            .map_err(|e| Error::run_file(&file, format!("record {}: {e}", records.len() + 1)))?;
        running = continue_digest(&running, line.as_bytes());
        covered += line.len();
        records.push(record);
    }
    if records.len() != n || running != digest {
        let message = format!(
            "holds {} whole records that do not match the checkpoint's {n}; the run cannot be resumed",
            records.len()
        );
        return Err(Error::run_file(&file, message));
    }
    Ok((records, covered as u64))
}
