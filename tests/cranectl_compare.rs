//! System tests of `cranectl compare`: the real binary, run as a user would run it,
//! each test in its own scratch directory, removed afterwards.

use crane_config::ControllerKind;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A scratch directory unique to one test, removed when dropped (also on failure).
struct Scratch(PathBuf);

impl Scratch {
    fn new(name: &str) -> Scratch {
        let dir =
            std::env::temp_dir().join(format!("crane-rt-compare-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("scratch dir");
        Scratch(dir)
    }

    fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn cranectl_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cranectl"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("cranectl runs")
}

fn json_in(dir: &Path, args: &[&str]) -> Value {
    let out = cranectl_in(dir, args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object on stdout")
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf8 path")
}

/// What compare must run: every kind, the baselines without and with feed-forward.
fn expected_runs() -> Vec<(&'static str, bool)> {
    ControllerKind::ALL
        .iter()
        .flat_map(|k| {
            let ff: &[bool] = if matches!(k.name(), "lqr" | "smc") {
                &[false, true]
            } else {
                &[false]
            };
            ff.iter().map(move |&ff| (k.name(), ff))
        })
        .collect()
}

fn run_names() -> Vec<String> {
    expected_runs()
        .into_iter()
        .map(|(k, ff)| format!("{k}{}", if ff { "-ff" } else { "" }))
        .collect()
}

fn without_paper(run: &Value) -> serde_json::Map<String, Value> {
    let mut m = run.as_object().expect("run object").clone();
    m.remove("paper");
    m
}

#[test]
fn compare_json_runs_every_controller_on_the_sim_code_path() {
    let dir = Scratch::new("json");
    let report = json_in(&dir.0, &["compare", "--json"]);
    assert_eq!(report["experiment"], 1);
    let runs = report["runs"].as_array().expect("runs");
    let expected = expected_runs();
    assert_eq!(runs.len(), expected.len(), "{report}");

    let sim_keys: Vec<String> = json_in(&dir.0, &["sim", "--duration", "0.1", "--json"])
        .as_object()
        .expect("object")
        .keys()
        .cloned()
        .collect();
    for (run, &(kind, ff)) in runs.iter().zip(&expected) {
        assert_eq!(run["controller"], kind);
        assert_eq!(run["friction_feedforward"], ff);
        let keys: Vec<String> = without_paper(run).keys().cloned().collect();
        assert_eq!(
            keys, sim_keys,
            "{kind} ff={ff}: the field names of sim --json"
        );
        let paper = &run["paper"];
        assert!(paper.is_object(), "{run}");
        assert!(paper["transport_time_s"].as_f64().is_some(), "{run}");
        assert!(paper["max_swing_rad"].as_f64().is_some(), "{run}");
        if ff {
            let t = run["transport_time_s"]
                .as_f64()
                .unwrap_or_else(|| panic!("{kind} with feed-forward did not arrive: {run}"));
            assert!(t > 0.5 && t < 10.0, "{kind}: {t}");
        }

        // The same move through `cranectl sim`: identical metrics.
        let layer = dir.path(&format!("{kind}.toml"));
        std::fs::write(&layer, format!("[control]\ncontroller = \"{kind}\"\n")).expect("write");
        let sim = json_in(
            &dir.0,
            &[
                "sim",
                "--config",
                s(&layer),
                "--friction-ff",
                if ff { "on" } else { "off" },
                "--json",
            ],
        );
        assert_eq!(
            Value::Object(without_paper(run)),
            sim,
            "{kind} ff={ff}: compare and sim differ"
        );
    }
    let paper = |i: usize, key: &str| runs[i]["paper"][key].clone();
    assert_eq!(paper(0, "controller"), "LQR");
    assert_eq!(paper(0, "transport_time_s"), 2.78);
    assert_eq!(paper(0, "final_position_error_is_bound"), true);
}

#[test]
fn compare_plot_writes_png_and_svg_figures() {
    let dir = Scratch::new("plot");
    let figs = dir.path("out/figures"); // created by the command
    let out = cranectl_in(&dir.0, &["compare", "--duration", "4", "--plot", s(&figs)]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let mut stems: Vec<String> = run_names().iter().map(|n| format!("exp1-{n}")).collect();
    stems.extend(["exp1-xi", "exp1-bound-x", "exp1-bound-theta"].map(String::from));
    for stem in &stems {
        let png = figs.join(format!("{stem}.png"));
        let svg = figs.join(format!("{stem}.svg"));
        let bytes = std::fs::read(&png).unwrap_or_else(|e| panic!("{}: {e}", png.display()));
        assert!(
            bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
            "{}: not a PNG",
            png.display()
        );
        assert!(
            bytes.len() > 1000,
            "{}: {} bytes",
            png.display(),
            bytes.len()
        );
        let text =
            std::fs::read_to_string(&svg).unwrap_or_else(|e| panic!("{}: {e}", svg.display()));
        let head = text.trim_start();
        assert!(
            head.starts_with("<svg") || head.starts_with("<?xml"),
            "{}: {}",
            svg.display(),
            &head[..head.len().min(60)]
        );
        assert!(text.trim_end().ends_with("</svg>"), "{}", svg.display());
        assert!(
            stdout.contains(s(&png)) && stdout.contains(s(&svg)),
            "{stdout}"
        );
    }
    let written = std::fs::read_dir(&figs).expect("figures").count();
    assert_eq!(written, 2 * stems.len(), "nothing else is written");
}

#[test]
fn compare_disturbance_is_experiment_2() {
    let dir = Scratch::new("exp2");
    let one = json_in(&dir.0, &["compare", "--json"]);
    let two = json_in(&dir.0, &["compare", "--disturbance", "--json"]);
    assert_eq!(two["experiment"], 2);
    let (r1, r2) = (
        one["runs"].as_array().expect("runs"),
        two["runs"].as_array().expect("runs"),
    );
    assert_eq!(r1.len(), r2.len());
    for (a, b) in r1.iter().zip(r2) {
        assert_eq!(a["controller"], b["controller"]);
        assert_eq!(a["friction_feedforward"], b["friction_feedforward"]);
        assert_ne!(
            without_paper(a),
            without_paper(b),
            "the kick changed nothing"
        );
        // The paper gives plots only for Experiment 2.
        assert_eq!(b["paper"]["transport_time_s"], Value::Null, "{b}");
        assert_eq!(b["paper"]["max_swing_rad"], Value::Null, "{b}");
    }
    assert_eq!(r2[0]["paper"]["figure"], "Fig. 8");

    // The table says so.
    let out = cranectl_in(&dir.0, &["compare", "--disturbance"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("Experiment 2"), "{text}");
    assert!(text.contains("payload kick at t = 4 s"), "{text}");
    assert!(text.contains("plots only"), "{text}");
}

#[test]
fn compare_bad_input_exits_2_naming_the_flag_or_field() {
    let dir = Scratch::new("bad");
    let bad = dir.path("bad.toml");
    std::fs::write(&bad, "[control]\nmax_force_n = -1.0\n").expect("write");
    let missing = dir.path("missing.toml");
    for (args, needle) in [
        (vec!["compare", "--duration", "0"], "--duration 0"),
        (vec!["compare", "--target", "nan"], "--target"),
        (
            vec!["compare", "--config", s(&bad)],
            "bad.toml: control.max_force_n = -1",
        ),
        (vec!["compare", "--config", s(&missing)], "missing.toml"),
        (vec!["compare", "--update-doc", "x.md"], "--plot"),
    ] {
        let out = cranectl_in(&dir.0, &args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

#[test]
fn compare_plot_dir_that_cannot_be_created_exits_1() {
    let dir = Scratch::new("noplot");
    let file = dir.path("a-file");
    std::fs::write(&file, "not a directory").expect("write");
    let target = file.join("figures");
    let out = cranectl_in(
        &dir.0,
        &["compare", "--duration", "0.5", "--plot", s(&target)],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains(s(&target)), "{err}");
    assert!(err.contains("os error"), "{err}");
}

#[test]
fn compare_update_doc_rewrites_only_between_the_markers() {
    let dir = Scratch::new("doc");
    let doc = dir.path("docs/results.md");
    std::fs::create_dir_all(dir.path("docs")).expect("mkdir");
    let before = "# Results\n\nprose before\n\n<!-- compare:begin -->\nold table\n<!-- compare:end -->\n\nprose after\n";
    std::fs::write(&doc, before).expect("write");
    let args = [
        "compare",
        "--duration",
        "3",
        "--plot",
        "docs/figures",
        "--update-doc",
        "docs/results.md",
    ];
    let out = cranectl_in(&dir.0, &args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let after = std::fs::read_to_string(&doc).expect("doc");
    assert!(after.starts_with("# Results\n\nprose before\n\n<!-- compare:begin -->\n"));
    assert!(
        after.ends_with("<!-- compare:end -->\n\nprose after\n"),
        "{after}"
    );
    assert!(!after.contains("old table"));
    for needle in [
        "### Experiment 1",
        "### Experiment 2",
        "| lqr | LQR |",
        "(figures/exp1-lqr.png)",
        "(figures/exp2-smc-ff.svg)",
        "(figures/exp1-xi.png)",
        "(figures/exp1-bound-theta.png)",
    ] {
        assert!(after.contains(needle), "{needle} missing:\n{after}");
    }
    for stem in ["exp1-lqr", "exp2-lqr", "exp1-bound-x"] {
        assert!(
            dir.path(&format!("docs/figures/{stem}.png")).is_file(),
            "{stem}"
        );
    }
    // Regenerating gives the same document.
    let again = cranectl_in(&dir.0, &args);
    assert!(again.status.success());
    assert_eq!(std::fs::read_to_string(&doc).expect("doc"), after);
}

#[test]
fn compare_update_doc_without_markers_exits_1_and_writes_nothing() {
    let dir = Scratch::new("nomarkers");
    let doc = dir.path("results.md");
    std::fs::write(&doc, "# Results\n\nno markers here\n").expect("write");
    let figs = dir.path("figures");
    let out = cranectl_in(
        &dir.0,
        &["compare", "--plot", s(&figs), "--update-doc", s(&doc)],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("results.md") && err.contains("<!-- compare:begin -->"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(&doc).expect("doc"),
        "# Results\n\nno markers here\n"
    );
    assert!(
        !figs.exists(),
        "figures written although the document is wrong"
    );
}
