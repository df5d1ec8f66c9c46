//! The CPU probes: frequency governors, isolated CPUs, the pinning of the tick threads
//! and the PM QoS device that holds the C-states down.

use super::{Check, processes, read_trimmed};
use crane_config::RuntimeConfig;
use crane_tick::{PM_QOS_DEVICE, format_cpu_list, parse_cpu_list};

// ---------------------------------------------------------------------------------------
// CPU frequency governor

/// Judge the scaling governors, one `(cpu, governor)` per CPU that exposes cpufreq.
fn classify_governors(governors: &[(usize, String)]) -> Check {
    const NAME: &str = "cpu_governor";
    if governors.is_empty() {
        return Check::ok(NAME, "not exposed (virtual machine or fixed clock)");
    }
    let mut by_gov: Vec<(&str, Vec<usize>)> = Vec::new();
    for (cpu, gov) in governors {
        match by_gov.iter_mut().find(|(g, _)| g == gov) {
            Some((_, cpus)) => cpus.push(*cpu),
            None => by_gov.push((gov, vec![*cpu])),
        }
    }
    let found = by_gov
        .iter()
        .map(|(g, cpus)| format!("{g} on CPU {}", format_cpu_list(cpus)))
        .collect::<Vec<_>>()
        .join(", ");
    if by_gov.iter().all(|(g, _)| *g == "performance") {
        Check::ok(NAME, found)
    } else {
        Check::warn(
            NAME,
            format!("{found}: frequency changes add latency"),
            "cpupower frequency-set -g performance",
        )
    }
}

pub(super) fn check_cpu_governor() -> Check {
    let mut governors = Vec::new();
    if let Ok(dir) = std::fs::read_dir("/sys/devices/system/cpu") {
        for entry in dir.flatten() {
            let name = entry.file_name();
            let Some(cpu) = name
                .to_str()
                .and_then(|n| n.strip_prefix("cpu"))
                .and_then(|n| n.parse::<usize>().ok())
            else {
                continue;
            };
            if let Some(gov) = read_trimmed(entry.path().join("cpufreq/scaling_governor")) {
                governors.push((cpu, gov));
            }
        }
    }
    governors.sort();
    classify_governors(&governors)
}

// ---------------------------------------------------------------------------------------
// Isolated CPUs and pinning

fn read_cpu_list(path: &str) -> Vec<usize> {
    read_trimmed(path)
        .and_then(|s| parse_cpu_list(&s).ok())
        .unwrap_or_default()
}

fn pinned(rt: &RuntimeConfig) -> Vec<(&'static str, usize)> {
    processes(rt)
        .iter()
        .filter_map(|(n, p)| p.cpu.map(|c| (*n, c as usize)))
        .collect()
}

/// Judge the isolated CPUs against the pinned tick threads.
fn classify_isolation(isolated: &[usize], nohz_full: &[usize], pinned: &[(&str, usize)]) -> Check {
    const NAME: &str = "isolated_cpus";
    let found = format!(
        "isolated {}, nohz_full {}",
        format_cpu_list(isolated),
        format_cpu_list(nohz_full)
    );
    if isolated.is_empty() {
        return Check::warn(
            NAME,
            format!("{found}: the tick shares its CPU with everything else"),
            "isolcpus=1 nohz_full=1 rcu_nocbs=1 on the kernel command line, and runtime.io.cpu = 1",
        );
    }
    let on_isolated: Vec<String> = pinned
        .iter()
        .filter(|(_, c)| isolated.contains(c))
        .map(|(n, c)| format!("{n} on CPU {c}"))
        .collect();
    if on_isolated.is_empty() {
        return Check::warn(
            NAME,
            format!("{found}, but no tick thread is pinned to an isolated CPU"),
            format!("runtime.io.cpu = {} in the configuration", isolated[0]),
        );
    }
    Check::ok(NAME, format!("{found}; {}", on_isolated.join(", ")))
}

/// Judge the pinned CPUs against the online ones.
fn classify_pinning(online: &[usize], pinned: &[(&str, usize)]) -> Check {
    const NAME: &str = "cpu_pinning";
    if pinned.is_empty() {
        return Check::ok(
            NAME,
            format!(
                "no tick thread pinned (runtime.*.cpu unset); online CPUs {}",
                format_cpu_list(online)
            ),
        );
    }
    let offline: Vec<String> = pinned
        .iter()
        .filter(|(_, c)| !online.contains(c))
        .map(|(n, c)| format!("runtime.{n}.cpu = {c}"))
        .collect();
    let online_list = format_cpu_list(online);
    if offline.is_empty() {
        let all = pinned
            .iter()
            .map(|(n, c)| format!("{n} on CPU {c}"))
            .collect::<Vec<_>>()
            .join(", ");
        return Check::ok(NAME, format!("{all}; online CPUs {online_list}"));
    }
    Check::fail(
        NAME,
        format!(
            "{} but the online CPUs are {online_list}: pinning fails",
            offline.join(", ")
        ),
        format!("set runtime.*.cpu to an online CPU ({online_list}) or remove it"),
    )
}

