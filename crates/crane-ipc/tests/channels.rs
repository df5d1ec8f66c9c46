//! The channels over real iceoryx2, in one process (the system tests in the root
//! package cover separate processes).

use crane_ipc::{IpcError, Rig, SensorSample, SetpointSample};
use std::time::Duration;

fn prefix(test: &str) -> String {
    format!("test-ipc-{}-{test}", std::process::id())
}

#[test]
fn a_sample_arrives_whole_and_in_order() {
    let (rig, _) = Rig::open(&prefix("order"), "test").unwrap();
    let sensor = rig.sensor().unwrap();
    let publisher = sensor.publisher(&rig).unwrap();
    let subscriber = sensor.subscriber(16).unwrap();
    for seq in 0..10 {
        let s = SensorSample {
            seq,
            x_m: seq as f64 * 0.5,
            truth: [1.0, 2.0, 3.0, seq as f64],
            ..SensorSample::default()
        };
        publisher.send(s).unwrap();
    }
    let mut got = Vec::new();
    let n = subscriber.drain(|s| got.push(s)).unwrap();
    assert_eq!(n, 10);
    for (i, s) in got.iter().enumerate() {
        assert_eq!(s.seq, i as u64);
        assert_eq!(s.x_m, i as f64 * 0.5);
        assert_eq!(s.truth, [1.0, 2.0, 3.0, i as f64]);
    }
}

#[test]
fn a_full_subscriber_loses_its_oldest_samples_and_never_blocks_the_publisher() {
    let (rig, _) = Rig::open(&prefix("overflow"), "test").unwrap();
    let sensor = rig.sensor().unwrap();
    let publisher = sensor.publisher(&rig).unwrap();
    let slow = sensor.subscriber(2).unwrap();
    for seq in 0..100 {
        let s = SensorSample {
            seq,
            ..SensorSample::default()
        };
        publisher.send(s).unwrap();
    }
    let mut got = Vec::new();
    slow.drain(|s| got.push(s.seq)).unwrap();
    assert_eq!(got, vec![98, 99], "the newest two survive");
}

#[test]
fn a_second_publisher_on_a_single_publisher_channel_is_refused_by_name() {
    let p = prefix("second");
    let (rig, _) = Rig::open(&p, "first").unwrap();
    let sensor = rig.sensor().unwrap();
    let _first = sensor.publisher(&rig).unwrap();
    let (rig2, _) = Rig::open(&p, "second").unwrap();
    let sensor2 = rig2.sensor().unwrap();
    let err = match sensor2.publisher(&rig2) {
        Ok(_) => panic!("a second sensor publisher was allowed"),
        Err(e) => e,
    };
    assert!(matches!(err, IpcError::AlreadyPublished { .. }), "{err:?}");
    let msg = err.to_string();
    assert!(msg.contains(&format!("{p}/sensor")), "{msg}");
    assert!(
        msg.contains(&format!("first@{p} (pid {})", std::process::id())),
        "{msg}"
    );
}

#[test]
fn an_event_wakes_a_listener_and_a_timeout_returns_false() {
    let (rig, _) = Rig::open(&prefix("event"), "test").unwrap();
    let ready = rig.sensor_ready().unwrap();
    let notifier = ready.notifier().unwrap();
    let listener = ready.listener().unwrap();
    assert!(!listener.wait(Duration::from_millis(5)).unwrap());
    notifier.notify().unwrap();
    assert!(listener.wait(Duration::from_secs(5)).unwrap());
}

#[test]
fn a_late_setpoint_subscriber_gets_the_last_target() {
    let (rig, _) = Rig::open(&prefix("history"), "test").unwrap();
    let setpoint = rig.setpoint().unwrap();
    let publisher = setpoint.publisher(&rig).unwrap();
    for (seq, target_m) in [(0, 0.1), (1, 0.4)] {
        publisher
            .send(SetpointSample {
                seq,
                ..SetpointSample::new(target_m, 0)
            })
            .unwrap();
    }
    let late = setpoint.subscriber(4).unwrap();
    // History is delivered when the publisher next updates its connections.
    publisher
        .send(SetpointSample {
            seq: 2,
            ..SetpointSample::new(0.4, 0)
        })
        .unwrap();
    let mut got = Vec::new();
    late.drain(|s| got.push(s.seq)).unwrap();
    assert_eq!(
        got,
        vec![1, 2],
        "the last target before it connected, then the new one"
    );
}

#[test]
fn processes_on_a_prefix_are_listed_by_name() {
    let p = prefix("list");
    let (rig, _) = Rig::open(&p, "crane-sim").unwrap();
    let alive = rig.alive_processes();
    assert_eq!(
        alive,
        vec![("crane-sim".to_string(), std::process::id() as i32)]
    );
}

