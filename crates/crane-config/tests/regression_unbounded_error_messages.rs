//! Issue 15, point 6: error messages echoed unbounded input (a 10 MB controller name
//! gave a 10 MB message, `1e308` printed 309 digits) and invalid UTF-8 was reported
//! without a line or column. Every message now stays readable whatever the input.

use crane_config::{Config, ConfigError, DEFAULT_TOML};

const TEN_MIB: usize = 10 * 1024 * 1024;

fn message(text: &str) -> String {
    match Config::from_toml_str(text, "t.toml") {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    }
}

/// No line of `msg` is longer than a readable line of a terminal or two.
fn assert_readable(msg: &str) {
    for line in msg.lines() {
        assert!(
            line.chars().count() <= 700,
            "a line of {} characters: {}…",
            line.chars().count(),
            line.chars().take(200).collect::<String>()
        );
    }
    assert!(msg.len() < 4000, "a message of {} bytes", msg.len());
}

#[test]
fn a_ten_megabyte_controller_name_is_cut_with_its_length() {
    let name = "x".repeat(TEN_MIB);
    let msg = message(&format!("[control]\ncontroller = \"{name}\"\n"));
    assert_eq!(
        msg,
        format!(
            "t.toml: control.controller = \"{}…\" (10485760 bytes) is not allowed: one of lqr, smc, adaptive, planned-tracking",
            "x".repeat(60)
        )
    );
}

#[test]
fn every_string_field_is_cut() {
    let long = "y".repeat(TEN_MIB);
    let spaces = " ".repeat(TEN_MIB);
    for (table, key, v) in [
        ("control", "controller", &long),
        ("runtime", "service_prefix", &long),
        ("runtime", "controller_wake", &long),
        ("runtime", "io_process", &long),
        ("runtime", "iceoryx2_config", &format!("/{long}")),
        ("supervisor", "eq15", &long),
        ("control.adaptive", "filter_start", &long),
        ("logger", "dir", &spaces),
    ] {
        let msg = message(&format!("[{table}]\n{key} = \"{v}\"\n"));
        assert!(
            msg.starts_with(&format!("t.toml: {table}.{key} = \"")),
            "{table}.{key}: {}",
            &msg[..200.min(msg.len())]
        );
        assert!(msg.contains("bytes) is not allowed: "), "{table}.{key}");
        assert_readable(&msg);
    }
}

#[test]
fn huge_numbers_print_in_exponent_form_everywhere() {
    // Every float field at 1e308, and at -1e308: the value and every bound quoted
    // beside it stay short.
    let default: toml::Table = DEFAULT_TOML.parse().expect("default parses");
    let mut paths = Vec::new();
    float_paths(&default, "", &mut paths);
    assert!(paths.len() >= 30);
    for path in &paths {
        for bad in [1e308, -1e308, 1e-300] {
            let mut t = default.clone();
            set(&mut t, path, toml::Value::Float(bad));
            let Err(e) = Config::from_table(t, "t.toml") else {
                continue; // 1e-300 is a fine value for some fields
            };
            let msg = e.to_string();
            assert_readable(&msg);
            assert!(!msg.contains("00000000000000000"), "{path} = {bad}: {msg}");
        }
    }
    let msg = message("[supervisor]\nrail_min_m = 1e308\n");
    assert_eq!(
        msg,
        "t.toml: supervisor.rail_min_m = 1e308 is not allowed: -1000 <= value <= 1000 (finite)\n\
         t.toml: supervisor.rail_max_m = 0.7 is not allowed: > supervisor.rail_min_m = 1e308"
    );
}

#[test]
fn schema_errors_cut_unknown_keys_and_wrong_values() {
    let long = "z".repeat(TEN_MIB);
    for text in [
        format!("[control]\n{long} = 1.0\n"),
        format!("[control]\ntarget_m = \"{long}\"\n"),
        format!("[plant.disturbance]\nkind = \"{long}\"\n"),
        format!("[{long}]\nkey = 1\n"),
    ] {
        let msg = message(&text);
        assert!(
            msg.contains("(10485760 bytes)"),
            "{}",
            &msg[..300.min(msg.len())]
        );
        assert_readable(&msg);
    }
    // Short ones are left as they were.
    let msg = message("[plant.friction]\nf1 = 1.0\n");
    assert!(msg.starts_with("t.toml: plant.friction"), "{msg}");
    assert!(
        msg.contains("unknown field `f1`, expected one of `coulomb_n`"),
        "{msg}"
    );
}

#[test]
fn a_syntax_error_on_a_long_line_gives_line_column_and_an_excerpt() {
    let msg = message("[plant]\nrope_length_m = = 1\n");
    assert_eq!(
        msg,
        "t.toml: not valid TOML: line 2, column 17: extra `=`, expected nothing\n  | rope_length_m = = 1\n  |                 ^"
    );
    let long = "w".repeat(TEN_MIB);
    let msg = message(&format!("[control]\ncontroller = \"{long}\" x\n"));
    assert!(
        msg.starts_with("t.toml: not valid TOML: line 2, column 10485777: "),
        "{}",
        &msg[..300.min(msg.len())]
    );
    assert_readable(&msg);
    let lines: Vec<&str> = msg.lines().collect();
    assert!(lines[1].ends_with("ww\" x"), "{msg}");
    assert_eq!(
        lines[2].chars().count(),
        lines[1].chars().count(),
        "the caret is under the x: {msg}"
    );
}

#[test]
fn invalid_utf8_is_reported_with_line_and_column() {
    // "é" is two bytes, one character: the column counts characters.
    let bytes = b"[plant]\nrope_length_m = 0.8 # \xc3\xa9\xff\n";
    match Config::from_toml_bytes(bytes, "t.toml") {
        Err(ConfigError::Encoding {
            line,
            column,
            offset,
            ..
        }) => assert_eq!((line, column, offset), (2, 24, 32)),
        other => panic!("expected Encoding, got {other:?}"),
    }
    let file = std::env::temp_dir().join(format!("crane-config-utf8-{}.toml", std::process::id()));
    std::fs::write(&file, b"[control]\ncontroller = \"lqr\xe9\"\n").expect("write");
    let msg = Config::load(&file).unwrap_err().to_string();
    std::fs::remove_file(&file).ok();
    assert_eq!(
        msg,
        format!(
            "{}: not valid UTF-8 at line 2, column 18 (byte 27): a configuration is UTF-8 text",
            file.display()
        )
    );
    // Valid UTF-8 loads as before.
    assert!(
        Config::from_toml_bytes("[control]\ntarget_m = 0.3 # é\n".as_bytes(), "t.toml").is_ok()
    );
}

/// Set `path` (dotted, `[i]` for array elements) in `t` to `v`.
fn set(t: &mut toml::Table, path: &str, v: toml::Value) {
    let mut parts: Vec<&str> = path.split('.').collect();
    let last = parts.pop().expect("non-empty path");
    let mut cur = t;
    for p in parts {
        cur = cur
            .get_mut(p)
            .and_then(|t| t.as_table_mut())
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

/// Every float leaf of `t`, as dotted paths.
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
