//! Every configuration field's check: NaN, infinity and out-of-range values are refused
//! with the file, the field, the value and the allowed range.

use crane_config::{Config, ConfigError, ControllerKind, DEFAULT_TOML};

fn default_table() -> toml::Table {
    DEFAULT_TOML.parse().expect("default parses")
}

/// Set `path` (dotted, `[i]` for array elements) in `t` to `v`.
fn set(t: &mut toml::Table, path: &str, v: toml::Value) {
    let mut parts: Vec<&str> = path.split('.').collect();
    let last = parts.pop().expect("non-empty path");
    let mut cur = t;
    for p in parts {
        cur = cur
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .expect("table");
    }
    if let Some((name, idx)) = last.strip_suffix(']').and_then(|s| s.split_once('[')) {
        let i: usize = idx.parse().expect("index");
        cur.get_mut(name)
            .and_then(|a| a.as_array_mut())
            .expect("array")[i] = v;
    } else {
        cur.insert(last.to_string(), v);
    }
}

/// Every float leaf of the default configuration, as dotted paths.
fn float_paths(t: &toml::Table, prefix: &str, out: &mut Vec<String>) {
    for (k, v) in t {
        let path = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Float(_) => out.push(path),
            toml::Value::Table(sub) => float_paths(sub, &path, out),
            toml::Value::Array(a) => {
                for (i, e) in a.iter().enumerate() {
                    if e.is_float() {
                        out.push(format!("{path}[{i}]"));
                    }
                }
            }
            _ => {}
        }
    }
}

fn refused(t: toml::Table) -> String {
    match Config::from_table(t, "test.toml") {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn the_default_is_valid_and_is_the_papers_rig() {
    let c = Config::default_sim();
    assert_eq!(c.plant.params.trolley_mass_kg, 1.6);
    assert_eq!(c.plant.params.payload_mass_kg, 1.2);
    assert_eq!(c.plant.params.rope_length_m, 0.8);
    assert_eq!(c.plant.params.gravity_m_per_s2, 9.8);
    assert_eq!(c.plant.friction.coulomb_n, 1.0);
    assert_eq!(c.plant.friction.quadratic_n_s2_per_m2, -0.5);
    assert_eq!(c.control.kind, ControllerKind::PlannedTracking);
    assert_eq!(c.control.period_s, 0.001);
    assert!(c.control.build(&c.source_name).is_ok());
    assert_eq!(c.logger.compression, crane_runfile::Compression::Zstd);
    assert_eq!(c.logger.compression_level, 3);
    let plain = Config::from_toml_str("[logger]\ncompression = \"none\"\n", "plain.toml").unwrap();
    assert_eq!(plain.logger.compression, crane_runfile::Compression::None);
}

#[test]
fn the_embedded_default_is_config_sim_toml() {
    let on_disk = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../config/sim.toml"
    ))
    .expect("config/sim.toml");
    assert_eq!(on_disk, DEFAULT_TOML);
}

#[test]
fn nan_and_infinity_are_refused_in_every_float_field() {
    let mut paths = Vec::new();
    float_paths(&default_table(), "", &mut paths);
    assert!(paths.len() >= 30, "found only {} float fields", paths.len());
    for path in &paths {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut t = default_table();
            set(&mut t, path, toml::Value::Float(bad));
            let msg = refused(t);
            assert!(
                msg.contains(&format!("test.toml: {path} = ")) && msg.contains("value"),
                "{path} = {bad}: message does not name it: {msg}"
            );
        }
    }
}

