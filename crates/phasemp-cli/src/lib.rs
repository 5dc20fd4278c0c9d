//! The figures of the `phasemp` command, as a library: a front end that
//! registers plant kinds of its own (a test, another binary) draws their
//! figures as the command draws the built-in ones.

mod extension_figures;
pub mod figures;
