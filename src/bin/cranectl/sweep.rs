//! `cranectl sweep` and `cranectl sweep merge`: the runs of
//! [`crane_experiments::sweep`] on every core (rayon; each run owns its configuration,
//! simulator and controller, and shares nothing with the others), the rows as CSV and
//! JSON, the summary, and the plots.

use crate::Failure;
use crate::cli::{SweepArgs, SweepMergeArgs};
use crane_config::Config;
use crane_experiments::sweep::{
    self, METRICS, MetricSummary, Row, Shard, Sweep, SweepResult, Vary,
};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The name of the rows' JSON file in a sweep's directory.
const JSON_FILE: &str = "sweep.json";
/// The name of the rows' CSV file.
const CSV_FILE: &str = "sweep.csv";

fn input(e: impl std::fmt::Display) -> Failure {
    Failure::Input(e.to_string())
}

/// What `sweep --json` prints.
#[derive(Serialize)]
struct Printed<'a> {
    runs: usize,
    refused: usize,
    threads: usize,
    wall_s: Option<f64>,
    runs_per_s: Option<f64>,
    json: PathBuf,
    csv: PathBuf,
    plots: Vec<PathBuf>,
    summary: &'a [MetricSummary],
}

/// `cranectl sweep`.
pub fn run(config: &Config, args: &SweepArgs) -> Result<(), Failure> {
    crate::moves::check_duration(args.duration)?;
    let vary = args
        .vary
        .iter()
        .map(|v| v.parse::<Vary>())
        .collect::<Result<Vec<_>, _>>()
        .map_err(input)?;
    let sweep =
        Sweep::new(vary, args.samples.map(|n| (n, args.seed)), args.duration).map_err(input)?;
    let shard = match &args.shard {
        Some(s) => s.parse::<Shard>().map_err(input)?,
        None => Shard::WHOLE,
    };
    // A key the configuration does not have, or a range end out of its range, stops
    // the sweep before it starts; a combination refused by a cross-check is a refused
    // row.
    for v in &sweep.vary {
        for end in [v.lo, v.hi] {
            config
                .with_settings(&[format!("{}={end:?}", v.key)])
                .map_err(|e| Failure::Input(format!("--vary {v}: {e}")))?;
        }
    }
    let (json_path, csv_path) = outputs(&args.out)?;
    let (threads, pool) = workers(args.threads)?;

    let points = sweep.points();
    let todo: Vec<(usize, &Vec<f64>)> = points
        .iter()
        .enumerate()
        .filter(|(i, _)| shard.has(*i))
        .collect();
    let bar = progress(todo.len() as u64, args.json);
    let start = Instant::now();
    let rows: Vec<Row> = pool.install(|| {
        todo.par_iter()
            .map(|&(i, values)| {
                let row = sweep::run_one(config, &sweep, i, values);
                bar.inc(1);
                row
            })
            .collect()
    });
    let wall_s = start.elapsed().as_secs_f64();
    bar.finish_and_clear();

    let result = SweepResult::new(sweep, config.source_name.clone(), shard, rows);
    let timing = (threads, Some(wall_s));
    finish(
        &result,
        (&json_path, &csv_path),
        args.plot.as_deref(),
        timing,
        args.json,
    )
}

/// The pool of worker threads: `threads`, or one per CPU.
pub fn workers(threads: Option<u32>) -> Result<(usize, rayon::ThreadPool), Failure> {
    let threads = match threads {
        Some(n) => n as usize,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Failure::Runtime(format!("cannot start {threads} worker threads: {e}")))?;
    Ok((threads, pool))
}

/// `cranectl sweep merge`.
pub fn merge(args: &SweepMergeArgs) -> Result<(), Failure> {
    let mut shards = Vec::new();
    for p in &args.shards {
        let file = if p.is_dir() {
            p.join(JSON_FILE)
        } else {
            p.clone()
        };
        let text = std::fs::read_to_string(&file)
            .map_err(|e| Failure::Input(format!("{}: cannot read: {e}", file.display())))?;
        let shard: SweepResult = serde_json::from_str(&text).map_err(|e| {
            Failure::Input(format!(
                "{}: not a sweep's {JSON_FILE}: {e}",
                file.display()
            ))
        })?;
        shards.push(shard);
    }
    let whole = SweepResult::merge(shards).map_err(input)?;
    let (json_path, csv_path) = outputs(&args.out)?;
    finish(
        &whole,
        (&json_path, &csv_path),
        args.plot.as_deref(),
        (0, None),
        args.json,
    )
}

/// Write the rows, draw the plots, print the summary.
fn finish(
    result: &SweepResult,
    (json_path, csv_path): (&Path, &Path),
    plot: Option<&Path>,
    (threads, wall_s): (usize, Option<f64>),
    json: bool,
) -> Result<(), Failure> {
    let text = serde_json::to_string_pretty(result).map_err(|e| Failure::Runtime(e.to_string()))?;
    std::fs::write(json_path, text + "\n")
        .map_err(|e| Failure::Runtime(format!("{}: cannot write: {e}", json_path.display())))?;
    write_csv(csv_path, result)?;
    let plots = match plot {
        Some(dir) => sweep::plot(result, dir).map_err(|e| Failure::Runtime(e.to_string()))?,
        None => Vec::new(),
    };
    let runs = result.rows.len();
    let printed = Printed {
        runs,
        refused: result.refused,
        threads,
        wall_s,
        runs_per_s: wall_s.filter(|&w| w > 0.0).map(|w| runs as f64 / w),
        json: json_path.to_path_buf(),
        csv: csv_path.to_path_buf(),
        plots,
        summary: &result.summary,
    };
    if json {
        println!(
            "{}",
            serde_json::to_string(&printed).map_err(|e| Failure::Runtime(e.to_string()))?
        );
    } else {
        print!("{}", table(result, &printed));
    }
    Ok(())
}

