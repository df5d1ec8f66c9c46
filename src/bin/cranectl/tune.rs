//! `cranectl tune`: [`crane_experiments::tune`]'s search, the cases of each evaluation
//! on every core (rayon), its path and the before/after table printed, and the result
//! written as a configuration layer once it meets every constraint and the
//! configuration's own checks.

use crate::Failure;
use crate::cli::TuneArgs;
use crate::sweep::workers;
use crane_config::{Config, ControllerKind, control_layer, layer_with_settings};
use crane_experiments::tune::{self, Case, CaseResult, Evaluation, Limits};
use rayon::prelude::*;
use serde::Serialize;
use std::path::Path;

/// What `tune --json` prints.
#[derive(Serialize)]
struct Printed<'a> {
    controller: &'static str,
    gains: Vec<&'static str>,
    cases: &'a [Case],
    limits: Limits,
    path: &'a [Evaluation],
    start: &'a Evaluation,
    best: &'a Evaluation,
    written: String,
}

/// `cranectl tune`.
pub fn run(config: &Config, args: &TuneArgs) -> Result<(), Failure> {
    crate::moves::check_duration(args.duration)?;
    if !(args.step.is_finite() && args.step > 1.0 && args.step <= 100.0) {
        return Err(Failure::Input(format!(
            "--step {} is not allowed: 1 < factor <= 100",
            args.step
        )));
    }
    if args.out.exists() {
        return Err(Failure::Input(format!(
            "{} exists: give another --out, or remove it",
            args.out.display()
        )));
    }
    let config = match args.controller {
        Some(c) => config.with_overrides(
            control_layer("controller", c.config_name().into()),
            "--controller",
        )?,
        None => config.clone(),
    };
    let kind = config.control.kind;
    let gains = tune::gains(kind).map_err(|e| Failure::Input(e.to_string()))?;
    let start = tune::current(&config, gains).map_err(|e| Failure::Input(e.to_string()))?;
    let limits = limits(&config, args)?;
    let cases = tune::robustness_set(&config);
    let (_, pool) = workers(args.threads)?;

    let mut path: Vec<Evaluation> = Vec::new();
    let evaluate = |x: &[f64], path: &mut Vec<Evaluation>| {
        let settings = tune::settings(gains, x);
        let results: Vec<CaseResult> = pool.install(|| {
            cases
                .par_iter()
                .map(|c| tune::run_case(&config, &settings, c, args.duration))
                .collect()
        });
        let e = Evaluation::new(path.len() + 1, x.to_vec(), results, &limits, args.duration);
        if !args.json {
            println!("{e}");
        }
        let cost = e.cost;
        path.push(e);
        cost
    };
    if !args.json {
        let names: Vec<&str> = gains.iter().map(|g| g.name).collect();
        println!(
            "tune: {} gains [{}] of {} on {} cases, {} s each, at most {} evaluations",
            gains.len(),
            names.join(", "),
            kind.name(),
            cases.len(),
            args.duration,
            args.max_evals
        );
    }
    let best_x = tune::search(gains, &start, args.step, args.max_evals as usize, |x| {
        evaluate(x, &mut path)
    });
    let start_eval = &path[0];
    let best = path
        .iter()
        .filter(|e| e.feasible())
        .min_by(|a, b| a.cost.total_cmp(&b.cost))
        .ok_or_else(|| {
            Failure::Runtime(
                tune::TuneError::Infeasible {
                    evals: path.len(),
                    why: start_eval.violations.first().cloned().unwrap_or_default(),
                }
                .to_string(),
            )
        })?;
    debug_assert!(best.gains.len() == best_x.len());
    let written = write_layer(args, &config, gains, (start_eval, best))?;
    if args.json {
        let printed = Printed {
            controller: kind.name(),
            gains: gains.iter().map(|g| g.name).collect(),
            cases: &cases,
            limits,
            path: &path,
            start: start_eval,
            best,
            written: args.out.display().to_string(),
        };
        println!(
            "{}",
            serde_json::to_string(&printed).map_err(|e| Failure::Runtime(e.to_string()))?
        );
    } else {
        print!("{}", table(gains, start_eval, best));
        println!("written: {} ({written})", args.out.display());
    }
    Ok(())
}

