//! The viewer's background work: loading a mesh (with progress), recomputing
//! normals when the crease or weighting changes, and building the wireframe's
//! edge list. Each runs on its own thread and reports through a channel; the
//! window keeps drawing meanwhile. On wasm32, which has no threads, a job
//! runs at the next [`Jobs::poll`] instead (see [`spawn`]): the frame that
//! started it is drawn first.

use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Mutex};
use web_time::Instant;

use std::borrow::Cow;
use std::future::Future;
use std::pin::Pin;

use meshlight_mesh::steps::Pause;
use meshlight_mesh::{CreaseSetup, PolyMesh, Sphere};
use meshlight_pipeline::{PipelineError, Prepared, Reuse, Timings};
use meshlight_ply::{FileBytes, ReadOptions};
use meshlight_scene::{NormalsSection, Scene};

/// Runs `job` in the background: on a thread of its own, or on wasm32 (no
/// threads) at the next [`run_deferred`], which [`Jobs::poll`] calls.
pub fn spawn(job: impl FnOnce() + Send + 'static) {
    #[cfg(not(target_arch = "wasm32"))]
    std::thread::spawn(job);
    #[cfg(target_arch = "wasm32")]
    DEFERRED.with(|d| d.borrow_mut().push_back(Box::new(job)));
}

#[cfg(target_arch = "wasm32")]
thread_local! {
    /// The jobs waiting for [`run_deferred`] (wasm32 only).
    static DEFERRED: std::cell::RefCell<std::collections::VecDeque<Box<dyn FnOnce()>>> =
        std::cell::RefCell::default();
}

/// On wasm32, runs the oldest job [`spawn`] deferred, if any; elsewhere
/// nothing (the jobs run on their threads).
pub fn run_deferred() {
    #[cfg(target_arch = "wasm32")]
    if let Some(job) = DEFERRED.with(|d| d.borrow_mut().pop_front()) {
        job();
    }
}

/// On wasm32, runs every deferred job (for a caller that must wait for one
/// to finish); elsewhere nothing.
pub(crate) fn run_all_deferred() {
    #[cfg(target_arch = "wasm32")]
    while DEFERRED.with(|d| !d.borrow().is_empty()) {
        run_deferred();
    }
}

