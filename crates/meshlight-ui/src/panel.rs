//! The egui side panel, the help window, the loading bar and error messages.

use meshlight_scene::{
    LightSection, LightType, ProjectionKind, Rgb, Scene, ShadingKind, SpaceKind, SpecularKind,
    WeightingKind,
};
use meshlight_shading::SpecularModel;
use meshlight_viewer::{Actions, Inspection, OrbitMode};

/// What the panel edits: a copy of the viewer's editable state, written
/// back after the frame's widgets ran.
pub struct UiState {
    /// The scene being edited.
    pub scene: Scene,
    /// Perspective or orthographic.
    pub projection: ProjectionKind,
    /// Turntable or trackball.
    pub orbit_mode: OrbitMode,
    /// The wireframe is shown.
    pub wire: bool,
    /// The normals are shown.
    pub normals: bool,
    /// The lights' gizmos are shown.
    pub gizmos: bool,
    /// The path the scene is saved to and loaded from.
    pub scene_path: String,
    /// The path typed into the Mesh section's box.
    pub mesh_path: String,
}

/// What the panel shows.
pub struct PanelInfo<'a> {
    /// The mesh's display name.
    pub name: &'a str,
    /// Vertices drawn.
    pub vertices: usize,
    /// Triangles drawn.
    pub triangles: usize,
    /// Degenerate faces dropped.
    pub dropped: usize,
    /// The reader's warnings.
    pub warnings: &'a [String],
    /// How long loading took, ms.
    pub load_ms: f64,
    /// How long the normals took, ms.
    pub normals_ms: f64,
    /// The file has vertex normals.
    pub has_file_normals: bool,
    /// The mesh has textures (and texture coordinates).
    pub has_textures: bool,
    /// Whether the scene estimates this mesh's normals (its "auto" resolved).
    pub estimating: bool,
    /// The mesh is closed (its back faces are skipped).
    pub closed: bool,
    /// The last frame's time, ms.
    pub frame_ms: f64,
    /// The GPU adapter, in words.
    pub adapter: &'a str,
    /// The status line.
    pub status: &'a str,
    /// An error to show, if any.
    pub error: Option<&'a str>,
    /// A load in progress: its name, the share done and the stage.
    pub loading: Option<(&'a str, f32, &'a str)>,
    /// Normals are being recomputed.
    pub normals_busy: bool,
    /// The wireframe is being built.
    pub wire_busy: bool,
    /// How many normals the overlay skips between two it draws.
    pub normals_stride: usize,
    /// The lighting inspector's point, if one is picked.
    pub inspection: Option<&'a Inspection>,
    /// The specular model in use.
    pub specular: SpecularModel,
    /// The light being dragged, if any.
    pub dragging_light: Option<usize>,
    /// The mesh is drawn as points (a cloud, or `primitive = "points"`).
    pub points: bool,
    /// The splat diameter the density rule gives now, in pixels.
    pub auto_point_size: f32,
    /// Eye-dome lighting is on for the mesh (the scene's "auto" resolved).
    pub edl: bool,
    /// A 3D Gaussian Splatting scene: its splat count and SH degree.
    pub splats: Option<(usize, u32)>,
}

/// What the panel says of a splat scene, beside its count.
pub const SPLAT_NOTE: &str = "a 3D Gaussian Splatting scene: each splat carries its own \
radiance, so the lights, shadows, ground and material do not apply";

/// The keys and mouse actions, as the help window shows them.
pub const HELP: &str = "Left drag: orbit (T: turntable / trackball)\n\
Left drag on a light's handle: move it (a spot's second handle aims it)\n\
Click: inspect the lighting at that point (click the background to clear)\n\
Right or middle drag: pan\n\
Wheel: zoom towards the cursor\n\
Double click: centre on the point\n\
R: reset    1-6: front, back, left, right, top, bottom    U: up axis\n\
F: flat / Gouraud / Phong    B: Phong / Blinn-Phong\n\
W: wireframe    N: normals    G: light gizmos\n\
A splat scene: W A S D fly (forward, left, back, right), Q E down, up\n\
O: orthographic    A: add a spot light    L: panel    H: this help\n\
S or F12: screenshot (PNG, and the scene as TOML beside it)\n\
Drop a PLY file to open it, or a .toml scene to load it\n\
Esc: quit";

