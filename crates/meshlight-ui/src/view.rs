//! The viewer's 3-D view on the GPU, for any front end: the mesh's buffers
//! for the viewer's current generation, its overlays, drawing a frame into
//! a colour target (a window's surface, a browser canvas's texture), and a
//! screenshot through the offscreen path.

use std::sync::Arc;

use anyhow::{Context, anyhow};
use glam::Vec3;
use meshlight_gpu::{
    GpuMesh, GpuRenderer, GpuSplats, LineVertex, Lines, Overlay, Pipelines, SPLAT_FORMAT,
    SplatComposite, SplatPipeline, Wireframe, wgpu,
};
use meshlight_splat::Projection2;
use meshlight_viewer::{Segment, Viewer, normal_segments};

// The viewer caps the lights at what the GPU pipeline can draw.
const _: () = assert!(meshlight_viewer::MAX_LIGHTS == meshlight_gpu::MAX_LIGHTS);

/// The most normals the N overlay draws (every k-th beyond that).
const MAX_NORMAL_LINES: usize = 300_000;

/// The 3-D view's GPU state on one device.
pub struct ViewGpu {
    device: wgpu::Device,
    queue: wgpu::Queue,
    pipelines: Pipelines,
    offscreen: GpuRenderer,
    depth: Option<((u32, u32), wgpu::TextureView)>,
    /// The generation of the mesh the buffers below hold.
    generation: u64,
    smooth: Option<GpuMesh>,
    flat: Option<GpuMesh>,
    wire: Option<Wireframe>,
    /// The normals overlay: for flat shading or not, and its stride.
    normal_lines: Option<(bool, Lines, usize)>,
    /// A splat scene's buffers and order, for the generation held.
    splats: Option<SplatView>,
    /// The splat pipelines, made on first use: the blend (only where the
    /// device draws splats) and the composite into the view's format.
    splat_blend: Option<SplatPipeline>,
    splat_composite: Option<SplatComposite>,
    format: wgpu::TextureFormat,
}

/// How far the view may turn (degrees) before the splats are sorted again;
/// a still view is sorted for exactly where it is.
const RESORT_DEGREES: f32 = 2.0;

/// The view a splat order was sorted for: the eye and the forward direction.
#[derive(Debug, Clone, Copy, PartialEq)]
struct SortKey {
    eye: Vec3,
    forward: Vec3,
}

impl SortKey {
    fn of(proj: &Projection2) -> SortKey {
        SortKey {
            eye: proj.eye,
            // The camera frame's third row is its forward axis.
            forward: proj.rotation.transpose().z_axis,
        }
    }

    /// Whether an order sorted for `self` is far from right at `now`: the
    /// view turned by more than [`RESORT_DEGREES`], or the eye moved by
    /// more than that angle's share of its distance to the scene.
    fn stale(&self, now: &SortKey, distance: f32) -> bool {
        let turned = self
            .forward
            .dot(now.forward)
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees();
        let moved = self.eye.distance(now.eye);
        turned > RESORT_DEGREES || moved > distance * RESORT_DEGREES.to_radians()
    }
}

/// A splat scene on the GPU, the order it is drawn in, and the sort under
/// way (on a thread of its own, so no frame waits for it; on wasm32, in
/// the frame).
struct SplatView {
    gaussians: Arc<meshlight_splat::Gaussians>,
    /// The scene on the GPU; `None` on a device whose vertex shaders read
    /// no storage buffers (WebGL2): there the CPU renderer draws each new
    /// view, sorted on the CPU, and the image is put over the background
    /// as the GPU's would be.
    gpu: Option<GpuSplats>,
    /// The CPU path's last image: its view and size.
    cpu_drawn: Option<(SortKey, (u32, u32))>,
    /// What the order drawn was sorted for (none yet: nothing is drawn).
    sorted: Option<SortKey>,
    /// The sort under way, and what for.
    sorting: Option<(SortKey, std::sync::mpsc::Receiver<Vec<u32>>)>,
    /// The view of the last frame (a view the same two frames running is still).
    last: Option<SortKey>,
    /// The blend target, the view's size.
    target: Option<((u32, u32), wgpu::Texture, wgpu::TextureView)>,
}

