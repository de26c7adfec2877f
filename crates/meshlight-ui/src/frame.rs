//! One frame of the viewer's egui interface, as every front end shows it:
//! the panel's copy of the viewer's state, what the panel shows about the
//! mesh, the panel, help and messages, and the edits written back.

use meshlight_viewer::{Actions, Inspection, Viewer};

use crate::panel::{self, PanelInfo, UiState};

/// What the front end knows that the viewer does not.
pub struct FrameInfo<'a> {
    /// The GPU adapter, in words.
    pub adapter: &'a str,
    /// The last frame's time, ms.
    pub frame_ms: f64,
    /// How many normals the overlay skips between two it draws.
    pub normals_stride: usize,
    /// A notice to show at the bottom of the view, if any.
    pub notice: Option<&'a str>,
    /// The lighting inspector's point, if it is shown this frame.
    pub inspection: Option<&'a Inspection>,
}

/// Shows the panel (when it is on), the help and message windows and the
/// notice for `v`, writes the panel's edits back into `v`, and returns the
/// rectangle left for the 3-D view, in points. The panel's buttons land in
/// `act` (for [`Viewer::act`]).
pub fn show(ui: &mut egui::Ui, v: &mut Viewer, f: &FrameInfo<'_>, act: &mut Actions) -> egui::Rect {
    let mut st = UiState {
        scene: v.scene.clone(),
        projection: v.projection_kind,
        orbit_mode: v.orbit.mode,
        wire: v.show.wire,
        normals: v.show.normals,
        gizmos: v.show.gizmos,
        scene_path: std::mem::take(&mut v.scene_path),
        mesh_path: std::mem::take(&mut v.mesh_path),
    };
    let pre = v.settings();
    {
        let loading = v
            .jobs
            .loading
            .as_ref()
            .map(|(name, p)| (name.as_str(), p.now()));
        let m = v.mesh.as_ref().map(|m| &m.loaded);
        let info = PanelInfo {
            name: m.map_or("(no mesh: drop a PLY file here)", |m| m.name.as_str()),
            vertices: m.map_or(0, |m| m.prepared.tri.positions.len()),
            triangles: m.map_or(0, |m| m.prepared.tri.triangle_count()),
            dropped: m.map_or(0, |m| m.prepared.report.tessellation.dropped_faces()),
            warnings: m.map_or(&[][..], |m| m.warnings.as_slice()),
            load_ms: m.map_or(0.0, |m| m.load_ms),
            normals_ms: m.map_or(0.0, |m| m.normals_ms),
            has_file_normals: m.is_some_and(|m| m.poly.attributes.normals.is_some()),
            has_textures: m.is_some_and(|m| m.prepared.textures.is_some()),
            estimating: m.is_some_and(|m| meshlight_pipeline::estimates(&m.poly, &v.scene)),
            closed: m.is_some_and(|m| m.closure.back_faces_hidden()),
            frame_ms: f.frame_ms,
            adapter: f.adapter,
            status: &v.status,
            error: v.message.as_deref(),
            loading: loading.map(|(n, (done, stage))| (n, done, stage)),
            normals_busy: v.jobs.normals,
            wire_busy: v.jobs.wire,
            normals_stride: f.normals_stride,
            inspection: f.inspection,
            specular: v.scene.render.specular_model.into(),
            dragging_light: v.dragging.map(|d| d.0),
            points: m
                .is_some_and(|m| m.prepared.primitive == meshlight_pipeline::Primitive::Points),
            edl: pre.as_ref().is_some_and(|s| s.edl.is_some()),
            splats: m
                .and_then(|m| m.splats.as_ref())
                .map(|g| (g.len(), g.sh_degree)),
            auto_point_size: match (m, &pre) {
                (Some(m), Some(s)) => meshlight_pipeline::density_point_size(&m.prepared, s),
                _ => 0.0,
            },
        };
        if v.show.panel {
            panel::panel(ui, &mut st, &info, act);
        }
        panel::windows(ui.ctx(), &info, v.show.help, act);
    }
    if let Some(n) = f.notice {
        panel::notice(ui.ctx(), n);
    }
    let up = st.scene.camera.up;
    let up_changed = up != v.scene.camera.up;
    v.scene = st.scene;
    if up_changed {
        v.set_up(up);
    }
    v.projection_kind = st.projection;
    v.orbit.mode = st.orbit_mode;
    v.show.wire = st.wire;
    v.show.normals = st.normals;
    v.show.gizmos = st.gizmos;
    v.scene_path = st.scene_path;
    v.mesh_path = st.mesh_path;
    ui.available_rect_before_wrap()
}