/// The up axis (U cycles it too): one of the six, shown as the vector when
/// a scene set another.
fn up_axis(ui: &mut egui::Ui, up: &mut [f32; 3]) {
    let axes = meshlight_viewer::Viewer::UP_AXES;
    let name = axes
        .iter()
        .find(|(_, v)| v == up)
        .map_or_else(|| format!("{up:?}"), |(n, _)| (*n).to_owned());
    // On the orbit's row, so the rows below keep their places.
    ui.label("up");
    egui::ComboBox::from_id_salt("up axis")
        .width(48.0)
        .selected_text(name)
        .show_ui(ui, |ui| {
            for (n, v) in axes {
                ui.selectable_value(up, v, n);
            }
        })
        .response
        .on_hover_text("the file's up axis (U cycles it)");
}

fn rgb(ui: &mut egui::Ui, label: &str, c: &mut Rgb) {
    ui.horizontal(|ui| {
        ui.color_edit_button_rgb(&mut c.0);
        ui.label(label);
    });
}

/// The brightest channel of a colour as a number (the colour picker stops at
/// 1): changing it scales all three channels, keeping the hue.
fn strength(ui: &mut egui::Ui, c: &mut Rgb) {
    let old = c.0.iter().copied().fold(0.0f32, f32::max);
    let mut k = old;
    ui.horizontal(|ui| {
        ui.add(
            egui::DragValue::new(&mut k)
                .speed(0.01)
                .range(0.0..=100.0)
                .max_decimals(3),
        );
        ui.label("strength (brightest channel)");
    });
    if k != old {
        if old > 0.0 {
            for x in &mut c.0 {
                *x *= k / old;
            }
        } else {
            c.0 = [k; 3];
        }
    }
}

fn vec3(ui: &mut egui::Ui, label: &str, v: &mut [f32; 3]) {
    ui.horizontal(|ui| {
        ui.label(label);
        for x in v.iter_mut() {
            ui.add(egui::DragValue::new(x).speed(0.02).max_decimals(3));
        }
    });
}

fn v3(v: glam::Vec3) -> String {
    format!("({:.3}, {:.3}, {:.3})", v.x, v.y, v.z)
}

/// The help and error windows, and the loading bar, over the view.
pub fn windows(ctx: &egui::Context, info: &PanelInfo<'_>, help: bool, act: &mut Actions) {
    if help {
        egui::Window::new("Help")
            .anchor(egui::Align2::RIGHT_TOP, [-8.0, 8.0])
            .show(ctx, |ui| {
                ui.label(HELP);
            });
    }
    if let Some(e) = info.error {
        egui::Window::new("Error")
            .anchor(egui::Align2::CENTER_TOP, [0.0, 8.0])
            .collapsible(false)
            .show(ctx, |ui| {
                ui.colored_label(egui::Color32::from_rgb(255, 110, 100), e);
                if ui.button("dismiss").clicked() {
                    act.dismiss_error = true;
                }
            });
    }
    if info.inspection.is_some() {
        egui::Window::new("Lighting inspector")
            .anchor(egui::Align2::RIGHT_BOTTOM, [-8.0, -8.0])
            .collapsible(true)
            .resizable(false)
            .show(ctx, |ui| inspector(ui, info, act));
    }
    if let Some((name, fraction, stage)) = info.loading {
        egui::Window::new("Loading")
            .anchor(egui::Align2::CENTER_CENTER, [0.0, 0.0])
            .collapsible(false)
            .resizable(false)
            .show(ctx, |ui| {
                ui.label(name);
                ui.add(
                    egui::ProgressBar::new(fraction)
                        .show_percentage()
                        .text(stage),
                );
            });
    }
}

