//! Benchmarks of the per-tick channel operations of the I/O process, over real
//! iceoryx2 in one process (no wake-ups of other processes: those are what
//! `cranectl bench` measures).
//!
//! `cargo bench --bench ipc`. Each runs with two subscribers / one listener attached,
//! as on the rig (controller, supervisor).

use crane_ipc::{Rig, SensorSample};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let prefix = format!("bench-ipc-{}", std::process::id());
    let (rig, _) = Rig::open(&prefix, "bench").expect("rig");
    let sensor = rig.sensor().expect("sensor");
    let publisher = sensor.publisher(&rig).expect("publisher");
    let sub_a = sensor.subscriber(2).expect("subscriber");
    let sub_b = sensor.subscriber(2).expect("subscriber");
    let ready = rig.sensor_ready().expect("event");
    let notifier = ready.notifier().expect("notifier");
    let listener = ready.listener().expect("listener");
    let sample = SensorSample::default();

    c.bench_function("sensor_send_two_subscribers", |b| {
        b.iter(|| publisher.send(black_box(sample)))
    });
    c.bench_function("sensor_drain_one", |b| {
        b.iter(|| {
            publisher.send(sample).unwrap();
            sub_a.drain(|s| {
                black_box(s);
            })
        })
    });
    c.bench_function("notify_one_listener", |b| b.iter(|| notifier.notify()));
    c.bench_function("clear_listener", |b| b.iter(|| listener.clear()));
    c.bench_function("monotonic_ns", |b| b.iter(crane_tick::monotonic_ns));
    drop(sub_b);
    loan_path(c, &prefix);
}

/// What the one allocation of iceoryx2's loan path costs (docs/realtime.md, "What
/// iceoryx2 allocates"): every `loan_uninit` (and so `send_copy` and `Pub::send`) puts
/// the loan's shared state on the heap (`ChunkMutSharedState::new`), and returning the
/// loan frees it. A loan returned unsent is the loan path alone; the allocation alone is
/// a heap box of the same size (an `Rc` of the 32-byte inner state: 48 bytes).
fn loan_path(c: &mut Criterion, prefix: &str) {
    use iceoryx2::prelude::*;
    let node = NodeBuilder::new().create::<ipc::Service>().expect("node");
    let name = ServiceName::new(&format!("{prefix}/loan")).expect("name");
    let service = node
        .service_builder(&name)
        .publish_subscribe::<SensorSample>()
        .enable_safe_overflow(true)
        .open_or_create()
        .expect("service");
    let publisher = service.publisher_builder().create().expect("publisher");
    let _subscriber = service.subscriber_builder().create().expect("subscriber");
    c.bench_function("loan_uninit_returned_unsent", |b| {
        b.iter(|| drop(black_box(publisher.loan_uninit().expect("loan"))))
    });
    c.bench_function("heap_box_48_bytes", |b| {
        b.iter(|| drop(black_box(Box::new([0u64; 6]))))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
