//! The execute stage's telemetry through the CLI: `telemetry.mcap` read back
//! with the `mcap` crate (channels, schemas, counts, simulation times, a
//! decoded frame tree, a fault's Log), and the live view (`run --live`)
//! read by a WebSocket client on loopback.

mod common;

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

use common::*;
use foxglove::Decode;
use foxglove::messages::{FrameTransforms, Log};
use serde_json::Value;

/// Every topic with its schema name, schema encoding and message encoding.
const CHANNELS: [(&str, &str, &str, &str); 9] = [
    ("/tf", "foxglove.FrameTransforms", "protobuf", "protobuf"),
    (
        "/scene/object",
        "foxglove.SceneUpdate",
        "protobuf",
        "protobuf",
    ),
    (
        "/scene/plan",
        "foxglove.SceneUpdate",
        "protobuf",
        "protobuf",
    ),
    ("/scene/ink", "foxglove.SceneUpdate", "protobuf", "protobuf"),
    ("/joints", "robodraw.Joints", "jsonschema", "json"),
    ("/force", "robodraw.Force", "jsonschema", "json"),
    ("/tracking", "robodraw.Tracking", "jsonschema", "json"),
    ("/contact", "robodraw.Contact", "jsonschema", "json"),
    ("/faults", "foxglove.Log", "protobuf", "protobuf"),
];

/// One message as read back.
struct Read {
    topic: String,
    log_time: u64,
    data: Vec<u8>,
}

/// Runs and exports the rabbit with `extra`; the export folder.
fn export(sb: &Sandbox, extra: &str) -> std::path::PathBuf {
    let job = sb.rabbit_job(extra);
    let out = sb.path().join("out");
    let o = sb.export(&job, "execute", &out, &[]);
    assert_code(&o, 0);
    out
}

/// The file's messages, after checking that every channel has its schema.
fn read_mcap(path: &Path) -> Vec<Read> {
    let bytes = std::fs::read(path).unwrap();
    let mut seen = BTreeMap::new();
    let mut out = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let c = &m.channel;
        let s = c.schema.as_ref().expect("every channel has a schema");
        seen.insert(
            c.topic.clone(),
            (
                s.name.clone(),
                s.encoding.clone(),
                c.message_encoding.clone(),
            ),
        );
        out.push(Read {
            topic: c.topic.clone(),
            log_time: m.log_time,
            data: m.data.into_owned(),
        });
    }
    for (topic, name, enc, msg) in CHANNELS {
        if let Some((n, e, me)) = seen.get(topic) {
            assert_eq!(
                (n.as_str(), e.as_str(), me.as_str()),
                (name, enc, msg),
                "{topic}"
            );
        }
    }
    out
}

fn count(msgs: &[Read], topic: &str) -> usize {
    msgs.iter().filter(|m| m.topic == topic).count()
}

/// `t_s` of every `joints.csv` row.
fn csv_times(out: &Path) -> Vec<f64> {
    let text = std::fs::read_to_string(out.join("joints.csv")).unwrap();
    text.lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect()
}

