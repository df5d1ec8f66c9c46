//! Parameter sweeps of the offline simulation (`cranectl sweep`, docs/tuning.md): the
//! runs a sweep makes (a grid, or a seeded random sample of ranges), the slice of them
//! a shard runs, one run (the configuration with the run's values `--set` over it,
//! simulated as `cranectl sim` simulates, scored as it scores), and the summary of the
//! rows. Pure: no threads, no files; the binary runs the runs on its cores and writes
//! the rows.

use crate::simulate;
use crane_config::Config;
use crane_runs::summary::RunSummary;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// The most runs one sweep may have (grid points multiplied, or `--samples`).
pub const MAX_RUNS: usize = 1_000_000;

/// What a sweep refuses, naming the argument.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SweepError {
    /// A `--vary` that is not `KEY=LO..HI:N` (grid) or `KEY=LO..HI` (random).
    #[error("--vary {arg}: {why}")]
    Vary {
        /// The argument as given.
        arg: String,
        /// What is wrong with it.
        why: String,
    },
    /// A `--shard` that is not `I/N` with `1 <= I <= N`.
    #[error("--shard {arg}: {why}")]
    Shard {
        /// The argument as given.
        arg: String,
        /// What is wrong with it.
        why: String,
    },
    /// The `--vary` arguments do not make one design.
    #[error("{0}")]
    Design(String),
    /// Shards that do not make one sweep.
    #[error("merge: {0}")]
    Merge(String),
}

/// One `--vary`: a configuration key and its range, with a number of grid points, or
/// without (a range a random sample draws from, uniformly).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Vary {
    /// The dotted key, as `--set` takes it (`plant.payload_mass_kg`).
    pub key: String,
    /// The lower end.
    pub lo: f64,
    /// The upper end.
    pub hi: f64,
    /// Grid points from `lo` to `hi`, both included (`None`: a range to sample).
    pub points: Option<usize>,
}

impl FromStr for Vary {
    type Err = SweepError;

    fn from_str(arg: &str) -> Result<Self, SweepError> {
        let bad = |why: &str| SweepError::Vary {
            arg: arg.to_string(),
            why: format!(
                "{why}: give KEY=LO..HI:N (a grid of N points) or KEY=LO..HI (a range for --samples)"
            ),
        };
        let (key, range) = arg.split_once('=').ok_or_else(|| bad("no `=`"))?;
        let key = key.trim();
        if key.split('.').count() < 2 || key.split('.').any(str::is_empty) {
            return Err(bad(&format!("`{key}` is not a dotted key")));
        }
        let (range, points) = match range.split_once(':') {
            Some((r, n)) => {
                let n: usize = n
                    .trim()
                    .parse()
                    .map_err(|_| bad(&format!("`{n}` is not a number of points")))?;
                if !(1..=MAX_RUNS).contains(&n) {
                    return Err(bad(&format!(
                        "{n} points is not allowed: 1 <= N <= {MAX_RUNS}"
                    )));
                }
                (r, Some(n))
            }
            None => (range, None),
        };
        let (lo, hi) = range.split_once("..").ok_or_else(|| bad("no `..`"))?;
        let number = |s: &str| {
            s.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(&format!("`{}` is not a finite number", s.trim())))
        };
        let (lo, hi) = (number(lo)?, number(hi)?);
        if lo > hi {
            return Err(bad(&format!("{lo} > {hi}: LO must not be above HI")));
        }
        Ok(Vary {
            key: key.to_string(),
            lo,
            hi,
            points,
        })
    }
}

impl fmt::Display for Vary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}={}..{}", self.key, self.lo, self.hi)?;
        match self.points {
            Some(n) => write!(f, ":{n}"),
            None => Ok(()),
        }
    }
}

impl Vary {
    /// Grid point `i` of `n`: `lo` to `hi` in equal steps (`lo` alone for one point).
    fn grid(&self, i: usize, n: usize) -> f64 {
        if n <= 1 {
            self.lo
        } else {
            self.lo + (self.hi - self.lo) * i as f64 / (n - 1) as f64
        }
    }
}

/// How the runs are chosen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "kind")]
pub enum Design {
    /// Every combination of the grids (the last `--vary` changes fastest).
    Grid,
    /// `samples` draws, each value uniform in its range, from a seeded generator
    /// (ChaCha8: the same seed gives the same runs on every machine).
    Random {
        /// Runs.
        samples: usize,
        /// The generator's seed.
        seed: u64,
    },
}

