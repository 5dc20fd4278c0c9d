//! Integration tests of phasemp-core against docs/method.md: its invariants,
//! closed-form cases and independent re-implementations of its formulas.

mod common;

mod basis;
mod cmaes;
mod crossing;
mod driver;
mod experiment;
mod fit;
mod limits;
mod metrics;
mod params;
mod phase;
mod plan;
mod plan_optimality;
mod robustness;
mod rwr;
mod spline;
mod warm;
