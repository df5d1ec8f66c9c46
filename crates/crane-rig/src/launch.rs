//! What a run needs before its processes start: their binaries, the effective
//! configuration in a file they read, the run id, and who already holds the prefix.

use crate::RigError;
use crane_config::Config;
use std::path::{Path, PathBuf};

/// A run id for the logger (and so the run file's name): 8 hex digits from the time and
/// cranectl's pid. cranectl names it so that it can find the file whatever the logger
/// manages to say.
pub(crate) fn run_id() -> String {
    let ms = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as u64);
    format!("{:08x}", ms as u32 ^ std::process::id().rotate_left(16))
}

/// The processes of the rig already running on a prefix, for the refusal of a second
/// one: every `crane-*` process and the `cranectl run` that started them, each as
/// `NAME pid N`; never this process itself, nor other operator tools that merely look
/// at the rig (`cranectl status`, a test's watcher).
pub(crate) fn describe(alive: &[(String, i32)]) -> String {
    let me = i32::try_from(std::process::id()).unwrap_or(-1);
    let rig: Vec<String> = alive
        .iter()
        .filter(|(name, pid)| {
            *pid != me && (name.starts_with("crane-") || name.as_str() == "cranectl-run")
        })
        .map(|(name, pid)| format!("{name} pid {pid}"))
        .collect();
    if rig.is_empty() {
        "its processes are not known: none alive has joined the prefix".into()
    } else {
        rig.join(", ")
    }
}

/// Where crane-sim and crane-controller are: `--bin-dir`, else next to this cranectl.
pub(crate) fn bin_dir(arg: Option<&Path>) -> Result<PathBuf, RigError> {
    let dir = match arg {
        Some(d) => d.to_path_buf(),
        None => std::env::current_exe()
            .ok()
            .and_then(|p| p.parent().map(Path::to_path_buf))
            .ok_or_else(|| RigError::Failed("cannot find the directory of cranectl".into()))?,
    };
    for bin in ["crane-supervisor", "crane-controller", "crane-logger"] {
        if !dir.join(bin).is_file() {
            return Err(RigError::Input(format!(
                "--bin-dir {}: no {bin} there (build it with `cargo build --release`)",
                dir.display()
            )));
        }
    }
    Ok(dir)
}

pub(crate) fn require(dir: &Path, bin: &str) -> Result<(), RigError> {
    if dir.join(bin).is_file() {
        Ok(())
    } else {
        Err(RigError::Input(format!(
            "--bin-dir {}: no {bin} there (build it with `cargo build --release`)",
            dir.display()
        )))
    }
}

/// The effective configuration in a file the child processes read; removed on drop,
/// which `cranectl run` lets happen as soon as every process has read it.
pub(crate) struct TempConfig(PathBuf);

impl TempConfig {
    pub(crate) fn write(config: &Config, prefix: &str) -> Result<Self, RigError> {
        let safe: String = prefix
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
            .collect();
        let path =
            std::env::temp_dir().join(format!("cranectl-run-{}-{safe}.toml", std::process::id()));
        let text = format!(
            "# effective configuration of `cranectl run`, from {}\n{}",
            config.source_name,
            config.to_toml()
        );
        std::fs::write(&path, text)
            .map_err(|e| RigError::Failed(format!("{}: cannot write: {e}", path.display())))?;
        Ok(TempConfig(path))
    }

    pub(crate) fn path_str(&self) -> String {
        self.0.display().to_string()
    }
}

impl Drop for TempConfig {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_running_rig_is_named_without_this_process_or_mere_observers() {
        let me = std::process::id() as i32;
        let alive = [
            ("crane-controller".to_string(), 12),
            ("crane-sim".to_string(), 11),
            ("cranectl-run".to_string(), 10),
            ("cranectl-run".to_string(), me),
            ("cranectl-status".to_string(), 13),
            ("test-watch".to_string(), 14),
        ];
        assert_eq!(
            describe(&alive),
            "crane-controller pid 12, crane-sim pid 11, cranectl-run pid 10"
        );
        assert!(describe(&alive[3..]).contains("not known"));
    }
}