/// A sweep: what varies, how the runs are chosen, how long each move is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sweep {
    /// The varied keys, in the order given.
    pub vary: Vec<Vary>,
    /// Grid or random.
    pub design: Design,
    /// Simulated time of each run, s.
    pub duration_s: f64,
}

impl Sweep {
    /// A sweep of `vary` (all grids, or with `samples`, all ranges).
    pub fn new(
        vary: Vec<Vary>,
        samples: Option<(usize, u64)>,
        duration_s: f64,
    ) -> Result<Sweep, SweepError> {
        if vary.is_empty() {
            return Err(SweepError::Design(
                "nothing to sweep: give at least one --vary KEY=LO..HI:N".into(),
            ));
        }
        let design = match samples {
            None => {
                if let Some(v) = vary.iter().find(|v| v.points.is_none()) {
                    return Err(SweepError::Design(format!(
                        "--vary {v} has no number of points: give {v}:N for a grid, or --samples N for a random sample"
                    )));
                }
                let runs = vary
                    .iter()
                    .try_fold(1usize, |n, v| n.checked_mul(v.points.unwrap_or(1)))
                    .filter(|&n| n <= MAX_RUNS);
                if runs.is_none() {
                    return Err(SweepError::Design(format!(
                        "the grid has more than {MAX_RUNS} runs"
                    )));
                }
                Design::Grid
            }
            Some((samples, seed)) => {
                if let Some(v) = vary.iter().find(|v| v.points.is_some()) {
                    return Err(SweepError::Design(format!(
                        "--vary {v} is a grid, and --samples draws from ranges: give {}={}..{} with --samples",
                        v.key, v.lo, v.hi
                    )));
                }
                if !(1..=MAX_RUNS).contains(&samples) {
                    return Err(SweepError::Design(format!(
                        "--samples {samples} is not allowed: 1 <= N <= {MAX_RUNS}"
                    )));
                }
                Design::Random { samples, seed }
            }
        };
        Ok(Sweep {
            vary,
            design,
            duration_s,
        })
    }

    /// The number of runs.
    pub fn runs(&self) -> usize {
        match self.design {
            Design::Grid => self.vary.iter().map(|v| v.points.unwrap_or(1)).product(),
            Design::Random { samples, .. } => samples,
        }
    }

    /// The values of every run, in run order.
    pub fn points(&self) -> Vec<Vec<f64>> {
        match self.design {
            Design::Grid => (0..self.runs())
                .map(|mut i| {
                    let mut values = vec![0.0; self.vary.len()];
                    for (j, v) in self.vary.iter().enumerate().rev() {
                        let n = v.points.unwrap_or(1);
                        values[j] = v.grid(i % n, n);
                        i /= n;
                    }
                    values
                })
                .collect(),
            Design::Random { samples, seed } => {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                (0..samples)
                    .map(|_| {
                        self.vary
                            .iter()
                            .map(|v| {
                                // 53 random bits: uniform in [0, 1).
                                let u = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
                                v.lo + (v.hi - v.lo) * u
                            })
                            .collect()
                    })
                    .collect()
            }
        }
    }

    /// The `--set` arguments of one run's values.
    pub fn settings(&self, values: &[f64]) -> Vec<String> {
        self.vary
            .iter()
            .zip(values)
            .map(|(v, x)| format!("{}={x:?}", v.key))
            .collect()
    }
}

/// `--shard I/N`: the I-th of N disjoint slices of a sweep's runs (run `r` is in shard
/// `r % N + 1`), so that slow and fast corners of a grid spread over the shards.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// 1-based.
    pub index: usize,
    /// How many.
    pub count: usize,
}

impl FromStr for Shard {
    type Err = SweepError;

    fn from_str(arg: &str) -> Result<Self, SweepError> {
        let bad = |why: String| SweepError::Shard {
            arg: arg.to_string(),
            why,
        };
        let (i, n) = arg
            .split_once('/')
            .ok_or_else(|| bad("give I/N, e.g. 3/8".into()))?;
        let parse = |s: &str| {
            s.trim()
                .parse::<usize>()
                .map_err(|_| bad(format!("`{s}` is not a whole number")))
        };
        let (index, count) = (parse(i)?, parse(n)?);
        if count == 0 || index == 0 || index > count {
            return Err(bad(format!("{index}/{count} is not allowed: 1 <= I <= N")));
        }
        Ok(Shard { index, count })
    }
}

