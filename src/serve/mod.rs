//! `morphmix serve` and `morphmix view`: the live loop in the browser.
//!
//! A [`Server`] loads the asset once, builds the recipe (reusing the welded models
//! through a [`ModelCache`]), and serves the result to the bundled WebGL2 viewer
//! (`web/`, embedded in the binary) on 127.0.0.1. The recipe and the painted masks it
//! names are watched; each save rebuilds, and the page polls `/state.json` and fetches
//! the new GLB when the build number moves. A failed build keeps the last good result
//! on the page and reports its error beside it.
//!
//! The served asset always carries float `_MASK_<TARGET>_<REGION>` attributes for every
//! new target, so that the viewer's engine-side masked blend has them; the optional
//! `--out` file is built with the user's own options and gets them only if the recipe
//! (or `--emit-weights`) asks.
//!
//! Threads: one per connection, with its own timeouts, which only clones an `Arc` of the
//! latest snapshot under a short lock, so a slow or stalled client never holds up a
//! build or another client, and a build never waits on a client.

mod conn;
mod http;
mod snapshot;
mod watch;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::build::{BuildOptions, ModelCache};
use crate::error::{Error, ErrorKind, Result};
use crate::gltf::{Asset, LoadOptions, SaveOptions};

pub use snapshot::Snapshot;

/// For the fuzz target `http_head`: the status of each response that a connection which
/// sends `bytes`, read `read_size` bytes at a time, would get, up to the one that closes
/// it, from the request reader and connection loop of the server without a socket or a
/// build (a request that routes counts as 200). The server's port is taken to be 8080.
/// It never panics, and `read_size` changes nothing.
#[doc(hidden)]
pub fn fuzz_request_head(bytes: &[u8], read_size: usize) -> Vec<u16> {
    conn::exchange(bytes, read_size)
}

/// What a server shows.
#[derive(Debug, Clone)]
pub enum Source {
    /// A recipe built on an asset, rebuilt when the recipe (or a painted mask) changes.
    Recipe {
        /// The recipe file.
        recipe: PathBuf,
        /// The asset it applies to.
        input: PathBuf,
    },
    /// An asset as it is, reloaded when it changes.
    View {
        /// The asset file.
        file: PathBuf,
    },
}

/// How a server listens and builds.
#[derive(Debug, Clone)]
pub struct ServeOptions {
    /// The port on 127.0.0.1 (0: any free one).
    pub port: u16,
    /// How the asset (and painted masks) are read. (Never mapped: see
    /// [`LoadOptions::map_files`].)
    pub load: LoadOptions,
    /// How new targets are written into `out`.
    pub build: BuildOptions,
    /// Also write each good build here.
    pub out: Option<PathBuf>,
    /// How `out` is written.
    pub save: SaveOptions,
    /// How long the files must be quiet before a rebuild.
    pub debounce: Duration,
    /// How long to wait before reading a recipe again that failed to read or parse (an
    /// editor may be half-way through saving it).
    pub retry: Duration,
}

impl Default for ServeOptions {
    fn default() -> Self {
        ServeOptions {
            port: 0,
            load: LoadOptions::default(),
            build: BuildOptions::default(),
            out: None,
            save: SaveOptions::default(),
            debounce: Duration::from_millis(200),
            retry: Duration::from_millis(300),
        }
    }
}

/// What the server tells the terminal.
#[derive(Debug, Clone)]
pub enum Event {
    /// A good build (or load), with its number.
    Built {
        /// The build number (1 for the first).
        build: u64,
        /// One line: what was built and how long it took.
        summary: String,
        /// Warnings of the build, one line each.
        warnings: Vec<String>,
    },
    /// A failed build; the page keeps the last good one.
    Failed {
        /// The error, as the command line prints it.
        message: String,
    },
    /// `--out` could not be written.
    NotWritten {
        /// The error.
        message: String,
    },
}

/// What the page reads from `/state.json`, beside the snapshot's own description.
#[derive(Debug, Default)]
struct State {
    /// Good builds so far; the number of the snapshot served.
    build: u64,
    /// Builds tried so far, good or not.
    attempts: u64,
    snapshot: Option<Arc<Snapshot>>,
    error: Option<String>,
}

type Shared = Arc<Mutex<State>>;

enum Msg {
    Changed,
    Stop,
}

/// Stops a running [`Server`] from another thread (a Ctrl-C handler, a test).
#[derive(Clone)]
pub struct Stopper {
    tx: Sender<Msg>,
}

impl Stopper {
    /// Asks the server to stop; [`Server::run`] returns soon after.
    pub fn stop(&self) {
        let _ = self.tx.send(Msg::Stop);
    }
}

/// A bound server: built once, not yet watching. [`Server::run`] serves until stopped.
pub struct Server {
    source: Source,
    options: ServeOptions,
    /// Taken by [`Server::run`]'s acceptor.
    listener: Option<std::net::TcpListener>,
    addr: std::net::SocketAddr,
    url: String,
    state: Shared,
    asset: Asset,
    cache: ModelCache,
    tx: Sender<Msg>,
    rx: Receiver<Msg>,
    watcher: watch::Watcher,
    first: Option<Event>,
}

