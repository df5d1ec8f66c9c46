//! The crane-rt run-file format (being written).
