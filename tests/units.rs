//! The systemd units in systemd/ agree with the binaries and the configuration they
//! start: every flag an `ExecStart=` passes exists in that binary, the installed
//! configuration is valid, its priorities fit the units' `LimitRTPRIO=`, and the paths
//! the units open for writing are the ones the configuration uses. `scripts/check-units`
//! (in `.ci/run`) verifies the unit syntax and rates their exposure.

use iceoryx2::prelude::SemanticString;
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

const UNITS_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/systemd");

fn binary(name: &str) -> &'static str {
    match name {
        "crane-sim" => env!("CARGO_BIN_EXE_crane-sim"),
        "crane-gts400" => env!("CARGO_BIN_EXE_crane-gts400"),
        "crane-controller" => env!("CARGO_BIN_EXE_crane-controller"),
        "crane-supervisor" => env!("CARGO_BIN_EXE_crane-supervisor"),
        "crane-logger" => env!("CARGO_BIN_EXE_crane-logger"),
        "crane-bridge" => env!("CARGO_BIN_EXE_crane-bridge"),
        other => panic!("a unit starts {other}, which this workspace does not build"),
    }
}

/// Every `Key=value` of a unit file (and of the shared drop-in), last one wins, with
/// repeated keys also kept in order.
fn keys(text: &str) -> BTreeMap<String, Vec<String>> {
    let mut keys: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for line in text.lines() {
        let line = line.trim();
        if line.starts_with('#') || line.starts_with('[') || line.is_empty() {
            continue;
        }
        if let Some((key, value)) = line.split_once('=') {
            keys.entry(key.to_string())
                .or_default()
                .push(value.to_string());
        }
    }
    keys
}

fn services() -> Vec<(String, BTreeMap<String, Vec<String>>)> {
    let mut units: Vec<_> = std::fs::read_dir(UNITS_DIR)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "service"))
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, keys(&std::fs::read_to_string(&p).unwrap()))
        })
        .collect();
    units.sort();
    assert_eq!(units.len(), 6, "one unit per process");
    units
}

fn one<'a>(unit: &'a BTreeMap<String, Vec<String>>, key: &str, name: &str) -> &'a str {
    unit.get(key)
        .and_then(|v| v.last())
        .unwrap_or_else(|| panic!("{name} has no {key}="))
}

fn installed_config() -> crane_config::Config {
    let path = Path::new(UNITS_DIR).join("etc/crane.toml");
    crane_config::Config::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn every_flag_a_unit_passes_exists_in_its_binary() {
    for (name, unit) in services() {
        let exec = one(&unit, "ExecStart", &name);
        let mut words = exec.split_whitespace();
        let program = words.next().unwrap();
        let binary_name = Path::new(program).file_name().unwrap().to_str().unwrap();
        assert_eq!(
            format!("{binary_name}.service"),
            name,
            "each unit runs its own process"
        );
        let help = Command::new(binary(binary_name))
            .arg("--help")
            .output()
            .unwrap();
        assert!(help.status.success(), "{binary_name} --help");
        let help = String::from_utf8_lossy(&help.stdout);
        let flags: Vec<&str> = words.filter(|w| w.starts_with("--")).collect();
        assert!(!flags.is_empty(), "{name}: {exec}");
        for flag in flags {
            let flag = flag.split('=').next().unwrap();
            assert!(
                help.contains(&format!("{flag} ")) || help.contains(&format!("{flag}\n")),
                "{name} passes {flag}, which {binary_name} does not take:\n{help}"
            );
        }
        // A wrong flag is refused, so the check above means something.
        let wrong = Command::new(binary(binary_name))
            .arg("--no-such-flag")
            .output()
            .unwrap();
        assert_eq!(wrong.status.code(), Some(2), "{binary_name} --no-such-flag");
    }
}

#[test]
fn the_installed_configuration_is_valid_and_fits_the_units() {
    let config = installed_config();
    let rt = &config.runtime;
    let granted = |unit: &str| -> u8 {
        let services = services();
        let (_, keys) = services.iter().find(|(n, _)| n == unit).unwrap();
        one(keys, "LimitRTPRIO", unit).parse().unwrap()
    };
    for (unit, process) in [
        ("crane-sim.service", &rt.io),
        ("crane-gts400.service", &rt.io),
        ("crane-supervisor.service", &rt.supervisor),
        ("crane-controller.service", &rt.controller),
    ] {
        assert!(
            process.priority <= granted(unit),
            "{unit}: priority {} above LimitRTPRIO={}",
            process.priority,
            granted(unit)
        );
        assert!(process.require_realtime, "the rig refuses to run late");
    }
    assert!(
        rt.io.priority > rt.supervisor.priority && rt.supervisor.priority > rt.controller.priority,
        "I/O highest, then supervisor, then controller"
    );
    // The logger writes under its StateDirectory=.
    let logger = services()
        .into_iter()
        .find(|(n, _)| n == "crane-logger.service")
        .unwrap()
        .1;
    let state = format!(
        "/var/lib/{}",
        one(&logger, "StateDirectory", "crane-logger")
    );
    assert!(
        config.logger.dir.starts_with(&state),
        "logger.dir {} is not under {state}",
        config.logger.dir.display()
    );
}

#[test]
fn the_iceoryx2_configuration_is_where_the_units_may_write() {
    let config = installed_config();
    let path = config.runtime.iceoryx2_config.expect("the rig names one");
    assert_eq!(path, Path::new("/etc/crane/iceoryx2.toml"));
    let shipped = Path::new(UNITS_DIR).join("etc/iceoryx2.toml");
    let file = iceoryx2::prelude::FilePath::new(shipped.to_str().unwrap().as_bytes()).unwrap();
    let iceoryx2 = iceoryx2::config::Config::from_file(&file).expect("iceoryx2 reads it");
    let root = iceoryx2.global.root_path().to_string();
    assert_eq!(root, "/run/crane/iceoryx2/");
    let tmpfiles = std::fs::read_to_string(Path::new(UNITS_DIR).join("crane-rt.tmpfiles")).unwrap();
    assert!(
        tmpfiles.contains("d /run/crane/iceoryx2 0700 crane crane"),
        "tmpfiles creates the root for the crane user"
    );
    let shared = keys(
        &std::fs::read_to_string(Path::new(UNITS_DIR).join("crane-.service.d/10-crane-rt.conf"))
            .unwrap(),
    );
    let writable = one(&shared, "ReadWritePaths", "the drop-in");
    assert!(
        writable.split_whitespace().any(|p| root.starts_with(p)),
        "{writable}"
    );
    assert!(
        writable.split_whitespace().any(|p| p == "/dev/shm"),
        "{writable}"
    );
    assert_eq!(one(&shared, "RemoveIPC", "the drop-in"), "no");
    assert_eq!(one(&shared, "User", "the drop-in"), "crane");
}
