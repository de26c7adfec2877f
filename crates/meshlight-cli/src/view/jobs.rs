//! The viewer's background work: loading a mesh (with progress), recomputing
//! normals when the crease or weighting changes, and building the wireframe's
//! edge list. Each runs on its own thread and reports through a channel; the
//! window keeps drawing meanwhile.

use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use anyhow::Context;
use meshlight_mesh::PolyMesh;
use meshlight_ply::{FileBytes, ReadOptions};
use meshlight_scene::{NormalsSection, Scene};

use crate::render::{self, Prepared};
use crate::timings::Timings;

/// Where a mesh comes from.
#[derive(Clone)]
pub enum Source {
    /// A PLY file.
    File(PathBuf),
    /// Built-in bytes (the example cube), with a display name.
    Static(String, &'static [u8]),
}

impl Source {
    pub fn name(&self) -> String {
        match self {
            Source::File(p) => p.display().to_string(),
            Source::Static(n, _) => n.clone(),
        }
    }
}

/// How far a load has got, shared with the loading thread.
#[derive(Default)]
pub struct Progress {
    pub done: AtomicU64,
    pub total: AtomicU64,
    pub stage: Mutex<&'static str>,
}

impl Progress {
    fn stage(&self, s: &'static str) {
        if let Ok(mut g) = self.stage.lock() {
            *g = s;
        }
    }

    /// The fraction read, and what is being done.
    pub fn now(&self) -> (f32, &'static str) {
        let total = self.total.load(Ordering::Relaxed).max(1);
        let done = self.done.load(Ordering::Relaxed);
        let stage = self.stage.lock().map_or("loading", |g| *g);
        ((done as f64 / total as f64) as f32, stage)
    }
}

/// A mesh read and prepared.
pub struct Loaded {
    pub name: String,
    /// The polygons as read, kept to recompute normals from.
    pub poly: Arc<PolyMesh>,
    pub prepared: Prepared,
    pub warnings: Vec<String>,
    pub load_ms: f64,
    pub normals_ms: f64,
    pub normals: NormalsSection,
    /// Whether the polygons close a surface facing outwards (then the view
    /// skips back faces when the eye is outside the mesh: the same image, faster).
    pub closure: meshlight_mesh::Closure,
}

/// What a finished job hands back.
pub enum Done {
    Loaded(Box<anyhow::Result<Loaded>>),
    /// Normals recomputed for these settings, for the mesh of this generation.
    Normals(u64, NormalsSection, Box<anyhow::Result<(Prepared, f64)>>),
    /// A wireframe edge list for the mesh of this generation.
    Wire(u64, Vec<u32>),
}

/// The jobs in flight.
pub struct Jobs {
    tx: Sender<Done>,
    rx: Receiver<Done>,
    pub loading: Option<(String, Arc<Progress>)>,
    pub normals: bool,
    pub wire: bool,
}

impl Jobs {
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

    pub fn pending(&self) -> bool {
        self.loading.is_some() || self.normals || self.wire
    }

    /// The next finished job, if any.
    pub fn poll(&mut self) -> Option<Done> {
        let done = self.rx.try_recv().ok()?;
        match &done {
            Done::Loaded(_) => self.loading = None,
            Done::Normals(..) => self.normals = false,
            Done::Wire(..) => self.wire = false,
        }
        Some(done)
    }

    /// Reads and prepares a mesh for every shading mode.
    pub fn load(&mut self, source: Source, scene: &Scene, strict: bool) {
        let progress = Arc::new(Progress::default());
        self.loading = Some((source.name(), progress.clone()));
        let tx = self.tx.clone();
        let scene = scene.clone();
        std::thread::spawn(move || {
            let r = load(&source, &scene, strict, &progress);
            let _ = tx.send(Done::Loaded(Box::new(r)));
        });
    }

    /// Recomputes normals from the polygons with `scene.normals`.
    pub fn normals(&mut self, generation: u64, poly: Arc<PolyMesh>, scene: &Scene) {
        self.normals = true;
        let tx = self.tx.clone();
        let scene = scene.clone();
        std::thread::spawn(move || {
            let t = Instant::now();
            let r = render::prepare_with((*poly).clone(), &scene, true, true, &mut Timings::new())
                .map(|p| (p, t.elapsed().as_secs_f64() * 1000.0));
            let _ = tx.send(Done::Normals(generation, scene.normals, Box::new(r)));
        });
    }

    /// Builds the wireframe's edges (polygon edges, each once).
    pub fn wire(&mut self, generation: u64, indices: Arc<Vec<u32>>, source: Option<Arc<Vec<u32>>>) {
        self.wire = true;
        let tx = self.tx.clone();
        std::thread::spawn(move || {
            let edges = meshlight_view::wire_edges(&indices, source.as_deref().map(Vec::as_slice));
            let _ = tx.send(Done::Wire(generation, edges));
        });
    }
}

fn load(
    source: &Source,
    scene: &Scene,
    strict: bool,
    progress: &Progress,
) -> anyhow::Result<Loaded> {
    let t = Instant::now();
    let name = source.name();
    progress.stage("reading");
    let file;
    let bytes: &[u8] = match source {
        Source::File(p) => {
            file = FileBytes::open(p)?;
            &file
        }
        Source::Static(_, b) => b,
    };
    progress.total.store(bytes.len() as u64, Ordering::Relaxed);
    let cb = |done: u64, _total: u64| progress.done.store(done, Ordering::Relaxed);
    let opts = ReadOptions::new().with_strict(strict).with_progress(&cb);
    let (_, ply, warnings) =
        meshlight_ply::read_mesh(bytes, &opts).map_err(|e| e.with_path(&name))?;
    progress.done.store(bytes.len() as u64, Ordering::Relaxed);
    progress.stage("building the mesh");
    let poly = PolyMesh::from_ply(ply).with_context(|| format!("{name}: building the mesh"))?;
    let load_ms = t.elapsed().as_secs_f64() * 1000.0;
    progress.stage("checking the surface");
    let closure = meshlight_mesh::closure(poly.positions(), poly.faces());
    progress.stage("computing normals");
    let t = Instant::now();
    let prepared = render::prepare_with(poly.clone(), scene, true, true, &mut Timings::new())
        .with_context(|| format!("{name}: preparing the mesh"))?;
    Ok(Loaded {
        name,
        poly: Arc::new(poly),
        prepared,
        warnings: warnings.iter().map(ToString::to_string).collect(),
        load_ms,
        normals_ms: t.elapsed().as_secs_f64() * 1000.0,
        normals: scene.normals.clone(),
        closure,
    })
}
