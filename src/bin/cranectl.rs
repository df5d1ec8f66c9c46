//! cranectl placeholder while the workspace is assembled.
fn main() {}