/// The constraints, from the flags and the configuration.
fn limits(config: &Config, args: &TuneArgs) -> Result<Limits, Failure> {
    // The planner's swing bound (planned-tracking) or the supervisor's, as the
    // effective configuration says them.
    let table: toml::Table = config.to_toml().parse().unwrap_or_default();
    let deg = |section: &str, sub: Option<&str>| {
        let t = table.get(section)?;
        let t = match sub {
            Some(s) => t.get(s)?,
            None => t,
        };
        t.get("max_swing_deg")?.as_float()
    };
    let default_deg = match config.control.kind {
        ControllerKind::PlannedTracking => deg("control", Some("planner")).map(|d| d + 0.06),
        _ => deg("supervisor", None),
    };
    let swing_deg = args.max_swing_deg.or(default_deg).unwrap_or(1.75);
    let force = args.max_force_n.unwrap_or(config.control.max_force_n);
    for (flag, v, max) in [
        ("--max-swing-deg", swing_deg, 90.0),
        ("--max-force-n", force, 1e4),
        ("--max-final-error-mm", args.max_final_error_mm, 1e3),
    ] {
        if !(v.is_finite() && v > 0.0 && v <= max) {
            return Err(Failure::Input(format!(
                "{flag} {v} is not allowed: 0 < value <= {max}"
            )));
        }
    }
    Ok(Limits {
        max_swing_rad: swing_deg.to_radians(),
        max_force_n: force,
        max_final_error_m: args.max_final_error_mm * 1e-3,
        eq15: args.eq15,
    })
}

/// The layer: the `--config` file's tables, the `--set` values, then the gains found;
/// written only if it reads back as the configuration tuned and passes `config check`.
fn write_layer(
    args: &TuneArgs,
    config: &Config,
    gains: &[tune::Gain],
    (start, best): (&Evaluation, &Evaluation),
) -> Result<String, Failure> {
    let file: toml::Table = match &args.config {
        Some(p) => std::fs::read_to_string(p)
            .ok()
            .and_then(|t| t.parse().ok())
            .unwrap_or_default(),
        None => toml::Table::new(),
    };
    let mut settings = args.settings.set.clone();
    if let Some(c) = args.controller {
        settings.push(format!("control.controller={}", c.config_name()));
    }
    let tuned = tune::settings(gains, &best.gains);
    settings.extend(tuned.iter().cloned());
    let layer = layer_with_settings(file, &settings)?;
    let text = toml::to_string(&layer).map_err(|e| Failure::Runtime(e.to_string()))?;
    let source = args.out.display().to_string();
    let read_back = Config::from_toml_str(&text, &source)?;
    let wanted = config.with_settings(&tuned)?;
    if read_back.to_toml() != wanted.to_toml() {
        return Err(Failure::Runtime(format!(
            "{source}: the layer does not read back as the configuration tuned; not written"
        )));
    }
    read_back.control.build(&source)?;
    read_back
        .control
        .build_recovery(&source, read_back.supervisor.recovery.max_force_n)?;
    let header = format!(
        "# cranectl tune: {} gains on the robustness set ({} cases): worst settled {} \
         (from {} at the start), found at evaluation {}\n",
        read_back.control.kind.name(),
        best.cases.len(),
        settled(best.worst_settled_s),
        settled(start.worst_settled_s),
        best.eval
    );
    write(&args.out, &(header + &text))?;
    Ok(tuned.join(" "))
}

fn write(path: &Path, text: &str) -> Result<(), Failure> {
    std::fs::write(path, text)
        .map_err(|e| Failure::Runtime(format!("{}: cannot write: {e}", path.display())))
}

fn settled(s: Option<f64>) -> String {
    s.map_or("never".into(), |s| format!("{s:.3} s"))
}

/// Every case before (the start) and after (the best feasible evaluation).
fn table(gains: &[tune::Gain], start: &Evaluation, best: &Evaluation) -> String {
    let mut out = String::from("\n  gain                        start       best\n");
    for (i, g) in gains.iter().enumerate() {
        out.push_str(&format!(
            "  {:24} {:>10.4} {:>10.4}\n",
            g.name, start.gains[i], best.gains[i]
        ));
    }
    out.push_str(&format!(
        "\n  {:20} {:>21} {:>21} {:>17} {:>19} {:>13}\n",
        "case",
        "settled start/best",
        "swing deg start/best",
        "force N start/best",
        "final mm start/best",
        "eq15 outside"
    ));
    for (a, b) in start.cases.iter().zip(&best.cases) {
        out.push_str(&format!(
            "  {:20} {:>10}/{:<10} {:>10.3}/{:<10.3} {:>8.2}/{:<8.2} {:>9.4}/{:<9.4} {:>6}/{:<6}\n",
            a.case,
            settled(a.settled_s),
            settled(b.settled_s),
            a.max_swing_rad.to_degrees(),
            b.max_swing_rad.to_degrees(),
            a.peak_force_n,
            b.peak_force_n,
            a.final_error_m * 1e3,
            b.final_error_m * 1e3,
            a.eq15_outside,
            b.eq15_outside
        ));
    }
    out.push_str(&format!(
        "\n  worst settled: {} at the start, {} after (evaluation {}); {} constraint breaks at the start, none after\n",
        settled(start.worst_settled_s),
        settled(best.worst_settled_s),
        best.eval,
        start.violations.len()
    ));
    out
}
