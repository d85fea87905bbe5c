//! The live view (`robodraw run JOB --live`): the execute stage's telemetry
//! served over the Foxglove WebSocket protocol on the loopback interface
//! while the simulation runs, paced to real time × `--live-speed`.
//!
//! Design:
//! - [`LiveView`] is the execute stage's [`Observer`]: it builds the same
//!   messages as `telemetry.mcap` ([`Telemetry`]) from each log row and
//!   publishes them on its own [`foxglove::Context`], whose only sink is the
//!   WebSocket server. Pacing happens here (the observer sleeps until the
//!   row's wall time), so the stage and the runtime stay free of I/O and
//!   the artifact does not depend on whether anyone watches.
//! - When `execute` is cached, [`LiveView::replay`] sends the recorded run
//!   the same way.
//! - The server advertises the `time` capability and broadcasts the
//!   simulation time, so Foxglove's clock is the drawing's.
//! - The scene that does not move (object, plan) is sent again every
//!   second of wall time, so a client that connects late still sees it.

use std::net::IpAddr;
use std::sync::Arc;
use std::time::{Duration, Instant};

use foxglove::WebSocketServerHandle;
use foxglove::websocket::Capability;
use nalgebra::Vector3;
use robodraw_execute::telemetry::{Message, Telemetry};
use robodraw_execute::{FaultRecord, LogRow, Observer, RunStart};

use crate::telemetry::{Publisher, TelemetryError};

/// `--live`, `--live-addr`, `--live-port`, `--live-speed`.
#[derive(Clone, Copy, Debug)]
pub struct LiveOptions {
    /// The address to listen on; loopback only.
    pub addr: IpAddr,
    /// The port (0: any free one).
    pub port: u16,
    /// Simulated seconds per wall second.
    pub speed: f64,
}

/// Why the live view could not start.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// Not a loopback address.
    #[error(
        "--live-addr {0} is not a loopback address; the live view serves 127.0.0.1 (or ::1) only"
    )]
    NotLoopback(IpAddr),
    /// A speed that is not a positive number.
    #[error("--live-speed must be a positive number, got {0}")]
    BadSpeed(f64),
    /// The server did not start.
    #[error("the live view's WebSocket server on {addr}:{port} did not start: {message}")]
    Server {
        /// Address.
        addr: IpAddr,
        /// Port.
        port: u16,
        /// The SDK's error.
        message: String,
    },
    /// A channel could not be made.
    #[error(transparent)]
    Channel(#[from] TelemetryError),
}

impl LiveOptions {
    /// Refuses a non-loopback address and a bad speed.
    pub fn validate(&self) -> Result<(), LiveError> {
        if !self.addr.is_loopback() {
            return Err(LiveError::NotLoopback(self.addr));
        }
        if !(self.speed.is_finite() && self.speed > 0.0) {
            return Err(LiveError::BadSpeed(self.speed));
        }
        Ok(())
    }
}

/// Holds simulated time to wall time × speed, and remembers how far it fell
/// behind (a simulation, or a publisher, slower than the pace asked for).
struct Pace {
    speed: f64,
    origin: Option<(Instant, f64)>,
    worst_lag: Duration,
}

impl Pace {
    fn new(speed: f64) -> Self {
        Self {
            speed,
            origin: None,
            worst_lag: Duration::ZERO,
        }
    }

    /// Sleeps until simulated time `t_s` is due.
    fn wait(&mut self, t_s: f64) {
        let (wall0, t0) = *self.origin.get_or_insert((Instant::now(), t_s));
        let due = wall0 + Duration::from_secs_f64(((t_s - t0) / self.speed).max(0.0));
        let now = Instant::now();
        if due > now {
            std::thread::sleep(due - now);
        } else {
            self.worst_lag = self.worst_lag.max(now - due);
        }
    }
}