#[test]
fn out_of_range_values_are_refused_with_field_value_and_range() {
    let cases: &[(&str, f64, &str)] = &[
        ("plant.trolley_mass_kg", 0.0, "0 < value <= 10000"),
        ("plant.payload_mass_kg", -1.2, "0 < value"),
        ("plant.rope_length_m", 800.0, "value <= 100"),
        ("plant.gravity_m_per_s2", -9.8, "0 < value"),
        ("plant.friction.coulomb_n", -1.0, "0 <= value"),
        ("plant.friction.coulomb_velocity_m_per_s", 0.0, "0 < value"),
        ("plant.friction.quadratic_n_s2_per_m2", 0.5, "value <= 0"),
        ("plant.initial.position_m", 2000.0, "value <= 1000"),
        ("plant.initial.velocity_m_per_s", 1000.0, "value <= 100"),
        ("plant.initial.angle_rad", 2.0, "value < 1.57"),
        (
            "plant.initial.angular_rate_rad_per_s",
            -200.0,
            "-100 <= value",
        ),
        ("sensors.position_counts_per_m", 0.0, "0 < value"),
        ("sensors.angle_counts_per_rad", -5.0, "0 < value"),
        ("sensors.position_noise_std_m", -1e-3, "0 <= value"),
        ("sensors.angle_noise_std_rad", 2.0, "value <= 1"),
        ("sensors.velocity_filter_tau_s", -0.1, "0 <= value"),
        ("sensors.angular_rate_filter_tau_s", 11.0, "value <= 10"),
        ("control.period_s", 0.0, "0.00001 <= value"),
        ("control.max_force_n", 0.0, "0 < value"),
        ("control.target_m", 1e4, "value <= 1000"),
        ("control.model.trolley_mass_kg", 0.0, "0 < value"),
        ("control.model.payload_mass_kg", 0.0, "0 < value"),
        ("control.model.rope_length_m", 0.0, "0 < value"),
        ("control.model.gravity_m_per_s2", 0.0, "0 < value"),
        ("control.identified_friction.coulomb_n", -2.0, "0 <= value"),
        (
            "control.identified_friction.coulomb_velocity_m_per_s",
            -0.01,
            "0 < value",
        ),
        (
            "control.identified_friction.quadratic_n_s2_per_m2",
            1.0,
            "value <= 0",
        ),
        ("control.lqr.q_diag[2]", -50.0, "0 <= value"),
        ("control.lqr.r", 0.0, "0 < value"),
        ("control.smc.lambda11", 0.0, "0 < value"),
        ("control.smc.lambda21", -2e4, "-10000 <= value"),
        ("control.smc.ks", -1.0, "0 <= value"),
        ("control.smc.tanh_gain", 0.0, "0 < value"),
        ("metrics.position_tolerance_m", 0.0, "0 < value"),
    ];
    for &(path, value, range) in cases {
        let mut t = default_table();
        set(&mut t, path, toml::Value::Float(value));
        let msg = refused(t);
        assert!(
            msg.contains(&format!("test.toml: {path} = {value:?} is not allowed")),
            "{path}: {msg}"
        );
        assert!(msg.contains(range), "{path}: range {range:?} not in {msg}");
    }
}

#[test]
fn disturbance_fields_are_checked_per_kind() {
    let cases = [
        (
            "[plant.disturbance]\nkind = \"trolley-pulse\"\nstart_s = -1.0\nduration_s = 0.1\nforce_n = 2.0",
            "plant.disturbance.start_s = -1.0",
        ),
        (
            "[plant.disturbance]\nkind = \"trolley-pulse\"\nstart_s = 1.0\nduration_s = 0.0\nforce_n = 2.0",
            "plant.disturbance.duration_s = 0.0",
        ),
        (
            "[plant.disturbance]\nkind = \"trolley-pulse\"\nstart_s = 1.0\nduration_s = 0.1\nforce_n = nan",
            "plant.disturbance.force_n = NaN",
        ),
        (
            "[plant.disturbance]\nkind = \"payload-kick\"\ntime_s = inf\ndelta_omega_rad_per_s = 0.3",
            "plant.disturbance.time_s = inf",
        ),
        (
            "[plant.disturbance]\nkind = \"payload-kick\"\ntime_s = 3.0\ndelta_omega_rad_per_s = 300.0",
            "plant.disturbance.delta_omega_rad_per_s = 300.0",
        ),
        (
            "[plant.disturbance]\nkind = \"sinusoid\"\nstart_s = 0.0\namplitude_n = 1.0\nfrequency_hz = 0.0\nphase_rad = 0.0",
            "plant.disturbance.frequency_hz = 0.0",
        ),
        (
            "[plant.disturbance]\nkind = \"sinusoid\"\nstart_s = 0.0\namplitude_n = 1e9\nfrequency_hz = 1.0\nphase_rad = 0.0",
            "plant.disturbance.amplitude_n = 1000000000.0",
        ),
        (
            "[plant.disturbance]\nkind = \"sinusoid\"\nstart_s = 0.0\namplitude_n = 1.0\nfrequency_hz = 1.0\nphase_rad = nan",
            "plant.disturbance.phase_rad = NaN",
        ),
    ];
    for (text, expected) in cases {
        let msg = Config::from_toml_str(text, "scenario.toml")
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains(&format!("scenario.toml: {expected} is not allowed")),
            "{msg}"
        );
    }
}

