//! Helpers for the `robodraw pad` tests: start the server on a free port,
//! speak HTTP/1.1 to it (and to chromedriver: WebDriver is JSON over HTTP)
//! with nothing but `std::net`, so the tests add no dependency.
#![allow(dead_code)]

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use serde_json::Value;

/// The binary the pad tests run: this build's, or the one named by
/// `ROBODRAW_PAD_E2E_BIN` (to measure the page's latency on a release
/// build: `ROBODRAW_PAD_E2E_BIN=target/release/robodraw cargo test --test
/// pad_e2e -- --nocapture`).
pub fn robodraw_bin() -> std::path::PathBuf {
    std::env::var_os("ROBODRAW_PAD_E2E_BIN")
        .map(Into::into)
        .unwrap_or_else(|| env!("CARGO_BIN_EXE_robodraw").into())
}

/// A running `robodraw pad`; killed on drop.
pub struct Pad {
    pub child: Child,
    /// `127.0.0.1:PORT`.
    pub addr: String,
}

impl Pad {
    /// Starts `robodraw pad job --port 0` and reads the URL it prints.
    pub fn start(job: &Path, cache: &Path) -> Pad {
        let mut child = Command::new(robodraw_bin())
            .arg("--cache")
            .arg(cache)
            .args(["pad", "--port", "0"])
            .arg(job)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("robodraw runs");
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        let url = line
            .split_whitespace()
            .find(|w| w.starts_with("http://"))
            .unwrap_or_else(|| panic!("no URL in the pad's first line: {line:?}"));
        let addr = url
            .trim_start_matches("http://")
            .trim_end_matches('/')
            .to_string();
        Pad { child, addr }
    }

    pub fn url(&self) -> String {
        format!("http://{}/", self.addr)
    }

    /// A request to the pad: status and body.
    pub fn request(&self, method: &str, path: &str, body: Option<&[u8]>) -> (u16, Vec<u8>) {
        request(&self.addr, method, path, &[], body)
    }

    pub fn json(&self, method: &str, path: &str, body: &Value) -> (u16, Value) {
        let (status, bytes) = self.request(method, path, Some(body.to_string().as_bytes()));
        (
            status,
            serde_json::from_slice(&bytes).unwrap_or(Value::Null),
        )
    }
}