impl SplatView {
    /// Takes a finished sort, and starts another when the order is stale
    /// (turned too far, or the view is still and the order not its own).
    fn sort(&mut self, queue: &wgpu::Queue, proj: &Projection2, distance: f32) {
        let Some(gpu) = &mut self.gpu else { return };
        if let Some((key, rx)) = &self.sorting
            && let Ok(order) = rx.try_recv()
        {
            gpu.set_order(queue, &order);
            self.sorted = Some(*key);
            self.sorting = None;
        }
        let now = SortKey::of(proj);
        let still = self.last == Some(now);
        self.last = Some(now);
        let want = match self.sorted {
            None => true,
            Some(k) => k.stale(&now, distance) || (still && k != now),
        };
        if !want
            || self
                .sorting
                .as_ref()
                .is_some_and(|(k, _)| *k == now || !still)
        {
            return;
        }
        let (tx, rx) = std::sync::mpsc::channel();
        let (g, p) = (self.gaussians.clone(), *proj);
        let work = move || {
            let _ = tx.send(meshlight_splat::depth_order(&g, &p));
        };
        #[cfg(not(target_arch = "wasm32"))]
        std::thread::spawn(work);
        #[cfg(target_arch = "wasm32")]
        work();
        self.sorting = Some((now, rx));
    }
}

impl ViewGpu {
    /// The view on a device opened by the front end, drawing into targets
    /// of `format` (linear, not sRGB: the shader writes the equation's
    /// values with the scene's gamma, as `render` does).
    #[must_use]
    pub fn new(
        device: wgpu::Device,
        queue: wgpu::Queue,
        info: wgpu::AdapterInfo,
        format: wgpu::TextureFormat,
    ) -> ViewGpu {
        ViewGpu {
            pipelines: Pipelines::new(&device, format, true),
            offscreen: GpuRenderer::with_device(device.clone(), queue.clone(), info),
            device,
            queue,
            depth: None,
            generation: 0,
            smooth: None,
            flat: None,
            wire: None,
            normal_lines: None,
            splats: None,
            splat_blend: None,
            splat_composite: None,
            format,
        }
    }

    /// Whether a splat sort is under way (draw again soon, to show it).
    #[must_use]
    pub fn sorting(&self) -> bool {
        self.splats.as_ref().is_some_and(|s| s.sorting.is_some())
    }

    /// The device.
    #[must_use]
    pub fn device(&self) -> &wgpu::Device {
        &self.device
    }

    /// The queue.
    #[must_use]
    pub fn queue(&self) -> &wgpu::Queue {
        &self.queue
    }

    /// How many normals the overlay skips between two it draws.
    #[must_use]
    pub fn normals_stride(&self) -> usize {
        self.normal_lines.as_ref().map_or(1, |n| n.2)
    }