#[test]
fn whole_number_and_choice_fields_are_checked() {
    let cases = [
        (
            "[simulation]\nrk4_substeps = 0",
            "simulation.rk4_substeps = 0 is not allowed: 1 <= value <= 1000",
        ),
        (
            "[sensors]\nnoise_seed = -1",
            "sensors.noise_seed = -1 is not allowed",
        ),
        (
            "[control]\ncontroller = \"pid\"",
            "control.controller = \"pid\" is not allowed: one of lqr, smc, adaptive, planned-tracking",
        ),
        (
            "[control.lqr]\nq_diag = [1.0, 1.0, 1.0, 1.0]\nr = 1.0\ngain = [1.0, 1.0, 1.0, 1.0]",
            "control.lqr = { q_diag: given, r: given, gain: given }",
        ),
        (
            "[control.lqr]\nq_diag = [1.0, 1.0, 1.0, 1.0]",
            "control.lqr = { q_diag: given, r: missing, gain: missing }",
        ),
        (
            "[control.lqr]\ngain = [1.0, nan, 1.0, 1.0]",
            "control.lqr.gain[1] = NaN",
        ),
        (
            "[runtime]\nservice_prefix = \"crane rig\"",
            "runtime.service_prefix = \"crane rig\" is not allowed: 1 to 64 characters of A-Z a-z 0-9 _ -, segments separated by /",
        ),
        (
            "[runtime]\nservice_prefix = \"lab//crane\"",
            "runtime.service_prefix = \"lab//crane\" is not allowed",
        ),
        (
            "[runtime]\ncontroller_wake = \"interrupt\"",
            "runtime.controller_wake = \"interrupt\" is not allowed: \"event\" or \"poll\"",
        ),
        (
            "[runtime]\nstaleness_ticks = 0",
            "runtime.staleness_ticks = 0 is not allowed: 1 <= value <= 1000",
        ),
        (
            "[runtime]\ncommand_budget_us = 1000",
            "runtime.command_budget_us = 1000 is not allowed: 10 <= value <= 950",
        ),
        (
            "[runtime]\nanswer_spin_us = 201",
            "runtime.answer_spin_us = 201 is not allowed: 0 <= value <= 200",
        ),
        (
            "[runtime.io]\npriority = 100",
            "runtime.io.priority = 100 is not allowed: 1 <= value <= 99",
        ),
        (
            "[runtime.controller]\ncpu = -1",
            "runtime.controller.cpu = -1 is not allowed: 0 <= value <= 1023",
        ),
        (
            "[supervisor]\nrail_min_m = 0.5\nrail_max_m = 0.5",
            "supervisor.rail_max_m = 0.5 is not allowed: > supervisor.rail_min_m = 0.5",
        ),
        (
            "[supervisor]\nx4_margin = 1.5",
            "supervisor.x4_margin = 1.5 is not allowed: 0 < value <= 1 (finite)",
        ),
        (
            "[supervisor]\nmax_swing_deg = 90.0",
            "supervisor.max_swing_deg = 90.0 is not allowed: 0 < value <= 80 (finite)",
        ),
        (
            "[supervisor]\nmax_sensor_gap_ticks = 0",
            "supervisor.max_sensor_gap_ticks = 0 is not allowed: 1 <= value <= 1000",
        ),
        (
            "[supervisor]\nreset_max_swing_deg = 0.0",
            "supervisor.reset_max_swing_deg = 0.0 is not allowed: 0 < value <= 10 (finite)",
        ),
        (
            "[supervisor]\neq15 = \"maybe\"",
            "supervisor.eq15 = \"maybe\" is not allowed: \"off\", \"warn\" or \"trip\"",
        ),
        (
            "[logger]\ncompression = \"gzip\"",
            "logger.compression = \"gzip\" is not allowed: \"zstd\" or \"none\"",
        ),
        (
            "[logger]\ncompression_level = 22",
            "logger.compression_level = 22 is not allowed: 1 <= value <= 19",
        ),
        (
            "[runtime]\nverdict_staleness_ticks = 0",
            "runtime.verdict_staleness_ticks = 0 is not allowed: 1 <= value <= 1000",
        ),
        (
            "[faults]\nnan_angle_at_tick = -5",
            "faults.nan_angle_at_tick = -5 is not allowed: 0 <=",
        ),
        (
            "[faults]\nestop_input_ticks = 5",
            "faults.estop_input_ticks = 5 is not allowed: only with faults.estop_input_from_tick",
        ),
        (
            "[control.smc]\nalpha21 = 0.8",
            "control.smc.alpha21 = 0.8 is not allowed: |alpha21| < control.model.rope_length_m = 0.8",
        ),
        (
            "[control.planner]\nswing_margin_deg = 2.0",
            "control.planner.swing_margin_deg = 2.0 is not allowed: 0 <= value < control.planner.max_swing_deg = 1.69",
        ),
        (
            "[control.planner]\nmax_force_n = 40.0",
            "control.planner.max_force_n = 40.0 is not allowed: 0 < value <= control.max_force_n = 30",
        ),
        (
            "[supervisor]\nrecovery_max_force_n = 31.0",
            "supervisor.recovery_max_force_n = 31.0 is not allowed: <= control.max_force_n = 30",
        ),
        (
            "[supervisor]\nrecovery_settle_ms = 0",
            "supervisor.recovery_settle_ms = 0 is not allowed",
        ),
        (
            "[control.recovery]\nr = 0.0",
            "control.recovery.r = 0.0 is not allowed",
        ),
        (
            "[control.planner]\nmax_swing_deg = 45.0",
            "control.planner.max_swing_deg = 45.0 is not allowed: 0 < value <= 30 (finite)",
        ),
        (
            "[control.tracking]\nfunnel_start_m = 0.01",
            "control.tracking.funnel_start_m = 0.01 is not allowed: control.tracking.funnel_end_m = 0.015 <= value <= 10",
        ),
        (
            "[control.tracking]\npoles_rad_per_s = [5.0, 5.0, -1.0, 5.0]",
            "control.tracking.poles_rad_per_s",
        ),
    ];
    for (text, expected) in cases {
        let msg = Config::from_toml_str(text, "t.toml")
            .unwrap_err()
            .to_string();
        assert!(msg.contains(&format!("t.toml: {expected}")), "{msg}");
    }
}