/// A short notice at the bottom of the view (a saved screenshot's path).
pub fn notice(ctx: &egui::Context, text: &str) {
    egui::Area::new(egui::Id::unique("notice"))
        .anchor(egui::Align2::CENTER_BOTTOM, [0.0, -12.0])
        .interactable(false)
        .show(ctx, |ui| {
            egui::Frame::popup(ui.style()).show(ui, |ui| {
                ui.label(text);
            });
        });
}

/// The side panel's width, in points.
pub const PANEL_WIDTH: f32 = 300.0;

/// The side panel.
#[allow(clippy::too_many_lines)]
pub fn panel(ui: &mut egui::Ui, st: &mut UiState, info: &PanelInfo<'_>, act: &mut Actions) {
    // A fixed width, so the 3-D view does not move as the panel's content changes.
    egui::Panel::left("panel")
        .exact_size(PANEL_WIDTH)
        .show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| {
                ui.heading("Mesh");
                // One line whatever the path (hover for all of it): the layout
                // below does not move with the file name.
                ui.add(egui::Label::new(info.name).truncate())
                    .on_hover_text(info.name);
                if let Some((count, degree)) = info.splats {
                    ui.label(format!("{count} splats, SH degree {degree}"));
                    ui.label(SPLAT_NOTE);
                } else if info.points {
                    ui.label(format!("{} points", info.vertices));
                    ui.label("a point cloud: drawn as splats");
                } else {
                    ui.label(format!(
                        "{} vertices, {} triangles",
                        info.vertices, info.triangles
                    ));
                    // One line either way, so the layout below does not move.
                    ui.label(format!(
                        "{} degenerate faces dropped{}",
                        info.dropped,
                        if info.closed { "; closed surface" } else { "" }
                    ))
                    .on_hover_text(
                        "A closed surface facing outwards: seen from outside, its back \
                         faces are skipped (the same image, faster).",
                    );
                }
                ui.label(format!(
                    "loaded in {:.0} ms, normals {:.0} ms",
                    info.load_ms, info.normals_ms
                ));
                for w in info.warnings.iter().take(5) {
                    ui.colored_label(egui::Color32::YELLOW, w);
                }
                ui.label(format!(
                    "frame {:.1} ms ({:.0} fps)",
                    info.frame_ms,
                    1000.0 / info.frame_ms.max(1e-3)
                ));
                ui.label(info.adapter);
                ui.horizontal(|ui| {
                    ui.add(egui::TextEdit::singleline(&mut st.mesh_path).desired_width(150.0));
                    if ui.button("open").clicked() {
                        act.open_mesh = true;
                    }
                });
                ui.separator();
                if info.splats.is_some() {
                    // Radiance of their own: only the view and the scene's file.
                    ui.heading("View");
                    rgb(ui, "background", &mut st.scene.render.background);
                    view_controls(ui, st);
                    ui.separator();
                    scene_io(ui, st, info, act);
                    return;
                }
                ui.heading("Shading");
                let r = &mut st.scene.render;
                ui.horizontal(|ui| {
                    ui.radio_value(&mut r.shading, ShadingKind::Flat, "flat");
                    ui.radio_value(&mut r.shading, ShadingKind::Gouraud, "Gouraud");
                    ui.radio_value(&mut r.shading, ShadingKind::Phong, "Phong");
                });
                ui.horizontal(|ui| {
                    ui.radio_value(&mut r.specular_model, SpecularKind::Phong, "Phong");
                    ui.radio_value(
                        &mut r.specular_model,
                        SpecularKind::BlinnPhong,
                        "Blinn-Phong",
                    );
                });
                ui.checkbox(&mut r.two_sided, "two-sided lighting");
                if info.points {
                    point_size(ui, &mut r.point_size, info.auto_point_size);
                    edl(ui, r, info.edl);
                } else {
                    ui.checkbox(&mut r.cull, "cull back faces");
                }
                rgb(ui, "background", &mut r.background);
                view_controls(ui, st);
                ui.horizontal(|ui| {
                    // A cloud has no edges.
                    if !info.points {
                        ui.checkbox(&mut st.wire, "wireframe");
                        if info.wire_busy {
                            ui.spinner();
                        }
                    }
                    ui.checkbox(&mut st.normals, "normals");
                    ui.checkbox(&mut st.gizmos, "lights");
                });
                if st.normals && info.normals_stride > 1 {
                    ui.label(format!("showing 1 in {} normals", info.normals_stride));
                }
                ui.separator();
                ui.heading("Normals");
                let n = &mut st.scene.normals;
                if info.points {
                    estimate(ui, n, info);
                } else {
                    if info.has_file_normals {
                        ui.checkbox(&mut n.recompute, "recompute (ignore the file's normals)");
                    }
                    ui.add_enabled_ui(n.recompute || !info.has_file_normals, |ui| {
                        ui.horizontal(|ui| {
                            ui.radio_value(&mut n.weighting, WeightingKind::Area, "area");
                            ui.radio_value(&mut n.weighting, WeightingKind::Angle, "angle");
                            ui.radio_value(&mut n.weighting, WeightingKind::Uniform, "uniform");
                        });
                        ui.horizontal(|ui| {
                            ui.add(egui::Slider::new(&mut n.crease, 0.0..=180.0).text("crease °"));
                            if info.normals_busy {
                                ui.spinner();
                            }
                        });
                    });
                }
                ui.separator();
                ui.heading("Material");
                let m = &mut st.scene.material;
                rgb(ui, "ambient ρa", &mut m.ambient);
                rgb(ui, "diffuse ρd", &mut m.diffuse);
                rgb(ui, "specular ρsp", &mut m.specular);
                ui.add(egui::Slider::new(&mut m.shininess, 0.0..=256.0).text("exponent f"));
                ui.checkbox(&mut m.vertex_colors, "vertex colours");
                ui.add_enabled_ui(info.has_textures, |ui| {
                    ui.horizontal(|ui| {
                        ui.checkbox(&mut m.texture, "texture as ρd").on_hover_text(
                            "the file's texture replaces ρd where the faces have one",
                        );
                        ui.add_enabled(
                            m.texture,
                            egui::Checkbox::new(&mut m.texture_ambient, "and ρa"),
                        );
                    });
                });
                ui.separator();
                lights(ui, st, info, act);
                ui.separator();
                inspector(ui, info, act);
                ui.separator();
                scene_io(ui, st, info, act);
            });
        });
}