impl Shard {
    /// The whole sweep.
    pub const WHOLE: Shard = Shard { index: 1, count: 1 };

    /// Whether run `run` is in this shard.
    pub fn has(&self, run: usize) -> bool {
        run % self.count == self.index - 1
    }
}

/// The metrics of a row, in column order, and how each is read from a run's summary.
pub const METRICS: [&str; 10] = [
    "settled_time_s",
    "time_optimal_ratio",
    "transport_time_s",
    "max_swing_rad",
    "residual_swing_rad",
    "swing_last_second_rad",
    "final_position_error_m",
    "peak_force_n",
    "control_effort_n2_s",
    "time_optimal_s",
];

fn metric_values(s: &RunSummary) -> Vec<Option<f64>> {
    let m = &s.metrics;
    vec![
        m.settled_time_s,
        s.time_optimal_ratio,
        m.transport_time_s,
        Some(m.max_swing_rad),
        m.residual_swing_rad,
        Some(m.swing_last_second_rad),
        Some(m.final_position_error_m.abs()),
        Some(m.peak_force_n),
        Some(m.control_effort_n2_s),
        s.time_optimal_s,
    ]
}

/// One run of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Its index in the sweep (what a shard is chosen by).
    pub run: usize,
    /// The varied values, in `--vary` order.
    pub values: Vec<f64>,
    /// [`METRICS`], in that order; `None` where the move never reached the figure (a
    /// move that never settled has no settled time), and for a run whose
    /// configuration was refused.
    pub metrics: Vec<Option<f64>>,
    /// Why the run's configuration was refused (a value out of a key's range), if it
    /// was.
    pub refused: Option<String>,
    /// Samples that were not finite.
    pub non_finite_samples: u64,
}

/// Run `run` of `sweep` over `base`: its values `--set` over the configuration,
/// simulated for the sweep's duration as `cranectl sim` simulates, scored as it scores
/// (true state, the time-optimal ratio on the configured plant).
pub fn run_one(base: &Config, sweep: &Sweep, run: usize, values: &[f64]) -> Row {
    let refused = |why: String| Row {
        run,
        values: values.to_vec(),
        metrics: vec![None; METRICS.len()],
        refused: Some(why),
        non_finite_samples: 0,
    };
    let config = match base.with_settings(&sweep.settings(values)) {
        Ok(c) => c,
        Err(e) => return refused(e.to_string()),
    };
    let metrics = match simulate(&config, config.ticks(sweep.duration_s), |_| {}) {
        Ok(m) => m,
        Err(e) => return refused(e.to_string()),
    };
    let non_finite_samples = metrics.non_finite_samples;
    let summary = crate::score(&config, metrics);
    Row {
        run,
        values: values.to_vec(),
        metrics: metric_values(&summary),
        refused: None,
        non_finite_samples,
    }
}

/// One metric over the rows: the spread, and the worst run (the largest value; a run
/// without the figure, such as a move that never settled, is worse than any).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetricSummary {
    /// Its name ([`METRICS`]).
    pub metric: String,
    /// Runs with the figure.
    pub count: usize,
    /// Runs without it.
    pub missing: usize,
    /// Smallest.
    pub min: Option<f64>,
    /// Median (nearest rank).
    pub p50: Option<f64>,
    /// 90th percentile (nearest rank).
    pub p90: Option<f64>,
    /// 99th percentile (nearest rank).
    pub p99: Option<f64>,
    /// Largest.
    pub max: Option<f64>,
    /// The worst run, and its values.
    pub worst_run: Option<usize>,
}

/// Nearest-rank percentile of sorted values.
fn percentile(sorted: &[f64], p: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let rank = ((p / 100.0) * sorted.len() as f64).ceil().max(1.0) as usize;
    Some(sorted[rank.min(sorted.len()) - 1])
}