impl Drop for Pad {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// One HTTP/1.1 request (`Connection: close`), JSON body when given.
pub fn request(
    addr: &str,
    method: &str,
    path: &str,
    headers: &[(&str, &str)],
    body: Option<&[u8]>,
) -> (u16, Vec<u8>) {
    let mut s = TcpStream::connect(addr).unwrap_or_else(|e| panic!("connect {addr}: {e}"));
    s.set_read_timeout(Some(Duration::from_secs(300))).unwrap();
    let mut head = format!("{method} {path} HTTP/1.1\r\nConnection: close\r\n");
    if !headers.iter().any(|(k, _)| k.eq_ignore_ascii_case("host")) {
        head.push_str(&format!("Host: {addr}\r\n"));
    }
    for (k, v) in headers {
        head.push_str(&format!("{k}: {v}\r\n"));
    }
    if let Some(b) = body {
        head.push_str(&format!(
            "Content-Type: application/json\r\nContent-Length: {}\r\n",
            b.len()
        ));
    }
    head.push_str("\r\n");
    s.write_all(head.as_bytes()).unwrap();
    if let Some(b) = body {
        // The server may answer (413) and close before it has read it all.
        let _ = s.write_all(b);
    }
    read_response(&mut s)
}

/// Reads one response: by `Content-Length`, or chunks, or to the end
/// (chromedriver keeps the connection open whatever the request says, so
/// reading to the end would wait for its timeout).
fn read_response(s: &mut TcpStream) -> (u16, Vec<u8>) {
    let mut raw = Vec::new();
    let mut buf = [0u8; 65536];
    loop {
        if let Some(end) = raw.windows(4).position(|w| w == b"\r\n\r\n") {
            let head = String::from_utf8_lossy(&raw[..end]).to_ascii_lowercase();
            let length = head
                .lines()
                .find_map(|l| l.strip_prefix("content-length:"))
                .map(|v| v.trim().parse::<usize>().unwrap());
            let done = match length {
                Some(n) => raw.len() >= end + 4 + n,
                None if head.contains("transfer-encoding: chunked") => {
                    raw[end..].windows(5).any(|w| w == b"0\r\n\r\n")
                }
                None => false,
            };
            if done {
                return parse_response(&raw);
            }
        }
        match s.read(&mut buf) {
            Ok(0) | Err(_) => return parse_response(&raw),
            Ok(n) => raw.extend_from_slice(&buf[..n]),
        }
    }
}

fn parse_response(raw: &[u8]) -> (u16, Vec<u8>) {
    let end = raw
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .unwrap_or_else(|| panic!("no HTTP head in {:?}", String::from_utf8_lossy(raw)));
    let head = String::from_utf8_lossy(&raw[..end]).to_string();
    let status: u16 = head.split_whitespace().nth(1).unwrap().parse().unwrap();
    let body = &raw[end + 4..];
    let chunked = head.lines().any(|l| {
        l.to_ascii_lowercase()
            .starts_with("transfer-encoding: chunked")
    });
    (
        status,
        if chunked {
            dechunk(body)
        } else {
            body.to_vec()
        },
    )
}

fn dechunk(mut b: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    loop {
        let Some(eol) = b.windows(2).position(|w| w == b"\r\n") else {
            return out;
        };
        let size_text = String::from_utf8_lossy(&b[..eol]);
        let size = usize::from_str_radix(size_text.split(';').next().unwrap().trim(), 16).unwrap();
        if size == 0 {
            return out;
        }
        out.extend_from_slice(&b[eol + 2..eol + 2 + size]);
        b = &b[eol + 2 + size + 2..];
    }
}

/// A free port on loopback (bound and released; good enough for a test).
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// Decodes standard base64 (WebDriver screenshots).
pub fn base64(text: &str) -> Vec<u8> {
    let value = |c: u8| match c {
        b'A'..=b'Z' => Some(c - b'A'),
        b'a'..=b'z' => Some(c - b'a' + 26),
        b'0'..=b'9' => Some(c - b'0' + 52),
        b'+' => Some(62),
        b'/' => Some(63),
        _ => None,
    };
    let digits: Vec<u8> = text.bytes().filter_map(value).collect();
    let mut out = Vec::with_capacity(digits.len() * 3 / 4);
    for c in digits.chunks(4) {
        let n = c.iter().fold(0u32, |n, &d| (n << 6) | d as u32) << (6 * (4 - c.len()));
        let bytes = n.to_be_bytes();
        out.extend_from_slice(&bytes[1..c.len()]);
    }
    out
}

/// The W3C element reference key.
pub const ELEMENT: &str = "element-6066-11e4-a52e-4f735466cecf";

/// A chromedriver process and one headless Chromium session on it; both
/// ended on drop.
pub struct Browser {
    driver: Child,
    addr: String,
    session: String,
}

impl Browser {
    /// `chromium` and `chromedriver` on PATH, or `None`.
    pub fn available() -> Option<(std::path::PathBuf, std::path::PathBuf)> {
        let find = |name: &str| {
            std::env::var_os("PATH").and_then(|p| {
                std::env::split_paths(&p)
                    .map(|d| d.join(name))
                    .find(|f| f.is_file())
            })
        };
        Some((find("chromium")?, find("chromedriver")?))
    }

