//! Logger throughput: records encoded into the batch buffer and written to a file on
//! disk, as `crane-logger` does (docs/run-file.md, "Throughput").
//!
//! `cargo bench --bench runfile`. One iteration is one second of the rig's records (1000
//! each of sensor, command and supervisor, as at 1 kHz), so the throughput criterion
//! prints is in records per second; the rig needs 4 channels x 1 kHz = 4000.

use crane_ipc::{CommandSample, SensorSample, SupervisorSample};
use crane_node::record::{bytes, channel, header};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::io::Write;

fn bench(c: &mut Criterion) {
    let config = crane_config::Config::default_sim();
    let dir = std::env::temp_dir().join(format!("crane-bench-runfile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("bench.cranerun");
    let mut file = std::fs::File::create(&path).expect("file");
    file.write_all(&crane_runfile::encode_preamble(&header(
        &config, "bench", 0, 0,
    )))
    .expect("preamble");
    let mut batch = Vec::with_capacity(4 << 20);
    let mut group = c.benchmark_group("logger");
    group.throughput(Throughput::Elements(3000));
    group.bench_function("encode_and_write_one_second_of_records", |b| {
        let mut seq = 0u64;
        b.iter(|| {
            for _ in 0..1000 {
                let s = SensorSample {
                    seq,
                    ..SensorSample::default()
                };
                let cmd = CommandSample {
                    seq,
                    ..CommandSample::default()
                };
                let v = SupervisorSample {
                    seq,
                    ..SupervisorSample::default()
                };
                crane_runfile::encode_frame(&mut batch, channel::SENSOR, bytes(&s));
                crane_runfile::encode_frame(&mut batch, channel::COMMAND, bytes(&cmd));
                crane_runfile::encode_frame(&mut batch, channel::SUPERVISOR, bytes(&v));
                seq += 1;
            }
            file.write_all(&batch).expect("write");
            batch.clear();
        })
    });
    group.finish();
    file.sync_all().expect("sync");
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, bench);
criterion_main!(benches);
