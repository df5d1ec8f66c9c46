//! `cranectl sim`: one move on the simulated crane, in-process.

use crate::Failure;
use crate::cli::SimArgs;
use crate::moves;
use crane_config::Config;
use crane_runs::Trajectory;
use crane_runs::summary::{self as report, RunSummary, Scored};

pub fn run(config: &Config, args: &SimArgs) -> Result<(), Failure> {
    moves::check_duration(args.run.duration)?;
    let config = config.with_layers(moves::overrides(
        args.controller,
        args.run.target,
        args.friction_ff,
    ))?;
    let ticks = config.ticks(args.run.duration);

    let mut trajectory = Trajectory::create(args.csv.as_deref())?;
    let metrics = moves::simulate(&config, ticks, |rec| trajectory.write(rec))?;
    let written = trajectory.finish()?;

    let summary = RunSummary::new(
        &config,
        config.plant.initial.x_m,
        config.control.target_m,
        metrics,
        Scored::TrueState,
    );
    if args.json {
        println!("{}", report::json(&summary));
    } else {
        print!("{}", report::table(&summary, &config));
        if let Some((path, rows)) = written {
            println!("trajectory: {} ({rows} rows)", path.display());
        }
    }
    Ok(())
}