/// The projection, the orbit's mode and the up axis.
fn view_controls(ui: &mut egui::Ui, st: &mut UiState) {
    ui.horizontal(|ui| {
        ui.radio_value(
            &mut st.projection,
            ProjectionKind::Perspective,
            "perspective",
        );
        ui.radio_value(
            &mut st.projection,
            ProjectionKind::Orthographic,
            "orthographic",
        );
    });
    ui.horizontal(|ui| {
        ui.radio_value(&mut st.orbit_mode, OrbitMode::Turntable, "turntable");
        ui.radio_value(&mut st.orbit_mode, OrbitMode::Trackball, "trackball");
        up_axis(ui, &mut st.scene.camera.up);
    });
}

/// The scene file (save, load), the screenshot, and the status line.
fn scene_io(ui: &mut egui::Ui, st: &mut UiState, info: &PanelInfo<'_>, act: &mut Actions) {
    ui.heading("Scene");
    ui.add(egui::TextEdit::singleline(&mut st.scene_path));
    ui.horizontal(|ui| {
        if ui.button("save").clicked() {
            act.save_scene = true;
        }
        if ui.button("load").clicked() {
            act.load_scene = true;
        }
        if ui.button("screenshot").clicked() {
            act.screenshot = true;
        }
    });
    if !info.status.is_empty() {
        ui.label(info.status);
    }
}

/// Points: the splat size, automatic (the density rule) or set in pixels.
fn point_size(ui: &mut egui::Ui, size: &mut Option<f32>, auto: f32) {
    let mut automatic = size.is_none();
    ui.horizontal(|ui| {
        if ui
            .checkbox(
                &mut automatic,
                format!("point size from the density ({auto:.1} px)"),
            )
            .changed()
        {
            *size = if automatic { None } else { Some(auto.max(1.0)) };
        }
    });
    if let Some(px) = size {
        ui.add(egui::Slider::new(px, 1.0..=32.0).text("point size px"));
    }
}

