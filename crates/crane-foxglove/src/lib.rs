//! The rig's channels as Foxglove topics: one set of topics, schemas and messages for
//! the live view (`crane-bridge`, the Foxglove WebSocket protocol) and for the MCAP
//! export of a run file (`cranectl export RUN --mcap FILE`), so a layout made on the
//! live rig opens yesterday's runs too.
//!
//! - **Topics**: one per channel, named `/<channel>` (`/sensor`, `/command`,
//!   `/supervisor`, `/setpoint`, `/request`, `/status`, `/action`; [`TOPICS`]).
//! - **Messages** are JSON objects whose fields are the columns of the CSV export
//!   (`crane_runs::export`, docs/run-file.md "Export files"): the same names, units and
//!   code names (`state: "armed"`, `reason: "e-stop"`); a missing value or a NaN is
//!   `null`. Each message's log time is the sample's own stamp on the wall clock.
//! - **Schemas**: a JSON schema per topic, made from the same row as the messages
//!   ([`schema_of`]), so a field cannot be in one and not the other.
//!
//! Nothing here touches the rig's channels or a file: [`Topics`] takes samples and logs
//! them into a Foxglove [`Context`], whose sinks (a WebSocket server, an MCAP writer)
//! do the rest. [`mcap`] writes a run file's records through it.

pub mod bridge;
pub mod mcap;

use crane_ipc::channels;
use crane_ipc::{
    ActionSample, CommandSample, RequestSample, SensorSample, SetpointSample, StatusSample,
    SupervisorSample,
};
use crane_runs::cell::Kind;
use crane_runs::export::{self, Row};
use foxglove::{Context, PartialMetadata, RawChannel, Schema};
use serde_json::{Map, Value, json};
use std::sync::Arc;

/// The channels the topics carry, in the order [`Topics`] creates them.
pub const TOPICS: [&str; 7] = [
    channels::SENSOR.name,
    channels::COMMAND.name,
    channels::SUPERVISOR.name,
    channels::SETPOINT.name,
    channels::REQUEST.name,
    channels::STATUS.name,
    channels::ACTION.name,
];

/// The topic of a channel: `/<channel>`.
pub fn topic(channel: &str) -> String {
    format!("/{channel}")
}

/// A Foxglove SDK failure (a channel refused, a file not written), with its source.
#[derive(Debug, thiserror::Error)]
pub enum FoxgloveError {
    /// The SDK refused a channel, a sink or a write.
    #[error("{what}: {source}")]
    Sdk {
        /// What was being done.
        what: String,
        /// The SDK's error.
        #[source]
        source: foxglove::FoxgloveError,
    },
    /// A message or the metadata could not be encoded as JSON.
    #[error("{what}: {source}")]
    Json {
        /// What was being encoded.
        what: String,
        /// The encoder's error.
        #[source]
        source: serde_json::Error,
    },
}

/// The wall-clock time of a monotonic stamp: two readings of both clocks taken at one
/// instant (the run file's header, or the bridge's start).
#[derive(Debug, Clone, Copy)]
pub struct Clock {
    /// The monotonic clock at that instant, ns.
    pub monotonic_ns: u64,
    /// The wall clock at that instant, ns since the Unix epoch.
    pub unix_ns: u64,
}

impl Clock {
    /// Nanoseconds since the Unix epoch at the monotonic `stamp_ns` (the epoch itself
    /// for a stamp that would fall before it).
    pub fn unix_ns(&self, stamp_ns: u64) -> u64 {
        let unix = i128::from(self.unix_ns) + i128::from(stamp_ns) - i128::from(self.monotonic_ns);
        u64::try_from(unix.max(0)).unwrap_or(u64::MAX)
    }
}

/// The JSON schema of the messages whose rows look like `row`: an object with one
/// property per column, typed by its cell, `null` allowed where a value can be missing.
pub fn schema_of(title: &str, row: &Row) -> Value {
    let mut properties = Map::new();
    for (name, cell) in row {
        let ty = match cell.kind() {
            Kind::Number => json!(["number", "null"]),
            Kind::Integer => json!(["integer", "null"]),
            Kind::Bool => json!(["boolean", "null"]),
            Kind::Text => json!("string"),
        };
        properties.insert((*name).to_string(), json!({ "type": ty }));
    }
    json!({
        "$schema": "http://json-schema.org/draft-07/schema#",
        "title": title,
        "type": "object",
        "properties": properties,
        "required": row.iter().map(|(n, _)| *n).collect::<Vec<_>>(),
    })
}

