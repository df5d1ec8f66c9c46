//! How input is echoed in error messages: readable and bounded, whatever the input.
//!
//! A message names the value it refuses, and a value can be anything a file holds: a
//! 10 MB string, `1e308`, a line of a million characters. So:
//!
//! - a string value is quoted and escaped, and cut after [`MAX_ECHO_CHARS`] characters
//!   with its full length appended: `"aaaa…" (10485760 bytes)`;
//! - a parser's message (TOML syntax, schema) has every quoted or unquoted run cut the
//!   same way, and the whole message after [`MAX_MESSAGE_CHARS`];
//! - a number as written ([`value`]) is the shortest text that reads back as the same
//!   `f64` (at most 17 significant digits, exponent form from `1e16` and below `1e-4`),
//!   a bound ([`bound`]) likewise without a trailing `.0`, a computed number
//!   ([`approx`]: an eigenvalue, a unit conversion) to 4 significant digits;
//! - a place in a file is a 1-based line and column ([`line_column`]), the column
//!   counted in characters.

/// The longest run of echoed input shown, in characters.
pub(crate) const MAX_ECHO_CHARS: usize = 60;

/// The longest parser message shown, in characters (a schema message lists the keys a
/// table allows: the longest list is about 400 characters).
pub(crate) const MAX_MESSAGE_CHARS: usize = 1000;

/// `s` quoted and escaped as Rust does (`"a\"b"`), at most [`MAX_ECHO_CHARS`]
/// characters of it, with the full length in bytes when cut.
pub(crate) fn string(s: &str) -> String {
    let mut out = String::from("\"");
    let mut shown = 0;
    for c in s.chars() {
        let escaped = c.escape_debug();
        shown += escaped.len();
        if shown > MAX_ECHO_CHARS {
            return format!("{out}…\" ({} bytes)", s.len());
        }
        out.extend(escaped);
    }
    out.push('"');
    out
}

/// `text` unchanged if it has at most `max_chars` characters, else its first
/// `max_chars` characters, `…` and its full length in bytes.
pub(crate) fn cut(text: &str, max_chars: usize) -> String {
    match text.char_indices().nth(max_chars) {
        None => text.to_string(),
        Some((end, _)) => format!("{}… ({} bytes)", &text[..end], text.len()),
    }
}

/// A parser's message with the input it echoes bounded: every run between quotes
/// (`` ` `` or `"`), and every run outside them, cut to [`MAX_ECHO_CHARS`], the whole
/// cut to [`MAX_MESSAGE_CHARS`]. The parsers' own words are far shorter than either.
pub(crate) fn message(m: &str) -> String {
    let mut out = String::new();
    let mut rest = m.trim_end();
    while let Some(i) = rest.find(['`', '"']) {
        out.push_str(&cut(&rest[..i], MAX_ECHO_CHARS));
        out.push_str(&rest[i..=i]);
        rest = &rest[i + 1..];
    }
    out.push_str(&cut(rest, MAX_ECHO_CHARS));
    cut(&out, MAX_MESSAGE_CHARS)
}

/// A dotted key path (`control.planner.max_swing_deg`) with every key cut to
/// [`MAX_ECHO_CHARS`], the whole to [`MAX_MESSAGE_CHARS`]: an unknown key can be of
/// any length.
pub(crate) fn path(p: &str) -> String {
    let keys: Vec<String> = p.split('.').map(|key| cut(key, MAX_ECHO_CHARS)).collect();
    cut(&keys.join("."), MAX_MESSAGE_CHARS)
}

/// A number as the file gave it: the shortest text that reads back as the same `f64`
/// (`2000.0`, `0.30000000000000004`, `1e308`, `NaN`, `inf`): what to search the file for.
pub(crate) fn value(v: f64) -> String {
    format!("{v:?}")
}

/// A bound of a range, or another field's value quoted in one: as [`value`] but
/// without a trailing `.0` (`0 < value <= 100`), in exponent form outside
/// `1e-5 <= |v| < 1e16`.
pub(crate) fn bound(v: f64) -> String {
    if v == 0.0 || (1e-5..1e16).contains(&v.abs()) {
        format!("{v}")
    } else if v.is_finite() {
        format!("{v:e}")
    } else {
        value(v)
    }
}

/// A computed number to 4 significant digits, trailing zeros dropped (`2.236`,
/// `0.1745`, `1234`, `-3.2e-7`, `1.235e4`).
pub(crate) fn approx(v: f64) -> String {
    if !v.is_finite() {
        return value(v);
    }
    if v == 0.0 {
        return "0".to_string();
    }
    let magnitude = v.abs().log10().floor() as i32;
    if (-4..4).contains(&magnitude) {
        let decimals = (3 - magnitude).max(0) as usize;
        trim_zeros(&format!("{v:.decimals$}")).to_string()
    } else {
        let text = format!("{v:.3e}");
        match text.split_once('e') {
            Some((mantissa, exponent)) => format!("{}e{exponent}", trim_zeros(mantissa)),
            None => text,
        }
    }
}

/// `1.2300` → `1.23`, `4.000` → `4`; text without a decimal point unchanged.
fn trim_zeros(text: &str) -> &str {
    if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.')
    } else {
        text
    }
}

/// The 1-based line and column (in characters) of byte `offset` of `text`; an offset
/// inside a character counts as that character, one past the end as the end.
pub(crate) fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..text.floor_char_boundary(offset)];
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let line = before.matches('\n').count() + 1;
    let column = before[line_start..].chars().count() + 1;
    (line, column)
}