    /// The wireframe and normals that are on and built, over the mesh.
    fn overlay(&self, wire: bool, normals: bool, background: Vec3) -> Overlay<'_> {
        let mut overlay = Overlay::default();
        if wire && let Some(w) = &self.wire {
            overlay.wire = Some((w, wire_color(background)));
        }
        if normals && let Some((_, l, _)) = &self.normal_lines {
            overlay.lines.push(l);
        }
        overlay
    }

    /// Uploads a finished wireframe edge list, if it is for the buffers held.
    pub fn upload_wire(&mut self, viewer: &mut Viewer, generation: u64, edges: &[u32]) {
        let Some(m) = &viewer.mesh else { return };
        if m.generation != generation || self.generation != generation {
            return;
        }
        match Wireframe::upload(&self.device, &m.loaded.prepared.tri.positions, edges) {
            Ok(w) => self.wire = Some(w),
            Err(e) => {
                viewer.show.wire = false;
                viewer.message = Some(format!("wireframe: {e}"));
            }
        }
    }

    /// Brings the GPU buffers up to the viewer's mesh and mode (starting the
    /// wireframe's edge job when it is shown and missing).
    pub fn sync(&mut self, viewer: &mut Viewer) -> anyhow::Result<()> {
        let Some(m) = &viewer.mesh else {
            return Ok(());
        };
        if self.generation != m.generation {
            self.generation = m.generation;
            self.smooth = None;
            self.flat = None;
            self.wire = None;
            self.normal_lines = None;
            self.splats = None;
        }
        if let Some(g) = &m.loaded.splats {
            if self.splats.is_none() {
                // A scene larger than the device binds is drawn on the CPU
                // too (slowly, but it opens).
                let gpu = meshlight_gpu::splats_supported(&self.device)
                    .then(|| GpuSplats::upload(&self.device, g))
                    .and_then(|r| match r {
                        Ok(gpu) => Some(gpu),
                        Err(e) => {
                            viewer.status = format!("drawn on the CPU: {e}");
                            None
                        }
                    });
                self.splats = Some(SplatView {
                    gpu,
                    cpu_drawn: None,
                    gaussians: g.clone(),
                    sorted: None,
                    sorting: None,
                    last: None,
                    target: None,
                });
            }
            return Ok(());
        }
        let prepared = &m.loaded.prepared;
        if let Some(why) = undrawable(prepared) {
            return Err(anyhow!(why));
        }
        if prepared.primitive == meshlight_pipeline::Primitive::Points {
            // Points take every shading mode alike: one buffer.
            if self.smooth.is_none() {
                let cloud = meshlight_pipeline::raster_points(prepared);
                self.smooth = Some(GpuMesh::upload_points(&self.device, &cloud)?);
            }
            return Ok(());
        }
        let flat = viewer.flat();
        let slot = if flat {
            &mut self.flat
        } else {
            &mut self.smooth
        };
        if slot.is_none() {
            let mesh = meshlight_pipeline::raster_mesh(prepared);
            if !flat && mesh.normals.is_none() {
                return Err(anyhow!("this mesh has no normals; use flat shading"));
            }
            *slot = Some(GpuMesh::upload(&self.device, &self.queue, &mesh, flat)?);
        }
        if viewer.show.wire && self.wire.is_none() && !viewer.jobs.wire {
            viewer.jobs.wire(
                m.generation,
                Arc::new(prepared.tri.indices.clone()),
                prepared.tri.source_face.clone().map(Arc::new),
            );
        }
        if viewer.show.normals
            && self
                .normal_lines
                .as_ref()
                .is_none_or(|(f, _, _)| *f != flat)
        {
            let (model, _, radius) = meshlight_pipeline::world_frame(prepared, &viewer.scene);
            let tri = &prepared.tri;
            let (points, normals): (Vec<Vec3>, Vec<Vec3>) = match (flat, &prepared.normals) {
                (false, Some(n)) => (tri.positions.clone(), n.clone()),
                _ => match &prepared.flat {
                    Some((n, c)) => (c.clone(), n.clone()),
                    None => tri
                        .triangles()
                        .iter()
                        .map(|t| {
                            let [a, b, c] = t.map(|i| tri.positions[i as usize]);
                            ((a + b + c) / 3.0, (b - a).cross(c - a))
                        })
                        .unzip(),
                },
            };
            let (segs, stride) = normal_segments(
                &points,
                &normals,
                model,
                0.02 * radius,
                MAX_NORMAL_LINES,
                [90, 160, 255, 255],
            );
            self.normal_lines = Some((
                flat,
                Lines::upload(&self.device, &line_vertices(&segs)),
                stride,
            ));
        }
        Ok(())
    }

    /// Records one frame of the 3-D view into `target` (`size` pixels):
    /// the viewer's mesh with its overlays and the segments `on_top`, in
    /// the viewer's viewport; the background alone without a mesh.
    ///
    /// # Errors
    /// When the mesh cannot be drawn on this device.
    pub fn encode(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        size: (u32, u32),
        viewer: &Viewer,
        on_top: &[Segment],
    ) -> anyhow::Result<()> {
        if self.depth.as_ref().is_none_or(|(s, _)| *s != size) {
            let tex = meshlight_gpu::target_texture(
                &self.device,
                "depth",
                size,
                meshlight_gpu::DEPTH_FORMAT,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
            );
            self.depth = Some((size, tex.create_view(&Default::default())));
        }
        if self.splats.is_some() {
            self.encode_splats(encoder, target, viewer);
            return Ok(());
        }
        let depth = &self.depth.as_ref().context("no depth buffer")?.1;
        let splat = point_size_of(viewer);
        let mesh = if viewer.flat() && splat.is_none() {
            self.flat.as_ref()
        } else {
            self.smooth.as_ref()
        };
        let top = Lines::upload(&self.device, &line_vertices(on_top));
        match (mesh, viewer.settings()) {
            (Some(mesh), Some(s)) => {
                let mut overlay = self.overlay(viewer.show.wire, viewer.show.normals, s.background);
                overlay.on_top.push(&top);
                self.pipelines.encode_with(
                    &self.device,
                    encoder,
                    target,
                    depth,
                    mesh,
                    &s,
                    viewer.viewport,
                    &overlay,
                    splat,
                )?;
            }
            _ => {
                let b = viewer.scene.render.background.vec();
                let _ = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("clear"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: target,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(meshlight_gpu::clear_color(b)),
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    depth_stencil_attachment: None,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                });
            }
        }
        Ok(())
    }

    /// The splats as the viewer's camera sees them, blended into a target
    /// of the view's size and put over the background in the viewport; the
    /// order is the last sort's (a newer one is asked for when it is stale).
    fn encode_splats(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        viewer: &Viewer,
    ) {
        let v = viewer.viewport;
        let size = ((v[2] as u32).max(1), (v[3] as u32).max(1));
        let cam = splat_camera(viewer);
        let proj = Projection2::new(&cam, size.0, size.1);
        let (device, queue) = (&self.device, &self.queue);
        let format = self.format;
        let composite = self
            .splat_composite
            .get_or_insert_with(|| SplatComposite::new(device, format));
        let Some(sv) = self.splats.as_mut() else {
            return;
        };
        sv.sort(queue, &proj, cam.eye.distance(cam.target));
        if sv.target.as_ref().is_none_or(|(s, _, _)| *s != size) {
            let tex = meshlight_gpu::target_texture(
                device,
                "splat target",
                size,
                SPLAT_FORMAT,
                wgpu::TextureUsages::RENDER_ATTACHMENT
                    | wgpu::TextureUsages::TEXTURE_BINDING
                    | wgpu::TextureUsages::COPY_DST,
            );
            let view = tex.create_view(&Default::default());
            sv.target = Some((size, tex, view));
            sv.cpu_drawn = None;
        }
        let Some((_, texture, splat_view)) = &sv.target else {
            return;
        };
        match &sv.gpu {
            Some(gpu) => {
                let blend = self
                    .splat_blend
                    .get_or_insert_with(|| SplatPipeline::new(device, SPLAT_FORMAT));
                blend.encode(device, encoder, splat_view, size, gpu, &proj);
            }
            None => {
                let key = (SortKey::of(&proj), size);
                if sv.cpu_drawn != Some(key) {
                    let (image, _) =
                        meshlight_splat::render(&sv.gaussians, &cam, size.0, size.1, Vec3::ZERO);
                    meshlight_gpu::write_splat_image(queue, texture, &image);
                    sv.cpu_drawn = Some(key);
                }
            }
        }
        let bg = viewer.scene.render.background.vec();
        composite.encode(device, encoder, target, splat_view, v, bg);
    }

    /// What the 3-D view shows (with the wireframe and normals when they
    /// are on), drawn through the offscreen path at the scene's size: the
    /// same image `render --gpu` makes of the viewer's scene.
    ///
    /// # Errors
    /// Without a mesh, or when it cannot be drawn.
    pub fn screenshot(&mut self, viewer: &mut Viewer) -> anyhow::Result<meshlight_raster::Image> {
        self.sync(viewer)?;
        if let Some(sv) = &mut self.splats {
            // At the scene's size, sorted for exactly this view.
            let r = &viewer.scene.render;
            let (w, h, s) = (r.width.max(1), r.height.max(1), r.samples.max(1));
            let cam = splat_camera(viewer);
            let Some(gpu) = &mut sv.gpu else {
                // No GPU path on this device: the CPU's own image.
                let (image, _) =
                    meshlight_pipeline::splats::render_camera(&sv.gaussians, &cam, &viewer.scene);
                return Ok(image);
            };
            let order =
                meshlight_splat::depth_order(&sv.gaussians, &Projection2::new(&cam, w * s, h * s));
            gpu.set_order(&self.queue, &order);
            sv.sorted = None;
            let (image, _) =
                self.offscreen
                    .render_splats(gpu, &cam, (w, h), s, r.background.vec())?;
            return Ok(image);
        }
        let settings = viewer.settings().context("no mesh to screenshot")?;
        let size = point_size_of(viewer);
        let flat = settings.shading == meshlight_raster::ShadingMode::Flat && size.is_none();
        let mesh = if flat {
            self.flat.as_ref()
        } else {
            self.smooth.as_ref()
        }
        .context("no mesh uploaded")?;
        let overlay = self.overlay(viewer.show.wire, viewer.show.normals, settings.background);
        let (image, _) = match size {
            Some(size) => self
                .offscreen
                .render_points(mesh, &settings, &overlay, size)?,
            None => self.offscreen.render_overlaid(mesh, &settings, &overlay)?,
        };
        Ok(image)
    }
}