/// Why a load or a recompute failed.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// The file could not be read (the error names it).
    #[error(transparent)]
    Read(#[from] meshlight_ply::Error),
    /// A file of another format than PLY could not be read (the error
    /// names it).
    #[error(transparent)]
    Foreign(#[from] Box<meshlight_formats::ForeignError>),
    /// The mesh named `name` could not be built or prepared.
    #[error("{name}")]
    Mesh {
        /// The mesh's display name.
        name: String,
        /// What failed.
        #[source]
        source: PipelineError,
    },
}

/// Where a mesh comes from.
#[derive(Clone)]
pub enum Source {
    /// A PLY file.
    File(PathBuf),
    /// Built-in bytes (the example cube), with a display name.
    Static(String, &'static [u8]),
    /// A file's bytes already in memory (dropped on a browser page, or
    /// fetched by URL), with its name; let go of once parsed.
    Bytes(String, Arc<Vec<u8>>),
    /// A model's bytes with the files given with it (dropped together on
    /// a browser page: an OBJ's MTL and textures, a glTF's `.bin`), which
    /// it finds by name.
    BytesWith(String, Arc<Vec<u8>>, SideSet),
}

/// Files given with a model, each with its name.
#[derive(Clone, Debug, Default)]
pub struct SideSet(pub Arc<Vec<(String, Arc<Vec<u8>>)>>);

impl SideSet {
    /// The file a model names, as it spells it (`/` or `\`): the one of that
    /// name, else the one of that file name (the last part of the path),
    /// letters in any case: a dropped file carries no folder.
    ///
    /// # Errors
    /// `NotFound`, naming the files there are, when none is it.
    pub fn find(&self, name: &str) -> std::io::Result<Vec<u8>> {
        let spelled = name.replace('\\', "/");
        let last = |n: &str| {
            let n = n.replace('\\', "/");
            n.rsplit('/').next().unwrap_or(&n).to_lowercase()
        };
        let want = last(&spelled);
        self.0
            .iter()
            .find(|(n, _)| n.replace('\\', "/") == spelled)
            .or_else(|| self.0.iter().find(|(n, _)| last(n) == want))
            .map(|(_, b)| b.as_ref().clone())
            .ok_or_else(|| {
                let names: Vec<&str> = self.0.iter().map(|(n, _)| n.as_str()).collect();
                std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    if names.is_empty() {
                        "no other file was given with the model".to_owned()
                    } else {
                        format!(
                            "not among the files given with the model ({})",
                            names.join(", ")
                        )
                    },
                )
            })
    }
}

impl Source {
    /// The name to show: the path, or the built-in's name.
    #[must_use]
    pub fn name(&self) -> String {
        match self {
            Source::File(p) => p.display().to_string(),
            Source::Static(n, _) | Source::Bytes(n, _) | Source::BytesWith(n, _, _) => n.clone(),
        }
    }
}

/// How far a load has got, shared with the loading thread.
#[derive(Default)]
pub struct Progress {
    /// Bytes read so far.
    pub done: AtomicU64,
    /// Bytes in all.
    pub total: AtomicU64,
    /// What the load is doing now.
    pub stage: Mutex<&'static str>,
    /// Set when another load replaced this one: it stops and sends nothing.
    pub cancelled: std::sync::atomic::AtomicBool,
}

impl Progress {
    /// Says what the load is doing now.
    pub fn stage(&self, s: &'static str) {
        if let Ok(mut g) = self.stage.lock() {
            *g = s;
        }
    }

    /// The fraction read, and what is being done.
    #[must_use]
    pub fn now(&self) -> (f32, &'static str) {
        let total = self.total.load(Ordering::Relaxed).max(1);
        let done = self.done.load(Ordering::Relaxed);
        let stage = self.stage.lock().map_or("loading", |g| *g);
        ((done as f64 / total as f64) as f32, stage)
    }
}

/// A mesh read and prepared.
pub struct Loaded {
    /// The display name.
    pub name: String,
    /// The polygons as read, kept to recompute normals from.
    pub poly: Arc<PolyMesh>,
    /// The mesh ready to draw in every shading mode, shared with the
    /// thread that builds the inspector's shadow maps.
    pub prepared: Arc<Prepared>,
    /// The reader's warnings, in words.
    pub warnings: Vec<String>,
    /// Reading and building the mesh, milliseconds.
    pub load_ms: f64,
    /// Preparing it (normals, tessellation), milliseconds.
    pub normals_ms: f64,
    /// The normals settings `prepared` was made with.
    pub normals: NormalsSection,
    /// The angle-independent part of the crease normals, kept from the first
    /// recompute on (each later angle then costs only the grouping).
    pub crease: Option<Arc<CreaseSetup>>,
    /// Whether the polygons close a surface facing outwards (then the view
    /// skips back faces when the eye is outside the mesh: the same image, faster).
    pub closure: meshlight_mesh::Closure,
    /// Each stage's steps (on wasm32, the work done between two frames).
    pub steps: Vec<StageSteps>,
    /// A 3D Gaussian Splatting scene: its splats, drawn in place of
    /// `prepared` (then the cloud of their centres, for framing and
    /// picking).
    pub splats: Option<Arc<meshlight_splat::Gaussians>>,
}

/// What a finished job hands back.
pub enum Done {
    /// A mesh read and prepared, or why not.
    Loaded(Box<Result<Loaded, JobError>>),
    /// Normals recomputed for these settings, for the mesh of this generation,
    /// with the crease setup used (to keep for the next angle).
    Normals(
        u64,
        NormalsSection,
        Box<Result<(Prepared, f64), PipelineError>>,
        Option<Arc<CreaseSetup>>,
    ),
    /// A wireframe edge list for the mesh of this generation.
    Wire(u64, Vec<u32>),
}

/// The jobs in flight.
pub struct Jobs {
    tx: Sender<Done>,
    rx: Receiver<Done>,
    /// The load in flight: its name and progress.
    pub loading: Option<(String, Arc<Progress>)>,
    /// Whether a normals recompute is in flight.
    pub normals: bool,
    /// Whether a wireframe edge list is being built.
    pub wire: bool,
}

impl Default for Jobs {
    fn default() -> Jobs {
        Jobs::new()
    }
}

impl Jobs {
    /// No jobs.
    #[must_use]
    pub fn new() -> Jobs {
        let (tx, rx) = channel();
        Jobs {
            tx,
            rx,
            loading: None,
            normals: false,
            wire: false,
        }
    }

    /// Whether any job is in flight.
    #[must_use]
    pub fn pending(&self) -> bool {
        self.loading.is_some() || self.normals || self.wire
    }

    /// The next finished job, if any.
    pub fn poll(&mut self) -> Option<Done> {
        let done = match self.rx.try_recv() {
            Ok(done) => done,
            Err(_) => {
                // Without threads (wasm32), a waiting job runs now.
                run_deferred();
                self.rx.try_recv().ok()?
            }
        };
        match &done {
            Done::Loaded(_) => self.loading = None,
            Done::Normals(..) => self.normals = false,
            Done::Wire(..) => self.wire = false,
        }
        Some(done)
    }

    /// Reads and prepares a mesh for every shading mode. A load still in
    /// flight is cancelled: only the last one opened is shown.
    pub fn load(&mut self, source: Source, scene: &Scene, strict: bool) {
        let progress = Arc::new(Progress::default());
        if let Some((_, old)) = self.loading.replace((source.name(), progress.clone())) {
            old.cancelled.store(true, Ordering::Relaxed);
        }
        let request = LoadRequest {
            source,
            scene: scene.clone(),
            strict,
            slice_bytes: 1 << 20,
        };
        let job = load_job(request, progress, job_pause());
        drive(job, self.tx.clone());
    }

    /// Shows a load whose bytes are still arriving (a file read by a
    /// browser a slice at a time), with the reader's `progress`; the load
    /// proper ([`Jobs::load`]) takes over once they are there. A load in
    /// flight is cancelled, as by [`Jobs::load`].
    pub fn arriving(&mut self, name: String, progress: Arc<Progress>) {
        if let Some((_, old)) = self.loading.replace((name, progress)) {
            old.cancelled.store(true, Ordering::Relaxed);
        }
    }

    /// Recomputes normals from the polygons with `scene.normals`, through
    /// `setup` when it fits (else a new one, made once for the weighting),
    /// keeping the bounding sphere and the textures (with their mipmaps)
    /// found before (`kept`).
    pub fn normals(
        &mut self,
        generation: u64,
        poly: Arc<PolyMesh>,
        scene: &Scene,
        setup: Option<Arc<CreaseSetup>>,
        kept_before: (Sphere, Option<Arc<meshlight_shading::TextureSet>>),
    ) {
        let (sphere, textures) = kept_before;
        self.normals = true;
        let scene = scene.clone();
        let pause = job_pause();
        let kept = (scene.normals.clone(), setup.clone());
        let work = {
            let pause = pause.clone();
            async move {
                let t = Instant::now();
                let (r, setup) =
                    recompute_stepped(&poly, &scene, setup, Some(sphere), textures, &pause).await;
                let r = r.map(|p| (p, t.elapsed().as_secs_f64() * 1000.0));
                Done::Normals(generation, scene.normals, Box::new(r), setup)
            }
        };
        let job = Stepped {
            work: Box::pin(work),
            pause,
            progress: None,
            on_panic: Some(Box::new(move |m| {
                let e = PipelineError::Internal(m);
                Done::Normals(generation, kept.0, Box::new(Err(e)), kept.1)
            })),
            steps: Vec::new(),
        };
        drive(job, self.tx.clone());
    }

    /// Builds the wireframe's edges (polygon edges, each once).
    pub fn wire(&mut self, generation: u64, indices: Arc<Vec<u32>>, source: Option<Arc<Vec<u32>>>) {
        self.wire = true;
        let tx = self.tx.clone();
        spawn(move || {
            let edges = std::panic::catch_unwind(|| {
                crate::wire_edges(&indices, source.as_deref().map(Vec::as_slice))
            })
            .unwrap_or_default();
            let _ = tx.send(Done::Wire(generation, edges));
        });
    }
}

/// The mesh prepared again for new normals settings, and the crease setup
/// that served it (`setup` when its weighting fits, else a new one; when no
/// crease is asked for, `setup` as it was). `sphere`: the one found before.
pub fn recompute(
    poly: &PolyMesh,
    scene: &Scene,
    setup: Option<Arc<CreaseSetup>>,
    sphere: Option<Sphere>,
) -> (Result<Prepared, PipelineError>, Option<Arc<CreaseSetup>>) {
    meshlight_mesh::steps::finish(recompute_stepped(
        poly,
        scene,
        setup,
        sphere,
        None,
        &Pause::never(),
    ))
}

/// [`recompute`] in steps that stop at `pause`'s points.
async fn recompute_stepped(
    poly: &PolyMesh,
    scene: &Scene,
    setup: Option<Arc<CreaseSetup>>,
    sphere: Option<Sphere>,
    textures: Option<Arc<meshlight_shading::TextureSet>>,
    pause: &Pause,
) -> (Result<Prepared, PipelineError>, Option<Arc<CreaseSetup>>) {
    let w = meshlight_pipeline::weighting(scene.normals.weighting);
    let setup =
        match setup {
            Some(s) if s.weighting() == w => Some(s),
            _ if meshlight_pipeline::splits_creases(poly, scene) => Some(Arc::new(
                CreaseSetup::new(poly.positions(), poly.faces(), w),
            )),
            s => s,
        };
    pause.point().await;
    let r = meshlight_pipeline::prepare_stepped(
        Cow::Borrowed(poly),
        scene,
        true,
        true,
        Reuse {
            crease: setup.as_deref(),
            sphere,
            textures: textures.as_ref(),
        },
        &mut Timings::new(),
        pause,
    )
    .await;
    (r, setup)
}

/// How long one step of a job may take on wasm32, where it runs between
/// two frames: the page stays responsive and the progress bar moves.
#[cfg(target_arch = "wasm32")]
const STEP: std::time::Duration = std::time::Duration::from_millis(40);

/// The pause a job runs under here: on a thread, never (the job runs to its
/// end in one go); on wasm32, a [`STEP`] a frame.
fn job_pause() -> Arc<Pause> {
    #[cfg(not(target_arch = "wasm32"))]
    return Arc::new(Pause::never());
    #[cfg(target_arch = "wasm32")]
    Arc::new(Pause::every(STEP))
}

/// What a stage of a load took, in steps between two frames.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StageSteps {
    /// The stage, as the progress names it.
    pub stage: &'static str,
    /// How many steps it took (one where nothing stops).
    pub steps: usize,
    /// The longest of them, milliseconds.
    pub longest_ms: f64,
    /// All of them together, milliseconds.
    pub total_ms: f64,
}