    /// Starts chromedriver on a free port and a headless Chromium with
    /// software WebGL (SwiftShader: CI machines have no GPU).
    ///
    /// One start at a time (the tests of a binary run in parallel), and up
    /// to three tries: a chromedriver that lost its port to another process
    /// between [`free_port`] and its bind, or that closed the connection
    /// while launching Chromium on a loaded machine (seen once in CI: an
    /// empty answer to `POST /session`), is killed and started again. The
    /// last try's failure is the test's.
    pub fn start(chromium: &Path, chromedriver: &Path) -> Browser {
        static STARTING: std::sync::Mutex<()> = std::sync::Mutex::new(());
        let _one = STARTING.lock().unwrap_or_else(|p| p.into_inner());
        for _ in 0..2 {
            let attempt = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                Self::start_once(chromium, chromedriver)
            }));
            if let Ok(b) = attempt {
                return b;
            }
            eprintln!("chromedriver did not start a session; starting it again");
        }
        Self::start_once(chromium, chromedriver)
    }

    /// One try of [`Browser::start`]; panics if it fails (dropping the
    /// half-made browser kills its chromedriver).
    fn start_once(chromium: &Path, chromedriver: &Path) -> Browser {
        let port = free_port();
        let driver = Command::new(chromedriver)
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("chromedriver starts");
        let addr = format!("127.0.0.1:{port}");
        let start = std::time::Instant::now();
        while TcpStream::connect(&addr).is_err() {
            assert!(
                start.elapsed() < Duration::from_secs(30),
                "chromedriver did not listen"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
        let caps = serde_json::json!({ "capabilities": { "alwaysMatch": {
            "browserName": "chrome",
            "goog:chromeOptions": {
                "binary": chromium,
                "args": ["--headless=new", "--no-sandbox", "--disable-dev-shm-usage",
                         "--window-size=1400,1000", "--use-angle=swiftshader",
                         "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist"]
            }
        }}});
        let mut b = Browser {
            driver,
            addr,
            session: String::new(),
        };
        let v = b.call("POST", "/session", &caps);
        b.session = v["sessionId"]
            .as_str()
            .unwrap_or_else(|| panic!("no session: {v}"))
            .to_string();
        b
    }

    /// A WebDriver command; the `value` of its answer. Panics on an error.
    pub fn call(&self, method: &str, path: &str, body: &Value) -> Value {
        let body = if method == "POST" {
            Some(body.to_string())
        } else {
            None
        };
        let (status, out) = request(
            &self.addr,
            method,
            path,
            &[],
            body.as_deref().map(str::as_bytes),
        );
        let v: Value = serde_json::from_slice(&out).unwrap_or(Value::Null);
        assert_eq!(status, 200, "WebDriver {method} {path}: {v}");
        v["value"].clone()
    }

    /// A command within the session.
    pub fn cmd(&self, method: &str, path: &str, body: &Value) -> Value {
        self.call(method, &format!("/session/{}{path}", self.session), body)
    }

    pub fn goto(&self, url: &str) {
        self.cmd("POST", "/url", &serde_json::json!({ "url": url }));
    }

    /// The element for a CSS selector, as a WebDriver reference.
    pub fn find(&self, css: &str) -> Value {
        let v = self.cmd(
            "POST",
            "/element",
            &serde_json::json!({ "using": "css selector", "value": css }),
        );
        serde_json::json!({ ELEMENT: v[ELEMENT] })
    }

    pub fn id(element: &Value) -> &str {
        element[ELEMENT].as_str().unwrap()
    }

    /// Runs `script` (a function body) in the page; its return value.
    pub fn eval(&self, script: &str) -> Value {
        self.cmd(
            "POST",
            "/execute/sync",
            &serde_json::json!({ "script": script, "args": [] }),
        )
    }

    /// Performs W3C actions (`[{type: pointer, ...}, ...]`).
    pub fn actions(&self, actions: Value) {
        self.cmd(
            "POST",
            "/actions",
            &serde_json::json!({ "actions": actions }),
        );
        self.cmd("DELETE", "/actions", &Value::Null);
    }

    /// Waits until `script` returns true, up to `seconds`.
    pub fn wait_for(&self, script: &str, seconds: u64, what: &str) {
        let start = std::time::Instant::now();
        while self.eval(script) != Value::Bool(true) {
            assert!(
                start.elapsed() < Duration::from_secs(seconds),
                "timed out waiting for {what}; page error: {}",
                self.eval("return document.getElementById('error').textContent")
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// PNG bytes of a screenshot of one element.
    pub fn screenshot(&self, element: &Value) -> Vec<u8> {
        let v = self.cmd(
            "GET",
            &format!("/element/{}/screenshot", Browser::id(element)),
            &Value::Null,
        );
        base64(v.as_str().unwrap())
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        if !self.session.is_empty() {
            let path = format!("/session/{}", self.session);
            let _ = request(&self.addr, "DELETE", &path, &[], None);
        }
        let _ = self.driver.kill();
        let _ = self.driver.wait();
    }
}