#[test]
fn all_problems_are_reported_together() {
    let text =
        "[plant]\ntrolley_mass_kg = -1.0\nrope_length_m = nan\n[control]\nmax_force_n = 0.0\n";
    match Config::from_toml_str(text, "t.toml") {
        Err(ConfigError::Invalid { problems, .. }) => {
            let fields: Vec<_> = problems.iter().map(|p| p.field.as_str()).collect();
            assert_eq!(
                fields,
                [
                    "plant.trolley_mass_kg",
                    "plant.rope_length_m",
                    "control.max_force_n"
                ]
            );
        }
        other => panic!("expected Invalid, got {other:?}"),
    }
}

#[test]
fn unknown_keys_and_wrong_types_name_their_path() {
    let msg = Config::from_toml_str("[plant.friction]\nf1 = 1.0\n", "t.toml")
        .unwrap_err()
        .to_string();
    assert!(msg.starts_with("t.toml: plant.friction"), "{msg}");
    assert!(msg.contains("unknown field `f1`"), "{msg}");
    let msg = Config::from_toml_str("[plant]\nrope_length_m = \"long\"\n", "t.toml")
        .unwrap_err()
        .to_string();
    assert!(msg.starts_with("t.toml: plant.rope_length_m"), "{msg}");
    let msg = Config::from_toml_str("[plant.disturbance]\nkind = \"earthquake\"\n", "t.toml")
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("plant.disturbance") && msg.contains("earthquake"),
        "{msg}"
    );
}

#[test]
fn syntax_errors_name_the_file_and_line() {
    let msg = Config::from_toml_str("[plant]\nrope_length_m = = 1\n", "bad.toml")
        .unwrap_err()
        .to_string();
    assert!(msg.starts_with("bad.toml: not valid TOML"), "{msg}");
    assert!(msg.contains("line 2"), "{msg}");
}

