//! How much one call may allocate on a caller's word.
//!
//! Functions that allocate by a size they are given (a number of samples
//! `T`, basis functions, parameters) ask [`check`] first: the size's values
//! are counted with checked arithmetic and compared with [`MAX_VALUES`], so
//! a huge request is an error that names the sizes, not an allocation
//! failure (which aborts the process, a Python interpreter with it) or an
//! overflow (a panic).
//!
//! ```
//! use phasemp_core::limits::{self, MAX_VALUES};
//! assert_eq!(limits::check("a basis", &[("T", 500), ("m", 9)]), Ok(4500));
//! let e = limits::check("a basis", &[("T", 1 << 40), ("m", 9)]).unwrap_err();
//! assert_eq!(e.values, Some(9 << 40));
//! assert!(e.to_string().contains(&format!("T = {}", 1u64 << 40)));
//! assert!(e.to_string().contains(&MAX_VALUES.to_string()));
//! assert_eq!(limits::check("x", &[("n", usize::MAX), ("m", 2)]).unwrap_err().values, None);
//! ```

use thiserror::Error;

/// The most `f64` values one request may ask for: 2^28, 2 GiB. The
/// paper's largest arrays (a 10,000-step phase-rate basis of 9 functions,
/// 30 samples of 37 parameters) hold under 10^5.
pub const MAX_VALUES: usize = 1 << 28;

/// A request for more values than [`MAX_VALUES`] (boxed, so that the
/// error enums that carry it stay small; its fields read through it).
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("{}: {}, {}, more than the limit of {MAX_VALUES} values (2 GiB)", .0.what, named(&.0.sizes), counted(&.0.values))]
pub struct LimitError(Box<Request>);

/// What a [`LimitError`] refused.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Request {
    /// What would have been allocated.
    pub what: String,
    /// The sizes it was asked for by, each with its name as the caller knows it.
    pub sizes: Vec<(String, usize)>,
    /// Their product, the values asked for; `None` when it overflows `usize`.
    pub values: Option<usize>,
}

impl std::ops::Deref for LimitError {
    type Target = Request;
    fn deref(&self) -> &Request {
        &self.0
    }
}

fn named(sizes: &[(String, usize)]) -> String {
    let named: Vec<String> = sizes.iter().map(|(name, n)| format!("{name} = {n}")).collect();
    named.join(" times ")
}

fn counted(values: &Option<usize>) -> String {
    match values {
        Some(v) => format!("{v} values"),
        None => "more values than a usize counts".into(),
    }
}

/// The number of values `what` holds, the product of `sizes` (each named
/// as the caller knows it), if it is at most [`MAX_VALUES`].
pub fn check(what: &str, sizes: &[(&str, usize)]) -> Result<usize, LimitError> {
    let values = sizes.iter().try_fold(1usize, |product, (_, n)| product.checked_mul(*n));
    match values {
        Some(v) if v <= MAX_VALUES => Ok(v),
        _ => Err(LimitError(Box::new(Request {
            what: what.to_string(),
            sizes: sizes.iter().map(|(name, n)| (name.to_string(), *n)).collect(),
            values,
        }))),
    }
}
