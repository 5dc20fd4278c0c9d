//! The simulated elastic arm (issue 3). Placeholder until that issue lands.