/// A job as a future polled a step at a time ([`Stepped::step`]): a load,
/// or a normals recompute.
struct Stepped {
    work: Pin<Box<dyn Future<Output = Done> + Send>>,
    pause: Arc<Pause>,
    /// The load's progress: its stage names the steps, and a cancelled load
    /// stops.
    progress: Option<Arc<Progress>>,
    /// What a panic (a bug) in the work is answered with.
    on_panic: Option<Box<dyn FnOnce(String) -> Done + Send>>,
    /// Each stage's steps so far, in order.
    steps: Vec<StageSteps>,
}

impl Stepped {
    /// Polls the work for one step: what it hands back once it has ended
    /// (the stages' steps added to a load), or `None`.
    fn step(&mut self) -> Option<Done> {
        let stage = self.progress.as_ref().map_or("", |p| p.now().1);
        let t = Instant::now();
        let polled = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            meshlight_mesh::steps::poll_once(self.work.as_mut(), &self.pause)
        }));
        let ms = t.elapsed().as_secs_f64() * 1000.0;
        match self.steps.last_mut() {
            Some(s) if s.stage == stage => {
                s.steps += 1;
                s.longest_ms = s.longest_ms.max(ms);
                s.total_ms += ms;
            }
            _ => self.steps.push(StageSteps {
                stage,
                steps: 1,
                longest_ms: ms,
                total_ms: ms,
            }),
        }
        let done = match polled {
            Ok(done) => done?,
            Err(p) => {
                let on_panic = self.on_panic.take().expect("a job panics once");
                on_panic(meshlight_pipeline::panic_message(p.as_ref()))
            }
        };
        Some(match done {
            Done::Loaded(mut r) => {
                if let Ok(loaded) = &mut *r {
                    loaded.steps = std::mem::take(&mut self.steps);
                }
                Done::Loaded(r)
            }
            d => d,
        })
    }

    fn cancelled(&self) -> bool {
        self.progress
            .as_ref()
            .is_some_and(|p| p.cancelled.load(Ordering::Relaxed))
    }
}