#[test]
fn the_rabbit_telemetry_has_every_channel_a_message_per_log_row_at_simulation_time() {
    let sb = Sandbox::new();
    let out = export(&sb, "");
    let path = out.join("telemetry.mcap");
    let msgs = read_mcap(&path);
    let times = csv_times(&out);
    assert!(times.len() > 2000, "{} log rows", times.len());
    for (topic, ..) in CHANNELS.iter().filter(|c| c.0 != "/faults") {
        assert!(count(&msgs, topic) > 0, "{topic} is empty");
    }
    for topic in ["/tf", "/joints", "/force", "/tracking", "/contact"] {
        assert_eq!(count(&msgs, topic), times.len(), "{topic}");
    }
    assert_eq!(count(&msgs, "/scene/object"), 1);
    assert_eq!(count(&msgs, "/scene/plan"), 1);
    assert_eq!(count(&msgs, "/faults"), 0);
    // Log time is simulation time: the joints' times are the CSV's (µs there).
    let joints: Vec<u64> = msgs
        .iter()
        .filter(|m| m.topic == "/joints")
        .map(|m| m.log_time)
        .collect();
    for (ns, t) in joints.iter().zip(&times) {
        assert!(
            (*ns as f64 * 1e-9 - t).abs() < 1e-6,
            "{ns} ns against {t} s"
        );
    }
    assert!(
        msgs.windows(2).all(|w| w[0].log_time <= w[1].log_time),
        "time order"
    );
    let last = msgs.last().unwrap().log_time as f64 * 1e-9;
    let metrics: Value =
        serde_json::from_slice(&std::fs::read(out.join("metrics.json")).unwrap()).unwrap();
    let duration = metrics["duration_s"].as_f64().unwrap();
    assert!(
        last <= duration + 1e-9 && last > duration - 0.05,
        "{last} s of {duration} s"
    );
    // The frame tree decodes: every link, the pen, the object both ways,
    // the measured object where the job put it (pose.fixed, 800 0 150 mm).
    let tf = msgs.iter().find(|m| m.topic == "/tf").unwrap();
    let tf = FrameTransforms::decode(tf.data.as_slice()).unwrap();
    let children: Vec<&str> = tf
        .transforms
        .iter()
        .map(|t| t.child_frame_id.as_str())
        .collect();
    for c in [
        "iiwa_link_1",
        "iiwa_link_7",
        "pen",
        "pen_true",
        "pen_desired",
        "pen_estimate",
        "object_true",
        "object_measured",
    ] {
        assert!(children.contains(&c), "{c} missing from {children:?}");
    }
    let object = tf
        .transforms
        .iter()
        .find(|t| t.child_frame_id == "object_measured")
        .unwrap();
    let p = object.translation.unwrap();
    assert!(
        (p.x - 0.8).abs() < 1e-9 && p.y.abs() < 1e-9 && (p.z - 0.15).abs() < 1e-9,
        "{p:?}"
    );
    // The plots are JSON with the documented fields; the force reaches the target.
    let peak = msgs
        .iter()
        .filter(|m| m.topic == "/force")
        .map(|m| {
            serde_json::from_slice::<Value>(&m.data).unwrap()["true_n"]
                .as_f64()
                .unwrap()
        })
        .fold(0.0, f64::max);
    assert!(peak > 3.0, "peak force {peak} N");
    let size = std::fs::metadata(&path).unwrap().len();
    eprintln!(
        "telemetry.mcap of the rabbit: {size} bytes, {} messages",
        msgs.len()
    );
    assert!(size < 50 << 20, "{size} bytes");
}

#[test]
fn a_run_with_faults_has_a_log_line_for_each_at_its_time() {
    let sb = Sandbox::new();
    let out = export(
        &sb,
        "[execute.sim.optical]\ndropout_rate_hz = 1.0\ndropout_s = 0.4\n",
    );
    let metrics: Value =
        serde_json::from_slice(&std::fs::read(out.join("metrics.json")).unwrap()).unwrap();
    let faults = metrics["faults"].as_array().unwrap();
    assert!(!faults.is_empty());
    let msgs = read_mcap(&out.join("telemetry.mcap"));
    let logs: Vec<&Read> = msgs.iter().filter(|m| m.topic == "/faults").collect();
    assert_eq!(logs.len(), faults.len());
    for (m, f) in logs.iter().zip(faults) {
        let log = Log::decode(m.data.as_slice()).unwrap();
        assert_eq!(log.message, f["message"].as_str().unwrap());
        assert_eq!(log.name, "execute/optical_lost");
        let t = f["t_s"].as_f64().unwrap();
        assert!(
            (m.log_time as f64 * 1e-9 - t).abs() < 1e-9,
            "{} against {t}",
            m.log_time
        );
    }
}

/// `robodraw run JOB --live --live-port 0 …`, stderr piped.
fn spawn_live(sb: &Sandbox, job: &Path, extra: &[&str]) -> Child {
    robodraw_cmd(&sb.cache())
        .args(["run", job.to_str().unwrap(), "--live", "--live-port", "0"])
        .args(extra)
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap()
}

/// Reads stderr up to the live view's URL; the rest of stderr, in a thread.
fn live_url(child: &mut Child) -> (String, std::thread::JoinHandle<String>) {
    let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
    let url = loop {
        let line = lines.next().expect("stderr ended before the URL").unwrap();
        if let Some(rest) = line.strip_prefix("live view: open ") {
            break rest.split_whitespace().next().unwrap().to_string();
        }
    };
    let rest =
        std::thread::spawn(move || lines.map_while(Result::ok).collect::<Vec<_>>().join("\n"));
    (url, rest)
}

type Socket = tungstenite::WebSocket<tungstenite::stream::MaybeTlsStream<std::net::TcpStream>>;

fn connect(url: &str) -> Socket {
    use tungstenite::client::IntoClientRequest;
    let mut req = url.into_client_request().unwrap();
    req.headers_mut()
        .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    let (socket, _) = tungstenite::connect(req).unwrap();
    socket
}

