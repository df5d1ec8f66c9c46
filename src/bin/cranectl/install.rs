//! `cranectl install` and `cranectl uninstall`: put the rig's services on this machine,
//! or take them off (docs/operations.md). The plans and their steps are
//! `crane_deploy::install`'s; here the flags become its options, and each step is
//! printed as it is done. `--dry-run` prints the same plan and changes nothing.

use crate::Failure;
use crate::cli::{InstallArgs, IoArg, UninstallArgs};
use crane_config::IoProcess;
use crane_deploy::install::{
    Applied, InstallOptions, Step, UninstallOptions, install_plan, io_unit, uninstall_plan,
};
use std::path::Path;

fn io_process(io: IoArg) -> IoProcess {
    match io {
        IoArg::Sim => IoProcess::Simulator,
        IoArg::Gts400 => IoProcess::Gts400,
    }
}

/// Print the plan, applying each step after its line unless `dry_run`, so that the
/// step a failure stopped at is the last one printed. `what` is the heading: "install
/// crane-rt into" or "uninstall crane-rt from".
fn execute(what: &str, root: &Path, plan: &[Step], dry_run: bool) -> Result<(), Failure> {
    if dry_run {
        println!(
            "{what} {}: the plan (dry run, nothing is changed)",
            root.display()
        );
    } else {
        println!("{what} {}", root.display());
    }
    for step in plan {
        println!("  {step}");
        if dry_run {
            continue;
        }
        match step.apply()? {
            Applied::Done => {}
            Applied::KeptNonEmpty(path) => {
                println!("          kept {}: it holds files of yours", path.display())
            }
            Applied::Warned(problem) => eprintln!("warning: {problem}; going on"),
        }
    }
    Ok(())
}

pub fn install(args: &InstallArgs) -> Result<(), Failure> {
    let options = InstallOptions {
        root: args.root.clone(),
        dry_run: args.dry_run,
        bin_dir: args.bin_dir.clone(),
        io: io_process(args.io),
    };
    let plan = install_plan(&options)?;
    execute("install crane-rt into", &args.root, &plan, args.dry_run)?;
    if !args.dry_run {
        let io = io_unit(options.io);
        println!("done: {io} is crane-io.service. Next (docs/operations.md):");
        println!("  systemctl start crane.target            # the supervisor starts tripped");
        println!("  sudo -u crane cranectl --help           # operate as the crane user, with");
        println!("  export CRANE_CONFIG=/etc/crane/crane.toml  # the rig's configuration");
        println!("  systemctl enable crane.target           # optional: start at boot");
    }
    Ok(())
}

pub fn uninstall(args: &UninstallArgs) -> Result<(), Failure> {
    let options = UninstallOptions {
        root: args.root.clone(),
        dry_run: args.dry_run,
        purge: args.purge,
    };
    let plan = uninstall_plan(&options)?;
    execute("uninstall crane-rt from", &args.root, &plan, args.dry_run)
}