/// Runs `job` to its end: on a thread of its own, or on wasm32 a step per
/// frame ([`spawn`] again after each). A cancelled load stops at its next
/// step and sends nothing.
fn drive(mut job: Stepped, tx: Sender<Done>) {
    spawn(move || {
        loop {
            if job.cancelled() {
                return;
            }
            if let Some(done) = job.step() {
                let _ = tx.send(done);
                return;
            }
            if job.pause.stepped() {
                return drive(job, tx);
            }
        }
    });
}

/// What a load reads, and how.
struct LoadRequest {
    source: Source,
    scene: Scene,
    /// Strict reading: warnings are errors.
    strict: bool,
    /// The body a stepped read takes between two looks at the clock.
    slice_bytes: usize,
}

/// A load as a stepped job: reading (in steps when the bytes are in memory
/// and the pause stops), building the mesh, orienting it, and preparing it.
/// The progress names the stage under way.
fn load_job(request: LoadRequest, progress: Arc<Progress>, pause: Arc<Pause>) -> Stepped {
    progress.stage("reading");
    let name = request.source.name();
    let work = load(request, progress.clone(), pause.clone());
    Stepped {
        work: Box::pin(async move { Done::Loaded(Box::new(work.await)) }),
        pause,
        progress: Some(progress),
        on_panic: Some(Box::new(move |m| {
            Done::Loaded(Box::new(Err(JobError::Mesh {
                name,
                source: PipelineError::Internal(m),
            })))
        })),
        steps: Vec::new(),
    }
}

/// The load's work ([`load_job`]).
async fn load(
    request: LoadRequest,
    progress: Arc<Progress>,
    pause: Arc<Pause>,
) -> Result<Loaded, JobError> {
    let LoadRequest {
        source,
        scene,
        strict,
        slice_bytes,
    } = request;
    let name = source.name();
    let started = Instant::now();
    let mesh_error = |source| JobError::Mesh {
        name: name.clone(),
        source,
    };
    if let Some(g) = read_splats(&source, strict, &progress)? {
        return splat_loaded(name, g, &scene, started);
    }
    let ((header, ply, warnings), notes) =
        read(source, strict, &progress, &pause, slice_bytes).await?;
    // The source (and a file's bytes in memory) is let go of now.
    let mut warnings: Vec<String> = warnings.iter().map(ToString::to_string).collect();
    warnings.extend(notes);
    warnings.extend(meshlight_pipeline::check_positions(&header).map_err(mesh_error)?);
    drop(header);
    progress.stage("building the mesh");
    pause.point().await;
    let (poly, skipped) = PolyMesh::from_ply_skipping_non_finite(ply)
        .map_err(|e| mesh_error(PipelineError::Mesh(e)))?;
    if skipped.vertices > 0 {
        warnings.push(format!(
            "{} vertices with a non-finite position skipped, with the {} faces that use them",
            skipped.vertices, skipped.faces
        ));
    }
    pause.point().await;
    let (mut poly, origin) = meshlight_pipeline::skip_origin_points(poly, &scene);
    warnings.extend(meshlight_pipeline::origin_note(origin));
    let load_ms = started.elapsed().as_secs_f64() * 1000.0;
    progress.stage("checking the surface");
    pause.point().await;
    // Orienting finds the closure of the oriented surface in the same edge
    // pass; with "keep", the file's surface is checked as it is.
    let plan =
        meshlight_pipeline::orient_stepped(&mut poly, &scene, &mut Timings::new(), &pause).await;
    let orientation = plan.as_ref().map(|p| p.report);
    let closure = match plan {
        Some(p) => p.closure,
        None => {
            pause.point().await;
            meshlight_mesh::closure(poly.positions(), poly.faces())
        }
    };
    progress.stage("computing normals");
    pause.point().await;
    let t = Instant::now();
    let mut prepared = meshlight_pipeline::prepare_stepped(
        Cow::Borrowed(&poly),
        &scene,
        true,
        true,
        Reuse::default(),
        &mut Timings::new(),
        &pause,
    )
    .await
    .map_err(mesh_error)?;
    prepared.report.orientation = orientation;
    warnings.extend(orientation.and_then(|o| meshlight_pipeline::orientation_note(&o)));
    Ok(Loaded {
        name: name.clone(),
        poly: Arc::new(poly),
        prepared: Arc::new(prepared),
        warnings,
        load_ms,
        normals_ms: t.elapsed().as_secs_f64() * 1000.0,
        normals: scene.normals.clone(),
        crease: None,
        closure,
        steps: Vec::new(),
        splats: None,
    })
}