pub(super) fn check_isolated_cpus(rt: &RuntimeConfig) -> Check {
    classify_isolation(
        &read_cpu_list("/sys/devices/system/cpu/isolated"),
        &read_cpu_list("/sys/devices/system/cpu/nohz_full"),
        &pinned(rt),
    )
}

pub(super) fn check_cpu_pinning(rt: &RuntimeConfig) -> Check {
    classify_pinning(
        &read_cpu_list("/sys/devices/system/cpu/online"),
        &pinned(rt),
    )
}

// ---------------------------------------------------------------------------------------
// PM QoS

pub(super) fn check_pm_qos(rt: &RuntimeConfig) -> Check {
    const NAME: &str = "pm_qos";
    let users: Vec<&str> = processes(rt)
        .iter()
        .filter(|(_, p)| p.pm_qos)
        .map(|(n, _)| *n)
        .collect();
    if users.is_empty() {
        return Check::warn(
            NAME,
            "pm_qos = false for every process: deep C-states add wake-up latency",
            "runtime.io.pm_qos = true (and controller, supervisor) in the configuration",
        );
    }
    // Opened and closed at once: the request it makes lives only while it is open.
    match std::fs::OpenOptions::new().write(true).open(PM_QOS_DEVICE) {
        Ok(_) => Check::ok(
            NAME,
            format!(
                "{PM_QOS_DEVICE} writable ({} hold it at 0 while running)",
                users.join(", ")
            ),
        ),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Check::warn(
            NAME,
            format!("{PM_QOS_DEVICE} missing: C-state exit latency is not held down"),
            "use a kernel with CONFIG_CPU_IDLE and PM QoS (every Debian kernel), or \
             intel_idle.max_cstate=1 on the kernel command line",
        ),
        Err(e) => Check::warn(
            NAME,
            format!("{PM_QOS_DEVICE} not writable ({e}): C-state exit latency is not held down"),
            "run the rig as root, or a udev rule KERNEL==\"cpu_dma_latency\", \
             GROUP=\"crane\", MODE=\"0660\" for the crane user",
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::doctor::Status;

    #[test]
    fn governor_lists() {
        assert_eq!(classify_governors(&[]).status, Status::Ok);
        assert!(classify_governors(&[]).found.contains("not exposed"));
        let perf = classify_governors(&[(0, "performance".into()), (1, "performance".into())]);
        assert_eq!(perf.status, Status::Ok);
        assert_eq!(perf.found, "performance on CPU 0-1");
        let mixed = classify_governors(&[
            (0, "powersave".into()),
            (1, "powersave".into()),
            (2, "performance".into()),
            (3, "powersave".into()),
        ]);
        assert_eq!(mixed.status, Status::Warn);
        assert!(
            mixed
                .found
                .starts_with("powersave on CPU 0-1,3, performance on CPU 2"),
            "{}",
            mixed.found
        );
        assert_eq!(
            mixed.fix.as_deref(),
            Some("cpupower frequency-set -g performance")
        );
    }

    #[test]
    fn isolation_and_pinning() {
        let none = classify_isolation(&[], &[], &[]);
        assert_eq!(none.status, Status::Warn);
        assert!(
            none.fix
                .unwrap()
                .starts_with("isolcpus=1 nohz_full=1 rcu_nocbs=1")
        );
        assert_eq!(
            classify_isolation(&[1], &[1], &[("controller", 0)]).status,
            Status::Warn
        );
        assert_eq!(
            classify_isolation(&[1], &[1], &[("io", 1)]).status,
            Status::Ok
        );
        assert_eq!(classify_pinning(&[0, 1], &[]).status, Status::Ok);
        assert_eq!(classify_pinning(&[0, 1], &[("io", 1)]).status, Status::Ok);
        let offline = classify_pinning(&[0, 1], &[("io", 1), ("controller", 3)]);
        assert_eq!(offline.status, Status::Fail);
        assert!(offline.found.contains("runtime.controller.cpu = 3"));
    }
}