#[test]
fn a_file_states_only_what_differs_and_choice_tables_are_taken_whole() {
    let text = "[plant]\npayload_mass_kg = 2.0\n[plant.disturbance]\nkind = \"payload-kick\"\ntime_s = 4.0\ndelta_omega_rad_per_s = 0.3\n[control.lqr]\ngain = [1.0, 2.0, -3.0, -1.0]\n";
    let c = Config::from_toml_str(text, "t.toml").expect("valid");
    assert_eq!(c.plant.params.payload_mass_kg, 2.0);
    assert_eq!(
        c.plant.params.trolley_mass_kg, 1.6,
        "unstated keys keep the default"
    );
    assert_eq!(
        c.plant.disturbance,
        crane_plant::Disturbance::PayloadKick {
            time_s: 4.0,
            delta_omega_rad_per_s: 0.3
        }
    );
    assert_eq!(
        c.control.lqr,
        crane_control::LqrGain::Direct {
            k: [1.0, 2.0, -3.0, -1.0]
        }
    );
}

#[test]
fn overrides_are_validated_like_the_file() {
    let c = Config::default_sim();
    let mut o = toml::Table::new();
    set(&mut o, "control.target_m", toml::Value::Float(f64::NAN));
    let msg = c.with_overrides(o, "--target").unwrap_err().to_string();
    assert!(
        msg.starts_with("--target: control.target_m = NaN is not allowed"),
        "{msg}"
    );
    let mut o = toml::Table::new();
    set(
        &mut o,
        "control.controller",
        toml::Value::String("smc".into()),
    );
    assert_eq!(
        c.with_overrides(o, "--controller")
            .expect("valid")
            .control
            .kind,
        ControllerKind::Smc
    );
}

#[test]
fn show_prints_a_config_that_reads_back_the_same() {
    let c = Config::default_sim();
    let again = Config::from_toml_str(&c.to_toml(), "shown").expect("round trip");
    assert_eq!(again.plant, c.plant);
    assert_eq!(again.control, c.control);
    assert_eq!(again.sensors, c.sensors);
}

#[test]
fn the_supervisor_envelope_uses_the_controllers_model_and_force_limit() {
    let c = Config::default_sim();
    let l = c.supervisor.limits;
    assert!((l.max_swing_rad - 10f64.to_radians()).abs() < 1e-15);
    assert_eq!(l.rope_length_m, c.control.model.rope_length_m);
    assert_eq!(l.gravity_m_per_s2, c.control.model.gravity_m_per_s2);
    assert_eq!(l.max_force_n, c.control.max_force_n);
    assert_eq!((l.rail_min_m, l.rail_max_m), (-0.1, 0.7));
    assert_eq!((l.max_sensor_gap_ticks, l.max_command_age_ticks), (3, 50));
}

#[test]
fn faults_are_off_by_default_and_read_when_given() {
    assert!(Config::default_sim().faults.is_none());
    let c = Config::from_toml_str(
        "[faults]\nnan_angle_at_tick = 7\nestop_input_from_tick = 10\nestop_input_ticks = 5\ninvert_force_from_tick = 3",
        "test",
    )
    .unwrap();
    assert_eq!(c.faults.nan_angle_at_tick, Some(7));
    assert_eq!(c.faults.estop_input, Some((10, Some(5))));
    assert_eq!(c.faults.invert_force_from_tick, Some(3));
    let r = Config::default_sim().supervisor.reset;
    assert!((r.max_swing_rad - 0.5f64.to_radians()).abs() < 1e-15);
    assert_eq!(Config::default_sim().runtime.verdict_staleness_ticks, 3);
}

#[test]
fn a_planner_force_limit_the_path_cannot_meet_is_refused_at_design() {
    // 2 N cannot even hold (M + m_p) g tan(1.65 deg) plus the friction.
    let c = Config::from_toml_str(
        "[control]\ncontroller = \"planned-tracking\"\n[control.planner]\nmax_force_n = 2.0\n",
        "t.toml",
    )
    .expect("every value is in range");
    let msg = c.control.build("t.toml").unwrap_err().to_string();
    assert!(
        msg.starts_with("t.toml: control.planner: planner max_force_n = 2 is not allowed"),
        "{msg}"
    );
    // 5 N can, with longer ramps than configured.
    let c =
        Config::from_toml_str("[control.planner]\nmax_force_n = 5.0\n", "t.toml").expect("valid");
    let ramp = c.control.tracking.path_limits().expect("feasible").ramp_s;
    assert!(ramp > 0.15, "ramp {ramp}");
}