/// The splat size of the viewer's mesh when it is drawn as points.
fn point_size_of(viewer: &Viewer) -> Option<meshlight_raster::PointSize> {
    let m = viewer.mesh.as_ref()?;
    let prepared = &m.loaded.prepared;
    if prepared.primitive != meshlight_pipeline::Primitive::Points {
        return None;
    }
    let settings = viewer.settings()?;
    Some(meshlight_pipeline::point_size(
        prepared,
        &viewer.scene,
        &settings,
    ))
}

/// Why a front end cannot draw a prepared mesh, if it cannot.
#[must_use]
pub fn undrawable(prepared: &meshlight_pipeline::Prepared) -> Option<&'static str> {
    if prepared.primitive == meshlight_pipeline::Primitive::Points {
        None
    } else if prepared.tri.triangle_count() == 0 {
        Some("nothing to draw: every face of the mesh is degenerate")
    } else {
        None
    }
}

fn line_vertices(segs: &[Segment]) -> Vec<LineVertex> {
    let mut v = Vec::with_capacity(segs.len() * 2);
    for s in segs {
        v.push(LineVertex {
            position: s.a.to_array(),
            color: s.color,
        });
        v.push(LineVertex {
            position: s.b.to_array(),
            color: s.color,
        });
    }
    v
}

/// A wireframe colour that shows on the background and on a lit surface.
fn wire_color(background: Vec3) -> Vec3 {
    if background.max_element() > 0.5 {
        Vec3::new(0.05, 0.05, 0.1)
    } else {
        Vec3::new(0.1, 0.1, 0.12)
    }
}

/// The viewer's camera in the splats' own frame: the orbit's camera of the
/// fitted (unit) frame taken back around the scene's sphere.
fn splat_camera(viewer: &Viewer) -> meshlight_shading::Camera {
    let cam = viewer.camera();
    match &viewer.mesh {
        Some(m) if viewer.scene.camera.fit => {
            meshlight_pipeline::splats::to_world(cam, m.loaded.prepared.sphere)
        }
        _ => cam,
    }
}
