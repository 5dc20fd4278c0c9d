//! `phasemp optimize --interactive`: the value of each rollout
//! (`task.kind = "measured"`) typed in by a person on the terminal.

use phasemp_experiment::task::measured::Prompt;
use std::io::{BufRead, Write};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};

/// The lines of standard input, read on a thread of their own so that a
/// wait can time out; `None` once the input ended.
fn lines() -> &'static Mutex<Receiver<Option<String>>> {
    static LINES: OnceLock<Mutex<Receiver<Option<String>>>> = OnceLock::new();
    LINES.get_or_init(|| {
        let (send, receive) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for line in std::io::stdin().lock().lines() {
                let Ok(line) = line else { break };
                if send.send(Some(line)).is_err() {
                    return;
                }
            }
            let _ = send.send(None);
        });
        Mutex::new(receive)
    })
}

/// The prompt on standard error, answered on standard input.
pub struct Terminal;

impl Prompt for Terminal {
    fn ask(
        &self,
        what: &str,
        timeout: f64,
        accept: &dyn Fn(f64) -> Result<(), String>,
    ) -> Result<f64, String> {
        let lines = lines().lock().unwrap_or_else(|p| p.into_inner());
        let deadline = Instant::now() + Duration::from_secs_f64(timeout);
        let mut stderr = std::io::stderr();
        let _ = write!(stderr, "measured value of the movement just executed, {what} (within {timeout} s): ");
        let _ = stderr.flush();
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let line = match lines.recv_timeout(left) {
                Ok(Some(line)) => line,
                Ok(None) | Err(RecvTimeoutError::Disconnected) => {
                    return Err(
                        "the input ended before a value was typed at the prompt (--interactive)".into()
                    );
                }
                Err(RecvTimeoutError::Timeout) => {
                    return Err(format!(
                        "no value was typed at the prompt within {timeout} s (task.options.timeout)"
                    ));
                }
            };
            let typed = line.trim();
            let checked = typed
                .parse::<f64>()
                .map_err(|_| format!("{typed:?} is not a number"))
                .and_then(|v| accept(v).map(|()| v));
            match checked {
                Ok(value) => return Ok(value),
                Err(why) => {
                    let _ = write!(stderr, "{why}; type {what}: ");
                    let _ = stderr.flush();
                }
            }
        }
    }
}
