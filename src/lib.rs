//! crane-rt: the binaries (`cranectl` and the rig processes) and the system tests.
//!
//! The binaries live in `src/bin/`; the logic they run lives in the crates under
//! `crates/`. System tests that start the binaries are in `tests/`.
