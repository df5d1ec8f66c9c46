//! `cranectl sim`: one move on the simulated crane, in-process.

use crate::Failure;
use crate::cli::SimArgs;
use crate::moves;
use crane_config::Config;
use crane_runs::Trajectory;
use crane_runs::summary as report;

pub fn run(config: &Config, args: &SimArgs) -> Result<(), Failure> {
    moves::check_duration(args.run.duration)?;
    let config = config.with_layers(moves::overrides(
        args.controller,
        args.run.target,
        args.friction_ff,
    ))?;
    let ticks = config.ticks(args.run.duration);

    let mut trajectory = Trajectory::create(args.csv.as_deref())?;
    let to_stdout = trajectory.to_stdout();
    let metrics = moves::simulate(&config, ticks, |rec| trajectory.write(rec))?;
    let written = trajectory.finish()?;

    let summary = crane_experiments::score(&config, metrics);
    let text = if args.json {
        format!("{}\n", report::json(&summary))
    } else {
        let mut t = report::table(&summary, &config);
        if let Some((path, rows)) = written.as_ref().filter(|_| !to_stdout) {
            t.push_str(&format!("trajectory: {} ({rows} rows)\n", path.display()));
        }
        t
    };
    // With `--csv -` the trajectory is standard output; the metrics go beside it.
    if to_stdout {
        eprint!("{text}");
    } else {
        print!("{text}");
    }
    Ok(())
}
