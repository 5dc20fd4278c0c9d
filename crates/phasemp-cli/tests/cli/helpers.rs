//! Helpers: a temporary directory with generated demonstrations and
//! configs, and a runner for the binary.

use std::path::{Path, PathBuf};
use std::process::Command;

/// Rate and length of the paper's recording.
pub const RATE: f64 = 480.0;
pub const SAMPLES: usize = 5959;

/// Minimum-jerk interpolation through `(time, value)` knots.
fn min_jerk(knots: &[(f64, f64)], t: f64) -> f64 {
    if t <= knots[0].0 {
        return knots[0].1;
    }
    for w in knots.windows(2) {
        let ((t0, q0), (t1, q1)) = (w[0], w[1]);
        if t <= t1 {
            let s = (t - t0) / (t1 - t0);
            return q0 + (q1 - q0) * s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
        }
    }
    knots[knots.len() - 1].1
}

fn joint_1_knots() -> [(f64, f64); 7] {
    let end = (SAMPLES - 1) as f64 / RATE;
    [(0.0, 0.0), (2.0, 0.0), (6.0, -0.35), (6.4, -0.35), (7.6, 0.40), (8.5, 0.40), (end, 0.0)]
}

/// The docs/arm.md §3 putt: joint 1 backswings to -0.35 rad by 6 s, pauses,
/// downswings to +0.40 by 7.6 s through 0.1 rad, holds, returns; joints 2-4
/// hold an address pose and settle slowly (still when joint 1 crosses).
pub fn putt() -> nalgebra::DMatrix<f64> {
    let end = (SAMPLES - 1) as f64 / RATE;
    let settle = [(0.0, 0.0), (2.0, 0.0), (6.0, 1.0), (8.5, 1.0), (end, 0.0)];
    let pose = [0.0, 0.6, -0.9, 0.3];
    let small = [0.0, 0.02, -0.03, 0.015];
    let j1 = joint_1_knots();
    nalgebra::DMatrix::from_fn(SAMPLES, 4, |i, d| {
        let t = i as f64 / RATE;
        if d == 0 { min_jerk(&j1, t) } else { pose[d] + small[d] * min_jerk(&settle, t) }
    })
}

/// The time at which the demonstration's downswing passes `q` rad.
pub fn putt_crossing_time(q: f64) -> f64 {
    let (t0, q0, t1, q1) = (6.4, -0.35, 7.6, 0.40);
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..60 {
        let s: f64 = 0.5 * (lo + hi);
        let p = q0 + (q1 - q0) * s.powi(3) * (10.0 - 15.0 * s + 6.0 * s * s);
        if p < q { lo = s } else { hi = s }
    }
    t0 + lo * (t1 - t0)
}

/// The shipped arm model, `data/biorob.xml`.
pub fn model_file() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/biorob.xml")
}

/// A temporary directory for one test.
pub struct Tmp(tempfile::TempDir);

impl Tmp {
    pub fn new() -> Self {
        Self(tempfile::tempdir().unwrap())
    }

    pub fn path(&self, name: &str) -> PathBuf {
        self.0.path().join(name)
    }

    fn demo(&self, name: &str) -> PathBuf {
        let path = self.path(name);
        let names = ["j1", "j2", "j3", "j4"].map(String::from).to_vec();
        let t = phasemp_experiment::trajectory::Trajectory::at_rate(names, putt(), RATE);
        phasemp_experiment::formats::write(&path, "/joint_states", &t).unwrap();
        path
    }

    /// The putt as CSV.
    pub fn csv_demo(&self) -> PathBuf {
        self.demo("putt.csv")
    }

    /// The putt as MCAP on `/joint_states`.
    pub fn mcap_demo(&self) -> PathBuf {
        self.demo("putt.mcap")
    }

    /// A config `name` for `demo` with `extra` TOML appended.
    pub fn config(&self, name: &str, demo: &Path, extra: &str) -> PathBuf {
        let path = self.path(name);
        let text = format!("[demonstration]\npath = {:?}\n\n{extra}", demo.to_str().unwrap());
        std::fs::write(&path, text).unwrap();
        path
    }

    /// A file `name` with `content`.
    pub fn file(&self, name: &str, content: impl AsRef<[u8]>) -> PathBuf {
        let path = self.path(name);
        std::fs::write(&path, content).unwrap();
        path
    }
}

/// A short run of `mode`: a test that is not about convergence.
pub fn few_iterations(mode: &str) -> String {
    format!("[optimizer]\nmode = \"{mode}\"\niterations = 6\nsamples = 12\n")
}

/// A path as `&str`.
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// What a run of the binary did.
pub struct Run {
    pub code: Option<i32>,
    pub stdout: String,
    pub stderr: String,
}

impl Run {
    /// Asserts exit code 0.
    pub fn success(&self) {
        assert_eq!(self.code, Some(0), "stderr: {}", self.stderr);
    }

    /// Asserts exit code `code` and an error message containing `text`.
    pub fn fails(&self, code: i32, text: &str) {
        assert_eq!(self.code, Some(code), "stderr: {}", self.stderr);
        assert!(self.stderr.contains(text), "expected {text:?} in: {}", self.stderr);
        assert!(!self.stderr.contains("panicked"), "{}", self.stderr);
    }
}

/// Runs `phasemp args...`.
pub fn phasemp(args: &[&str]) -> Run {
    let out = Command::new(env!("CARGO_BIN_EXE_phasemp")).args(args).output().unwrap();
    Run {
        code: out.status.code(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// Runs `phasemp args...`, killed after `limit` (a test of something that
/// could block, such as reading a FIFO, fails instead of hanging).
pub fn phasemp_within(args: &[&str], limit: std::time::Duration) -> Run {
    use std::process::Stdio;
    let mut child = Command::new(env!("CARGO_BIN_EXE_phasemp"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > limit {
            child.kill().unwrap();
            child.wait().unwrap();
            panic!("phasemp {args:?} still ran after {limit:?}: killed");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let out = child.wait_with_output().unwrap();
    Run {
        code: out.status.code(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// A FIFO (named pipe) `name` in `t`, which no process writes.
pub fn fifo(t: &Tmp, name: &str) -> PathBuf {
    let path = t.path(name);
    let status = Command::new("mkfifo").arg(&path).status().unwrap();
    assert!(status.success(), "mkfifo {path:?}");
    path
}

/// A JSON file.
pub fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// A JSON array of numbers.
pub fn f64s(v: &serde_json::Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}