/// The WebSocket server and the channels, watching a run.
pub struct LiveView {
    /// The channels and the server hang off it; it must outlive them.
    _ctx: Arc<foxglove::Context>,
    server: WebSocketServerHandle,
    publisher: Publisher,
    telemetry: Option<Telemetry>,
    scene: Vec<Message>,
    scene_sent: Instant,
    pace: Pace,
}

/// How often the still scene is sent again, for clients that join late.
const SCENE_EVERY: Duration = Duration::from_secs(1);

impl LiveView {
    /// Starts the server (the channels are advertised at once).
    pub fn start(opts: &LiveOptions) -> Result<Self, LiveError> {
        opts.validate()?;
        let ctx = foxglove::Context::new();
        let publisher = Publisher::new(&ctx)?;
        let server = ctx
            .websocket_server()
            .name("robodraw")
            .bind(opts.addr.to_string(), opts.port)
            .capabilities([Capability::Time])
            .start_blocking()
            .map_err(|e| LiveError::Server {
                addr: opts.addr,
                port: opts.port,
                message: e.to_string(),
            })?;
        Ok(Self {
            _ctx: ctx,
            server,
            publisher,
            telemetry: None,
            scene: Vec::new(),
            scene_sent: Instant::now(),
            pace: Pace::new(opts.speed),
        })
    }

    /// The URL to open in Foxglove.
    pub fn url(&self, addr: IpAddr) -> String {
        match addr {
            IpAddr::V6(a) => format!("ws://[{a}]:{}", self.server.port()),
            IpAddr::V4(a) => format!("ws://{a}:{}", self.server.port()),
        }
    }

    /// The most a message was sent after its due time: how far the run
    /// fell behind the pace (a few ms is scheduling; more means the
    /// simulation or the publishing is slower than `--live-speed`).
    pub fn worst_lag(&self) -> Duration {
        self.pace.worst_lag
    }

    /// Clients connected now.
    pub fn clients(&self) -> usize {
        self.server.client_count()
    }

    /// Sends a recorded run (`execute` was cached), paced like a live one.
    pub fn replay(&mut self, messages: &[Message]) {
        for m in messages {
            self.send(m);
        }
    }

    fn send(&mut self, m: &Message) {
        let t_s = m.log_time_ns as f64 * 1e-9;
        self.pace.wait(t_s);
        if self.scene_sent.elapsed() >= SCENE_EVERY {
            for s in &self.scene {
                self.publisher.publish(s);
            }
            self.scene_sent = Instant::now();
        }
        self.server.broadcast_time(m.log_time_ns);
        self.publisher.publish(m);
    }

    /// Stops the server, waiting for it to close its connections.
    pub fn stop(self) {
        self.server.stop().wait_blocking();
    }
}

impl Observer for LiveView {
    fn started(&mut self, start: &RunStart<'_>) {
        let (telemetry, scene) = Telemetry::start(start);
        self.telemetry = Some(telemetry);
        for m in &scene {
            self.publisher.publish(m);
        }
        self.scene = scene;
        self.scene_sent = Instant::now();
    }

    fn logged(&mut self, row: &LogRow, ink: &[Vec<Vector3<f64>>]) {
        let Some(t) = self.telemetry.as_mut() else {
            return;
        };
        for m in t.row(row, ink) {
            self.send(&m);
        }
    }

    fn fault(&mut self, fault: &FaultRecord) {
        self.send(&Telemetry::fault(fault));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pace_sleeps_until_due_and_remembers_how_late_it_was() {
        let mut pace = Pace::new(2.0);
        let start = Instant::now();
        pace.wait(1.0); // the origin: due at once
        pace.wait(1.1); // 0.1 s simulated at 2×: 50 ms of wall time
        assert!(start.elapsed() >= Duration::from_millis(50));
        assert!(pace.worst_lag < Duration::from_millis(50));
        std::thread::sleep(Duration::from_millis(80));
        pace.wait(1.1); // due 80 ms ago
        assert!(
            pace.worst_lag >= Duration::from_millis(80),
            "{:?}",
            pace.worst_lag
        );
    }
}
