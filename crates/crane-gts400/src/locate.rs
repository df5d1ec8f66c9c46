//! Where the configured vendor library is looked for (`gts400.library`, docs/rig.md):
//!
//! - a path with a directory (`/opt/googol/lib/libgts.so`, `lib/libgts.so`) is loaded
//!   as it is, a relative one from the working directory;
//! - a bare file name (`libgts_fake.so`) is looked up beside the running executable
//!   first (where `cargo build` puts the binaries and the fake board library), then by
//!   the dynamic loader's own search (`LD_LIBRARY_PATH`, `/etc/ld.so.cache`, `/lib`,
//!   `/usr/lib`).

use std::ffi::OsStr;
use std::path::{Component, Path, PathBuf};

/// One place a library is looked for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Place {
    /// A file at this path.
    File(PathBuf),
    /// The dynamic loader's search for this bare name.
    Loader(PathBuf),
}

/// The dynamic loader's search, in words.
pub const LOADER_SEARCH: &str =
    "the dynamic loader's search path (LD_LIBRARY_PATH, /etc/ld.so.cache, /lib, /usr/lib)";

impl std::fmt::Display for Place {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Place::File(p) => write!(f, "{}", p.display()),
            Place::Loader(name) => write!(f, "{} in {LOADER_SEARCH}", name.display()),
        }
    }
}

/// The file name of `configured` if it is a bare name (no directory at all).
fn bare_name(configured: &Path) -> Option<&OsStr> {
    let mut parts = configured.components();
    match (parts.next(), parts.next()) {
        (Some(Component::Normal(name)), None) => Some(name),
        _ => None,
    }
}

/// Where `configured` is looked for, in order; `exe_dir` is the running executable's
/// directory (if known).
pub fn places(configured: &Path, exe_dir: Option<&Path>) -> Vec<Place> {
    match bare_name(configured) {
        None => vec![Place::File(configured.to_path_buf())],
        Some(name) => exe_dir
            .map(|dir| Place::File(dir.join(name)))
            .into_iter()
            .chain([Place::Loader(PathBuf::from(name))])
            .collect(),
    }
}

/// The directory of the running executable.
pub fn exe_dir() -> Option<PathBuf> {
    std::env::current_exe()
        .ok()
        .and_then(|p| p.parent().map(Path::to_path_buf))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bare_name_is_looked_for_beside_the_executable_then_by_the_loader() {
        let exe = Path::new("/opt/crane/bin");
        assert_eq!(
            places(Path::new("libgts_fake.so"), Some(exe)),
            [
                Place::File(PathBuf::from("/opt/crane/bin/libgts_fake.so")),
                Place::Loader(PathBuf::from("libgts_fake.so"))
            ]
        );
        assert_eq!(
            places(Path::new("libgts.so"), None),
            [Place::Loader(PathBuf::from("libgts.so"))]
        );
    }

    #[test]
    fn a_path_with_a_directory_is_taken_as_it_is() {
        let exe = Some(Path::new("/opt/crane/bin"));
        for p in [
            "/opt/googol/lib/libgts.so",
            "target/debug/libgts_fake.so",
            "./libgts.so",
            "../libgts.so",
        ] {
            assert_eq!(
                places(Path::new(p), exe),
                [Place::File(PathBuf::from(p))],
                "{p}"
            );
        }
    }
}
