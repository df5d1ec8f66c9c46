//! `cranectl gts probe`: the first thing to run on a new rig (docs/rig.md). Opens the
//! board, prints its status, every encoder's count and velocity and the inputs, live,
//! without ever enabling the servo; the configured position and angle encoders also in
//! SI units, as crane-gts400 reads them.

use crate::Failure;
use crate::cli::ProbeArgs;
use crane_gts400::{Gts, di, status};
use std::time::{Duration, Instant};

/// Encoders shown (a GTS-400 has up to 8 axes).
const ENCODERS: usize = 8;

fn board(e: crane_gts400::GtsError) -> Failure {
    Failure::Runtime(e.to_string())
}

/// The names of the bits set in an axis status word.
pub fn status_names(word: i64) -> String {
    let names: Vec<&str> = [
        (status::DRIVE_ALARM, "drive alarm"),
        (status::FOLLOWING_ERROR, "following error"),
        (status::LIMIT_POSITIVE, "limit +"),
        (status::LIMIT_NEGATIVE, "limit -"),
        (status::ESTOP, "e-stop input"),
        (status::ENABLED, "servo on"),
    ]
    .into_iter()
    .filter(|(bit, _)| word & bit != 0)
    .map(|(_, n)| n)
    .collect();
    if names.is_empty() {
        "-".into()
    } else {
        names.join(", ")
    }
}

pub fn probe(args: &ProbeArgs) -> Result<(), Failure> {
    let config = crate::load(args.config.as_deref(), &args.settings)?;
    let g = &config.gts400;
    let gts = Gts::load(&g.library).map_err(board)?;
    gts.open(g.channel, g.param).map_err(board)?;
    let result = probe_open(&gts, args, &config);
    // Whatever happened, the board is left as found: servo off, DAC untouched, closed.
    let closed = gts.close().map_err(board);
    result.and(closed)
}

/// The device nodes this process holds open (after `GT_Open`: the board's), for the
/// unit's `DeviceAllow=`.
fn opened_devices() -> Vec<String> {
    let Ok(fds) = std::fs::read_dir("/proc/self/fd") else {
        return Vec::new();
    };
    let mut devices: Vec<String> = fds
        .filter_map(|fd| std::fs::read_link(fd.ok()?.path()).ok())
        .filter(|target| target.starts_with("/dev/") && !target.starts_with("/dev/pts"))
        .map(|target| target.display().to_string())
        .filter(|target| {
            !matches!(
                target.as_str(),
                "/dev/null" | "/dev/tty" | "/dev/cpu_dma_latency"
            )
        })
        .collect();
    devices.sort();
    devices.dedup();
    devices
}

/// The configured position and angle encoders' readings in SI units, as crane-gts400
/// turns them into `x` and `theta`: the sign of `[gts400]` times the count over the
/// resolution of `[sensors]`; `pos` and `vel` (counts per ms) are encoders 1..=8.
pub fn si_lines(
    g: &crane_config::Gts400Config,
    s: &crane_sensing::SensorSpec,
    pos: &[f64; ENCODERS],
    vel: &[f64; ENCODERS],
) -> String {
    let reading = |encoder: i16| {
        let i = usize::try_from(encoder - 1).unwrap_or(0).min(ENCODERS - 1);
        (pos[i], vel[i])
    };
    let (x_counts, v_counts) = reading(g.position_encoder);
    let x_m = g.position_sign * x_counts / s.position_counts_per_m;
    let v_m_per_s = g.position_sign * v_counts * 1e3 / s.position_counts_per_m;
    let (th_counts, om_counts) = reading(g.angle_encoder);
    let theta_rad = g.angle_sign * th_counts / s.angle_counts_per_rad;
    let omega_rad_per_s = g.angle_sign * om_counts * 1e3 / s.angle_counts_per_rad;
    format!(
        "  x     enc{} {x_counts:>9.0} counts = {x_m:+.5} m, v {v_m_per_s:+.4} m/s\n  \
         theta enc{} {th_counts:>9.0} counts = {theta_rad:+.4} rad ({:+.3} deg), omega \
         {omega_rad_per_s:+.4} rad/s ({:+.2} deg/s)\n",
        g.position_encoder,
        g.angle_encoder,
        theta_rad.to_degrees(),
        omega_rad_per_s.to_degrees()
    )
}

fn probe_open(gts: &Gts, args: &ProbeArgs, config: &crane_config::Config) -> Result<(), Failure> {
    let g = &config.gts400;
    let s = &config.sensors;
    println!(
        "GTS-400 at {} (GT_Open({}, {})); servo stays off. Axis {}: position encoder {}, \
         angle encoder {} (configured). Move the trolley and the payload by hand and watch \
         which counts change.",
        gts.path().display(),
        g.channel,
        g.param,
        g.axis,
        g.position_encoder,
        g.angle_encoder
    );
    println!(
        "In SI units: x = position_sign ({:+}) x count / {} counts/m, theta = angle_sign \
         ({:+}) x count / {} counts/rad ([gts400] and [sensors], as crane-gts400 reads them; \
         counts from the board's zero: crane-gts400 zeroes them at start-up if \
         zero_encoders_at_start).",
        g.position_sign, s.position_counts_per_m, g.angle_sign, s.angle_counts_per_rad
    );
    match opened_devices() {
        devices if devices.is_empty() => println!(
            "the vendor library holds no device under /dev open (nothing for DeviceAllow=)"
        ),
        devices => println!(
            "the vendor library holds open: {} (crane-gts400.service needs DeviceAllow= for it, docs/operations.md)",
            devices.join(", ")
        ),
    }
    let interval = Duration::from_millis(args.interval_ms);
    let shutdown = crane_tick::Shutdown::install().map_err(Failure::runtime)?;
    let mut shown = 0u64;
    while args.count.is_none_or(|n| shown < n) && !shutdown.requested() {
        let started = Instant::now();
        let mut pos = [0.0; ENCODERS];
        let mut vel = [0.0; ENCODERS];
        let clock = gts.enc_pos(1, &mut pos).map_err(board)?;
        gts.enc_vel(1, &mut vel).map_err(board)?;
        let mut word = [0i64];
        gts.sts(g.axis, &mut word).map_err(board)?;
        let mut inputs = Vec::new();
        for (kind, name) in [
            (di::LIMIT_POSITIVE, "limit+"),
            (di::LIMIT_NEGATIVE, "limit-"),
            (di::ALARM, "alarm"),
            (di::GENERAL, "inputs"),
        ] {
            inputs.push(format!("{name} {:#06b}", gts.di(kind).map_err(board)?));
        }
        let encoders: Vec<String> = pos
            .iter()
            .zip(vel.iter())
            .enumerate()
            .map(|(i, (p, v))| format!("enc{} {:>9.0} ({:+.2}/ms)", i + 1, p, v))
            .collect();
        println!("clock {clock} ms");
        println!("  {}", encoders[..4].join("  "));
        println!("  {}", encoders[4..].join("  "));
        print!("{}", si_lines(g, s, &pos, &vel));
        println!(
            "  axis {} status {:#06x}: {}; {}",
            g.axis,
            word[0],
            status_names(word[0]),
            inputs.join(", ")
        );
        shown += 1;
        if let Some(rest) = interval.checked_sub(started.elapsed()) {
            std::thread::sleep(rest);
        }
    }
    Ok(())
}
