//! The local server behind `forwardrobe view`: the page and its vendored libraries, the live
//! avatar's bundle, and the edits the page asks for. One worker thread owns the models and the
//! avatar and runs the requests that change or render them one at a time; the HTTP side only
//! queues them and reads the current bundle.

use crate::assets;
use crate::bundle::{motion_name, Bundle};
use crate::{Result, ViewerError};
use avatar::recolor::{parse_hex_colour, recolor_avatar_with_residue, Recolor};
use avatar::tryon::{try_on, TryOnOptions};
use avatar::Avatar;
use axum::body::{Body, Bytes};
use axum::extract::{DefaultBodyLimit, Path as UrlPath, Query, State};
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::Router;
use pipeline::animate::{CameraSpec, DriveOptions, FilmOptions};
use pipeline::Models;
use serde_json::{json, Value};
use std::collections::HashMap;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::{mpsc, Arc, RwLock};

/// Largest motion file the page may upload.
pub const MAX_UPLOAD_BYTES: usize = 64 << 20;

/// What `forwardrobe view` serves.
#[derive(Clone, Debug)]
pub struct ServeOptions {
    /// The avatar file.
    pub avatar: PathBuf,
    /// How it is driven first.
    pub drive: DriveOptions,
    /// A folder of garments (`.fwg` / `.fwr`) the page can try on.
    pub wardrobe: Option<PathBuf>,
    /// Address to bind (127.0.0.1 unless asked otherwise).
    pub addr: SocketAddr,
    /// Frames of a motion the page gets at most.
    pub max_frames: usize,
    /// Size of the GIF the page downloads.
    pub gif_size: u32,
}

/// A failed request: its status and message.
struct Failure(StatusCode, String);

impl IntoResponse for Failure {
    fn into_response(self) -> Response {
        (self.0, axum::Json(json!({ "error": self.1 }))).into_response()
    }
}

fn bad(e: impl std::fmt::Display) -> Failure {
    Failure(StatusCode::BAD_REQUEST, e.to_string())
}

