//! The control file named by `GTS_FAKE_CONTROL`: inputs and failures set by a test.

use std::os::unix::fs::MetadataExt;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// The exported functions, for failure injection (`fail.NAME = code`): the driver's own
/// list, so that the fake names exactly the functions the driver resolves.
pub use crane_gts400::Symbol as Func;

/// How often the control file is re-read even when its metadata looks unchanged (file
/// times have a coarse granularity).
const REREAD: Duration = Duration::from_millis(5);

/// What identifies one version of the file: inode, size and modification time.
type FileKey = (u64, u64, i64, i64);

/// The values of the control file, and when it was last read.
#[derive(Debug, Clone, PartialEq)]
pub struct Control {
    path: Option<PathBuf>,
    key: Option<FileKey>,
    last_read: Option<Instant>,
    /// The IO e-stop input is active.
    pub estop: bool,
    /// The drive alarm input of axis 1 is active.
    pub alarm: bool,
    /// The following-error flag of axis 1 is set.
    pub following_error: bool,
    /// The payload kick: a change of this value adds it to the swing rate once.
    pub kick_omega_rad_per_s: f64,
    fails: [i16; Func::COUNT],
}

impl Control {
    /// No file: all inputs off, no failures.
    pub const NONE: Control = Control {
        path: None,
        key: None,
        last_read: None,
        estop: false,
        alarm: false,
        following_error: false,
        kick_omega_rad_per_s: 0.0,
        fails: [0; Func::COUNT],
    };

    /// The code `func` is made to return (0: none).
    pub fn fail(&self, func: Func) -> i16 {
        self.fails[func as usize]
    }

    /// Take the file's path from the environment (a changed path is read at the next
    /// [`Control::refresh`]).
    pub fn path_from_env(&mut self) {
        let path = std::env::var_os(crate::CONTROL_ENV)
            .filter(|p| !p.is_empty())
            .map(PathBuf::from);
        if path != self.path {
            self.path = path;
            self.key = None;
            self.last_read = None;
            self.set_values("", false);
        }
    }

    /// Re-read the file if its metadata changed or 5 ms have passed since the last
    /// read.
    pub fn refresh(&mut self, now: Instant) {
        let Some(path) = &self.path else {
            return;
        };
        let key = std::fs::metadata(path)
            .ok()
            .map(|m| (m.ino(), m.size(), m.mtime(), m.mtime_nsec()));
        let changed = key != self.key;
        let due = self
            .last_read
            .is_none_or(|t| now.saturating_duration_since(t) >= REREAD);
        if !changed && !due {
            return;
        }
        // A missing or unreadable file means all off.
        let text = std::fs::read_to_string(path).unwrap_or_default();
        self.key = key;
        self.last_read = Some(now);
        // Warn about bad lines only when the file changed, not at every periodic read.
        self.set_values(&text, changed);
    }

    fn set_values(&mut self, text: &str, warn: bool) {
        self.estop = false;
        self.alarm = false;
        self.following_error = false;
        self.kick_omega_rad_per_s = 0.0;
        self.fails = [0; Func::COUNT];
        for (n, line) in text.lines().enumerate() {
            if let Err(e) = self.apply_line(line)
                && warn
            {
                eprintln!("gts-fake: control file line {}: {e}: {line:?}", n + 1);
            }
        }
    }

    fn apply_line(&mut self, line: &str) -> Result<(), String> {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            return Ok(());
        }
        let (key, value) = line
            .split_once('=')
            .ok_or_else(|| "expected `key = value`".to_string())?;
        let (key, value) = (key.trim(), value.trim());
        let flag = || match value {
            "1" | "true" => Ok(true),
            "0" | "false" => Ok(false),
            _ => Err(format!("{key} must be 0 or 1")),
        };
        match key {
            "estop" => self.estop = flag()?,
            "alarm" => self.alarm = flag()?,
            "following_error" => self.following_error = flag()?,
            "kick_omega_rad_per_s" => {
                let v: f64 = value.parse().map_err(|e| format!("{key}: {e}"))?;
                if !v.is_finite() {
                    return Err(format!("{key} must be finite"));
                }
                self.kick_omega_rad_per_s = v;
            }
            _ => {
                let name = key
                    .strip_prefix("fail.")
                    .ok_or_else(|| format!("unknown key {key}"))?;
                let func =
                    Func::from_name(name).ok_or_else(|| format!("unknown function {name}"))?;
                self.fails[func as usize] = value.parse().map_err(|e| format!("{key}: {e}"))?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parsed(text: &str) -> Control {
        let mut c = Control::NONE;
        c.set_values(text, false);
        c
    }

    #[test]
    fn lines_set_inputs_and_failures() {
        let c = parsed(
            "# a comment\n\nestop = 1\nalarm=true\nfail.GT_GetEncPos = -10\n\
             fail.GT_Open = -6 # trailing comment\nkick_omega_rad_per_s = 0.5\n",
        );
        assert!(c.estop && c.alarm && !c.following_error);
        assert_eq!(c.fail(Func::GetEncPos), -10);
        assert_eq!(c.fail(Func::Open), -6);
        assert_eq!(c.fail(Func::Close), 0);
        assert_eq!(c.kick_omega_rad_per_s, 0.5);
    }

    #[test]
    fn bad_lines_are_skipped_and_the_rest_applies() {
        let c = parsed("estop = maybe\nfail.GT_Nope = 1\nnonsense\nalarm = 1\nfail.GT_Stop = x\n");
        assert!(!c.estop && c.alarm);
        assert_eq!(c.fails, [0; 16]);
    }

    #[test]
    fn every_name_maps_to_its_function() {
        for (i, f) in Func::ALL.iter().enumerate() {
            assert_eq!(*f as usize, i);
            assert_eq!(Func::from_name(f.name()), Some(*f));
        }
    }
}