/// Subscribes to every advertised channel; then collects `(topic, time,
/// payload)` of the data messages until `enough` of `topic` arrived.
fn receive(socket: &mut Socket, topic: &str, enough: usize) -> Vec<(String, u64, Vec<u8>)> {
    use tungstenite::Message as Ws;
    let mut topics = BTreeMap::new();
    let mut subs = BTreeMap::new();
    let mut got = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(120);
    while got
        .iter()
        .filter(|(t, ..): &&(String, u64, Vec<u8>)| t == topic)
        .count()
        < enough
    {
        assert!(Instant::now() < deadline, "no {topic} messages in time");
        match socket.read().unwrap() {
            Ws::Text(text) => {
                let v: Value = serde_json::from_str(&text).unwrap();
                if v["op"] == "advertise" {
                    let mut subscriptions = Vec::new();
                    for c in v["channels"].as_array().unwrap() {
                        let id = c["id"].as_u64().unwrap();
                        topics.insert(id, c["topic"].as_str().unwrap().to_string());
                        let sub = subs.len() as u64 + 1;
                        subs.insert(sub, id);
                        subscriptions.push(serde_json::json!({"id": sub, "channelId": id}));
                    }
                    let msg =
                        serde_json::json!({"op": "subscribe", "subscriptions": subscriptions});
                    socket.send(Ws::Text(msg.to_string().into())).unwrap();
                }
            }
            Ws::Binary(b) if b.first() == Some(&1) => {
                let sub = u32::from_le_bytes(b[1..5].try_into().unwrap()) as u64;
                let time = u64::from_le_bytes(b[5..13].try_into().unwrap());
                let t = topics[&subs[&sub]].clone();
                got.push((t, time, b[13..].to_vec()));
            }
            _ => {}
        }
    }
    got
}

#[test]
fn the_live_view_serves_the_channels_on_loopback_and_replays_a_cached_run() {
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    let mut child = spawn_live(&sb, &job, &["--live-speed", "4"]);
    let (url, rest) = live_url(&mut child);
    assert!(url.starts_with("ws://127.0.0.1:"), "{url}");
    let mut socket = connect(&url);
    let got = receive(&mut socket, "/force", 20);
    let force: Vec<u64> = got
        .iter()
        .filter(|m| m.0 == "/force")
        .map(|m| m.1)
        .collect();
    assert!(force.windows(2).all(|w| w[0] < w[1]), "{force:?}");
    // Simulation time, 10 ms apart at the default 100 Hz log.
    assert!(
        force
            .windows(2)
            .all(|w| (w[1] - w[0]).abs_diff(10_000_000) < 1_000),
        "{force:?}"
    );
    let f: Value =
        serde_json::from_slice(&got.iter().find(|m| m.0 == "/force").unwrap().2).unwrap();
    assert!(f["desired_n"].is_number() && f["true_n"].is_number(), "{f}");
    assert!(got.iter().any(|m| m.0 == "/tf"));
    socket.close(None).unwrap();
    drop(socket);
    let status = child.wait().unwrap();
    let err = rest.join().unwrap();
    assert!(status.success(), "{err}");
    // Cached now: the recording is replayed, and said so.
    let out = robodraw_cmd(&sb.cache())
        .args([
            "run",
            job.to_str().unwrap(),
            "--live",
            "--live-port",
            "0",
            "--live-speed",
            "1000",
        ])
        .output()
        .unwrap();
    assert_code(&out, 0);
    assert!(
        stderr(&out).contains("execute is cached; replaying"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn the_live_view_refuses_an_address_that_is_not_loopback() {
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    for addr in ["0.0.0.0", "192.0.2.1"] {
        let out = sb.robodraw(&["run", job.to_str().unwrap(), "--live", "--live-addr", addr]);
        assert_code(&out, 2);
        assert!(
            stderr(&out).contains("not a loopback address"),
            "{}",
            stderr(&out)
        );
    }
    let out = sb.robodraw(&["run", job.to_str().unwrap(), "--live", "--live-speed", "0"]);
    assert_code(&out, 2);
}

#[test]
fn watching_live_does_not_change_the_artifact() {
    let plain = Sandbox::new();
    let watched = Sandbox::new();
    let a = export(&plain, "");
    let job = watched.rabbit_job("");
    let out = robodraw_cmd(&watched.cache())
        .args([
            "run",
            job.to_str().unwrap(),
            "--live",
            "--live-port",
            "0",
            "--live-speed",
            "1000",
        ])
        .output()
        .unwrap();
    assert_code(&out, 0);
    let b = export(&watched, "");
    let read = |d: &Path| std::fs::read(d.join("execute.json")).unwrap();
    assert!(read(&a) == read(&b), "execute.json differs with --live");
}
