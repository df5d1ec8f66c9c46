//! crane-rt: binaries (`cranectl`, later the rig processes) and system tests.
//!
//! The binaries live in `src/bin/`; the logic they run lives in the crates under
//! `crates/`. System tests that start the binaries are in `tests/`.
