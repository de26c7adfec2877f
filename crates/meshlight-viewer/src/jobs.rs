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
}

impl Source {
    /// The name to show: the path, or the built-in's name.
    #[must_use]
    pub fn name(&self) -> String {
        match self {
            Source::File(p) => p.display().to_string(),
            Source::Static(n, _) | Source::Bytes(n, _) => n.clone(),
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
        drive(
            LoadSteps::new(source, scene.clone(), strict, progress),
            self.tx.clone(),
        );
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
    /// keeping the bounding `sphere` found before.
    pub fn normals(
        &mut self,
        generation: u64,
        poly: Arc<PolyMesh>,
        scene: &Scene,
        setup: Option<Arc<CreaseSetup>>,
        sphere: Sphere,
    ) {
        self.normals = true;
        let tx = self.tx.clone();
        let scene = scene.clone();
        spawn(move || {
            let t = Instant::now();
            let kept = setup.clone();
            let (r, setup) = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                recompute(&poly, &scene, setup, Some(sphere))
            }))
            .unwrap_or_else(|p| {
                let e = PipelineError::Internal(meshlight_pipeline::panic_message(p.as_ref()));
                (Err(e), kept)
            });
            let r = r.map(|p| (p, t.elapsed().as_secs_f64() * 1000.0));
            let _ = tx.send(Done::Normals(generation, scene.normals, Box::new(r), setup));
        });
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
    let w = meshlight_pipeline::weighting(scene.normals.weighting);
    let setup =
        match setup {
            Some(s) if s.weighting() == w => Some(s),
            _ if meshlight_pipeline::splits_creases(poly, scene) => Some(Arc::new(
                CreaseSetup::new(poly.positions(), poly.faces(), w),
            )),
            s => s,
        };
    let r = meshlight_pipeline::prepare_with(
        Cow::Borrowed(poly),
        scene,
        true,
        true,
        Reuse {
            crease: setup.as_deref(),
            sphere,
        },
        &mut Timings::new(),
    );
    (r, setup)
}

/// How long one step of a load may take on wasm32, where it runs between
/// two frames: the page stays responsive and the progress bar moves.
#[cfg(target_arch = "wasm32")]
const STEP: std::time::Duration = std::time::Duration::from_millis(40);

/// Runs `steps` to its end: on a thread of its own, or on wasm32 a step per
/// frame ([`spawn`] again after each). A cancelled load stops at its next
/// step and sends nothing.
fn drive(mut steps: LoadSteps, tx: Sender<Done>) {
    spawn(move || {
        #[cfg(not(target_arch = "wasm32"))]
        let slice = None;
        #[cfg(target_arch = "wasm32")]
        let slice = Some(STEP);
        loop {
            if steps.progress.cancelled.load(Ordering::Relaxed) {
                return;
            }
            if let Some(r) = steps.step_caught(slice) {
                let _ = tx.send(Done::Loaded(Box::new(r)));
                return;
            }
            if slice.is_some() {
                return drive(steps, tx);
            }
        }
    });
}

/// A load as a sequence of steps: reading (on wasm32 a slice of the body
/// at a time), building the mesh, orienting it, and preparing it. The
/// progress names the step to come (what a page shows between two steps,
/// and while the next one runs).
struct LoadSteps {
    /// The bytes' owner, let go of once parsed.
    source: Option<Source>,
    name: String,
    scene: Scene,
    strict: bool,
    progress: Arc<Progress>,
    started: Instant,
    load_ms: f64,
    warnings: Vec<String>,
    stage: Stage,
    /// Bytes of the body a stepped read takes between two looks at the clock.
    slice_bytes: usize,
}

enum Stage {
    Read,
    Reading(Box<meshlight_ply::SteppedRead>),
    Build(Box<meshlight_ply::PlyMesh>),
    Orient(Box<PolyMesh>),
    Prepare(
        Box<PolyMesh>,
        Option<meshlight_mesh::Orientation>,
        meshlight_mesh::Closure,
    ),
    Over,
}

impl LoadSteps {
    fn new(source: Source, scene: Scene, strict: bool, progress: Arc<Progress>) -> LoadSteps {
        progress.stage("reading");
        LoadSteps {
            name: source.name(),
            source: Some(source),
            scene,
            strict,
            progress,
            started: Instant::now(),
            load_ms: 0.0,
            warnings: Vec::new(),
            stage: Stage::Read,
            slice_bytes: 1 << 20,
        }
    }