/// The line of `text` holding byte `offset`, at most [`MAX_ECHO_CHARS`] characters of
/// it around the offset, and a caret under the offset's character:
///
/// ```text
///   | rope_length_m = = 1
///   |                 ^
/// ```
pub(crate) fn excerpt(text: &str, offset: usize) -> String {
    let offset = text.floor_char_boundary(offset);
    let start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let end = text[offset..].find('\n').map_or(text.len(), |i| offset + i);
    let line: Vec<char> = text[start..end]
        .trim_end_matches('\r')
        .chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect();
    let at = text[start..offset].chars().count();
    // A window of MAX_ECHO_CHARS characters, the offset a third of the way in.
    let first = at
        .saturating_sub(MAX_ECHO_CHARS / 3)
        .min(line.len().saturating_sub(MAX_ECHO_CHARS));
    let last = (first + MAX_ECHO_CHARS).min(line.len());
    let lead = if first > 0 { "…" } else { "" };
    let tail = if last < line.len() { "…" } else { "" };
    let shown: String = line[first..last].iter().collect();
    let caret = " ".repeat(at - first + lead.chars().count());
    format!("  | {lead}{shown}{tail}\n  | {caret}^")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_strings_are_quoted_whole() {
        assert_eq!(string("lqr"), "\"lqr\"");
        assert_eq!(string("a\"b\n"), "\"a\\\"b\\n\"");
    }

    #[test]
    fn long_strings_are_cut_with_their_length() {
        let long = "x".repeat(10 * 1024 * 1024);
        let shown = string(&long);
        assert_eq!(
            shown,
            format!("\"{}…\" (10485760 bytes)", "x".repeat(MAX_ECHO_CHARS))
        );
        // Escapes count as what they print: control characters cannot inflate it.
        let shown = string(&"\u{1}".repeat(1000));
        assert!(shown.chars().count() < 2 * MAX_ECHO_CHARS, "{shown}");
    }

    #[test]
    fn cut_keeps_whole_characters() {
        assert_eq!(cut("ééé", 2), "éé… (6 bytes)");
        assert_eq!(cut("ééé", 3), "ééé");
    }

    #[test]
    fn messages_are_cut_per_quoted_run() {
        let key = "k".repeat(5000);
        let m = message(&format!(
            "unknown field `{key}`, expected one of `a`, `b`\n"
        ));
        assert_eq!(
            m,
            format!(
                "unknown field `{}… (5000 bytes)`, expected one of `a`, `b`",
                "k".repeat(MAX_ECHO_CHARS)
            )
        );
        let quotes = "\"".repeat(100_000);
        assert!(message(&quotes).chars().count() < MAX_MESSAGE_CHARS + 30);
    }

    #[test]
    fn paths_are_cut_per_key() {
        assert_eq!(path("control.lqr.gain[2]"), "control.lqr.gain[2]");
        let key = "x".repeat(1 << 20);
        assert_eq!(
            path(&format!("control.{key}")),
            format!("control.{}… (1048576 bytes)", "x".repeat(MAX_ECHO_CHARS))
        );
        assert!(path(&".".repeat(1 << 20)).chars().count() < MAX_MESSAGE_CHARS + 30);
    }

    #[test]
    fn numbers_have_a_bounded_number_of_digits() {
        assert_eq!(value(1e308), "1e308");
        assert_eq!(value(2000.0), "2000.0");
        assert_eq!(value(f64::NAN), "NaN");
        assert_eq!(bound(1e308), "1e308");
        assert_eq!(bound(-1e-300), "-1e-300");
        assert_eq!(bound(1e-5), "0.00001");
        assert_eq!(bound(10000.0), "10000");
        assert_eq!(bound(f64::MAX).len(), "1.7976931348623157e308".len());
        assert_eq!(approx(2.2360679), "2.236");
        assert_eq!(approx(0.17453292), "0.1745");
        assert_eq!(approx(-4.0), "-4");
        assert_eq!(approx(123456.0), "1.235e5");
        assert_eq!(approx(-3.2e-7), "-3.2e-7");
        assert_eq!(approx(1e308), "1e308");
        assert_eq!(approx(0.0), "0");
    }

    #[test]
    fn places_are_lines_and_character_columns() {
        let text = "a = 1\nbé = 2\n";
        assert_eq!(line_column(text, 0), (1, 1));
        assert_eq!(line_column(text, 6), (2, 1));
        assert_eq!(line_column(text, 9), (2, 3)); // after "bé": é is two bytes
        assert_eq!(line_column(text, text.len()), (3, 1));
    }

    #[test]
    fn an_excerpt_shows_a_window_of_the_line_with_a_caret() {
        assert_eq!(
            excerpt("[plant]\nrope_length_m = = 1\n", 24),
            "  | rope_length_m = = 1\n  |                 ^"
        );
        let long = format!("key = \"{}\" x", "v".repeat(1_000_000));
        let e = excerpt(&long, long.len() - 1);
        let lines: Vec<&str> = e.lines().collect();
        assert!(lines[0].ends_with("v\" x"), "{e}");
        assert!(lines[0].chars().count() < MAX_ECHO_CHARS + 10, "{e}");
        assert_eq!(
            lines[0].chars().count(),
            lines[1].chars().count(),
            "the caret is under the last character: {e}"
        );
    }
}
