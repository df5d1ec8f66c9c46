//! The iceoryx2 probes: the directories every channel needs, and the node registry
//! with the resources dead processes left behind (removed with `clean`).

use super::Check;
use crane_ipc::iceoryx2_root;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Create `dir` if missing, then create and remove a probe file in it.
fn probe_writable(dir: &Path, create: bool) -> Result<bool, String> {
    let mut created = false;
    if create && !dir.exists() {
        std::fs::create_dir_all(dir).map_err(|e| format!("cannot create: {e}"))?;
        created = true;
    }
    let probe = dir.join(format!(".cranectl-doctor-{}", std::process::id()));
    std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
        .map_err(|e| format!("not writable: {e}"))?;
    std::fs::remove_file(&probe).map_err(|e| format!("probe not removable: {e}"))?;
    Ok(created)
}

pub(super) fn check_iceoryx2_dirs() -> Check {
    const NAME: &str = "iceoryx2_dirs";
    let root = PathBuf::from(iceoryx2_root());
    let shm = Path::new("/dev/shm");
    let mut found = Vec::new();
    let mut fixes = Vec::new();
    match probe_writable(shm, false) {
        Ok(_) => found.push(format!("{} writable", shm.display())),
        Err(e) => {
            found.push(format!("{} {e}", shm.display()));
            fixes.push("mount -t tmpfs -o mode=1777 tmpfs /dev/shm".to_string());
        }
    }
    match probe_writable(&root, true) {
        Ok(created) => found.push(format!(
            "{} writable{}",
            root.display(),
            if created { " (created)" } else { "" }
        )),
        Err(e) => {
            found.push(format!("{} {e}", root.display()));
            fixes.push(format!(
                "run the rig as the owner of {0}, or remove {0} and let the rig's user create it",
                root.display()
            ));
        }
    }
    if fixes.is_empty() {
        Check::ok(NAME, found.join(", "))
    } else {
        Check::fail(
            NAME,
            format!("{}: no process can open a channel", found.join(", ")),
            fixes.join("; "),
        )
    }
}

/// What the iceoryx2 node registry holds.
#[derive(Debug, Default, Clone, PartialEq, Eq)]
struct NodeCensus {
    /// Nodes of running processes, described as `name (pid N)`.
    pub alive: Vec<String>,
    /// Nodes of dead processes still holding resources (after --clean: not removed).
    pub dead: usize,
    /// Dead nodes whose resources --clean removed.
    pub removed: usize,
    /// Dead nodes --clean could not remove, with the reason.
    pub clean_errors: Vec<String>,
    /// Nodes this user may not inspect.
    pub inaccessible: usize,
    /// Nodes in an undefined (corrupted) state.
    pub undefined: usize,
}

/// Judge the node census.
fn classify_nodes(census: &NodeCensus, clean: bool) -> Check {
    const NAME: &str = "iceoryx2_nodes";
    let mut found = format!("{} alive", census.alive.len());
    if !census.alive.is_empty() {
        let _ = write!(found, " ({})", census.alive.join(", "));
    }
    let _ = write!(found, ", {} dead", census.dead);
    if clean {
        let _ = write!(found, ", {} removed by --clean", census.removed);
    }
    if !census.clean_errors.is_empty() {
        let _ = write!(found, " (not removed: {})", census.clean_errors.join(", "));
    }
    if census.inaccessible > 0 {
        let _ = write!(found, ", {} inaccessible", census.inaccessible);
    }
    if census.undefined > 0 {
        let _ = write!(found, ", {} undefined", census.undefined);
    }
    let mut fixes = Vec::new();
    if census.dead > 0 {
        fixes.push(if clean {
            "stop the rig and run cranectl doctor --clean as root".to_string()
        } else {
            "cranectl doctor --clean".to_string()
        });
    }
    if census.inaccessible > 0 {
        fixes.push("run cranectl doctor as the rig's user or as root".to_string());
    }
    if census.undefined > 0 {
        fixes.push(
            "stop every crane process, then remove the iceoryx2 directory and /dev/shm/iox2_*"
                .to_string(),
        );
    }
    if fixes.is_empty() {
        Check::ok(NAME, found)
    } else {
        Check::warn(NAME, found, fixes.join("; "))
    }
}

fn node_census(clean: bool) -> Result<NodeCensus, String> {
    use iceoryx2::node::{NodeCleanupFailure, NodeView};
    use iceoryx2::prelude::{CallbackProgression, Config, Node, NodeState, ipc};
    let mut census = NodeCensus::default();
    Node::<ipc::Service>::list(Config::global_config(), |state| {
        match state {
            NodeState::Alive(view) => census.alive.push(match view.details() {
                Some(d) => format!("{} pid {}", d.executable(), d.process_id()),
                None => "? pid ?".to_string(),
            }),
            NodeState::Dead(view) if clean => match view.try_remove_stale_resources() {
                Ok(()) | Err(NodeCleanupFailure::ResourcesAlreadyCleanedUp) => census.removed += 1,
                Err(e) => {
                    census.dead += 1;
                    census.clean_errors.push(e.to_string());
                }
            },
            NodeState::Dead(_) => census.dead += 1,
            NodeState::Inaccessible(_) => census.inaccessible += 1,
            NodeState::Undefined(_) => census.undefined += 1,
        }
        CallbackProgression::Continue
    })
    .map_err(|e| e.to_string())?;
    Ok(census)
}

pub(super) fn check_iceoryx2_nodes(clean: bool) -> Check {
    match node_census(clean) {
        Ok(census) => classify_nodes(&census, clean),
        Err(e) => Check::warn(
            "iceoryx2_nodes",
            format!("cannot list the nodes under {} ({e})", iceoryx2_root()),
            "make the iceoryx2 directory readable (see iceoryx2_dirs)",
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::doctor::Status;

    #[test]
    fn node_census_verdicts() {
        let clean = NodeCensus::default();
        assert_eq!(classify_nodes(&clean, false).status, Status::Ok);
        let dead = NodeCensus {
            alive: vec!["crane-sim pid 7".into()],
            dead: 2,
            ..NodeCensus::default()
        };
        let c = classify_nodes(&dead, false);
        assert_eq!(c.status, Status::Warn);
        assert_eq!(c.found, "1 alive (crane-sim pid 7), 2 dead");
        assert_eq!(c.fix.as_deref(), Some("cranectl doctor --clean"));
        let removed = NodeCensus {
            removed: 2,
            ..NodeCensus::default()
        };
        let c = classify_nodes(&removed, true);
        assert_eq!(c.status, Status::Ok);
        assert_eq!(c.found, "0 alive, 0 dead, 2 removed by --clean");
    }
}