/// Every metric over `rows` (refused runs left out).
pub fn summarise(rows: &[Row]) -> Vec<MetricSummary> {
    let ran: Vec<&Row> = rows.iter().filter(|r| r.refused.is_none()).collect();
    METRICS
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let mut values: Vec<f64> = ran.iter().filter_map(|r| r.metrics[i]).collect();
            values.sort_by(f64::total_cmp);
            let worst_run = ran
                .iter()
                .find(|r| r.metrics[i].is_none())
                .or_else(|| {
                    ran.iter().max_by(|a, b| {
                        let (x, y) = (a.metrics[i].unwrap_or(0.0), b.metrics[i].unwrap_or(0.0));
                        // The first of equal worst runs.
                        x.total_cmp(&y).then(b.run.cmp(&a.run))
                    })
                })
                .map(|r| r.run);
            MetricSummary {
                metric: (*name).to_string(),
                count: values.len(),
                missing: ran.len() - values.len(),
                min: values.first().copied(),
                p50: percentile(&values, 50.0),
                p90: percentile(&values, 90.0),
                p99: percentile(&values, 99.0),
                max: values.last().copied(),
                worst_run,
            }
        })
        .collect()
}

/// What a sweep (or one shard of it) wrote: enough to merge shards and to check that
/// they belong together.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepResult {
    /// The sweep.
    pub sweep: Sweep,
    /// The configuration it was laid over (its source name).
    pub config: String,
    /// The slice of the sweep these rows are ([`Shard::WHOLE`] for all of it).
    pub shard: Shard,
    /// [`METRICS`].
    pub metrics: Vec<String>,
    /// The rows, in run order.
    pub rows: Vec<Row>,
    /// Runs whose configuration was refused.
    pub refused: usize,
    /// [`summarise`] of the rows.
    pub summary: Vec<MetricSummary>,
}

impl SweepResult {
    /// The result of the rows of `shard` of `sweep` over the configuration `config`.
    pub fn new(sweep: Sweep, config: String, shard: Shard, mut rows: Vec<Row>) -> Self {
        rows.sort_by_key(|r| r.run);
        SweepResult {
            summary: summarise(&rows),
            refused: rows.iter().filter(|r| r.refused.is_some()).count(),
            sweep,
            config,
            shard,
            metrics: METRICS.iter().map(|m| m.to_string()).collect(),
            rows,
        }
    }

    /// The shards of one sweep as the whole: the same sweep and configuration, each of
    /// `1..=N` once, every run once; the rows and the summary are then what the
    /// unsharded sweep gives.
    pub fn merge(shards: Vec<SweepResult>) -> Result<SweepResult, SweepError> {
        let first = shards
            .first()
            .ok_or_else(|| SweepError::Merge("no shard given".into()))?;
        let (sweep, config, count) = (first.sweep.clone(), first.config.clone(), first.shard.count);
        let mut seen = vec![false; count];
        let mut rows = Vec::new();
        for s in shards {
            if s.sweep != sweep || s.config != config {
                return Err(SweepError::Merge(format!(
                    "shard {}/{} is of another sweep ({} over {}, not {} over {})",
                    s.shard.index,
                    s.shard.count,
                    describe(&s.sweep),
                    s.config,
                    describe(&sweep),
                    config
                )));
            }
            if s.shard.count != count {
                return Err(SweepError::Merge(format!(
                    "shard {}/{} is one of {} shards, the first one given is one of {count}",
                    s.shard.index, s.shard.count, s.shard.count
                )));
            }
            if std::mem::replace(&mut seen[s.shard.index - 1], true) {
                return Err(SweepError::Merge(format!(
                    "shard {}/{count} is given twice",
                    s.shard.index
                )));
            }
            if let Some(r) = s.rows.iter().find(|r| !s.shard.has(r.run)) {
                return Err(SweepError::Merge(format!(
                    "shard {}/{count} has run {}, which is not in it",
                    s.shard.index, r.run
                )));
            }
            rows.extend(s.rows);
        }
        if let Some(i) = seen.iter().position(|s| !s) {
            return Err(SweepError::Merge(format!(
                "shard {}/{count} is missing",
                i + 1
            )));
        }
        rows.sort_by_key(|r| r.run);
        let expected = sweep.runs();
        let whole = rows.len() == expected && rows.iter().enumerate().all(|(i, r)| r.run == i);
        if !whole {
            return Err(SweepError::Merge(format!(
                "the shards hold {} rows, not the sweep's {expected} runs once each",
                rows.len()
            )));
        }
        Ok(SweepResult::new(sweep, config, Shard::WHOLE, rows))
    }
}