/// A splat scene read whole, with its warnings, when the source's header
/// declares one (`None`: it is read as a mesh).
fn read_splats(
    source: &Source,
    strict: bool,
    progress: &Progress,
) -> Result<Option<(meshlight_splat::Gaussians, Vec<String>)>, JobError> {
    let name = source.name();
    let opts = ReadOptions::new().with_strict(strict);
    let file;
    let bytes: &[u8] = match source {
        Source::Static(_, b) => b,
        Source::Bytes(_, b) | Source::BytesWith(_, b, _) => b.as_slice(),
        Source::File(p) => {
            file = FileBytes::open(p)?;
            &file
        }
    };
    if !meshlight_pipeline::splats::declares_splats(bytes, &opts) {
        return Ok(None);
    }
    progress.total.store(bytes.len() as u64, Ordering::Relaxed);
    let (g, warnings) =
        meshlight_pipeline::splats::read_gaussians(bytes, &opts).map_err(|e| match e {
            PipelineError::Ply(p) => JobError::from(p.with_path(&name)),
            other => JobError::Mesh {
                name: name.clone(),
                source: other,
            },
        })?;
    progress.done.store(bytes.len() as u64, Ordering::Relaxed);
    Ok(Some((
        g,
        warnings.iter().map(ToString::to_string).collect(),
    )))
}

/// A splat scene as the viewer shows it: the splats, and the cloud of
/// their centres (no normals: none are estimated) to frame and pick.
fn splat_loaded(
    name: String,
    (g, mut warnings): (meshlight_splat::Gaussians, Vec<String>),
    scene: &Scene,
    started: Instant,
) -> Result<Loaded, JobError> {
    let mesh_error = |source| JobError::Mesh {
        name: name.clone(),
        source,
    };
    let ply = meshlight_ply::PlyMesh {
        positions: g.means.iter().map(|p| p.to_array()).collect(),
        ..meshlight_ply::PlyMesh::default()
    };
    let (poly, skipped) = PolyMesh::from_ply_skipping_non_finite(ply)
        .map_err(|e| mesh_error(PipelineError::Mesh(e)))?;
    if skipped.vertices > 0 {
        warnings.push(format!(
            "{} splats with a non-finite centre are not drawn",
            skipped.vertices
        ));
    }
    let load_ms = started.elapsed().as_secs_f64() * 1000.0;
    let t = Instant::now();
    let mut cloud = scene.clone();
    cloud.normals.estimate = meshlight_scene::Auto::Off;
    let mut prepared = meshlight_pipeline::prepare(poly.clone(), &cloud, &mut Timings::new())
        .map_err(mesh_error)?;
    // Framed as `render` frames it (stray splats do not shrink the scene).
    prepared.sphere = meshlight_pipeline::splats::splat_sphere(&g);
    Ok(Loaded {
        name,
        poly: Arc::new(poly),
        prepared: Arc::new(prepared),
        warnings,
        load_ms,
        normals_ms: t.elapsed().as_secs_f64() * 1000.0,
        normals: cloud.normals,
        crease: None,
        closure: meshlight_mesh::Closure {
            closed: false,
            volume: 0.0,
            pieces: 0,
            inward_pieces: 0,
        },
        steps: Vec::new(),
        splats: Some(Arc::new(g)),
    })
}

/// What reading a PLY gives: its header, the mesh view and the warnings.
type ReadPly = (
    meshlight_ply::Header,
    meshlight_ply::PlyMesh,
    Vec<meshlight_ply::Warning>,
);

/// Reads a file of another format than PLY (OBJ, STL, OFF) whole, with
/// its side files read by `side`; its notes join the warnings.
fn read_foreign(
    bytes: &[u8],
    name: &str,
    side: meshlight_formats::SideFiles<'_>,
    opts: &ReadOptions<'_>,
) -> Result<(ReadPly, Vec<String>), JobError> {
    match meshlight_formats::read_mesh(bytes, Some(name), side, opts) {
        Ok(l) => {
            let mut notes = l.notes;
            notes.extend(l.left_out);
            Ok(((l.header, l.mesh, l.warnings), notes))
        }
        Err(meshlight_formats::Error::Ply(e)) => Err(e.into()),
        Err(meshlight_formats::Error::Foreign(e)) => Err(e.into()),
    }
}