/// `DIR/sweep.json` and `DIR/sweep.csv`, the directory created; refused when either is
/// there already (a sweep's rows are never overwritten).
fn outputs(dir: &Path) -> Result<(PathBuf, PathBuf), Failure> {
    let (json, csv) = (dir.join(JSON_FILE), dir.join(CSV_FILE));
    for p in [&json, &csv] {
        if p.exists() {
            return Err(Failure::Input(format!(
                "{} exists: give another --out, or remove it",
                p.display()
            )));
        }
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| Failure::Runtime(format!("{}: cannot create: {e}", dir.display())))?;
    Ok((json, csv))
}

/// One row per run: the run, the varied values, every metric (empty where the move
/// never reached it), the non-finite samples, and why a run was refused.
fn write_csv(path: &Path, result: &SweepResult) -> Result<(), Failure> {
    let fail = |e: &dyn std::fmt::Display| {
        Failure::Runtime(format!("{}: cannot write: {e}", path.display()))
    };
    let mut w = csv::Writer::from_path(path).map_err(|e| fail(&e))?;
    let mut header = vec!["run".to_string()];
    header.extend(result.sweep.vary.iter().map(|v| v.key.clone()));
    header.extend(METRICS.iter().map(|m| m.to_string()));
    header.extend(["non_finite_samples".to_string(), "refused".to_string()]);
    w.write_record(&header).map_err(|e| fail(&e))?;
    for r in &result.rows {
        let mut rec = vec![r.run.to_string()];
        rec.extend(r.values.iter().map(|v| v.to_string()));
        rec.extend(
            r.metrics
                .iter()
                .map(|m| m.map_or_else(String::new, |v| v.to_string())),
        );
        rec.push(r.non_finite_samples.to_string());
        rec.push(r.refused.clone().unwrap_or_default());
        w.write_record(&rec).map_err(|e| fail(&e))?;
    }
    w.flush().map_err(|e| fail(&e))
}

/// The progress bar over the runs, on a terminal and without `--json`.
fn progress(runs: u64, json: bool) -> ProgressBar {
    if json || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(runs), ProgressDrawTarget::stderr_with_hz(5));
    if let Ok(style) = ProgressStyle::with_template(
        "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} runs, {per_sec}, eta {eta}",
    ) {
        bar.set_style(style);
    }
    bar
}

/// A figure with up to 4 significant digits.
fn num(v: Option<f64>) -> String {
    match v {
        None => "-".into(),
        Some(v) if v != 0.0 && (v.abs() >= 1e5 || v.abs() < 1e-3) => format!("{v:.3e}"),
        Some(v) => {
            // Four significant digits.
            let decimals = (3 - v.abs().log10().floor() as i32).clamp(0, 6) as usize;
            format!("{v:.decimals$}")
        }
    }
}

/// The text summary: what ran, then each metric's spread and worst run.
fn table(result: &SweepResult, p: &Printed) -> String {
    let s = &result.sweep;
    let what: Vec<String> = s.vary.iter().map(Vary::to_string).collect();
    let mut out = format!(
        "sweep: {} runs of {} s over {} ({})",
        p.runs,
        s.duration_s,
        result.config,
        what.join(", ")
    );
    if let sweep::Design::Random { samples, seed } = s.design {
        out.push_str(&format!(", {samples} random samples, seed {seed}"));
    }
    if result.shard != Shard::WHOLE {
        out.push_str(&format!(
            ", shard {}/{}",
            result.shard.index, result.shard.count
        ));
    }
    out.push('\n');
    if let (Some(w), Some(rate)) = (p.wall_s, p.runs_per_s) {
        out.push_str(&format!(
            "  {} threads, {w:.1} s: {rate:.2} runs/s ({:.0} simulated seconds per second)\n",
            p.threads,
            rate * s.duration_s
        ));
    }
    if result.refused > 0 {
        out.push_str(&format!(
            "  {} runs refused by the configuration's checks (their reason is in the rows)\n",
            result.refused
        ));
    }
    out.push_str(&format!(
        "\n  {:24} {:>5} {:>7} {:>10} {:>10} {:>10} {:>10} {:>10}  worst run\n",
        "metric", "runs", "missing", "min", "p50", "p90", "p99", "max"
    ));
    for m in &result.summary {
        let worst = m
            .worst_run
            .and_then(|i| result.rows.iter().find(|r| r.run == i));
        let worst = worst.map_or("-".to_string(), |r| {
            let values: Vec<String> = s
                .vary
                .iter()
                .zip(&r.values)
                .map(|(v, x)| format!("{}={}", v.key, num(Some(*x))))
                .collect();
            format!("{} ({})", r.run, values.join(", "))
        });
        out.push_str(&format!(
            "  {:24} {:>5} {:>7} {:>10} {:>10} {:>10} {:>10} {:>10}  {worst}\n",
            m.metric,
            m.count,
            m.missing,
            num(m.min),
            num(m.p50),
            num(m.p90),
            num(m.p99),
            num(m.max)
        ));
    }
    out.push_str(&format!(
        "\nrows: {}, {}\n",
        p.csv.display(),
        p.json.display()
    ));
    if !p.plots.is_empty() {
        out.push_str(&format!("plots: {} files\n", p.plots.len()));
    }
    out
}
