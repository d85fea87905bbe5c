//! Publishing the execute stage's telemetry
//! ([`robodraw_execute::telemetry`]) through the Foxglove SDK: one channel
//! per [`Topic`] on an explicit [`foxglove::Context`] (never the global
//! one, so tests and parallel runs do not share channels), to an MCAP file
//! in memory (`telemetry.mcap`) or to the live view's WebSocket server.

use std::collections::BTreeMap;
use std::io::Cursor;
use std::sync::Arc;

use foxglove::messages::{FrameTransforms, Log, SceneUpdate};
use foxglove::{Channel, Context, McapWriteOptions, PartialMetadata, RawChannel, Schema};
use robodraw_execute::telemetry::{Body, Encoding, Message, Topic};

/// A channel of either kind.
enum Sink {
    Transforms(Channel<FrameTransforms>),
    Scene(Channel<SceneUpdate>),
    Log(Channel<Log>),
    Json(Arc<RawChannel>),
}

/// Every telemetry channel on one context.
pub struct Publisher {
    channels: BTreeMap<Topic, Sink>,
}

/// A channel could not be made (the SDK refused a schema).
#[derive(Debug, thiserror::Error)]
#[error("telemetry channel {topic}: {message}")]
pub struct TelemetryError {
    topic: String,
    message: String,
}

impl Publisher {
    /// Advertises every topic on `ctx`.
    pub fn new(ctx: &Arc<Context>) -> Result<Self, TelemetryError> {
        let mut channels = BTreeMap::new();
        for topic in Topic::ALL {
            let b = ctx.channel_builder(topic.name());
            let sink = match (topic, topic.encoding()) {
                (Topic::Tf, _) => Sink::Transforms(b.build()),
                (Topic::Faults, _) => Sink::Log(b.build()),
                (_, Encoding::WellKnown) => Sink::Scene(b.build()),
                (_, Encoding::Json { name, schema }) => Sink::Json(
                    b.message_encoding("json")
                        .schema(Schema::new(name, "jsonschema", schema))
                        .build_raw()
                        .map_err(|e| TelemetryError {
                            topic: topic.name().into(),
                            message: e.to_string(),
                        })?,
                ),
            };
            channels.insert(topic, sink);
        }
        Ok(Self { channels })
    }

    /// Logs one message at its simulation time.
    pub fn publish(&self, m: &Message) {
        let meta = PartialMetadata {
            log_time: Some(m.log_time_ns),
        };
        match (&self.channels[&m.topic], &m.body) {
            (Sink::Transforms(c), Body::Transforms(b)) => c.log_with_meta(b, meta),
            (Sink::Scene(c), Body::Scene(b)) => c.log_with_meta(b, meta),
            (Sink::Log(c), Body::Log(b)) => c.log_with_meta(b, meta),
            (Sink::Json(c), Body::Json(b)) => c.log_with_meta(b, meta),
            _ => unreachable!("telemetry builds each topic's body kind"),
        }
    }
}

/// `telemetry.mcap`: every message into an MCAP file in memory
/// (uncompressed: the SDK's compressors build C code; see the README).
pub fn mcap_bytes(messages: &[Message]) -> Result<Vec<u8>, TelemetryError> {
    let err = |message: String| TelemetryError {
        topic: "(mcap)".into(),
        message,
    };
    let ctx = Context::new();
    let options = McapWriteOptions::new().compression(None);
    let writer = ctx
        .mcap_writer_with_options(options)
        .create(Cursor::new(Vec::new()))
        .map_err(|e| err(e.to_string()))?;
    let publisher = Publisher::new(&ctx)?;
    for m in messages {
        publisher.publish(m);
    }
    let cursor = writer.close().map_err(|e| err(e.to_string()))?;
    Ok(cursor.into_inner())
}
