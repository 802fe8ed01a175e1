//! A small harness for driving alight's dashboard in real headless Chromium from `cargo test`:
//! it starts Debian's `chromedriver` on a free loopback port, opens a Chromium session with a
//! fresh profile, and offers the few page operations the tests need, with waits that report
//! what they were waiting for and screenshots saved under `target/browser-screenshots/`.
//!
//! # Layout
//! - [`Chromedriver`]: the driver process (its own process group, killed on drop).
//! - [`Browser`]: one Chromium session: go to a page, click, type, select, read, wait, shoot.
//! - [`HarnessError`]: what can go wrong, each with the sentence a developer needs.
//!
//! Chromium and chromedriver come from `deploy/install-deps.sh` (Debian's `chromium` and
//! `chromium-driver`). Without them the tests fail with a message that says so; they are never
//! skipped silently.

use fantoccini::{Client, ClientBuilder, Locator};
use serde_json::{json, Value};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Where Debian installs the browser and its driver.
pub const CHROMIUM: &str = "/usr/bin/chromium";
pub const CHROMEDRIVER: &str = "/usr/bin/chromedriver";

/// The WebDriver code point of the Escape key, for [`Browser::press`].
pub const ESCAPE: char = '\u{E00C}';

/// How long chromedriver may take to listen after it is started.
const DRIVER_START: Duration = Duration::from_secs(30);
/// How often waits re-check their condition.
const POLL: Duration = Duration::from_millis(50);

