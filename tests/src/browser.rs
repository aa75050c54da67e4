//! Headless Chromium driven over the DevTools protocol on a pipe, for the tests that look at a page
//! as a browser draws it: open a `file://` page, evaluate JavaScript in it, take screenshots, and
//! collect what went wrong (console errors, uncaught exceptions, error log entries, any request that
//! would need the network, which is switched off).
//!
//! Chromium is Debian's `chromium` (`scripts/ci/install-chromium.sh` installs it); WebGL renders in
//! software (SwiftShader), no GPU needed. The protocol runs over `--remote-debugging-pipe`: commands
//! on the browser's file descriptor 3, answers and events on 4, each a JSON message ended by a NUL
//! byte. A small `sh` wrapper moves the child's standard input and output onto those descriptors.

use std::fs::{self, File};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use serde_json::{json, Value};

/// The browser binary: `$STEWART_CHROMIUM` if set, else `chromium` on the `PATH`.
pub fn chromium_binary() -> String {
    std::env::var("STEWART_CHROMIUM").unwrap_or_else(|_| "chromium".to_string())
}

/// Whether the browser binary runs (`chromium --version`).
pub fn chromium_available() -> bool {
    Command::new(chromium_binary())
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// The flags of every launch: headless, software WebGL through ANGLE's SwiftShader, nothing that
/// reaches the network, a fresh profile (the `--user-data-dir` is added per launch). No
/// `--disable-gpu`: WebGL renders without it too, but through a path that logs GL stalls.
pub const CHROMIUM_FLAGS: &[&str] = &[
    "--headless",
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--no-first-run",
    "--no-default-browser-check",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-default-apps",
    "--disable-extensions",
    "--hide-scrollbars",
    "--mute-audio",
    "--remote-debugging-pipe",
];

/// What can go wrong when driving the browser.
#[derive(Debug, thiserror::Error)]
pub enum BrowserError {
    /// The browser could not be started or its profile folder not made.
    #[error("cannot start {binary}: {source}")]
    Launch {
        /// The binary.
        binary: String,
        /// Why.
        source: std::io::Error,
    },
    /// The browser closed its pipe (it crashed or exited); the tail of its log says why.
    #[error("the browser closed the connection; its log ends with:\n{log}")]
    Closed {
        /// The last lines the browser wrote on standard error.
        log: String,
    },
    /// No answer in time.
    #[error("no answer to {what} within {seconds} s")]
    Timeout {
        /// The command or event waited for.
        what: String,
        /// The time waited.
        seconds: u64,
    },
    /// The browser answered a command with an error.
    #[error("{method} failed: {message}")]
    Command {
        /// The protocol method.
        method: String,
        /// The browser's message.
        message: String,
    },
    /// A script evaluated in the page threw.
    #[error("the page's script threw: {0}")]
    Script(String),
    /// A screenshot that is no readable PNG.
    #[error("screenshot: {0}")]
    Screenshot(String),
}

/// How long one command or one awaited event may take.
const TIMEOUT: Duration = Duration::from_secs(60);

/// A running headless Chromium with one page (tab) attached. Dropping it ends the browser and
/// removes its profile folder.
pub struct Browser {
    child: Child,
    commands: ChildStdin,
    messages: Receiver<Value>,
    /// Events received and not yet consumed by a wait (in arrival order).
    events: Vec<Value>,
    session: String,
    next_id: u64,
    profile: PathBuf,
    problems: Vec<String>,
}

impl Browser {
    /// Starts the browser with a fresh profile and opens a blank page of `width` × `height` CSS
    /// pixels (device scale 1), with the network switched off.
    pub fn launch(width: u32, height: u32) -> Result<Browser, BrowserError> {
        let binary = chromium_binary();
        let launch_error = |source| BrowserError::Launch {
            binary: binary.clone(),
            source,
        };
        let profile = fresh_profile_dir().map_err(launch_error)?;
        let log = File::create(profile.join("chromium.log")).map_err(launch_error)?;
        let mut child = Command::new("sh")
            .arg("-c")
            .arg(r#"exec "$0" "$@" 3<&0 4>&1 0</dev/null 1>&2"#)
            .arg(&binary)
            .args(CHROMIUM_FLAGS)
            .arg(format!("--user-data-dir={}", profile.display()))
            .arg(format!("--window-size={width},{height}"))
            .arg("about:blank")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::from(log))
            .spawn()
            .map_err(launch_error)?;
        let commands = child.stdin.take().expect("stdin is piped");
        let answers = child.stdout.take().expect("stdout is piped");
        let (sender, messages) = mpsc::channel();
        std::thread::spawn(move || {
            let mut reader = BufReader::new(answers);
            let mut message = Vec::new();
            while reader.read_until(0, &mut message).is_ok_and(|n| n > 0) {
                message.pop_if(|b| *b == 0);
                if let Ok(value) = serde_json::from_slice::<Value>(&message) {
                    if sender.send(value).is_err() {
                        return;
                    }
                }
                message.clear();
            }
        });
        let mut browser = Browser {
            child,
            commands,
            messages,
            events: Vec::new(),
            session: String::new(),
            next_id: 0,
            profile,
            problems: Vec::new(),
        };
        let target = browser.browser_call("Target.createTarget", json!({"url": "about:blank"}))?;
        let attached = browser.browser_call(
            "Target.attachToTarget",
            json!({"targetId": target["targetId"], "flatten": true}),
        )?;
        browser.session = attached["sessionId"]
            .as_str()
            .unwrap_or_default()
            .to_string();
        for domain in [
            "Page.enable",
            "Runtime.enable",
            "Log.enable",
            "Network.enable",
        ] {
            browser.call(domain, json!({}))?;
        }
        browser.call(
            "Network.emulateNetworkConditions",
            json!({"offline": true, "latency": 0, "downloadThroughput": -1, "uploadThroughput": -1}),
        )?;
        browser.call(
            "Emulation.setDeviceMetricsOverride",
            json!({"width": width, "height": height, "deviceScaleFactor": 1, "mobile": false}),
        )?;
        Ok(browser)
    }

    /// Opens `path` as a `file://` page and waits for its load event (scripts have run).
    pub fn open(&mut self, path: &Path) -> Result<(), BrowserError> {
        let path = fs::canonicalize(path).map_err(|source| BrowserError::Launch {
            binary: chromium_binary(),
            source,
        })?;
        self.events.clear();
        let url = format!("file://{}", path.display());
        let answer = self.call("Page.navigate", json!({ "url": url }))?;
        if let Some(error) = answer["errorText"].as_str() {
            return Err(BrowserError::Command {
                method: "Page.navigate".into(),
                message: format!("{url}: {error}"),
            });
        }
        self.wait_event("Page.loadEventFired")?;
        Ok(())
    }

    /// Evaluates `expression` in the page (awaiting a promise) and returns its value as JSON.
    pub fn evaluate(&mut self, expression: &str) -> Result<Value, BrowserError> {
        let answer = self.call(
            "Runtime.evaluate",
            json!({"expression": expression, "returnByValue": true, "awaitPromise": true}),
        )?;
        if let Some(details) = answer.get("exceptionDetails") {
            return Err(BrowserError::Script(exception_text(details)));
        }
        Ok(answer["result"]["value"].clone())
    }

    /// Presses and releases a key, as typed on the page: `key` and `code` as in a DOM
    /// `KeyboardEvent` (e.g. `" "` and `"Space"`), `key_code` its Windows virtual key code (32).
    pub fn press(&mut self, key: &str, code: &str, key_code: u32) -> Result<(), BrowserError> {
        for kind in ["keyDown", "keyUp"] {
            self.call(
                "Input.dispatchKeyEvent",
                json!({"type": kind, "key": key, "code": code, "windowsVirtualKeyCode": key_code}),
            )?;
        }
        Ok(())
    }

    /// A screenshot of the page as the browser draws it.
    pub fn screenshot(&mut self) -> Result<Screenshot, BrowserError> {
        let answer = self.call("Page.captureScreenshot", json!({"format": "png"}))?;
        let encoded = answer["data"].as_str().unwrap_or_default();
        use base64::Engine as _;
        let png = base64::engine::general_purpose::STANDARD
            .decode(encoded)
            .map_err(|e| BrowserError::Screenshot(e.to_string()))?;
        Screenshot::from_png(png)
    }

    /// What went wrong in the page so far: console errors, uncaught exceptions, error log
    /// entries, requests to anything but `file:`, `data:` or `about:` addresses.
    pub fn problems(&mut self) -> Vec<String> {
        while let Ok(message) = self.messages.try_recv() {
            self.note(message);
        }
        self.problems.clone()
    }

    /// Sends `method` to the page's session and returns its result.
    fn call(&mut self, method: &str, params: Value) -> Result<Value, BrowserError> {
        let session = self.session.clone();
        self.send(method, params, Some(&session))
    }

    /// Sends `method` to the browser itself and returns its result.
    fn browser_call(&mut self, method: &str, params: Value) -> Result<Value, BrowserError> {
        self.send(method, params, None)
    }

    fn send(
        &mut self,
        method: &str,
        params: Value,
        session: Option<&str>,
    ) -> Result<Value, BrowserError> {
        self.next_id += 1;
        let id = self.next_id;
        let mut message = json!({"id": id, "method": method, "params": params});
        if let Some(session) = session {
            message["sessionId"] = json!(session);
        }
        let mut bytes = serde_json::to_vec(&message).expect("a JSON value serializes");
        bytes.push(0);
        if self
            .commands
            .write_all(&bytes)
            .and_then(|()| self.commands.flush())
            .is_err()
        {
            return Err(self.closed());
        }
        let answer = self.receive(method, |m| m["id"] == json!(id))?;
        if let Some(error) = answer.get("error") {
            return Err(BrowserError::Command {
                method: method.into(),
                message: error["message"].as_str().unwrap_or_default().to_string(),
            });
        }
        Ok(answer["result"].clone())
    }

    /// Waits for the page's event `method` (or takes it if it already came).
    fn wait_event(&mut self, method: &str) -> Result<Value, BrowserError> {
        if let Some(i) = self.events.iter().position(|e| e["method"] == method) {
            return Ok(self.events.remove(i));
        }
        self.receive(method, |m| m["method"] == method)
    }

    /// Receives messages until one satisfies `wanted`; notes every other one.
    fn receive(
        &mut self,
        what: &str,
        wanted: impl Fn(&Value) -> bool,
    ) -> Result<Value, BrowserError> {
        let deadline = Instant::now() + TIMEOUT;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.messages.recv_timeout(left) {
                Ok(message) if wanted(&message) => return Ok(message),
                Ok(message) => self.note(message),
                Err(RecvTimeoutError::Timeout) => {
                    return Err(BrowserError::Timeout {
                        what: what.into(),
                        seconds: TIMEOUT.as_secs(),
                    })
                }
                Err(RecvTimeoutError::Disconnected) => return Err(self.closed()),
            }
        }
    }

    /// Records an event: a problem if it reports one, else kept for [`Browser::wait_event`].
    fn note(&mut self, message: Value) {
        let params = &message["params"];
        let problem = match message["method"].as_str().unwrap_or_default() {
            "Runtime.consoleAPICalled"
                if matches!(params["type"].as_str(), Some("error" | "assert")) =>
            {
                let args: Vec<String> = params["args"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .map(|a| match &a["value"] {
                        Value::String(s) => s.clone(),
                        Value::Null => a["description"].as_str().unwrap_or_default().to_string(),
                        v => v.to_string(),
                    })
                    .collect();
                Some(format!("console.error: {}", args.join(" ")))
            }
            "Runtime.exceptionThrown" => Some(format!(
                "uncaught exception: {}",
                exception_text(&params["exceptionDetails"])
            )),
            "Log.entryAdded" if params["entry"]["level"] == "error" => Some(format!(
                "log error ({}): {} {}",
                params["entry"]["source"].as_str().unwrap_or_default(),
                params["entry"]["text"].as_str().unwrap_or_default(),
                params["entry"]["url"].as_str().unwrap_or_default()
            )),
            "Network.requestWillBeSent" => {
                let url = params["request"]["url"].as_str().unwrap_or_default();
                let local = ["file:", "data:", "about:", "blob:"]
                    .iter()
                    .any(|scheme| url.starts_with(scheme));
                (!local).then(|| format!("network request: {url}"))
            }
            _ => None,
        };
        match problem {
            Some(problem) => self.problems.push(problem),
            None => self.events.push(message),
        }
    }

    fn closed(&mut self) -> BrowserError {
        let log = fs::read_to_string(self.profile.join("chromium.log")).unwrap_or_default();
        let lines: Vec<&str> = log.lines().collect();
        BrowserError::Closed {
            log: lines[lines.len().saturating_sub(20)..].join("\n"),
        }
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = fs::remove_dir_all(&self.profile);
    }
}

/// The text of a protocol `ExceptionDetails`: the exception's description, else its text.
fn exception_text(details: &Value) -> String {
    details["exception"]["description"]
        .as_str()
        .or(details["text"].as_str())
        .unwrap_or("(no description)")
        .to_string()
}

/// A new empty folder for a browser profile under the system's temporary folder.
fn fresh_profile_dir() -> std::io::Result<PathBuf> {
    let nanos = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    let dir = std::env::temp_dir().join(format!("stewart-chromium-{}-{nanos}", std::process::id()));
    fs::create_dir_all(&dir)?;
    Ok(dir)
}

/// A decoded screenshot: 8-bit RGB pixels, row by row, and the PNG it came from.
pub struct Screenshot {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width × height` RGB triples, top row first.
    pub rgb: Vec<[u8; 3]>,
    /// The PNG as the browser sent it.
    pub png: Vec<u8>,
}

impl Screenshot {
    fn from_png(png: Vec<u8>) -> Result<Screenshot, BrowserError> {
        let error = |e: png::DecodingError| BrowserError::Screenshot(e.to_string());
        let mut decoder = png::Decoder::new(std::io::Cursor::new(&png));
        decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
        let mut reader = decoder.read_info().map_err(error)?;
        let size = reader
            .output_buffer_size()
            .ok_or_else(|| BrowserError::Screenshot("image too large".into()))?;
        let mut buffer = vec![0; size];
        let frame = reader.next_frame(&mut buffer).map_err(error)?;
        let channels = frame.color_type.samples();
        if channels < 3 {
            return Err(BrowserError::Screenshot(format!(
                "{:?} pixels, expected RGB",
                frame.color_type
            )));
        }
        let rgb = buffer[..frame.buffer_size()]
            .chunks_exact(channels)
            .map(|p| [p[0], p[1], p[2]])
            .collect();
        Ok(Screenshot {
            width: frame.width as usize,
            height: frame.height as usize,
            rgb,
            png,
        })
    }

    /// The pixel at column `x`, row `y`.
    pub fn pixel(&self, x: usize, y: usize) -> [u8; 3] {
        self.rgb[y * self.width + x]
    }
}
