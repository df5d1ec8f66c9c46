//! Loading the vendor library: a library that is not the vendor's is refused, naming
//! the first missing function.

use crane_gts400::{Gts, GtsError};
use std::path::Path;

/// libm is on every Linux machine and has none of the GT_ functions: the same
/// situation as Debian's unrelated libgts.so.
#[test]
fn a_library_without_the_functions_is_refused_naming_the_first_missing() {
    let libm = [
        "/lib/x86_64-linux-gnu/libm.so.6",
        "/usr/lib/libm.so.6",
        "/lib64/libm.so.6",
    ]
    .into_iter()
    .map(Path::new)
    .find(|p| p.exists())
    .expect("libm");
    match Gts::load(libm) {
        Err(e @ GtsError::MissingSymbol { symbol, .. }) => {
            assert_eq!(symbol, "GT_Open");
            let text = e.to_string();
            assert!(text.contains("GNU Triangulated Surface"), "{text}");
            assert!(text.contains("gts400.library"), "{text}");
        }
        other => panic!("{other:?}"),
    }
}
