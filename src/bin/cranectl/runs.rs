//! `cranectl export`, `report` and `replay`: what a control engineer does with a run
//! file (docs/run-file.md). The work is in `crane_runs`; here it is printed.

use crate::Failure;
use crane_runs::{Run, export, replay, report};
use std::path::Path;

/// The run file at `path`, its reader's warnings on stderr.
fn load(path: &Path) -> Result<Run, Failure> {
    let run = crane_runs::load(path)?;
    for w in &run.warnings {
        eprintln!("warning: {w}");
    }
    Ok(run)
}

/// `cranectl export RUN --csv DIR`; `--csv -`: the merged per-tick table on stdout.
pub fn export(run: &Path, csv: Option<&Path>, mcap: Option<&Path>) -> Result<(), Failure> {
    let run = load(run)?;
    // The MCAP first: with `--csv -` standard output is the table's alone.
    if let Some(file) = mcap {
        if file.exists() {
            return Err(Failure::Input(format!(
                "--mcap {}: the file exists; remove it or name another",
                file.display()
            )));
        }
        let written = crane_foxglove::mcap::write(&run, file).map_err(Failure::runtime)?;
        let counts: Vec<String> = written
            .messages
            .iter()
            .map(|(topic, n)| format!("{topic} {n}"))
            .collect();
        let line = format!(
            "{} ({} messages: {})",
            file.display(),
            written.total(),
            counts.join(", ")
        );
        if csv.is_some_and(crane_runs::trajectory::is_stdout) {
            eprintln!("{line}");
        } else {
            println!("{line}");
        }
    }
    let Some(dir) = csv else {
        return Ok(());
    };
    if crane_runs::trajectory::is_stdout(dir) {
        let stdout = std::io::stdout().lock();
        export::write_ticks(&run, std::io::BufWriter::new(stdout))
            .map_err(|e| crane_runs::RunsError::write(dir, e))?;
        return Ok(());
    }
    for (path, rows) in export::export(&run, dir)? {
        match rows {
            Some(rows) => println!("{} ({rows} rows)", path.display()),
            None => println!("{}", path.display()),
        }
    }
    Ok(())
}

/// `cranectl report RUN [--plot DIR] [--json]`.
pub fn report(run: &Path, plot: Option<&Path>, json: bool) -> Result<(), Failure> {
    let analysis = report::analyse(load(run)?)?;
    if let Some(dir) = plot {
        for written in analysis.plot(dir)? {
            if !json {
                println!("figure: {} and .svg", written.png.display());
            }
        }
    }
    if json {
        println!("{}", analysis.json()?);
    } else {
        print!("{analysis}");
    }
    Ok(())
}

/// `cranectl replay RUN [--config LAYER] [--json]`: exit code 1 if the replay differs
/// from the record; with `--config` a what-if, which is expected to differ (exit 0).
pub fn replay(
    run: &Path,
    overrides: Option<&Path>,
    settings: &[String],
    json: bool,
) -> Result<(), Failure> {
    let replayed = replay::replay(&load(run)?, overrides, settings)?;
    for w in &replayed.warnings {
        eprintln!("warning: {w}");
    }
    if json {
        println!("{}", replayed.json()?);
    }
    match replayed.divergence() {
        Some(d) => Err(Failure::Runtime(d)),
        None => {
            if !json {
                println!("{}", replayed.to_string().trim_end());
            }
            Ok(())
        }
    }
}