/// Points: eye-dome lighting, checked as the scene resolves for this cloud
/// ("auto": on when it is drawn unlit); a click decides for good.
fn edl(ui: &mut egui::Ui, r: &mut meshlight_scene::RenderSection, on_now: bool) {
    let mut on = on_now;
    if ui
        .checkbox(&mut on, "eye-dome lighting (depth cues)")
        .changed()
    {
        r.edl = on.into();
    }
    if on {
        ui.add(egui::Slider::new(&mut r.edl_strength, 0.05..=5.0).text("EDL strength"));
        ui.add(egui::Slider::new(&mut r.edl_radius, 1.0..=8.0).text("EDL radius px"));
    }
}

/// Points: normals estimated from the neighbours (on a thread; the buffers
/// swap when they are ready), or the file's, or none (unlit).
fn estimate(ui: &mut egui::Ui, n: &mut meshlight_scene::NormalsSection, info: &PanelInfo<'_>) {
    // Checked as the scene resolves for this cloud ("auto": on for one with
    // neither normals nor colours); a click decides for good.
    let mut on = info.estimating;
    ui.horizontal(|ui| {
        if ui
            .checkbox(&mut on, "estimate normals (PCA of the neighbours)")
            .changed()
        {
            n.estimate = on.into();
        }
        if info.normals_busy {
            ui.spinner();
        }
    });
    ui.add_enabled(
        on,
        egui::Slider::new(&mut n.neighbours, 3..=64).text("neighbours k"),
    );
    if !on && !info.has_file_normals {
        ui.label("no normals: the points are drawn unlit");
    }
}

fn lights(ui: &mut egui::Ui, st: &mut UiState, info: &PanelInfo<'_>, act: &mut Actions) {
    ui.heading("Lights");
    // Shadows: an extension of the lecture's local model (point clouds
    // neither cast nor receive them).
    if !info.points {
        let r = &mut st.scene.render;
        // Two rows: the panel's width holds no more.
        ui.checkbox(&mut r.ground, "ground plane")
            .on_hover_text("A ground under the model, across the up axis, that receives shadows");
        ui.add(egui::Slider::new(&mut r.shadow_softness, 0..=8).text("shadow softness"))
            .on_hover_text("The shadow filter's radius in map texels (0: hard edges)");
    }
    let lights = st.scene.lights.get_or_insert_with(Vec::new);
    let mut remove = None;
    for (i, l) in lights.iter_mut().enumerate() {
        ui.push_id(i, |ui| {
            ui.horizontal(|ui| {
                let mut title = egui::RichText::new(format!("light {}", i + 1));
                if info.dragging_light == Some(i) {
                    title = title.strong();
                }
                ui.label(title);
                egui::ComboBox::from_id_salt("kind")
                    .selected_text(match l.kind {
                        LightType::Point => "point",
                        LightType::Directional => "directional",
                        LightType::Spot => "spot",
                    })
                    .show_ui(ui, |ui| {
                        ui.selectable_value(&mut l.kind, LightType::Point, "point");
                        ui.selectable_value(&mut l.kind, LightType::Directional, "directional");
                        ui.selectable_value(&mut l.kind, LightType::Spot, "spot");
                    });
                if ui.button("remove").clicked() {
                    remove = Some(i);
                }
            });
            if l.kind != LightType::Directional {
                vec3(ui, "position", &mut l.position);
            }
            if l.kind != LightType::Point {
                vec3(ui, "direction", &mut l.direction);
            }
            rgb(ui, "intensity Is", &mut l.intensity);
            strength(ui, &mut l.intensity);
            rgb(ui, "ambient Ia", &mut l.ambient);
            if l.kind == LightType::Spot {
                ui.add(egui::Slider::new(&mut l.cutoff, 0.0..=90.0).text("cutoff °"));
                ui.add(egui::Slider::new(&mut l.exponent, 0.0..=128.0).text("exponent e"));
            }
            if l.kind != LightType::Directional {
                vec3(ui, "attenuation kc kl kq", &mut l.attenuation);
            }
            ui.horizontal(|ui| {
                ui.radio_value(&mut l.space, SpaceKind::World, "world");
                ui.radio_value(&mut l.space, SpaceKind::Camera, "camera");
                if !info.points {
                    ui.checkbox(&mut l.shadows, "shadows");
                }
            });
        });
        ui.separator();
    }
    if let Some(i) = remove {
        lights.remove(i);
    }
    if lights.len() < meshlight_gpu::MAX_LIGHTS {
        ui.horizontal(|ui| {
            if ui.button("add light").clicked() {
                lights.push(LightSection::default());
            }
            if ui.button("add spot").clicked() {
                act.add_spot = true;
            }
        });
    }
}