/// Reads the source's PLY: a slice of the body at a time when its bytes
/// are in memory and the pause stops, else in one go (a file through a
/// map). The source is let go of at the end.
async fn read(
    source: Source,
    strict: bool,
    progress: &Progress,
    pause: &Pause,
    slice_bytes: usize,
) -> Result<(ReadPly, Vec<String>), JobError> {
    let name = source.name();
    let opts = ReadOptions::new().with_strict(strict);
    let (bytes, sides): (&[u8], Option<&SideSet>) = match &source {
        Source::Static(_, b) => (b, None),
        Source::Bytes(_, b) => (b.as_slice(), None),
        Source::BytesWith(_, b, s) => (b.as_slice(), Some(s)),
        Source::File(p) => return read_file(p, &opts, progress),
    };
    // A PLY that names a texture given with it goes through the formats'
    // reader too, which reads the image.
    if through_formats(bytes, &name, &opts, sides.is_some()) {
        progress.total.store(bytes.len() as u64, Ordering::Relaxed);
        let find = |n: &str| match sides {
            Some(s) => s.find(n),
            None => meshlight_formats::no_side_files(n),
        };
        let read = read_foreign(bytes, &name, &find, &opts)?;
        progress.done.store(bytes.len() as u64, Ordering::Relaxed);
        return Ok(read);
    }
    progress.total.store(bytes.len() as u64, Ordering::Relaxed);
    let read = if pause.stepped() {
        let mut read =
            meshlight_ply::SteppedRead::new(bytes, &opts).map_err(|e| e.with_path(&name))?;
        while !read
            .step(bytes, slice_bytes)
            .map_err(|e| e.with_path(&name))?
        {
            progress
                .done
                .store(read.progress(bytes).0, Ordering::Relaxed);
            pause.point().await;
        }
        read.finish(bytes)
    } else {
        read_all(bytes, &opts, progress)
    };
    let read = read.map_err(|e| e.with_path(&name))?;
    progress.done.store(bytes.len() as u64, Ordering::Relaxed);
    Ok((read, Vec::new()))
}

/// A whole PLY from bytes, its progress told as it goes.
fn read_all(
    bytes: &[u8],
    opts: &ReadOptions<'_>,
    progress: &Progress,
) -> Result<ReadPly, meshlight_ply::Error> {
    let cb = |done: u64, _total: u64| progress.done.store(done, Ordering::Relaxed);
    meshlight_ply::read_mesh(bytes, &(*opts).with_progress(&cb))
}

/// Whether `bytes` are read by the formats' reader: another format than
/// PLY, or (when its side files can be read) a PLY whose header names a
/// texture, which that reader reads with it.
fn through_formats(bytes: &[u8], name: &str, opts: &ReadOptions<'_>, side_files: bool) -> bool {
    if meshlight_formats::detect(bytes, Some(name)) != meshlight_formats::Format::Ply {
        return true;
    }
    side_files
        && meshlight_ply::read_header(bytes, opts)
            .is_ok_and(|(h, _)| meshlight_formats::names_textures(&h))
}