/// A row as a JSON object (the message of a topic).
pub fn message_of(row: &Row) -> Value {
    Value::Object(
        row.iter()
            .map(|(name, cell)| ((*name).to_string(), cell.to_json()))
            .collect(),
    )
}

/// The topics of one rig in one Foxglove [`Context`]: each sample logged to its topic,
/// as a message of its columns, at its stamp's wall-clock time.
pub struct Topics {
    cx: export::Context,
    clock: Clock,
    sensor: Arc<RawChannel>,
    command: Arc<RawChannel>,
    supervisor: Arc<RawChannel>,
    setpoint: Arc<RawChannel>,
    request: Arc<RawChannel>,
    status: Arc<RawChannel>,
    action: Arc<RawChannel>,
}

impl Topics {
    /// The topics in `ctx`, their rows made with `cx` (the run's, or a live one's:
    /// its controller names the diagnostic columns), their log times from `clock`.
    pub fn new(
        ctx: &Arc<Context>,
        cx: export::Context,
        clock: Clock,
    ) -> Result<Self, FoxgloveError> {
        let channel = |name: &'static str, row: Row| -> Result<Arc<RawChannel>, FoxgloveError> {
            let title = format!("crane-rt {name} sample");
            let schema = serde_json::to_vec(&schema_of(&title, &row)).map_err(|source| {
                FoxgloveError::Json {
                    what: format!("the schema of topic {}", topic(name)),
                    source,
                }
            })?;
            ctx.channel_builder(topic(name))
                .message_encoding("json")
                .schema(Schema::new(title, "jsonschema", schema))
                .build_raw()
                .map_err(|source| FoxgloveError::Sdk {
                    what: format!("creating topic {}", topic(name)),
                    source,
                })
        };
        Ok(Topics {
            sensor: channel(
                channels::SENSOR.name,
                export::sensor_row(&cx, &SensorSample::default()),
            )?,
            command: channel(
                channels::COMMAND.name,
                export::command_row(&cx, &CommandSample::default()),
            )?,
            supervisor: channel(
                channels::SUPERVISOR.name,
                export::verdict_row(&cx, &SupervisorSample::default()),
            )?,
            setpoint: channel(
                channels::SETPOINT.name,
                export::setpoint_row(&cx, &SetpointSample::default()),
            )?,
            request: channel(
                channels::REQUEST.name,
                export::request_row(&cx, &RequestSample::default()),
            )?,
            status: channel(
                channels::STATUS.name,
                export::status_row(&cx, &StatusSample::default()),
            )?,
            action: channel(
                channels::ACTION.name,
                export::action_row(&cx, &ActionSample::default()),
            )?,
            cx,
            clock,
        })
    }

    /// Log `row` to `channel` at the monotonic `stamp_ns`; nothing is encoded when no
    /// sink wants the topic (no client subscribed to it).
    fn log(
        &self,
        channel: &RawChannel,
        stamp_ns: u64,
        row: impl FnOnce(&export::Context) -> Row,
    ) -> bool {
        if !channel.has_sinks() {
            return false;
        }
        // A row's cells are numbers, names and nulls: encoding one cannot fail.
        let Ok(bytes) = serde_json::to_vec(&message_of(&row(&self.cx))) else {
            return false;
        };
        channel.log_with_meta(
            &bytes,
            PartialMetadata {
                log_time: Some(self.clock.unix_ns(stamp_ns)),
            },
        );
        true
    }

    /// Log a sensor sample on `/sensor`; whether a sink took it.
    pub fn sensor(&self, s: &SensorSample) -> bool {
        self.log(&self.sensor, s.stamp_ns, |cx| export::sensor_row(cx, s))
    }

    /// Log a command on `/command` (at the stamp of the sensor sample it answers, so
    /// that a plot lines it up with its tick).
    pub fn command(&self, c: &CommandSample) -> bool {
        self.log(&self.command, c.sensor_stamp_ns, |cx| {
            export::command_row(cx, c)
        })
    }

    /// Log a verdict on `/supervisor`.
    pub fn verdict(&self, v: &SupervisorSample) -> bool {
        self.log(&self.supervisor, v.stamp_ns, |cx| {
            export::verdict_row(cx, v)
        })
    }

    /// Log a set-point on `/setpoint`.
    pub fn setpoint(&self, s: &SetpointSample) -> bool {
        self.log(&self.setpoint, s.stamp_ns, |cx| export::setpoint_row(cx, s))
    }

    /// Log an operator request on `/request`.
    pub fn request(&self, q: &RequestSample) -> bool {
        self.log(&self.request, q.stamp_ns, |cx| export::request_row(cx, q))
    }

    /// Log a process's status on `/status`.
    pub fn status(&self, s: &StatusSample) -> bool {
        self.log(&self.status, s.stamp_ns, |cx| export::status_row(cx, s))
    }

    /// Log an action (the answer to a set-point or a request) on `/action`.
    pub fn action(&self, a: &ActionSample) -> bool {
        self.log(&self.action, a.stamp_ns, |cx| export::action_row(cx, a))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crane_config::ControllerKind;

    #[test]
    fn schema_and_message_have_the_same_fields() {
        let cx = export::Context::live(1_000, ControllerKind::PlannedTracking);
        let s = SensorSample {
            seq: 5,
            stamp_ns: 2_000_001_000,
            x_m: 0.25,
            theta_rad: f64::NAN,
            ..SensorSample::default()
        };
        let row = export::sensor_row(&cx, &s);
        let schema = schema_of("sensor", &row);
        let message = message_of(&row);
        let props = schema["properties"].as_object().expect("properties");
        let fields = message.as_object().expect("an object");
        assert_eq!(props.len(), fields.len());
        for (name, value) in fields {
            let ty = &props[name]["type"];
            let ok = match value {
                Value::Null => ty.as_array().is_some_and(|t| t.contains(&json!("null"))),
                Value::Number(n) if n.is_u64() || n.is_i64() => {
                    ty.to_string().contains("integer") || ty.to_string().contains("number")
                }
                Value::Number(_) => ty.to_string().contains("number"),
                Value::String(_) => ty == "string",
                Value::Bool(_) => ty.to_string().contains("boolean"),
                _ => false,
            };
            assert!(ok, "{name}: {value} against {ty}");
        }
        assert_eq!(fields["x_measured_m"], json!(0.25));
        assert_eq!(fields["theta_measured_rad"], Value::Null, "NaN is null");
        assert_eq!(fields["t_s"], json!(2.0));
        assert_eq!(fields["seq"], json!(5));
    }

    #[test]
    fn the_clock_maps_monotonic_stamps_to_unix_time() {
        let clock = Clock {
            monotonic_ns: 1_000,
            unix_ns: 1_700_000_000_000_000_000,
        };
        assert_eq!(clock.unix_ns(1_500), 1_700_000_000_000_000_500);
        assert_eq!(clock.unix_ns(0), 1_699_999_999_999_999_000);
        let early = Clock {
            monotonic_ns: 1_000,
            unix_ns: 10,
        };
        assert_eq!(early.unix_ns(0), 0);
    }
}

