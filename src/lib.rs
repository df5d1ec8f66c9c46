//! crane-rt: binaries (`cranectl`, later the rig processes) and system tests.