/// A reply from the worker: bytes and their content type.
type Reply = std::result::Result<(Vec<u8>, &'static str), Failure>;

/// What the worker does.
enum Job {
    Motion(String),
    Upload(String, Vec<u8>),
    Recolor(String, String),
    TryOn(String),
    Fwr,
    FramePly(usize),
    Gif,
}

struct Shared {
    bundle: RwLock<Arc<Bundle>>,
    jobs: std::sync::Mutex<mpsc::Sender<(Job, tokio::sync::oneshot::Sender<Reply>)>>,
}

/// The worker's state: the live avatar and how it is driven.
struct Worker {
    models: Models,
    opts: ServeOptions,
    avatar: Avatar,
    title: String,
    drive: DriveOptions,
    uploads: HashMap<String, PathBuf>,
    /// A private folder for uploaded motions, removed with the server.
    upload_dir: tempfile::TempDir,
    layers_tag: u64,
    version: u64,
}

impl Worker {
    fn motions(&self) -> Vec<String> {
        let mut names: Vec<String> = body::motion::ProceduralKind::ALL
            .iter()
            .map(|k| k.name().to_string())
            .collect();
        let mut up: Vec<String> = self.uploads.keys().cloned().collect();
        up.sort();
        names.extend(up);
        names
    }

    fn wardrobe(&self) -> Vec<String> {
        let Some(dir) = &self.opts.wardrobe else {
            return Vec::new();
        };
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .map(|rd| {
                rd.filter_map(|e| e.ok())
                    .filter(|e| e.path().is_file())
                    .map(|e| e.file_name().to_string_lossy().to_string())
                    .filter(|n| n.ends_with(".fwg") || n.ends_with(".fwr"))
                    .collect()
            })
            .unwrap_or_default();
        names.sort();
        names
    }

    /// Rebuilds the bundle for the current avatar and drive.
    fn rebuild(&mut self, layers_changed: bool) -> Result<Bundle> {
        let mut b = Bundle::build(
            &self.models,
            &self.avatar,
            &self.drive,
            &self.title,
            self.opts.max_frames,
        )?;
        if layers_changed {
            self.layers_tag += 1;
        }
        self.version += 1;
        let m = &mut b.manifest;
        m["server"] = json!(true);
        m["motions"] = json!(self.motions());
        m["wardrobe"] = json!(self.wardrobe());
        m["version_tag"] = json!(self.version);
        m["layers_tag"] = json!(self.layers_tag);
        Ok(b)
    }

    fn run(&mut self, job: Job, shared: &Shared) -> Reply {
        let publish = |w: &mut Worker, layers_changed: bool| -> Reply {
            let b = w.rebuild(layers_changed).map_err(bad)?;
            let text = b.manifest.to_string().into_bytes();
            *shared.bundle.write().map_err(|_| internal())? = Arc::new(b);
            Ok((text, "application/json"))
        };
        match job {
            Job::Motion(name) => {
                let spec = match self.uploads.get(&name) {
                    Some(p) => p.to_string_lossy().to_string(),
                    None if body::motion::ProceduralKind::from_name(&name).is_some() => name,
                    None => {
                        return Err(bad(format!(
                        "motion {name:?}: not a procedural motion or an uploaded file (have {:?})",
                        self.motions()
                    )))
                    }
                };
                let old = std::mem::replace(&mut self.drive.motion, spec);
                publish(self, false).inspect_err(|_| self.drive.motion = old.clone())
            }
            Job::Upload(name, bytes) => {
                let safe: String = name
                    .chars()
                    .filter(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'))
                    .collect();
                if safe.is_empty() || safe.starts_with('.') {
                    return Err(bad(format!("upload {name:?}: give the file a plain name")));
                }
                let path = self.upload_dir.path().join(&safe);
                std::fs::write(&path, &bytes).map_err(|e| bad(format!("upload {safe}: {e}")))?;
                let key = motion_name(&path.to_string_lossy());
                let spec = path.to_string_lossy().to_string();
                let old = std::mem::replace(&mut self.drive.motion, spec);
                let replaced = self.uploads.insert(key.clone(), path.clone());
                publish(self, false).map_err(|Failure(s, m)| {
                    self.drive.motion = old.clone();
                    match &replaced {
                        Some(p) => {
                            self.uploads.insert(key.clone(), p.clone());
                        }
                        None => {
                            self.uploads.remove(&key);
                            std::fs::remove_file(&path).ok();
                        }
                    }
                    Failure(s, format!("upload {safe}: {m}"))
                })
            }
            Job::Recolor(layer, colour) => {
                let rgb = parse_hex_colour(&colour).map_err(bad)?;
                let before = self.avatar.clone();
                let body =
                    avatar::CanonicalBody::new(self.models.body, &self.avatar.shape.to_params())
                        .map_err(bad)?;
                recolor_avatar_with_residue(
                    &body,
                    &mut self.avatar,
                    Some(&layer),
                    Recolor::Target(rgb),
                )
                .map_err(bad)?;
                publish(self, true).inspect_err(|_| self.avatar = before.clone())
            }
            Job::TryOn(name) => {
                if !self.wardrobe().contains(&name) {
                    return Err(bad(format!(
                        "garment {name:?}: not in the wardrobe (have {:?})",
                        self.wardrobe()
                    )));
                }
                let dir = self.opts.wardrobe.clone().unwrap_or_default();
                let (g, shape) = pipeline::edit::load_garment(&self.models, &dir.join(&name), None)
                    .map_err(bad)?;
                let (out, _) = try_on(
                    self.models.body,
                    &self.avatar,
                    &g,
                    &shape,
                    &TryOnOptions::default(),
                )
                .map_err(bad)?;
                let before = std::mem::replace(&mut self.avatar, out);
                publish(self, true).inspect_err(|_| self.avatar = before.clone())
            }
            Job::Fwr => {
                let bytes = self.avatar.to_bytes(self.models.body).map_err(bad)?;
                Ok((bytes, "application/octet-stream"))
            }
            Job::FramePly(k) => {
                let cloud =
                    pipeline::animate::posed_frame(&self.models, &self.avatar, &self.drive, k)
                        .map_err(bad)?;
                Ok((
                    render::ply::ply_bytes(&cloud).map_err(bad)?,
                    "application/octet-stream",
                ))
            }
            Job::Gif => {
                let film = FilmOptions {
                    camera: Some(CameraSpec::Front),
                    size: self.opts.gif_size,
                    frames: Some(self.opts.max_frames),
                    ..FilmOptions::default()
                };
                let a = pipeline::animate::animate(
                    &self.models,
                    &self.avatar,
                    &self.drive,
                    &film,
                    &|_, _| {},
                )
                .map_err(bad)?;
                let bytes = avatar::animate::output::encode_gif(
                    &a.frames,
                    a.width as u16,
                    a.height as u16,
                    a.fps,
                )
                .map_err(bad)?;
                Ok((bytes, "image/gif"))
            }
        }
    }
}

fn internal() -> Failure {
    Failure(
        StatusCode::INTERNAL_SERVER_ERROR,
        "the viewer's state is poisoned".into(),
    )
}

async fn queue(shared: &Shared, job: Job) -> Response {
    let (tx, rx) = tokio::sync::oneshot::channel();
    let sent = shared
        .jobs
        .lock()
        .map(|s| s.send((job, tx)).is_ok())
        .unwrap_or(false);
    if !sent {
        return internal().into_response();
    }
    match rx.await {
        Ok(Ok((bytes, mime))) => ([(header::CONTENT_TYPE, mime)], bytes).into_response(),
        Ok(Err(f)) => f.into_response(),
        Err(_) => internal().into_response(),
    }
}

fn json_field(body: &Bytes, key: &str) -> std::result::Result<String, Failure> {
    let v: Value = serde_json::from_slice(body).map_err(|e| bad(format!("request body: {e}")))?;
    v.get(key)
        .and_then(Value::as_str)
        .map(str::to_string)
        .ok_or_else(|| bad(format!("request body: no string field {key:?}")))
}

async fn page(State(s): State<Arc<Shared>>, path: Option<UrlPath<String>>) -> Response {
    let path = path
        .map(|UrlPath(p)| p)
        .unwrap_or_else(|| "index.html".into());
    if path == "manifest.json" {
        let m = match s.bundle.read() {
            Ok(b) => b.manifest.to_string(),
            Err(_) => return internal().into_response(),
        };
        return (
            [
                (header::CONTENT_TYPE, "application/json"),
                (header::CACHE_CONTROL, "no-store"),
            ],
            m,
        )
            .into_response();
    }
    if let Some(a) = assets::find(&path) {
        return ([(header::CONTENT_TYPE, a.mime)], a.bytes).into_response();
    }
    let bytes = match s.bundle.read() {
        Ok(b) => b.files.get(&path).cloned(),
        Err(_) => return internal().into_response(),
    };
    match bytes {
        Some(b) => (
            [(header::CONTENT_TYPE, "application/octet-stream")],
            Body::from(b),
        )
            .into_response(),
        None => Failure(StatusCode::NOT_FOUND, format!("/{path}: no such file")).into_response(),
    }
}

/// The router over `shared` (the page, the bundle and the API).
fn router(shared: Arc<Shared>) -> Router {
    Router::new()
        .route("/", get(|s: State<Arc<Shared>>| page(s, None)))
        .route(
            "/api/motion",
            post(|State(s): State<Arc<Shared>>, body: Bytes| async move {
                match json_field(&body, "name") {
                    Ok(n) => queue(&s, Job::Motion(n)).await,
                    Err(f) => f.into_response(),
                }
            }),
        )
        .route(
            "/api/upload",
            post(
                |State(s): State<Arc<Shared>>, Query(q): Query<HashMap<String, String>>, body: Bytes| async move {
                    let name = q.get("name").cloned().unwrap_or_default();
                    if body.is_empty() {
                        return bad("upload: the file is empty").into_response();
                    }
                    queue(&s, Job::Upload(name, body.to_vec())).await
                },
            )
            .layer(DefaultBodyLimit::max(MAX_UPLOAD_BYTES)),
        )
        .route(
            "/api/recolor",
            post(|State(s): State<Arc<Shared>>, body: Bytes| async move {
                match (json_field(&body, "layer"), json_field(&body, "colour")) {
                    (Ok(l), Ok(c)) => queue(&s, Job::Recolor(l, c)).await,
                    (Err(f), _) | (_, Err(f)) => f.into_response(),
                }
            }),
        )
        .route(
            "/api/tryon",
            post(|State(s): State<Arc<Shared>>, body: Bytes| async move {
                match json_field(&body, "garment") {
                    Ok(g) => queue(&s, Job::TryOn(g)).await,
                    Err(f) => f.into_response(),
                }
            }),
        )
        .route(
            "/api/download/avatar.fwr",
            get(|State(s): State<Arc<Shared>>| async move { queue(&s, Job::Fwr).await }),
        )
        .route(
            "/api/download/animation.gif",
            get(|State(s): State<Arc<Shared>>| async move { queue(&s, Job::Gif).await }),
        )
        .route(
            "/api/download/frame.ply",
            get(|State(s): State<Arc<Shared>>, Query(q): Query<HashMap<String, String>>| async move {
                match q.get("frame").map(|f| f.parse::<usize>()) {
                    Some(Ok(k)) => queue(&s, Job::FramePly(k)).await,
                    _ => bad("frame.ply: give ?frame=K with K a frame number").into_response(),
                }
            }),
        )
        .route("/{*path}", get(|s: State<Arc<Shared>>, p: UrlPath<String>| page(s, Some(p))))
        .with_state(shared)
}

/// Loads the avatar, builds its first bundle and serves it until Ctrl-C or SIGTERM; `ready`
/// is called with the bound address once the server listens.
pub fn serve(models: Models, opts: ServeOptions, ready: impl FnOnce(SocketAddr)) -> Result<()> {
    let avatar = Avatar::load(&opts.avatar, models.body)
        .map_err(|e| ViewerError::from(pipeline::PipelineError::from(e).in_file(&opts.avatar)))?;
    if let Some(w) = &opts.wardrobe {
        if !w.is_dir() {
            return Err(ViewerError::Invalid(format!(
                "--wardrobe {}: not a folder",
                w.display()
            )));
        }
    }
    let title = opts
        .avatar
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_default();
    let upload_dir = tempfile::Builder::new()
        .prefix("forwardrobe-view-")
        .tempdir()
        .map_err(|e| ViewerError::Io {
            path: std::env::temp_dir(),
            source: e,
        })?;
    let mut worker = Worker {
        drive: opts.drive.clone(),
        models,
        opts: opts.clone(),
        avatar,
        title,
        uploads: HashMap::new(),
        upload_dir,
        layers_tag: 0,
        version: 0,
    };
    let first = worker.rebuild(true)?;
    let (tx, rx) = mpsc::channel::<(Job, tokio::sync::oneshot::Sender<Reply>)>();
    let shared = Arc::new(Shared {
        bundle: RwLock::new(Arc::new(first)),
        jobs: std::sync::Mutex::new(tx),
    });
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| ViewerError::Invalid(format!("cannot start the server runtime: {e}")))?;
    let listener = runtime
        .block_on(tokio::net::TcpListener::bind(opts.addr))
        .map_err(|e| ViewerError::Invalid(format!("cannot listen on {}: {e}", opts.addr)))?;
    let addr = listener
        .local_addr()
        .map_err(|e| ViewerError::Invalid(format!("cannot read the bound address: {e}")))?;
    ready(addr);
    let app = router(shared.clone());
    let server = runtime.spawn(async move {
        axum::serve(listener, app)
            .with_graceful_shutdown(stop_signal())
            .await
    });
    // The worker runs here, on the calling thread (it owns the models), until the server ends
    // and drops the job sender, which ends `recv`.
    let handle = shared.clone();
    let waiter = std::thread::spawn(move || {
        let r = runtime.block_on(server);
        if let Ok(mut s) = handle.jobs.lock() {
            *s = mpsc::channel().0;
        }
        r
    });
    while let Ok((job, reply)) = rx.recv() {
        let _ = reply.send(worker.run(job, &shared));
    }
    match waiter.join() {
        Ok(Ok(Ok(()))) => Ok(()),
        Ok(Ok(Err(e))) => Err(ViewerError::Invalid(format!("server: {e}"))),
        Ok(Err(e)) => Err(ViewerError::Invalid(format!("server task: {e}"))),
        Err(_) => Err(ViewerError::Invalid("server thread panicked".into())),
    }
}

/// Ctrl-C or SIGTERM.
async fn stop_signal() {
    let ctrl_c = async {
        tokio::signal::ctrl_c().await.ok();
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {},
        _ = term => {},
    }
}
