//! `[gts400]`: the board and its wiring (docs/rig.md).

use super::checker::{At, Checker, at};
use super::range::open_closed;
use crate::raw::RawGts400;

/// `[gts400]`: the board and its wiring (docs/rig.md). Encoder resolutions and the
/// velocity filters are those of `[sensors]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Gts400Config {
    /// The vendor library, an explicit path (Debian's `libgts.so` is another library).
    pub library: std::path::PathBuf,
    /// `GT_Open(channel, param)`.
    pub channel: i16,
    /// See `channel`.
    pub param: i16,
    /// A board configuration file for `GT_LoadConfig` (`None`: not loaded).
    pub board_config: Option<std::path::PathBuf>,
    /// The trolley's axis, `1..=8`.
    pub axis: i16,
    /// The DAC driving the servo in force (torque) mode, `1..=8`.
    pub dac: i16,
    /// The encoder of the trolley position (the servo motor's), `1..=8`.
    pub position_encoder: i16,
    /// The encoder of the swing-angle sensor, `1..=8` (not public: docs/rig.md).
    pub angle_encoder: i16,
    /// `+1` or `-1`: the sign that makes positive x toward the far rail end.
    pub position_sign: f64,
    /// `+1` or `-1`: the sign that makes theta positive as the paper defines it.
    pub angle_sign: f64,
    /// Force per volt of DAC output, N/V.
    pub newton_per_volt: f64,
    /// The largest DAC output allowed, V, `(0, 10]`.
    pub max_volts: f64,
    /// Zero both encoders at start-up (the trolley at the rail's origin, the payload
    /// hanging still).
    pub zero_encoders_at_start: bool,
    /// The servo-enable output index for `GT_SetDoBit` (`None`: `GT_AxisOn`/`Off` only).
    pub servo_enable_output: Option<i16>,
    /// The general output of the brake (`None`: no brake).
    pub brake_output: Option<i16>,
}

/// An axis, DAC or encoder of the board, `1..=8`.
fn index(c: &mut Checker, v: &At<i64>) -> i16 {
    c.int(v, 1, 8) as i16
}

/// `+1` or `-1`.
fn sign(c: &mut Checker, v: &At<i64>) -> f64 {
    if v.value != 1 && v.value != -1 {
        c.other(&v.path, v.value.to_string(), "1 or -1");
    }
    if v.value < 0 { -1.0 } else { 1.0 }
}

/// A general output, `1..=64`, or `0` for none.
fn optional_index(c: &mut Checker, v: &At<i64>) -> Option<i16> {
    (c.int(v, 0, 64) > 0).then_some(v.value as i16)
}

/// The checked `[gts400]`.
pub(super) fn check(c: &mut Checker, g: At<&RawGts400>) -> Gts400Config {
    let board_config = &g.value.board_config;
    let angle_encoder = at!(g.angle_encoder);
    let position_encoder = at!(g.position_encoder);
    let gts400 = Gts400Config {
        library: std::path::PathBuf::from(&g.value.library),
        channel: c.int(&at!(g.channel), 0, 16) as i16,
        param: c.int(&at!(g.param), 0, 16) as i16,
        board_config: (!board_config.is_empty()).then(|| std::path::PathBuf::from(board_config)),
        axis: index(c, &at!(g.axis)),
        dac: index(c, &at!(g.dac)),
        position_encoder: index(c, &position_encoder),
        angle_encoder: index(c, &angle_encoder),
        position_sign: sign(c, &at!(g.position_sign)),
        angle_sign: sign(c, &at!(g.angle_sign)),
        newton_per_volt: c.f(&at!(g.newton_per_volt), open_closed(0.0, 1.0e4)),
        max_volts: c.f(&at!(g.max_volts), open_closed(0.0, 10.0)),
        zero_encoders_at_start: g.value.zero_encoders_at_start,
        servo_enable_output: optional_index(c, &at!(g.servo_enable_output)),
        brake_output: optional_index(c, &at!(g.brake_output)),
    };
    if gts400.position_encoder == gts400.angle_encoder {
        c.other(
            &angle_encoder.path,
            gts400.angle_encoder.to_string(),
            &format!("an encoder other than {}", position_encoder.path),
        );
    }
    gts400
}