/// A harness failure.
#[derive(Debug, thiserror::Error)]
pub enum HarnessError {
    #[error("{what} is missing at {path}: run deploy/install-deps.sh (Debian packages chromium and chromium-driver)")]
    Missing { what: &'static str, path: PathBuf },
    #[error("cannot start chromedriver: {0}")]
    Spawn(std::io::Error),
    #[error("chromedriver did not listen on {addr} within {secs} s")]
    DriverTimeout { addr: SocketAddr, secs: u64 },
    #[error("cannot open a Chromium session: {0}")]
    Session(String),
    #[error("WebDriver command failed while {doing}: {error}")]
    Command { doing: String, error: String },
    #[error("timed out after {secs:.1} s waiting for {what}; last seen: {last}")]
    Timeout {
        what: String,
        secs: f64,
        last: String,
    },
    #[error("{0}")]
    Check(String),
    #[error("file error on {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

fn cmd<E: std::fmt::Display>(doing: impl Into<String>) -> impl FnOnce(E) -> HarnessError {
    let doing = doing.into();
    move |e| HarnessError::Command {
        doing,
        error: e.to_string(),
    }
}

/// A chromedriver process on a loopback port. Dropping it kills its process group (the driver
/// and any browser it left behind).
pub struct Chromedriver {
    child: Child,
    addr: SocketAddr,
}

impl Chromedriver {
    /// Start `chromedriver` on a free loopback port and wait until it accepts connections.
    pub fn start() -> Result<Chromedriver, HarnessError> {
        for (what, path) in [("chromium", CHROMIUM), ("chromedriver", CHROMEDRIVER)] {
            if !Path::new(path).exists() {
                return Err(HarnessError::Missing {
                    what,
                    path: path.into(),
                });
            }
        }
        let port = free_port()?;
        let addr = SocketAddr::from(([127, 0, 0, 1], port));
        let mut command = Command::new(CHROMEDRIVER);
        command
            .arg(format!("--port={port}"))
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null());
        #[cfg(unix)]
        {
            use std::os::unix::process::CommandExt;
            // Its own process group, so that drop can end the browser with it.
            command.process_group(0);
        }
        let child = command.spawn().map_err(HarnessError::Spawn)?;
        let driver = Chromedriver { child, addr };
        let deadline = Instant::now() + DRIVER_START;
        while TcpStream::connect_timeout(&addr, Duration::from_millis(200)).is_err() {
            if Instant::now() > deadline {
                return Err(HarnessError::DriverTimeout {
                    addr,
                    secs: DRIVER_START.as_secs(),
                });
            }
            std::thread::sleep(POLL);
        }
        Ok(driver)
    }

    /// The WebDriver URL.
    pub fn url(&self) -> String {
        format!("http://{}", self.addr)
    }
}

impl Drop for Chromedriver {
    fn drop(&mut self) {
        #[cfg(unix)]
        {
            // The group id is the driver's pid (process_group(0) above): only what it started.
            let _ = Command::new("kill")
                .args(["-KILL", "--", &format!("-{}", self.child.id())])
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .status();
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn free_port() -> Result<u16, HarnessError> {
    let l = TcpListener::bind(("127.0.0.1", 0)).map_err(HarnessError::Spawn)?;
    let port = l.local_addr().map_err(HarnessError::Spawn)?.port();
    Ok(port)
}

/// The directory the screenshots go to: `target/browser-screenshots/`.
pub fn screenshot_dir() -> PathBuf {
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target"));
    target.join("browser-screenshots")
}

/// One headless Chromium session. Call [`Browser::close`] at the end; a session that is not
/// closed is ended with its [`Chromedriver`].
pub struct Browser {
    client: Client,
    shots: PathBuf,
    prefix: String,
    count: usize,
    // Holds the fresh profile directory for the session's lifetime.
    _profile: tempfile::TempDir,
}

impl Browser {
    /// Open a headless Chromium session (no sandbox, GPU, QUIC or background networking) with a
    /// fresh profile, at `width` x `height`.
    /// Screenshots are named `<prefix>-NN-<step>.png`.
    pub async fn open(
        driver: &Chromedriver,
        prefix: &str,
        width: u32,
        height: u32,
    ) -> Result<Browser, HarnessError> {
        let profile = tempfile::Builder::new()
            .prefix("alight-chromium-")
            .tempdir()
            .map_err(|source| HarnessError::Io {
                path: std::env::temp_dir(),
                source,
            })?;
        let args = vec![
            "--headless".to_string(),
            "--no-sandbox".into(),
            "--disable-gpu".into(),
            "--disable-quic".into(),
            "--no-first-run".into(),
            "--disable-background-networking".into(),
            "--disable-component-update".into(),
            "--disable-sync".into(),
            "--disable-dev-shm-usage".into(),
            format!("--user-data-dir={}", profile.path().display()),
            format!("--window-size={width},{height}"),
        ];
        let mut caps = serde_json::Map::new();
        caps.insert("browserName".into(), json!("chrome"));
        caps.insert(
            "goog:chromeOptions".into(),
            json!({ "binary": CHROMIUM, "args": args }),
        );
        let connector = hyper_util::client::legacy::connect::HttpConnector::new();
        let client = ClientBuilder::new(connector)
            .capabilities(caps)
            .connect(&driver.url())
            .await
            .map_err(|e| HarnessError::Session(e.to_string()))?;
        let shots = screenshot_dir();
        std::fs::create_dir_all(&shots).map_err(|source| HarnessError::Io {
            path: shots.clone(),
            source,
        })?;
        Ok(Browser {
            client,
            shots,
            prefix: prefix.to_string(),
            count: 0,
            _profile: profile,
        })
    }

    /// The WebDriver client, for anything the helpers do not cover.
    pub fn client(&self) -> &Client {
        &self.client
    }

    pub async fn goto(&self, url: &str) -> Result<(), HarnessError> {
        self.client
            .goto(url)
            .await
            .map_err(cmd(format!("opening {url}")))
    }

    pub async fn click(&self, css: &str) -> Result<(), HarnessError> {
        let e = self.find(css).await?;
        e.click().await.map_err(cmd(format!("clicking {css}")))
    }

    /// Click `css` and type `text` into it.
    pub async fn type_into(&self, css: &str, text: &str) -> Result<(), HarnessError> {
        let e = self.find(css).await?;
        e.click().await.map_err(cmd(format!("focusing {css}")))?;
        e.send_keys(text)
            .await
            .map_err(cmd(format!("typing into {css}")))
    }

    /// Choose the option with `value` in the `<select>` at `css` (fires `change`).
    pub async fn select(&self, css: &str, value: &str) -> Result<(), HarnessError> {
        let e = self.find(css).await?;
        e.select_by_value(value)
            .await
            .map_err(cmd(format!("selecting {value} in {css}")))
    }

    /// Press and release one key on the keyboard, delivered to whatever has the focus (as a
    /// person's key press is). `key` may be a WebDriver code point such as `'\u{E00C}'`
    /// (Escape) or a character such as `' '`.
    pub async fn press(&self, key: char) -> Result<(), HarnessError> {
        use fantoccini::actions::{InputSource, KeyAction, KeyActions};
        let actions = KeyActions::new("keyboard".into())
            .then(KeyAction::Down { value: key })
            .then(KeyAction::Up { value: key });
        self.client
            .perform_actions(actions)
            .await
            .map_err(cmd(format!("pressing {key:?}")))
    }

    /// The element's visible text.
    pub async fn text(&self, css: &str) -> Result<String, HarnessError> {
        let e = self.find(css).await?;
        e.text().await.map_err(cmd(format!("reading {css}")))
    }

    async fn find(&self, css: &str) -> Result<fantoccini::elements::Element, HarnessError> {
        self.client
            .find(Locator::Css(css))
            .await
            .map_err(cmd(format!("finding {css}")))
    }

    /// Run a script in the page (`return ...;` gives a value).
    pub async fn js(&self, script: &str) -> Result<Value, HarnessError> {
        self.client
            .execute(script, vec![])
            .await
            .map_err(cmd("running a script"))
    }

    /// Poll `script` (which returns `{ok: bool, seen: any}`) until `ok`, for at most `timeout`.
    pub async fn wait_js(
        &self,
        what: &str,
        script: &str,
        timeout: Duration,
    ) -> Result<Value, HarnessError> {
        let start = Instant::now();
        loop {
            let v = self.js(script).await?;
            if v.get("ok").and_then(Value::as_bool) == Some(true) {
                return Ok(v.get("seen").cloned().unwrap_or(Value::Null));
            }
            if start.elapsed() > timeout {
                return Err(HarnessError::Timeout {
                    what: what.to_string(),
                    secs: start.elapsed().as_secs_f64(),
                    last: v.get("seen").map(Value::to_string).unwrap_or_default(),
                });
            }
            tokio::time::sleep(POLL).await;
        }
    }

    /// Wait until the text of `css` contains `needle`.
    pub async fn wait_text(
        &self,
        css: &str,
        needle: &str,
        timeout: Duration,
    ) -> Result<String, HarnessError> {
        let script = format!(
            "const e = document.querySelector({css}); const t = e ? e.textContent : null; \
             return {{ ok: t !== null && t.includes({needle}), seen: t }};",
            css = json!(css),
            needle = json!(needle),
        );
        let seen = self
            .wait_js(&format!("{css} to contain {needle:?}"), &script, timeout)
            .await?;
        Ok(seen.as_str().unwrap_or_default().to_string())
    }

    /// Save a screenshot of the window as `<prefix>-NN-<step>.png`; returns its path.
    pub async fn screenshot(&mut self, step: &str) -> Result<PathBuf, HarnessError> {
        let png = self
            .client
            .screenshot()
            .await
            .map_err(cmd(format!("taking screenshot {step}")))?;
        self.count += 1;
        let path = self
            .shots
            .join(format!("{}-{:02}-{}.png", self.prefix, self.count, step));
        std::fs::write(&path, png).map_err(|source| HarnessError::Io {
            path: path.clone(),
            source,
        })?;
        Ok(path)
    }

    /// End the session (and the browser).
    pub async fn close(self) -> Result<(), HarnessError> {
        self.client
            .close()
            .await
            .map_err(cmd("closing the session"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The harness itself: a driver starts, a page renders, a script runs, a waited-for text
    /// arrives and the screenshot is a real PNG of the window's size.
    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn harness_drives_chromium_and_saves_png_screenshots() {
        let driver = Chromedriver::start().expect("chromedriver");
        let mut b = Browser::open(&driver, "harness", 640, 480)
            .await
            .expect("session");
        let page = "data:text/html,<p id=p>wait</p><script>setTimeout(()=>{document.getElementById('p').textContent='ready'},300)</script>";
        let outcome = async {
            b.goto(page).await?;
            let seen = b.wait_text("#p", "ready", Duration::from_secs(10)).await?;
            let two = b.js("return 1 + 1;").await?;
            let timeout = b.wait_text("#p", "never", Duration::from_millis(200)).await;
            let path = b.screenshot("data-page").await?;
            Ok::<_, HarnessError>((seen, two, timeout, path))
        }
        .await;
        b.close().await.expect("close");
        let (seen, two, timeout, path) = outcome.expect("harness steps");
        assert_eq!(seen, "ready");
        assert_eq!(two, json!(2));
        match timeout {
            Err(HarnessError::Timeout { last, .. }) => assert!(last.contains("ready"), "{last}"),
            other => panic!("expected a timeout, got {other:?}"),
        }
        let png = std::fs::read(&path).expect("screenshot file");
        assert_eq!(&png[1..4], b"PNG");
        // IHDR width and height, big-endian, at bytes 16..24.
        let w = u32::from_be_bytes([png[16], png[17], png[18], png[19]]);
        assert!(w > 0 && w <= 640, "width {w}");
    }
}