#[cfg(test)]
mod layout {
    //! The saved Foxglove layout of docs/watching.md names only fields the topics have.
    use super::*;
    use crane_config::ControllerKind;

    const LAYOUT: &str = include_str!("../../../docs/foxglove-layout.json");

    /// Every string value of `v` that looks like a message path (`/topic.field`) or a
    /// topic (`/topic`).
    fn paths(v: &Value, out: &mut Vec<String>) {
        match v {
            Value::String(s) if s.starts_with('/') => out.push(s.clone()),
            Value::Array(a) => a.iter().for_each(|x| paths(x, out)),
            Value::Object(o) => o.values().for_each(|x| paths(x, out)),
            _ => {}
        }
    }

    #[test]
    fn the_saved_layout_names_real_topics_and_fields() {
        let layout: Value = serde_json::from_str(LAYOUT).expect("the layout is JSON");
        let cx = export::Context::live(0, ControllerKind::PlannedTracking);
        let rows: Vec<(&str, Row)> = vec![
            ("sensor", export::sensor_row(&cx, &SensorSample::default())),
            (
                "command",
                export::command_row(&cx, &CommandSample::default()),
            ),
            (
                "supervisor",
                export::verdict_row(&cx, &SupervisorSample::default()),
            ),
            ("action", export::action_row(&cx, &ActionSample::default())),
        ];
        let mut found = Vec::new();
        paths(&layout["configById"], &mut found);
        assert!(found.len() >= 8, "{found:?}");
        for path in found {
            let (topic_name, field) = match path[1..].split_once('.') {
                Some((t, f)) => (t, Some(f)),
                None => (&path[1..], None),
            };
            assert!(TOPICS.contains(&topic_name), "{path}: no such topic");
            if let Some(field) = field {
                let row = &rows.iter().find(|(t, _)| *t == topic_name).expect(&path).1;
                assert!(
                    row.iter().any(|(n, _)| *n == field),
                    "{path}: no such field"
                );
            }
        }
    }
}
