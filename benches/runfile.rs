//! Logger throughput: records encoded into the batch buffer, compressed (as one zstd
//! block per batch, the default) or not, and written to a file on disk, as
//! `crane-logger` does (docs/run-file.md, "Throughput" and "Size on disk").
//!
//! `cargo bench --bench runfile`. One iteration is one second of the rig's records (1000
//! each of sensor, command and supervisor, as at 1 kHz) in 100 batches of 10 ticks, as
//! the logger drains them every 10 ms, so the throughput criterion prints is in records
//! per second; the rig needs 4 channels x 1 kHz = 4000. The samples change as a move's do
//! (smooth position and swing, jittered stamps) rather than being zeros, so that zstd
//! has work to do; the ratio it prints is theirs, not a real run's (for that, the
//! `block_ratio` example of crane-runfile on a run file).

use crane_config::Config;
use crane_ipc::{CommandSample, SensorSample, SupervisorSample};
use crane_node::record::{bytes, channel, header};
use crane_runfile::{BlockEncoder, Compression};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::io::Write;

/// Ticks per batch: 10 ms at 1 kHz.
const BATCH_TICKS: usize = 10;

/// One second of samples that change as a move's do.
fn second_of_samples() -> Vec<(SensorSample, CommandSample, SupervisorSample)> {
    (0..1000u64)
        .map(|seq| {
            let t = seq as f64 * 1e-3;
            let x = 0.4 * (1.0 - (-t).exp());
            let s = SensorSample {
                seq,
                stamp_ns: 1_000_000_000 + seq * 1_000_000 + (seq * 7919) % 5000,
                x_m: x,
                v_m_per_s: 0.4 * (-t).exp(),
                theta_rad: 0.02 * (7.0 * t).sin(),
                omega_rad_per_s: 0.14 * (7.0 * t).cos(),
                position_counts: (x * 1e5) as i64,
                applied_force_n: 3.0 * (-t).exp(),
                applied_command_seq: seq.saturating_sub(1),
                ..SensorSample::default()
            };
            let cmd = CommandSample {
                seq,
                force_n: 3.0 * (-t).exp() - 0.5 * (7.0 * t).sin(),
                ..CommandSample::default()
            };
            let v = SupervisorSample {
                seq,
                ..SupervisorSample::default()
            };
            (s, cmd, v)
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let config = Config::default_sim();
    let dir = std::env::temp_dir().join(format!("crane-bench-runfile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let samples = second_of_samples();
    let mut group = c.benchmark_group("logger");
    group.throughput(Throughput::Elements(3000));
    for compression in [Compression::None, Compression::Zstd] {
        let mut config = config.clone();
        config.logger.compression = compression;
        let path = dir.join(format!("bench-{compression:?}.cranerun"));
        let mut file = std::fs::File::create(&path).expect("file");
        file.write_all(&crane_runfile::encode_preamble(&header(
            &config, "bench", 0, 0,
        )))
        .expect("preamble");
        let mut blocks = (compression == Compression::Zstd)
            .then(|| BlockEncoder::new(config.logger.compression_level, 4 << 20).expect("zstd"));
        let mut batch = Vec::with_capacity(4 << 20);
        let (mut raw, mut written) = (0u64, 0u64);
        let name = match compression {
            Compression::None => "encode_and_write_one_second_of_records",
            Compression::Zstd => "encode_compress_and_write_one_second_of_records",
        };
        group.bench_function(name, |b| {
            b.iter(|| {
                for ticks in samples.chunks(BATCH_TICKS) {
                    for (s, _, _) in ticks {
                        crane_runfile::encode_frame(&mut batch, channel::SENSOR, bytes(s));
                    }
                    for (_, cmd, _) in ticks {
                        crane_runfile::encode_frame(&mut batch, channel::COMMAND, bytes(cmd));
                    }
                    for (_, _, v) in ticks {
                        crane_runfile::encode_frame(&mut batch, channel::SUPERVISOR, bytes(v));
                    }
                    let out = match &mut blocks {
                        Some(blocks) => blocks.encode(&batch).expect("compress"),
                        None => &batch[..],
                    };
                    file.write_all(out).expect("write");
                    raw += batch.len() as u64;
                    written += out.len() as u64;
                    batch.clear();
                }
            })
        });
        file.sync_all().expect("sync");
        println!(
            "{name}: {:.2}x smaller on disk ({written} bytes for {raw} bytes of frames)",
            raw as f64 / written.max(1) as f64
        );
    }
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, bench);
criterion_main!(benches);