/// The plots of a sweep into `dir` (PNG and SVG each): every metric against every
/// varied key (`METRIC-vs-KEY`), and settled time against the largest swing for all
/// runs (`settled_time_s-vs-max_swing_deg`); one dot per run that has both figures.
/// Returns the files written.
pub fn plot(result: &SweepResult, dir: &Path) -> Result<Vec<PathBuf>, crane_plot::PlotError> {
    use crane_plot::{Figure, PALETTE, Panel, Series};
    let _ = std::fs::create_dir_all(dir);
    let ran: Vec<&Row> = result.rows.iter().filter(|r| r.refused.is_none()).collect();
    let mut written = Vec::new();
    let mut draw = |title: String,
                    x_label: &str,
                    y_label: &str,
                    points: Vec<(f64, f64)>,
                    stem: String| {
        if points.is_empty() {
            return Ok(());
        }
        let n = points.len();
        let figure = Figure::new(title, x_label).panel(
            Panel::new(y_label).series(Series::markers(format!("{n} runs"), points, PALETTE[0])),
        );
        let w = figure.write(&dir.join(stem))?;
        written.push(w.png);
        written.push(w.svg);
        Ok::<(), crane_plot::PlotError>(())
    };
    for (j, v) in result.sweep.vary.iter().enumerate() {
        for (i, metric) in METRICS.iter().enumerate() {
            let points = ran
                .iter()
                .filter_map(|r| r.metrics[i].map(|m| (r.values[j], m)))
                .collect();
            draw(
                format!("{metric} against {}", v.key),
                &v.key,
                metric,
                points,
                format!("{metric}-vs-{}", v.key.replace('.', "_")),
            )?;
        }
    }
    let settled = METRICS.iter().position(|m| *m == "settled_time_s");
    let swing = METRICS.iter().position(|m| *m == "max_swing_rad");
    if let (Some(s), Some(w)) = (settled, swing) {
        let points = ran
            .iter()
            .filter_map(|r| Some((r.metrics[w]?.to_degrees(), r.metrics[s]?)))
            .collect();
        draw(
            "settled time against the largest swing, every run".into(),
            "max swing [deg]",
            "settled time [s]",
            points,
            "settled_time_s-vs-max_swing_deg".into(),
        )?;
    }
    Ok(written)
}

