//! Issue 15, point 6: configurations whose every value was inside its own range but
//! that did not fit together passed `config check`: an initial position beyond a limit
//! switch, a soft rail limit outside the switches, a target off the rail, and a direct
//! LQR gain (`[-20, -10, 0, 0]`) that drove the trolley until the stopping-distance
//! check tripped. Each is now refused, naming the field, the value and the range.

use crane_config::{Config, ConfigError, ControllerKind};
use crane_control::{Lqr, LqrGain};
use std::path::{Path, PathBuf};

fn refused(text: &str) -> String {
    match Config::from_toml_str(text, "t.toml") {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn accepted(text: &str) -> Config {
    Config::from_toml_str(text, "t.toml").unwrap_or_else(|e| panic!("refused:\n{text}\n{e}"))
}

/// The problems of a refused file, as `(field, value)`.
fn problems(text: &str) -> Vec<(String, String)> {
    match Config::from_toml_str(text, "t.toml") {
        Err(ConfigError::Invalid { problems, .. }) => {
            problems.into_iter().map(|p| (p.field, p.value)).collect()
        }
        other => panic!("expected Invalid, got {other:?}"),
    }
}

const INSIDE_SWITCHES: &str = "is not allowed: simulation.limit_switches_m[0] = -0.15 < value < simulation.limit_switches_m[1] = 0.75 (inside the limit switches)";
const ON_RAIL: &str = "is not allowed: supervisor.rail_min_m = -0.1 <= value <= supervisor.rail_max_m = 0.7 (the travel the supervisor allows)";

#[test]
fn an_initial_position_beyond_a_limit_switch_is_refused() {
    for x in ["0.8", "0.75", "-0.15", "-3.0"] {
        let msg = refused(&format!("[plant.initial]\nposition_m = {x}\n"));
        assert_eq!(
            msg,
            format!("t.toml: plant.initial.position_m = {x} {INSIDE_SWITCHES}"),
            "a switch reads active at its position, so {x} is beyond it"
        );
    }
}

#[test]
fn an_initial_position_off_the_supervisors_rail_is_refused() {
    let msg = refused("[plant.initial]\nposition_m = 0.72\n");
    assert_eq!(
        msg,
        format!("t.toml: plant.initial.position_m = 0.72 {ON_RAIL}")
    );
    accepted("[plant.initial]\nposition_m = 0.7\n");
    accepted("[plant.initial]\nposition_m = -0.1\n");
}

#[test]
fn soft_rail_limits_outside_the_switches_are_refused() {
    let msg = refused("[supervisor]\nrail_min_m = -0.2\nrail_max_m = 0.75\n");
    assert_eq!(
        msg,
        format!(
            "t.toml: supervisor.rail_min_m = -0.2 {INSIDE_SWITCHES}\n\
             t.toml: supervisor.rail_max_m = 0.75 {INSIDE_SWITCHES}"
        )
    );
    // Moving the switches out makes the same rail good.
    accepted(
        "[simulation]\nlimit_switches_m = [-0.25, 0.8]\n[supervisor]\nrail_min_m = -0.2\nrail_max_m = 0.75\n",
    );
}

#[test]
fn a_target_off_the_rail_is_refused_in_a_file_and_as_an_override() {
    for x in ["0.71", "-0.5", "900.0"] {
        let msg = refused(&format!("[control]\ntarget_m = {x}\n"));
        assert_eq!(msg, format!("t.toml: control.target_m = {x} {ON_RAIL}"));
    }
    accepted("[control]\ntarget_m = 0.7\n");
    // `--target` is an override layer, checked the same way.
    let mut layer = toml::Table::new();
    let mut control = toml::Table::new();
    control.insert("target_m".into(), toml::Value::Float(0.9));
    layer.insert("control".into(), toml::Value::Table(control));
    let msg = Config::default_sim()
        .with_overrides(layer, "--target")
        .unwrap_err()
        .to_string();
    assert_eq!(msg, format!("--target: control.target_m = 0.9 {ON_RAIL}"));
}

/// The characteristic polynomial `s^4 + a3 s^3 + a2 s^2 + a1 s + a0` of `A - B K` for
/// the crane linearised at rest (`x-ddot = (u + m g theta) / M`, `theta-ddot = -(u +
/// (M + m) g theta) / (M l)`, `u = -K X`), derived by hand: an independent check of the
/// eigenvalues the configuration reports. Returns `[a0, a1, a2, a3]`.
fn characteristic_polynomial(k: [f64; 4]) -> [f64; 4] {
    let (big_m, m, l, g) = (1.6, 1.2, 0.8, 9.8);
    let b1 = 1.0 / big_m;
    let b2 = -1.0 / (big_m * l);
    let c = (big_m + m) * g / (big_m * l);
    let gml = g / (big_m * l);
    [
        k[0] * gml,
        k[1] * gml,
        c + k[0] * b1 + k[2] * b2,
        k[1] * b1 + k[3] * b2,
    ]
}

/// Routh–Hurwitz for a quartic: every root in the open left half plane. `None` when
/// the case is too close to the boundary to call either way.
fn hurwitz(a: [f64; 4]) -> Option<bool> {
    let [a0, a1, a2, a3] = a;
    let tests = [
        a0,
        a1,
        a2,
        a3,
        a3 * a2 - a1,
        a3 * a2 * a1 - a1 * a1 - a3 * a3 * a0,
    ];
    if tests.iter().any(|t| t.abs() < 1e-6) {
        return None;
    }
    Some(tests.iter().all(|&t| t > 0.0))
}

fn gain_toml(k: [f64; 4]) -> String {
    format!(
        "[control.lqr]\ngain = [{:?}, {:?}, {:?}, {:?}]\n",
        k[0], k[1], k[2], k[3]
    )
}

#[test]
fn the_gain_that_drove_the_trolley_away_is_refused_with_its_eigenvalue() {
    let k = [-20.0, -10.0, 0.0, 0.0];
    let msg = refused(&gain_toml(k));
    let head = "t.toml: control.lqr.gain = [-20.0, -10.0, 0.0, 0.0] is not allowed: a gain under \
                which control.model, linearised at the target, is stable with u = -K X: every \
                eigenvalue of A - B K with real part < 0 (this gain leaves the closed-loop \
                eigenvalue ";
    let eigenvalue: f64 = msg
        .strip_prefix(head)
        .and_then(|rest| rest.strip_suffix(')'))
        .unwrap_or_else(|| panic!("{msg}"))
        .parse()
        .unwrap_or_else(|_| panic!("a real eigenvalue: {msg}"));
    assert!(eigenvalue > 0.0, "{msg}");
    let [a0, a1, a2, a3] = characteristic_polynomial(k);
    let s = eigenvalue;
    let p = s.powi(4) + a3 * s.powi(3) + a2 * s * s + a1 * s + a0;
    let scale = s.powi(4) + (a3 * s.powi(3)).abs() + (a2 * s * s).abs() + (a1 * s).abs() + a0.abs();
    assert!(p.abs() < 1e-3 * scale, "{s} is not a root: p = {p}");
}

#[test]
fn a_gain_on_the_stability_boundary_is_refused() {
    // K = 0: the free pendulum, +-i sqrt((M + m) g / (M l)) = +-4.63i, and a double 0.
    let msg = refused(&gain_toml([0.0; 4]));
    assert!(
        msg.ends_with("(this gain leaves the closed-loop eigenvalue 0 ± 4.63i)"),
        "{msg}"
    );
    // The paper's gain with the signs of its swing terms flipped: an unstable pair.
    let msg = refused(&gain_toml([3.1623, 4.3898, 5.7902, 2.7238]));
    assert!(msg.contains("eigenvalue 0.5803 ± 4.403i"), "{msg}");
}

#[test]
fn refusal_of_a_gain_agrees_with_routh_hurwitz() {
    let values = [-8.0, -1.0, 2.5, 12.0];
    let mut decided = 0;
    for &k0 in &values {
        for &k1 in &values {
            for &k2 in &[-30.0, -6.0, 4.0] {
                for &k3 in &[-8.0, -1.5, 3.0] {
                    let k = [k0, k1, k2, k3];
                    let Some(stable) = hurwitz(characteristic_polynomial(k)) else {
                        continue;
                    };
                    decided += 1;
                    let result = Config::from_toml_str(&gain_toml(k), "t.toml");
                    assert_eq!(result.is_ok(), stable, "K = {k:?}: {:?}", result.err());
                }
            }
        }
    }
    assert!(decided > 100, "only {decided} gains decided");
}

#[test]
fn the_papers_gain_and_the_riccati_gain_pass_when_given_directly() {
    let paper = accepted(&gain_toml([3.1623, 4.3898, -5.7902, -2.7238]));
    assert!(paper.control.build("t.toml").is_ok());
    let c = Config::default_sim();
    let designed = Lqr::new(&c.control.model, c.control.lqr, None, c.control.period_s)
        .expect("the default design")
        .gain();
    let given = accepted(&gain_toml(designed));
    assert_eq!(given.control.lqr, LqrGain::Direct { k: designed });
}

#[test]
fn the_gain_is_checked_against_the_controllers_model() {
    // Stable for the paper's rig (Routh–Hurwitz), not for a 0.4 kg trolley: the check
    // uses the model the controller believes, [control.model], not the plant.
    let k = [1.0, 1.0, 8.0, -10.0];
    assert_eq!(hurwitz(characteristic_polynomial(k)), Some(true));
    accepted(&gain_toml(k));
    accepted(&format!("{}[plant]\ntrolley_mass_kg = 0.4\n", gain_toml(k)));
    let msg = refused(&format!(
        "{}[control.model]\ntrolley_mass_kg = 0.4\n",
        gain_toml(k)
    ));
    assert!(
        msg.starts_with("t.toml: control.lqr.gain = [1.0, 1.0, 8.0, -10.0] is not allowed"),
        "{msg}"
    );
}

#[test]
fn swings_are_compared_across_degrees_and_radians() {
    let msg = refused("[plant.initial]\nangle_rad = 0.2\n");
    assert_eq!(
        msg,
        "t.toml: plant.initial.angle_rad = 0.2 is not allowed: |value| <= supervisor.max_swing_deg = 10 deg = 0.1745 rad (the swing the supervisor allows)"
    );
    accepted("[plant.initial]\nangle_rad = -0.17\n");
    accepted("[plant.initial]\nangle_rad = 0.2\n[supervisor]\nmax_swing_deg = 12.0\n");
    for (field, v) in [("max_swing_deg", "12.0"), ("recovery_swing_deg", "10.0")] {
        let msg = refused(&format!("[control.planner]\n{field} = {v}\n"));
        assert_eq!(
            msg,
            format!(
                "t.toml: control.planner.{field} = {v} is not allowed: 0 < value < supervisor.max_swing_deg = 10 (a planned swing stays inside the supervisor's)"
            )
        );
    }
}

#[test]
fn a_key_in_the_wrong_angle_unit_is_told_the_key_the_table_has() {
    let msg = refused("[supervisor]\nmax_swing_rad = 0.17\n");
    assert!(
        msg.contains("unknown field `max_swing_rad`")
            && msg.contains("; this table gives it in degrees: `max_swing_deg`"),
        "{msg}"
    );
    let msg = refused("[plant.initial]\nangular_rate_deg_per_s = 1.0\n");
    assert!(
        msg.contains("; this table gives it in radians: `angular_rate_rad_per_s`"),
        "{msg}"
    );
    let msg = refused("[plant.initial]\nheight_m = 1.0\n");
    assert!(!msg.contains("this table gives it"), "{msg}");
}

#[test]
fn a_value_refused_by_its_own_check_is_not_cross_checked() {
    // One bad value, one message.
    assert_eq!(
        problems("[plant.initial]\nposition_m = nan\n"),
        [("plant.initial.position_m".to_string(), "NaN".to_string())]
    );
    assert_eq!(
        problems("[supervisor]\nrail_min_m = 1e308\n"),
        [
            ("supervisor.rail_min_m".to_string(), "1e308".to_string()),
            ("supervisor.rail_max_m".to_string(), "0.7".to_string()),
        ]
    );
    assert_eq!(
        problems("[control.lqr]\ngain = [-20.0, inf, 0.0, 0.0]\n"),
        [("control.lqr.gain[1]".to_string(), "inf".to_string())]
    );
    assert_eq!(
        problems("[control.lqr]\nr = 1.0\n")
            .into_iter()
            .map(|(f, _)| f)
            .collect::<Vec<_>>(),
        ["control.lqr"]
    );
    // Bad switches: nothing is checked against them, the rest still is.
    assert_eq!(
        problems("[simulation]\nlimit_switches_m = [0.75, -0.15]\n[control]\ntarget_m = 0.71\n")
            .into_iter()
            .map(|(f, _)| f)
            .collect::<Vec<_>>(),
        ["simulation.limit_switches_m", "control.target_m"]
    );
}

#[test]
fn every_problem_of_a_file_is_reported_together() {
    let text = "[plant.initial]\nposition_m = 0.8\nangle_rad = 0.3\n\
                [supervisor]\nrail_max_m = 0.76\n\
                [control]\ntarget_m = 0.9\n\
                [control.lqr]\ngain = [-20.0, -10.0, 0.0, 0.0]\n";
    let fields: Vec<String> = problems(text).into_iter().map(|(f, _)| f).collect();
    assert_eq!(
        fields,
        [
            "supervisor.rail_max_m",
            "plant.initial.position_m",
            "control.target_m",
            "plant.initial.angle_rad",
            "control.lqr.gain",
        ]
    );
}

fn repository() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn every_shipped_configuration_still_passes() {
    let root = repository();
    let mut files = vec![
        root.join("config/sim.toml"),
        root.join("config/rig-fake.toml"),
        root.join("systemd/etc/crane.toml"),
    ];
    for entry in std::fs::read_dir(root.join("config/scenarios")).expect("config/scenarios") {
        files.push(entry.expect("entry").path());
    }
    assert!(files.len() >= 6);
    for f in files {
        let c = Config::load(&f).unwrap_or_else(|e| panic!("{e}"));
        c.control
            .build(&c.source_name)
            .unwrap_or_else(|e| panic!("{e}"));
        // And with every controller, as `cranectl compare` runs them.
        for kind in ControllerKind::ALL {
            let mut layer = toml::Table::new();
            let mut control = toml::Table::new();
            control.insert("controller".into(), kind.name().into());
            layer.insert("control".into(), toml::Value::Table(control));
            let c = c
                .with_overrides(layer, "--controller")
                .unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            c.control
                .build(&c.source_name)
                .unwrap_or_else(|e| panic!("{}: {kind}: {e}", f.display()));
        }
    }
}