/// The lighting inspector: the equation with its numbers filled in.
fn inspector(ui: &mut egui::Ui, info: &PanelInfo<'_>, act: &mut Actions) {
    let Some(i) = info.inspection else {
        return;
    };
    ui.label("I = Σ over lights of  Ia ρa + max(0, Is ρd (s·m)) + max(0, Is ρsp (r·v)^f)");
    if i.lights.iter().any(|l| l.visible.is_some()) {
        ui.label("with shadows (beyond the lecture): a shadowed light's last two terms × its visibility v");
    }
    if i.shadows_pending {
        ui.label("shadows: building the shadow maps; the terms below are without v until then");
    }
    let spec = match info.specular {
        SpecularModel::Phong => "(r·v)^f",
        SpecularModel::BlinnPhong => "(h·m)^f",
    };
    ui.label("white m, yellow v, orange s, violet r or h");
    ui.label(format!("point {}", v3(i.point)));
    ui.label(format!(
        "m {}{}",
        v3(i.m),
        if i.back_face { "  (back face)" } else { "" }
    ));
    ui.label(format!("v {}", v3(i.v)));
    ui.label(format!(
        "ρa {}  ρd {}  ρsp {}  f {}",
        v3(i.material.ambient),
        v3(i.material.diffuse),
        v3(i.material.specular),
        i.material.shininess
    ));
    for (k, l) in i.lights.iter().enumerate() {
        ui.push_id(("inspect", k), |ui| {
            ui.label(egui::RichText::new(format!("light {}", k + 1)).strong());
            match l.s {
                Some(s) => {
                    ui.label(format!("s {}   s·m = {:.4}", v3(s), l.s_dot_m));
                    match info.specular {
                        SpecularModel::Phong => {
                            ui.label(format!("r {}   r·v = {:.4}", v3(l.r), l.specular_cos))
                        }
                        SpecularModel::BlinnPhong => {
                            ui.label(format!("h {}   h·m = {:.4}", v3(l.h), l.specular_cos))
                        }
                    };
                    ui.label(format!("Is (attenuated, spot) {}", v3(l.intensity)));
                }
                None => {
                    ui.label("no direct light here (outside the cone, or no direction)");
                }
            }
            ui.label(format!("Ia ρa = {}", v3(l.terms.ambient)));
            match l.visible {
                // The shadow extension: v scales the direct terms.
                Some(seen) => {
                    ui.label(format!("v = {seen:.4} (its shadow map)"));
                    ui.label(format!("v max(0, Is ρd (s·m)) = {}", v3(l.terms.diffuse)));
                    ui.label(format!(
                        "v max(0, Is ρsp {spec}) = {}",
                        v3(l.terms.specular)
                    ));
                }
                None => {
                    ui.label(format!("max(0, Is ρd (s·m)) = {}", v3(l.terms.diffuse)));
                    ui.label(format!("max(0, Is ρsp {spec}) = {}", v3(l.terms.specular)));
                }
            }
        });
    }
    ui.label(egui::RichText::new(format!("I = Σ = {}", v3(i.sum))).strong());
    ui.label(format!("clamped to [0, 1]: {}", v3(i.clamped)));
    if ui.button("clear").clicked() {
        act.clear_inspector = true;
    }
}