/// `plant.payload_mass_kg=0.84..1.56:9, ...` for messages.
fn describe(sweep: &Sweep) -> String {
    sweep
        .vary
        .iter()
        .map(Vary::to_string)
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vary(s: &str) -> Vary {
        s.parse().unwrap()
    }

    #[test]
    fn a_vary_reads_a_grid_or_a_range_and_refuses_the_rest_naming_it() {
        assert_eq!(
            vary("plant.payload_mass_kg=0.84..1.56:9"),
            Vary {
                key: "plant.payload_mass_kg".into(),
                lo: 0.84,
                hi: 1.56,
                points: Some(9)
            }
        );
        assert_eq!(vary("plant.friction.viscous_n_s_per_m = 1..3").points, None);
        for (bad, says) in [
            ("payload=1..2:3", "not a dotted key"),
            ("plant.m 1..2", "no `=`"),
            ("plant.m=1-2", "no `..`"),
            ("plant.m=2..1:3", "LO must not be above HI"),
            ("plant.m=1..nan:3", "not a finite number"),
            ("plant.m=1..2:0", "1 <= N"),
            ("plant.m=1..2:x", "not a number of points"),
        ] {
            let e = bad.parse::<Vary>().unwrap_err().to_string();
            assert!(
                e.starts_with(&format!("--vary {bad}: ")) && e.contains(says),
                "{e}"
            );
        }
    }

    #[test]
    fn a_grid_is_every_combination_with_the_last_key_fastest() {
        let s = Sweep::new(vec![vary("a.x=0..1:2"), vary("b.y=10..30:3")], None, 1.0).unwrap();
        assert_eq!(s.runs(), 6);
        assert_eq!(
            s.points(),
            vec![
                vec![0.0, 10.0],
                vec![0.0, 20.0],
                vec![0.0, 30.0],
                vec![1.0, 10.0],
                vec![1.0, 20.0],
                vec![1.0, 30.0]
            ]
        );
        assert_eq!(s.settings(&[1.0, 20.0]), vec!["a.x=1.0", "b.y=20.0"]);
    }

    #[test]
    fn a_random_sample_is_the_same_for_the_same_seed_and_inside_its_ranges() {
        let s = Sweep::new(
            vec![vary("a.x=1..2"), vary("b.y=-5..5")],
            Some((100, 7)),
            1.0,
        )
        .unwrap();
        let p = s.points();
        assert_eq!(p, s.points());
        assert_eq!(p.len(), 100);
        assert!(
            p.iter()
                .all(|v| (1.0..2.0).contains(&v[0]) && (-5.0..5.0).contains(&v[1]))
        );
        let other = Sweep::new(s.vary.clone(), Some((100, 8)), 1.0).unwrap();
        assert_ne!(p, other.points());
    }

    #[test]
    fn a_design_mixing_grids_and_ranges_is_refused() {
        let e = Sweep::new(vec![vary("a.x=1..2")], None, 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("has no number of points"), "{e}");
        let e = Sweep::new(vec![vary("a.x=1..2:3")], Some((5, 1)), 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("is a grid"), "{e}");
        assert!(Sweep::new(vec![], None, 1.0).is_err());
    }

    #[test]
    fn shards_are_disjoint_and_cover_every_run() {
        assert!("0/3".parse::<Shard>().is_err());
        assert!("4/3".parse::<Shard>().is_err());
        assert!(
            "x".parse::<Shard>()
                .unwrap_err()
                .to_string()
                .starts_with("--shard x: ")
        );
        let shards: Vec<Shard> = (1..=3).map(|i| format!("{i}/3").parse().unwrap()).collect();
        for run in 0..10 {
            assert_eq!(shards.iter().filter(|s| s.has(run)).count(), 1);
        }
    }

    fn row(run: usize, settled: Option<f64>) -> Row {
        Row {
            run,
            values: vec![run as f64],
            metrics: (0..METRICS.len())
                .map(|i| if i == 0 { settled } else { Some(run as f64) })
                .collect(),
            refused: None,
            non_finite_samples: 0,
        }
    }

    #[test]
    fn the_summary_has_the_spread_and_a_move_that_never_settled_is_the_worst() {
        let rows: Vec<Row> = (0..10).map(|i| row(i, Some(1.0 + i as f64))).collect();
        let s = summarise(&rows);
        assert_eq!(s[0].metric, "settled_time_s");
        assert_eq!(
            (s[0].min, s[0].p50, s[0].p90, s[0].max),
            (Some(1.0), Some(5.0), Some(9.0), Some(10.0))
        );
        assert_eq!(s[0].worst_run, Some(9));
        let mut rows = rows;
        rows[3].metrics[0] = None;
        let s = summarise(&rows);
        assert_eq!((s[0].count, s[0].missing, s[0].worst_run), (9, 1, Some(3)));
    }

    #[test]
    fn merged_shards_are_the_whole_sweep_and_bad_sets_are_refused() {
        let sweep = Sweep::new(vec![vary("a.x=0..9:10")], None, 1.0).unwrap();
        let rows: Vec<Row> = (0..10).map(|i| row(i, Some(i as f64))).collect();
        let whole = SweepResult::new(sweep.clone(), "c".into(), Shard::WHOLE, rows.clone());
        let shard = |i: usize| {
            let s = Shard { index: i, count: 3 };
            let mine = rows.iter().filter(|r| s.has(r.run)).cloned().collect();
            SweepResult::new(sweep.clone(), "c".into(), s, mine)
        };
        assert_eq!(
            SweepResult::merge(vec![shard(3), shard(1), shard(2)]).unwrap(),
            whole
        );
        let e = SweepResult::merge(vec![shard(1), shard(2)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("shard 3/3 is missing"), "{e}");
        let e = SweepResult::merge(vec![shard(1), shard(1), shard(2)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("given twice"), "{e}");
        let mut other = shard(2);
        other.config = "d".into();
        let e = SweepResult::merge(vec![shard(1), other, shard(3)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("another sweep"), "{e}");
    }
}
