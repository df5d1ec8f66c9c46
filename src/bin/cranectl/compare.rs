//! `cranectl compare`: every control law on the same simulated crane, beside the
//! paper's hardware figures (Sec. V), with the paper's plots and the Markdown tables of
//! `docs/results.md` ([`crane_experiments::compare`]). Here: the flags as
//! [`CompareOptions`], the tables or JSON and the files written printed.

use crate::Failure;
use crate::cli::CompareArgs;
use crate::moves;
use crane_config::Config;
use crane_experiments::{CompareOptions, Experiment};
use std::fmt::Write as _;

pub fn run(config: &Config, args: &CompareArgs) -> Result<(), Failure> {
    moves::check_duration(args.run.duration)?;
    // The results page holds both experiments.
    let experiments = if args.update_doc.is_some() {
        vec![Experiment::One, Experiment::Two]
    } else if args.disturbance {
        vec![Experiment::Two]
    } else {
        vec![Experiment::One]
    };
    let options = CompareOptions {
        target_m: args.run.target,
        duration_s: args.run.duration,
        experiments,
        plot_dir: args.plot.clone(),
        update_doc: args.update_doc.clone(),
        invocation: invocation(args),
    };
    let mut progress = moves::Progress::default();
    let comparison =
        crane_experiments::compare(config, &options, &mut |tick, of| progress.update(tick, of))?;

    if args.json {
        // One experiment (--json excludes --update-doc).
        for r in comparison.experiments() {
            println!("{}", r.json());
        }
    } else {
        print!("{comparison}");
    }
    let written = comparison.written();
    if !written.is_empty() {
        // Keep stdout one JSON object under --json.
        let mut list = String::from("files written:\n");
        for p in written {
            let _ = writeln!(list, "  {}", p.display());
        }
        if args.json {
            eprint!("{list}");
        } else {
            print!("\n{list}");
        }
    }
    Ok(())
}

/// The command that regenerates the section, as the user gave it.
fn invocation(args: &CompareArgs) -> String {
    let mut cmd = String::from("cargo run --release -- compare");
    if let Some(c) = &args.run.config {
        let _ = write!(cmd, " --config {}", c.display());
    }
    if let Some(t) = args.run.target {
        let _ = write!(cmd, " --target {t}");
    }
    if args.run.duration != 10.0 {
        let _ = write!(cmd, " --duration {}", args.run.duration);
    }
    if let Some(p) = &args.plot {
        let _ = write!(cmd, " --plot {}", p.display());
    }
    if let Some(d) = &args.update_doc {
        let _ = write!(cmd, " --update-doc {}", d.display());
    }
    cmd
}