impl Server {
    /// Loads the asset, binds 127.0.0.1:`options.port` and makes the first build. A
    /// recipe that fails to build is not an error here (the page shows it); an asset
    /// that fails to load, or a port that cannot be bound, is.
    pub fn start(source: Source, mut options: ServeOptions) -> Result<Server> {
        // Exporters rewrite the watched asset in place; a mapped file that shrinks under
        // a read would stop the server, so it is always read.
        options.load.map_files = false;
        let asset_path = match &source {
            Source::Recipe { input, .. } => input,
            Source::View { file } => file,
        };
        let asset = Asset::load(asset_path, &options.load)?;
        let (listener, addr) = conn::bind(options.port).map_err(|e| {
            Error::new(ErrorKind::Io, format!("cannot listen on 127.0.0.1:{}: {e}", options.port))
                .hint("pick another port with --port, or --port 0 for any free one")
        })?;
        let (tx, rx) = mpsc::channel();
        let changed = tx.clone();
        // Watching starts before the first build, so that no save after it is missed.
        let watcher = watch::Watcher::new(options.debounce, move || {
            let _ = changed.send(Msg::Changed);
        })?;
        let mut server = Server {
            source,
            options,
            listener: Some(listener),
            addr,
            url: format!("http://127.0.0.1:{}/", addr.port()),
            state: Shared::default(),
            asset,
            cache: ModelCache::default(),
            tx,
            rx,
            watcher,
            first: None,
        };
        let files = server.watched();
        server.watcher.watch(&files)?;
        server.first = Some(server.rebuild());
        let files = server.watched();
        server.watcher.watch(&files)?;
        Ok(server)
    }

    /// The page's address, `http://127.0.0.1:PORT/`.
    pub fn url(&self) -> &str {
        &self.url
    }

    /// A handle that stops [`Server::run`].
    pub fn stopper(&self) -> Stopper {
        Stopper { tx: self.tx.clone() }
    }

    /// Serves, watches and rebuilds until stopped; `log` hears of every build (the
    /// first one too). Returns once the accept loop has stopped; connections still open
    /// end with the process (or their timeouts).
    pub fn run(mut self, mut log: impl FnMut(Event)) -> Result<()> {
        if let Some(first) = self.first.take() {
            log(first);
        }
        let stop = Arc::new(AtomicBool::new(false));
        let acceptor = self.listener.take().map(|l| conn::spawn_acceptor(l, self.state.clone(), stop.clone()));
        let result = self.watch_loop(&mut log);
        stop.store(true, Ordering::SeqCst);
        if let Some(acceptor) = acceptor {
            conn::wake(self.addr);
            let _ = acceptor.join();
        }
        result
    }

    fn watch_loop(&mut self, log: &mut impl FnMut(Event)) -> Result<()> {
        loop {
            match self.rx.recv_timeout(Duration::from_secs(3600)) {
                Ok(Msg::Stop) | Err(RecvTimeoutError::Disconnected) => return Ok(()),
                Err(RecvTimeoutError::Timeout) => continue,
                Ok(Msg::Changed) => {}
            }
            // Several saves in a row: one build for all of them.
            let mut stop = false;
            while let Ok(msg) = self.rx.try_recv() {
                stop |= matches!(msg, Msg::Stop);
            }
            if stop {
                return Ok(());
            }
            log(self.rebuild());
            let files = self.watched();
            self.watcher.watch(&files)?;
        }
    }

    /// The files whose change triggers a rebuild: the recipe and the painted masks it
    /// names (as last read), or the viewed asset.
    fn watched(&self) -> Vec<PathBuf> {
        match &self.source {
            Source::View { file } => vec![file.clone()],
            Source::Recipe { recipe, .. } => {
                let mut files = vec![recipe.clone()];
                let dir = recipe.parent().unwrap_or(Path::new("."));
                if let Ok(r) = crate::io::read_recipe(recipe) {
                    files.extend(crate::io::texture_paths(&r).into_iter().map(|p| dir.join(p)));
                }
                files
            }
        }
    }

    /// One build (or reload), published to the page when good.
    fn rebuild(&mut self) -> Event {
        let started = Instant::now();
        let built = match &self.source {
            Source::Recipe { recipe, input } => {
                let read = || crate::io::read_recipe(recipe);
                // A recipe that does not read or parse may be a save in progress: one
                // more try after a pause, before the page hears of it.
                let parsed = read().or_else(|_| {
                    std::thread::sleep(self.options.retry);
                    read()
                });
                parsed.and_then(|r| snapshot::build(&self.asset, &r, recipe, input, &self.options, &self.cache))
            }
            Source::View { file } => {
                match Asset::load(file, &self.options.load) {
                    Ok(asset) => self.asset = asset,
                    // The file is mid-write, say: try once more, then keep the old one.
                    Err(_) => {
                        std::thread::sleep(self.options.retry);
                        match Asset::load(file, &self.options.load) {
                            Ok(asset) => self.asset = asset,
                            Err(err) => return self.fail(err),
                        }
                    }
                }
                snapshot::view(&self.asset, file)
            }
        };
        match built {
            Ok((snapshot, written)) => {
                let summary = format!("{} in {} ms", snapshot.summary, started.elapsed().as_millis());
                let warnings = snapshot.warnings.clone();
                let build = {
                    let mut state = self.state.lock().unwrap_or_else(|p| p.into_inner());
                    state.build += 1;
                    state.attempts += 1;
                    state.snapshot = Some(Arc::new(snapshot));
                    state.error = None;
                    state.build
                };
                match written {
                    Err(err) => Event::NotWritten { message: err.to_string() },
                    Ok(()) => Event::Built { build, summary, warnings },
                }
            }
            Err(err) => self.fail(err),
        }
    }

    fn fail(&self, err: Error) -> Event {
        let message = err.to_string();
        let mut state = self.state.lock().unwrap_or_else(|p| p.into_inner());
        state.attempts += 1;
        state.error = Some(message.clone());
        Event::Failed { message }
    }
}