    /// [`LoadSteps::step`], with a panic (a bug) answered as an error, so
    /// the window never waits on a load that died.
    fn step_caught(
        &mut self,
        slice: Option<std::time::Duration>,
    ) -> Option<Result<Loaded, JobError>> {
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.step(slice)))
            .unwrap_or_else(|p| {
                Some(Err(JobError::Mesh {
                    name: self.name.clone(),
                    source: PipelineError::Internal(meshlight_pipeline::panic_message(p.as_ref())),
                }))
            })
            .inspect(|_| self.stage = Stage::Over)
    }

    /// Does the next stage, or with `slice` on a stepped read, reads for
    /// about that long: the mesh (or the error) once done.
    fn step(&mut self, slice: Option<std::time::Duration>) -> Option<Result<Loaded, JobError>> {
        self.advance(slice).transpose()
    }

    fn advance(&mut self, slice: Option<std::time::Duration>) -> Result<Option<Loaded>, JobError> {
        let progress = &self.progress;
        let name = &self.name;
        let mesh_error = |e| JobError::Mesh {
            name: name.clone(),
            source: PipelineError::Mesh(e),
        };
        match std::mem::replace(&mut self.stage, Stage::Over) {
            Stage::Read => {
                let source = self.source.as_ref().expect("kept until parsed");
                let opts = ReadOptions::new().with_strict(self.strict);
                let in_memory = match source {
                    Source::Static(_, b) => Some(*b),
                    Source::Bytes(_, b) => Some(b.as_slice()),
                    Source::File(_) => None,
                };
                if let (Some(bytes), Some(_)) = (in_memory, slice) {
                    progress.total.store(bytes.len() as u64, Ordering::Relaxed);
                    let read = meshlight_ply::SteppedRead::new(bytes, &opts)
                        .map_err(|e| e.with_path(name))?;
                    self.stage = Stage::Reading(Box::new(read));
                    return Ok(None);
                }
                let file;
                let bytes: &[u8] = match (source, in_memory) {
                    (_, Some(b)) => b,
                    (Source::File(p), None) => {
                        file = FileBytes::open(p)?;
                        &file
                    }
                    _ => unreachable!("a source is in memory or a file"),
                };
                progress.total.store(bytes.len() as u64, Ordering::Relaxed);
                let cb = |done: u64, _total: u64| progress.done.store(done, Ordering::Relaxed);
                let opts = opts.with_progress(&cb);
                let (header, ply, warnings) =
                    meshlight_ply::read_mesh(bytes, &opts).map_err(|e| e.with_path(name))?;
                self.read(&header, ply, &warnings, bytes.len())?;
            }
            Stage::Reading(mut read) => {
                let source = self.source.as_ref().expect("kept until parsed");
                let bytes: &[u8] = match source {
                    Source::Static(_, b) => b,
                    Source::Bytes(_, b) => b,
                    Source::File(_) => unreachable!("only bytes in memory are read in steps"),
                };
                let t = Instant::now();
                let slice = slice.unwrap_or_default();
                loop {
                    let done = read
                        .step(bytes, self.slice_bytes)
                        .map_err(|e| e.with_path(name))?;
                    progress
                        .done
                        .store(read.progress(bytes).0, Ordering::Relaxed);
                    if done {
                        let (header, ply, warnings) =
                            read.finish(bytes).map_err(|e| e.with_path(name))?;
                        self.read(&header, ply, &warnings, bytes.len())?;
                        break;
                    }
                    if t.elapsed() >= slice {
                        self.stage = Stage::Reading(read);
                        break;
                    }
                }
            }
            Stage::Build(ply) => {
                let (poly, skipped) =
                    PolyMesh::from_ply_skipping_non_finite(*ply).map_err(mesh_error)?;
                if skipped.vertices > 0 {
                    self.warnings.push(format!(
                        "{} vertices with a non-finite position skipped, with the {} faces that use them",
                        skipped.vertices, skipped.faces
                    ));
                }
                let (poly, origin) = meshlight_pipeline::skip_origin_points(poly, &self.scene);
                self.warnings
                    .extend(meshlight_pipeline::origin_note(origin));
                self.load_ms = self.started.elapsed().as_secs_f64() * 1000.0;
                progress.stage("checking the surface");
                self.stage = Stage::Orient(Box::new(poly));
            }
            Stage::Orient(mut poly) => {
                // Orienting finds the closure of the oriented surface in the same edge
                // pass; with "keep", the file's surface is checked as it is.
                let plan = meshlight_pipeline::orient(&mut poly, &self.scene, &mut Timings::new());
                let orientation = plan.as_ref().map(|p| p.report);
                let closure = plan.map_or_else(
                    || meshlight_mesh::closure(poly.positions(), poly.faces()),
                    |p| p.closure,
                );
                progress.stage("computing normals");
                self.stage = Stage::Prepare(poly, orientation, closure);
            }
            Stage::Prepare(poly, orientation, closure) => {
                let t = Instant::now();
                let mut prepared = meshlight_pipeline::prepare_with(
                    Cow::Borrowed(&*poly),
                    &self.scene,
                    true,
                    true,
                    Reuse::default(),
                    &mut Timings::new(),
                )
                .map_err(|source| JobError::Mesh {
                    name: name.clone(),
                    source,
                })?;
                prepared.report.orientation = orientation;
                let mut warnings = std::mem::take(&mut self.warnings);
                warnings.extend(orientation.and_then(|o| meshlight_pipeline::orientation_note(&o)));
                return Ok(Some(Loaded {
                    name: name.clone(),
                    poly: Arc::from(poly),
                    prepared: Arc::new(prepared),
                    warnings,
                    load_ms: self.load_ms,
                    normals_ms: t.elapsed().as_secs_f64() * 1000.0,
                    normals: self.scene.normals.clone(),
                    crease: None,
                    closure,
                }));
            }
            Stage::Over => {}
        }
        Ok(None)
    }

    /// The body is read: the bytes are let go of, and the mesh is built
    /// next, once its positions are known to be there.
    fn read(
        &mut self,
        header: &meshlight_ply::Header,
        ply: meshlight_ply::PlyMesh,
        warnings: &[meshlight_ply::Warning],
        len: usize,
    ) -> Result<(), JobError> {
        self.progress.done.store(len as u64, Ordering::Relaxed);
        self.source = None;
        self.warnings = warnings.iter().map(ToString::to_string).collect();
        let note =
            meshlight_pipeline::check_positions(header).map_err(|source| JobError::Mesh {
                name: self.name.clone(),
                source,
            })?;
        self.warnings.extend(note);
        self.progress.stage("building the mesh");
        self.stage = Stage::Build(Box::new(ply));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use glam::Vec3;
    use meshlight_mesh::{PolyMesh, VertexAttributes};
    use meshlight_scene::{Scene, WeightingKind};

    use meshlight_pipeline::{Prepared, Timings};

    use super::{LoadSteps, Progress, Source, recompute};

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

    /// Runs a load to its end, in steps of `slice` (`None`: a stage a step,
    /// as on a thread), checking the progress as it goes: the loaded mesh,
    /// or the error's text, and the steps taken.
    fn run_load(
        source: Source,
        slice: Option<std::time::Duration>,
    ) -> (Result<super::Loaded, String>, usize) {
        let progress = Arc::new(Progress::default());
        let kept = source.clone();
        let mut let_go = 0;
        let mut stages = Vec::new();
        let mut steps = LoadSteps::new(source, Scene::default(), false, progress.clone());
        steps.slice_bytes = 4096;
        let mut last = 0.0;
        stages.push(progress.now().1);
        for n in 1.. {
            if let Some(r) = steps.step_caught(slice) {
                assert!(r.is_err() || let_go == 2, "seen after parsing: {let_go}");
                // Between two steps the progress names the next one.
                let all = [
                    "reading",
                    "building the mesh",
                    "checking the surface",
                    "computing normals",
                ];
                assert!(r.is_err() || stages == all, "{stages:?}");
                return (r.map_err(|e| crate::error_chain(&e)), n);
            }
            let (done, stage) = progress.now();
            if stages.last() != Some(&stage) {
                stages.push(stage);
            }
            assert!(
                done >= last && done <= 1.0,
                "progress went from {last} to {done}"
            );
            last = done;
            if let (Source::Bytes(_, b), super::Stage::Build(_) | super::Stage::Orient(_)) =
                (&kept, &steps.stage)
            {
                // Parsed: the load no longer holds the file's bytes.
                assert_eq!(Arc::strong_count(b), 2, "the caller's and ours");
                let_go += 1;
            }
        }
        unreachable!()
    }

    /// A browser's load (bytes in memory, read a slice a step) gives what a
    /// thread's gives, in many steps, and lets go of the file's bytes once
    /// they are parsed; a malformed file fails the same way.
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
        // Read, then build, orient and prepare: a stage a step.
        assert_eq!(one, 4, "stages");
        // 3 MB at 4 KiB a step.
        assert!(many > 700, "{many} steps");
        assert_eq!(
            Arc::strong_count(&bytes),
            1,
            "the file's bytes were let go of"
        );
        assert_eq!(whole.poly.positions(), stepped.poly.positions());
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