/// A whole PLY file, read through a map.
fn read_file(
    path: &std::path::Path,
    opts: &ReadOptions<'_>,
    progress: &Progress,
) -> Result<(ReadPly, Vec<String>), JobError> {
    let file = FileBytes::open(path)?;
    progress.total.store(file.len() as u64, Ordering::Relaxed);
    let name = path.display().to_string();
    // A PLY that names a texture goes through the formats' reader, which
    // reads the image beside it.
    let read = if through_formats(&file, &name, opts, true) {
        read_foreign(&file, &name, &meshlight_formats::beside(path), opts)?
    } else {
        (
            read_all(&file, opts, progress).map_err(|e| e.with_path(&name))?,
            Vec::new(),
        )
    };
    progress.done.store(file.len() as u64, Ordering::Relaxed);
    Ok(read)
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use glam::Vec3;
    use meshlight_mesh::{PolyMesh, VertexAttributes};
    use meshlight_scene::{Scene, WeightingKind};

    use meshlight_pipeline::{Prepared, Timings};

    use meshlight_mesh::steps::Pause;

    use super::{Done, LoadRequest, Progress, Source, load_job, recompute};

    /// A lumpy closed surface (a sphere with ridges), triangles, with colours.
    fn lumpy() -> PolyMesh {
        let (rows, cols) = (30usize, 40usize);
        let mut p = Vec::new();
        for i in 0..=rows {
            let t = std::f32::consts::PI * i as f32 / rows as f32;
            for j in 0..cols {
                let f = std::f32::consts::TAU * j as f32 / cols as f32;
                let r = 1.0 + 0.15 * ((5.0 * f).sin() * (3.0 * t).cos()).signum();
                p.push(Vec3::new(t.sin() * f.cos(), t.sin() * f.sin(), t.cos()) * r);
            }
        }
        let at = |i: usize, j: usize| (i * cols + j % cols) as u32;
        let mut idx = Vec::new();
        for i in 0..rows {
            for j in 0..cols {
                idx.extend([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
                idx.extend([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
            }
        }
        let colors = (0..p.len()).map(|k| [k as u8, 0, 0, 255]).collect();
        let attributes = VertexAttributes {
            colors: Some(colors),
            ..VertexAttributes::default()
        };
        PolyMesh::from_triangles(p, idx, attributes).expect("mesh")
    }

    fn fresh(poly: &PolyMesh, scene: &Scene) -> Prepared {
        let owned = std::borrow::Cow::Owned(poly.clone());
        meshlight_pipeline::prepare_with(
            owned,
            scene,
            true,
            true,
            meshlight_pipeline::Reuse::default(),
            &mut Timings::new(),
        )
        .expect("prepare")
    }

    fn same(a: &Prepared, b: &Prepared) -> bool {
        a.tri.positions == b.tri.positions
            && a.tri.indices == b.tri.indices
            && a.tri.attributes.colors == b.tri.attributes.colors
            && a.normals == b.normals
            && a.sphere == b.sphere
    }

    /// A slider: each angle through the kept setup gives what a fresh prepare
    /// gives, the setup is made once per weighting, and it is kept while the
    /// angle is 180 (no crease).
    #[test]
    fn recompute_through_a_kept_setup_matches_a_fresh_prepare() {
        let poly = lumpy();
        let mut scene = Scene::default();
        let mut setup = None;
        let mut made = 0;
        let sphere = fresh(&poly, &scene).sphere;
        for (w, degrees) in [
            (WeightingKind::Area, 60.0),
            (WeightingKind::Area, 10.0),
            (WeightingKind::Area, 180.0),
            (WeightingKind::Area, 0.0),
            (WeightingKind::Angle, 30.0),
            (WeightingKind::Angle, 90.0),
        ] {
            scene.normals.weighting = w;
            scene.normals.crease = degrees;
            let before = setup.clone();
            let (r, s) = recompute(&poly, &scene, setup, Some(sphere));
            let s: Option<Arc<_>> = s;
            if let (Some(a), Some(b)) = (&before, &s)
                && !Arc::ptr_eq(a, b)
            {
                made += 1;
            }
            if before.is_none() && s.is_some() {
                made += 1;
            }
            let ours = r.expect("recompute");
            assert!(same(&ours, &fresh(&poly, &scene)), "{w:?} {degrees}");
            let split = ours.tri.positions.len() > poly.positions().len();
            // The ridges split at small angles; 180 never splits.
            if degrees <= 10.0 || degrees >= 180.0 {
                assert_eq!(split, degrees <= 10.0, "{w:?} {degrees}: splits");
            }
            setup = s;
        }
        assert_eq!(made, 2, "one setup per weighting");
    }

    /// Runs a load to its end, in steps of `slice` (`None`: in one go, as
    /// on a thread), checking the progress as it goes: the loaded mesh, or
    /// the error's text, and the steps taken.
    fn run_load(
        source: Source,
        slice: Option<std::time::Duration>,
    ) -> (Result<super::Loaded, String>, usize) {
        let progress = Arc::new(Progress::default());
        let kept = source.clone();
        let mut let_go = 0;
        let mut stages = Vec::new();
        let pause = slice.map_or_else(Pause::never, Pause::every);
        let request = LoadRequest {
            source,
            scene: Scene::default(),
            strict: false,
            slice_bytes: 4096,
        };
        let mut job = load_job(request, progress.clone(), Arc::new(pause));
        let mut last = 0.0;
        for n in 1.. {
            let (done, stage) = progress.now();
            if stages.last() != Some(&stage) {
                stages.push(stage);
            }
            if let Some(done) = job.step() {
                let Done::Loaded(r) = done else {
                    panic!("a load ends in a mesh")
                };
                assert!(
                    r.is_err() || slice.is_none() || let_go > 2,
                    "seen after parsing: {let_go}"
                );
                // The progress named each stage as it ran.
                let all = [
                    "reading",
                    "building the mesh",
                    "checking the surface",
                    "computing normals",
                ];
                assert!(r.is_err() || slice.is_none() || stages == all, "{stages:?}");
                if let Ok(l) = &*r {
                    let named: Vec<_> = l.steps.iter().map(|s| s.stage).collect();
                    assert_eq!(named, stages, "the steps' stages");
                    assert_eq!(l.steps.iter().map(|s| s.steps).sum::<usize>(), n);
                }
                return (r.map_err(|e| crate::error_chain(&e)), n);
            }
            let (done, stage) = (progress.now().0.max(done), stage);
            assert!(
                done >= last && done <= 1.0,
                "progress went from {last} to {done}"
            );
            last = done;
            if let (Source::Bytes(_, b), true) = (&kept, stage != "reading") {
                // Parsed: the load no longer holds the file's bytes.
                assert_eq!(Arc::strong_count(b), 2, "the caller's and ours");
                let_go += 1;
            }
        }
        unreachable!()
    }

    /// A browser's load (bytes in memory, each stage cut into steps) gives
    /// what a thread's gives, and lets go of the file's bytes once they are
    /// parsed; a malformed file fails the same way.
    #[test]
    fn a_load_in_steps_gives_what_a_whole_load_gives() {
        let bunny =
            std::fs::read(meshlight_testkit::corpus("stanford/bun_zipper.ply")).expect("bunny");
        let bytes = Arc::new(bunny);
        let source = || Source::Bytes("bunny".into(), bytes.clone());
        let slice = Some(std::time::Duration::ZERO);
        let (whole, one) = run_load(source(), None);
        let (stepped, many) = run_load(source(), slice);
        let (whole, stepped) = (whole.expect("whole"), stepped.expect("stepped"));
        // Nothing stops on a thread.
        assert_eq!(one, 1, "steps");
        // 3 MB at 4 KiB a step.
        assert!(many > 700, "{many} steps");
        // Every stage after the read is cut too: the bunny's 69K faces are
        // oriented in three groups of chunks, then numbered, planned and
        // turned; the normals' crease has four passes before the grouping.
        for (stage, least) in [
            ("building the mesh", 2),
            ("checking the surface", 6),
            ("computing normals", 8),
        ] {
            let s = stepped.steps.iter().find(|s| s.stage == stage);
            let steps = s.map_or(0, |s| s.steps);
            assert!(steps >= least, "{stage}: {steps} steps");
        }
        assert_eq!(
            Arc::strong_count(&bytes),
            1,
            "the file's bytes were let go of"
        );
        assert_eq!(whole.poly.positions(), stepped.poly.positions());
        assert_eq!(whole.poly.faces().indices(), stepped.poly.faces().indices());
        assert_eq!(whole.closure, stepped.closure);
        assert_eq!(
            whole.prepared.report.orientation,
            stepped.prepared.report.orientation
        );
        assert!(same(&whole.prepared, &stepped.prepared));
        assert_eq!(whole.warnings, stepped.warnings);
        let bad = std::fs::read(meshlight_testkit::corpus(
            "malformed/plyodine_ply_ascii_entry_bad_float.ply",
        ))
        .expect("malformed file");
        let bad = Arc::new(bad);
        let source = || Source::Bytes("bad.ply".into(), bad.clone());
        let (e1, _) = run_load(source(), None);
        let (e2, _) = run_load(source(), slice);
        let e1 = e1.err().expect("an error");
        assert!(e1.contains("bad.ply") && e1.contains("line"), "{e1}");
        assert_eq!(Some(e1), e2.err());
    }

    /// A normals recompute in steps (a crease slider in the browser) gives
    /// what one in one go gives.
    #[test]
    fn a_recompute_in_steps_gives_what_a_whole_one_gives() {
        let poly = lumpy();
        let mut scene = Scene::default();
        scene.normals.crease = 20.0;
        let (whole, _) = recompute(&poly, &scene, None, None);
        let pause = Pause::every(std::time::Duration::ZERO);
        let (stepped, setup) = meshlight_mesh::steps::finish(super::recompute_stepped(
            &poly, &scene, None, None, None, &pause,
        ));
        assert!(setup.is_some(), "a crease setup was made");
        assert!(pause.stops() >= 5, "{} stops", pause.stops());
        assert!(same(&whole.expect("whole"), &stepped.expect("stepped")));
    }

    /// An OBJ dropped with its MTL and texture finds them by file name
    /// (the MTL spells the image with a folder and a backslash); dropped
    /// alone, it is drawn plain and the missing MTL is said.
    #[test]
    fn a_model_dropped_with_its_files_finds_them_by_name() {
        let obj = b"mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nusemtl t\nf 1/1 2/2 3/3\n";
        let mtl = b"newmtl t\nKd 1 1 1\nmap_Kd maps\\T.png\n";
        let png = meshlight_formats::texture::png_v_up(&meshlight_ply::TextureImage {
            name: "t".into(),
            width: 1,
            height: 1,
            rgba: vec![10, 200, 30, 255],
            v_up: true,
        })
        .unwrap();
        let sides = super::SideSet(Arc::new(vec![
            ("m.mtl".to_owned(), Arc::new(mtl.to_vec())),
            ("t.png".to_owned(), Arc::new(png)),
        ]));
        let bytes = Arc::new(obj.to_vec());
        let (r, _) = run_load(
            Source::BytesWith("q.obj".into(), bytes.clone(), sides),
            None,
        );
        let l = r.expect("loads");
        let set = l.prepared.textures.as_ref().expect("textured");
        assert_eq!(set.textures.len(), 1);
        assert!(
            l.warnings.iter().all(|w| !w.contains("m.mtl")),
            "{:?}",
            l.warnings
        );
        let (r, _) = run_load(Source::Bytes("q.obj".into(), bytes), None);
        let l = r.expect("loads");
        assert!(l.prepared.textures.is_none());
        assert!(
            l.warnings.iter().any(|w| w.contains("m.mtl")),
            "{:?}",
            l.warnings
        );
        // The names there are are said when one is missing.
        let only = super::SideSet(Arc::new(vec![("x.bin".to_owned(), Arc::new(Vec::new()))]));
        let e = only.find("m.mtl").unwrap_err().to_string();
        assert!(e.contains("x.bin"), "{e}");
    }

    /// A file without x and y is an error in the viewer too (whole and in
    /// steps), not a dot at the origin.
    #[test]
    fn a_vertex_element_without_positions_fails_to_load() {
        let text = b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float confidence\nend_header\n1\n2\n3\n";
        let bytes = Arc::new(text.to_vec());
        for slice in [None, Some(std::time::Duration::ZERO)] {
            let (r, _) = run_load(Source::Bytes("c.ply".into(), bytes.clone()), slice);
            let e = r.err().expect("an error");
            assert!(e.contains("c.ply") && e.contains("has no x y z"), "{e}");
        }
    }
}