/// Observers fill their share of a channel's subscriber slots and the next one is
/// refused with a message naming the limit; the slots kept for the safety chain are
/// still there (a restarted supervisor joins), and a slot an observer gives up is free
/// again.
#[test]
fn observers_never_take_the_safety_chains_slots() {
    use crane_ipc::channels::{MAX_SUBSCRIBERS, SAFETY_SLOTS};
    let (rig, _) = Rig::open(&prefix("slots"), "test").unwrap();
    let sensor = rig.sensor().unwrap();
    let controller = sensor.subscriber(2).unwrap();
    let mut observers: Vec<_> = (1..MAX_SUBSCRIBERS - SAFETY_SLOTS)
        .map(|_| sensor.observer(16).unwrap())
        .collect();
    assert_eq!(sensor.subscribers(), MAX_SUBSCRIBERS - SAFETY_SLOTS);
    let Err(refused) = sensor.observer(16) else {
        panic!("an observer beyond the share was let in");
    };
    let text = refused.to_string();
    assert!(matches!(refused, IpcError::ObserverLimit { .. }), "{text}");
    assert!(
        text.contains("observers may take 10 of its 16 slots"),
        "{text}"
    );
    // The safety chain: supervisor, I/O process, `cranectl run` and a restarted
    // supervisor all still join.
    let chain: Vec<_> = (0..SAFETY_SLOTS)
        .map(|_| sensor.subscriber(2).unwrap())
        .collect();
    assert_eq!(sensor.subscribers(), MAX_SUBSCRIBERS);
    drop(chain);
    observers.pop();
    assert!(sensor.observer(16).is_ok());
    drop(controller);
}

/// The same for publishers on `status` (every process publishes its own) and `request`
/// (an operator's e-stop and reset): observers fill their share, the next is refused,
/// and the safety chain's publishers still join.
#[test]
fn observers_never_take_the_safety_chains_publisher_slots() {
    use crane_ipc::channels::{MAX_SUBSCRIBERS, SAFETY_SLOTS};
    let (rig, _) = Rig::open(&prefix("pub-slots"), "test").unwrap();
    let status = rig.status().unwrap();
    let request = rig.request().unwrap();
    let observers: Vec<_> = (0..MAX_SUBSCRIBERS - SAFETY_SLOTS)
        .map(|_| status.observer_publisher(&rig).unwrap())
        .collect();
    let Err(refused) = status.observer_publisher(&rig) else {
        panic!("an observer's publisher beyond the share was let in");
    };
    let text = refused.to_string();
    assert!(
        text.contains("publishers: observers may take 10 of its 16 slots"),
        "{text}"
    );
    let chain: Vec<_> = (0..SAFETY_SLOTS)
        .map(|_| status.publisher(&rig).unwrap())
        .collect();
    assert_eq!(status.publishers(), MAX_SUBSCRIBERS);
    let monitors: Vec<_> = (0..MAX_SUBSCRIBERS - SAFETY_SLOTS)
        .map(|_| request.observer_publisher(&rig).unwrap())
        .collect();
    assert!(request.observer_publisher(&rig).is_err());
    let estop = request.publisher(&rig).unwrap();
    drop((observers, chain, monitors, estop));
}

/// A name iceoryx2 refuses (longer than a node name may be) keeps iceoryx2's own error
/// as the source, by type, and its words in the message.
#[test]
fn a_refused_name_keeps_iceoryx2s_error_as_its_source() {
    use iceoryx2::prelude::SemanticStringError;
    let prefix = "x".repeat(1000);
    let Err(err) = Rig::open(&prefix, "test") else {
        panic!("a 1000-character node name was accepted");
    };
    assert!(matches!(err, IpcError::Name { .. }), "{err:?}");
    let source = std::error::Error::source(&err).expect("iceoryx2's error as the source");
    assert_eq!(
        source.downcast_ref::<SemanticStringError>(),
        Some(&SemanticStringError::ExceedsMaximumLength)
    );
    assert!(err.to_string().contains("ExceedsMaximumLength"), "{err}");
}

/// A port beyond a channel's slots is refused naming the port and the service, with
/// iceoryx2's creation error as the source.
#[test]
fn a_refused_port_keeps_iceoryx2s_error_as_its_source() {
    use crane_ipc::channels::MAX_SUBSCRIBERS;
    use iceoryx2::port::subscriber::SubscriberCreateError;
    let p = prefix("port-source");
    let (rig, _) = Rig::open(&p, "test").unwrap();
    let sensor = rig.sensor().unwrap();
    let _all: Vec<_> = (0..MAX_SUBSCRIBERS)
        .map(|_| sensor.subscriber(2).unwrap())
        .collect();
    let Err(err) = sensor.subscriber(2) else {
        panic!("a subscriber beyond the channel's slots was let in");
    };
    let text = err.to_string();
    assert!(
        text.contains(&format!("cannot create a subscriber on \"{p}/sensor\"")),
        "{text}"
    );
    let source = std::error::Error::source(&err).expect("iceoryx2's error as the source");
    assert_eq!(
        source.downcast_ref::<SubscriberCreateError>(),
        Some(&SubscriberCreateError::ExceedsMaxSupportedSubscribers)
    );
}
