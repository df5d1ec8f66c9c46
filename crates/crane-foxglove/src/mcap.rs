//! `cranectl export RUN --mcap FILE`: a run file as an MCAP file with the live view's
//! topics and schemas, for Foxglove and PlotJuggler.
//!
//! Every record of every channel becomes one message on its topic, in the order of
//! the samples' stamps; zstd-compressed chunks with indexes. The run's description
//! (`run.json` of the CSV export: run id, host, revision, controller, start, end,
//! per-channel records and losses) is an MCAP metadata record named `crane-rt.run`,
//! and its effective configuration is attached as `config.toml`.

use crate::{Clock, FoxgloveError, TOPICS, Topics, topic};
use crane_runs::Run;
use crane_runs::export;
use foxglove::{Context, McapAttachment};
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::Path;

/// The name of the metadata record that describes the run.
pub const RUN_METADATA: &str = "crane-rt.run";

/// What an MCAP export wrote: messages per topic, in [`TOPICS`] order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Written {
    /// `(topic, messages)` for every topic, also those with none.
    pub messages: Vec<(String, usize)>,
}

impl Written {
    /// All messages written.
    pub fn total(&self) -> usize {
        self.messages.iter().map(|(_, n)| n).sum()
    }
}

/// One record to log: its stamp, and which sample of which channel.
#[derive(Clone, Copy)]
enum Item {
    Sensor(usize),
    Command(usize),
    Verdict(usize),
    Setpoint(usize),
    Request(usize),
    Status(usize),
    Action(usize),
}

/// Write the run `r` to `path` as MCAP.
pub fn write(r: &Run, path: &Path) -> Result<Written, FoxgloveError> {
    let sdk = |what: String| move |source| FoxgloveError::Sdk { what, source };
    let ctx = Context::new();
    let writer = ctx
        .mcap_writer()
        .create_new_buffered_file(path)
        .map_err(sdk(format!("creating {}", path.display())))?;
    let h = &r.file.header;
    let topics = Topics::new(
        &ctx,
        export::Context::of(r),
        Clock {
            monotonic_ns: h.start_monotonic_ns,
            unix_ns: h.start_unix_ns,
        },
    )?;

    let mut items: Vec<(u64, Item)> = Vec::new();
    items.extend(
        r.sensors
            .iter()
            .enumerate()
            .map(|(i, s)| (s.stamp_ns, Item::Sensor(i))),
    );
    items.extend(
        r.commands
            .iter()
            .enumerate()
            .map(|(i, c)| (c.sensor_stamp_ns, Item::Command(i))),
    );
    items.extend(
        r.verdicts
            .iter()
            .enumerate()
            .map(|(i, v)| (v.stamp_ns, Item::Verdict(i))),
    );
    items.extend(
        r.setpoints
            .iter()
            .enumerate()
            .map(|(i, s)| (s.stamp_ns, Item::Setpoint(i))),
    );
    items.extend(
        r.requests
            .iter()
            .enumerate()
            .map(|(i, q)| (q.stamp_ns, Item::Request(i))),
    );
    items.extend(
        r.statuses
            .iter()
            .enumerate()
            .map(|(i, s)| (s.stamp_ns, Item::Status(i))),
    );
    items.extend(
        r.actions
            .iter()
            .enumerate()
            .map(|(i, a)| (a.stamp_ns, Item::Action(i))),
    );
    // Stable: samples of one stamp keep their channel's order.
    items.sort_by_key(|(stamp, _)| *stamp);

    let mut counts = [0usize; TOPICS.len()];
    for (_, item) in items {
        let (slot, logged) = match item {
            Item::Sensor(i) => (0, topics.sensor(&r.sensors[i])),
            Item::Command(i) => (1, topics.command(&r.commands[i])),
            Item::Verdict(i) => (2, topics.verdict(&r.verdicts[i])),
            Item::Setpoint(i) => (3, topics.setpoint(&r.setpoints[i])),
            Item::Request(i) => (4, topics.request(&r.requests[i])),
            Item::Status(i) => (5, topics.status(&r.statuses[i])),
            Item::Action(i) => (6, topics.action(&r.actions[i])),
        };
        counts[slot] += usize::from(logged);
    }

    let files = vec![path.display().to_string()];
    let meta =
        serde_json::to_value(export::metadata(r, files)).map_err(|source| FoxgloveError::Json {
            what: "the run's metadata".into(),
            source,
        })?;
    let mut record = BTreeMap::new();
    if let Some(fields) = meta.as_object() {
        for (key, value) in fields {
            let text = match value {
                serde_json::Value::String(s) => s.clone(),
                serde_json::Value::Null => String::new(),
                other => other.to_string(),
            };
            record.insert(key.clone(), text);
        }
    }
    writer
        .write_metadata(RUN_METADATA, record)
        .map_err(sdk(format!("writing the metadata to {}", path.display())))?;
    writer
        .attach(&McapAttachment {
            log_time: h.start_unix_ns,
            create_time: h.start_unix_ns,
            name: "config.toml".into(),
            media_type: "application/toml".into(),
            data: Cow::Borrowed(h.config_toml.as_bytes()),
        })
        .map_err(sdk(format!("attaching config.toml to {}", path.display())))?;
    writer
        .close()
        .map_err(sdk(format!("finishing {}", path.display())))?;
    Ok(Written {
        messages: TOPICS
            .iter()
            .zip(counts)
            .map(|(name, n)| (topic(name), n))
            .collect(),
    })
}
