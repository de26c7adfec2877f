//! `meshlight render`: a mesh to PNG or JPEG with the CPU rasterizer or the GPU.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};

use crate::args::*;
use crate::io::*;
use crate::meshops;
use crate::timings::Timings;

/// `meshlight render`'s flags.
#[derive(clap::Args)]
pub(crate) struct Args {
    /// The mesh file: PLY, OBJ, STL, OFF or glTF (or use --example).
    #[arg(required_unless_present_any = ["example", "print_scene"])]
    pub(crate) mesh: Option<PathBuf>,
    /// Use a built-in example mesh instead of a file.
    #[arg(long, value_enum, conflicts_with = "mesh")]
    pub(crate) example: Option<Example>,
    /// The image to write, PNG or JPEG by its extension (.png, .jpg,
    /// .jpeg; `-` is a PNG on stdout; with --turntable N: OUT-000.png,
    /// OUT-001.png, ...).
    #[arg(short = 'o', long = "output", required_unless_present = "print_scene")]
    pub(crate) output: Option<PathBuf>,
    /// A TOML scene file: camera, material, render settings, lights.
    #[arg(long, value_name = "FILE")]
    pub(crate) scene: Option<PathBuf>,
    /// Image size in pixels, as WIDTHxHEIGHT.
    #[arg(long, value_parser = parse_size, value_name = "WxH")]
    pub(crate) size: Option<(u32, u32)>,
    /// Shading mode.
    #[arg(long, value_enum)]
    pub(crate) shading: Option<ShadingArg>,
    /// Specular model.
    #[arg(long, value_enum)]
    pub(crate) specular: Option<SpecularArg>,
    /// Projection.
    #[arg(long, value_enum)]
    pub(crate) projection: Option<ProjectionArg>,
    /// Orbit angle around the up axis, degrees (0 looks from +z when +y
    /// is up, from -y when +z is).
    #[arg(long, allow_negative_numbers = true, value_name = "DEG", value_parser = parse_finite)]
    pub(crate) azimuth: Option<f32>,
    /// Orbit angle above the horizon, degrees.
    #[arg(long, allow_negative_numbers = true, value_name = "DEG", value_parser = parse_finite)]
    pub(crate) elevation: Option<f32>,
    /// Background colour, linear RGB in [0, 1], as R,G,B.
    #[arg(long, value_parser = parse_rgb, value_name = "R,G,B")]
    pub(crate) background: Option<[f32; 3]>,
    /// Supersampling factor per axis (anti-aliasing).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=16))]
    pub(crate) samples: Option<u32>,
    /// Output gamma (1 writes the equation's linear values).
    #[arg(long, value_parser = parse_positive)]
    pub(crate) gamma: Option<f32>,
    /// Vertex normals: keep the file's (computed when it has none), smooth
    /// (always computed), flat (computed with a crease of 0), none (each
    /// face lit with its own normal: flat shading), or estimate.
    #[arg(long, value_enum)]
    pub(crate) normals: Option<meshops::NormalsMode>,
    /// How face normals are weighted into computed vertex normals.
    #[arg(long, value_enum)]
    pub(crate) weighting: Option<meshops::WeightingArg>,
    /// Crease angle for computed normals, degrees (180 = fully smooth).
    #[arg(long, value_name = "DEGREES", value_parser = parse_angle)]
    pub(crate) crease: Option<f32>,
    /// With --normals estimate: neighbours per point (3 to 64).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(3..=64))]
    pub(crate) neighbours: Option<u32>,
    /// Draw every vertex as a point (a file without faces is drawn as
    /// points anyway).
    #[arg(long)]
    pub(crate) points: bool,
    /// Points: the splat's diameter in pixels (default: from the point density).
    #[arg(long, value_name = "PIXELS", value_parser = parse_point_size)]
    pub(crate) point_size: Option<f32>,
    /// Print the complete effective scene as TOML on stdout (it can be fed
    /// back with --scene). Without -o, nothing is rendered.
    #[arg(long)]
    pub(crate) print_scene: bool,
    /// Write N frames orbiting the mesh: OUT-000.png ...
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=100_000))]
    pub(crate) turntable: Option<u32>,
    /// Render offscreen through the GPU pipeline (wgpu; on a machine
    /// without a GPU, Mesa's lavapipe) instead of the CPU rasterizer.
    #[arg(long)]
    pub(crate) gpu: bool,
    /// The flags `view` takes too.
    #[command(flatten)]
    pub(crate) shared: Shared,
}

/// Runs `meshlight render`.
pub(crate) fn run(args: Args, timings: &mut Timings) -> anyhow::Result<()> {
    let Args {
        shared,
        mesh,
        example,
        output,
        scene,
        size,
        shading,
        specular,
        projection,
        azimuth,
        elevation,
        background,
        samples,
        gamma,
        normals,
        weighting,
        crease,
        neighbours,
        points,
        point_size,
        print_scene,
        turntable,
        gpu,
    } = args;
    let mut sc = read_scene(scene.as_deref())?;
    use meshlight_scene::{NormalsFlag, ProjectionKind, ShadingKind, SpecularKind, WeightingKind};
    let flags = meshlight_scene::RenderFlags {
        width: size.map(|s| s.0),
        height: size.map(|s| s.1),
        shading: shading.map(|v| match v {
            ShadingArg::Flat => ShadingKind::Flat,
            ShadingArg::Gouraud => ShadingKind::Gouraud,
            ShadingArg::Phong => ShadingKind::Phong,
        }),
        specular: specular.map(|v| match v {
            SpecularArg::Phong => SpecularKind::Phong,
            SpecularArg::BlinnPhong => SpecularKind::BlinnPhong,
        }),
        projection: projection.map(|v| match v {
            ProjectionArg::Perspective => ProjectionKind::Perspective,
            ProjectionArg::Orthographic => ProjectionKind::Orthographic,
        }),
        azimuth,
        elevation,
        fov_y: None,
        background: background.map(meshlight_scene::Rgb),
        samples,
        gamma,
        normals: normals.map(|n| match n {
            meshops::NormalsMode::Keep => NormalsFlag::Keep,
            meshops::NormalsMode::Smooth => NormalsFlag::Smooth,
            meshops::NormalsMode::Flat => NormalsFlag::Flat,
            meshops::NormalsMode::None => NormalsFlag::None,
            meshops::NormalsMode::Estimate => NormalsFlag::Estimate,
        }),
        weighting: weighting.map(|w| match w {
            meshops::WeightingArg::Area => WeightingKind::Area,
            meshops::WeightingArg::Angle => WeightingKind::Angle,
            meshops::WeightingArg::Uniform => WeightingKind::Uniform,
        }),
        crease,
        neighbours,
        points: points.then_some(true),
        point_size,
        ..shared.flags()
    };
    flags.apply(&mut sc).map_err(|why| {
        // The rule's words, in the flags' spelling.
        Usage(
            why.replace("normals \"none\"", "--normals none")
                .replace("shading \"flat\"", "--shading flat")
                .replace("other normals", "other --normals"),
        )
    })?;
    if let Err((key, why)) = sc.validate() {
        // A value out of its range is a usage error: exit 2, as
        // clap's own range checks.
        return Err(Usage(format!("{key} {why} (from the flags or the scene file)")).into());
    }
    if print_scene && mesh.is_none() && example.is_none() {
        print!(
            "{}",
            meshlight_pipeline::effective(&sc, None).to_toml_every_key()
        );
        return Ok(());
    }
    let image_format = match output
        .as_deref()
        .map(meshlight_pipeline::ImageFormat::for_path)
    {
        Some(Err(why)) => return Err(Usage(why).into()),
        Some(Ok(f)) => f,
        None => meshlight_pipeline::ImageFormat::Png,
    };
    if let Some(out) = output.as_deref().filter(|o| is_stdout(o)) {
        let why = if turntable.is_some() {
            Some("--turntable writes numbered files (OUT-000.png ...); give -o a file name")
        } else if print_scene {
            Some("--print-scene prints the scene on stdout; -o - cannot share it")
        } else if std::io::stdout().is_terminal() {
            Some("refusing to write a PNG to a terminal: redirect stdout or name a file")
        } else {
            None
        };
        if let Some(why) = why {
            return Err(Usage(format!("-o {}: {why}", out.display())).into());
        }
    } else if let Some(out) = &output {
        let mut inputs: Vec<&Path> = mesh.iter().map(PathBuf::as_path).collect();
        if let Some(s) = &scene {
            inputs.push(s.as_path());
        }
        check_output(out, &inputs)?;
    }
    if let Some(path) = &mesh
        && let Some((name, g)) = crate::io::load_gaussians(path, shared.strict, timings)?
    {
        // Captures come in COLMAP's camera frame, y down.
        let scene_sets_up = scene
            .as_deref()
            .and_then(|p| std::fs::read_to_string(p).ok())
            .is_some_and(|t| meshlight_scene::Scene::text_sets(&t, "camera", "up"));
        meshlight_pipeline::splats::default_up(&mut sc, flags.up.is_some() || scene_sets_up);
        return render_splats(
            &name,
            &g,
            &sc,
            output,
            print_scene,
            turntable,
            gpu,
            image_format,
            timings,
        );
    }
    let (name, prepared) = load_prepared(mesh, example, shared.strict, &sc, timings)?;
    if print_scene {
        print!(
            "{}",
            meshlight_pipeline::effective(&sc, Some(prepared.sphere.radius)).to_toml_every_key()
        );
    }
    let Some(out) = output else {
        return Ok(());
    };
    let frames = turntable.unwrap_or(1);
    // The GPU path opens its device and uploads the mesh once.
    let gpu = if gpu {
        let points = prepared.primitive == meshlight_pipeline::Primitive::Points;
        if !points && prepared.tri.triangle_count() == 0 {
            bail!("{name}: nothing to draw: every face of the mesh is degenerate");
        }
        let t = Instant::now();
        let renderer = meshlight_gpu::GpuRenderer::new()?;
        let flat = sc.render.shading == meshlight_scene::ShadingKind::Flat;
        let mesh = if points {
            meshlight_gpu::GpuMesh::upload_points(
                renderer.device(),
                &meshlight_pipeline::raster_points(&prepared),
            )?
        } else {
            meshlight_gpu::GpuMesh::upload(
                renderer.device(),
                renderer.queue(),
                &meshlight_pipeline::raster_mesh(&prepared),
                flat,
            )?
        };
        timings.add("gpu_setup_ms", t);
        Some((renderer, mesh))
    } else {
        None
    };
    for k in 0..frames {
        let az = sc.camera.azimuth + 360.0 * k as f32 / frames as f32;
        let t = Instant::now();
        let image = match &gpu {
            Some((renderer, mesh)) => {
                let settings = meshlight_pipeline::frame_settings(&prepared, &sc, az);
                // The readback and resolve are held in this process too.
                meshlight_pipeline::check_memory(&sc, &settings)?;
                let (image, stats) = if prepared.primitive == meshlight_pipeline::Primitive::Points
                {
                    let size = meshlight_pipeline::point_size(&prepared, &sc, &settings);
                    renderer.render_points(
                        mesh,
                        &settings,
                        &meshlight_gpu::Overlay::default(),
                        size,
                    )?
                } else {
                    renderer.render_with_stats(mesh, &settings)?
                };
                timings.add("render_ms", t);
                timings.add_ms("gpu_draw_ms", stats.draw_ms);
                timings.add_ms("gpu_readback_ms", stats.readback_ms);
                timings.add_ms("gpu_resolve_ms", stats.resolve_ms);
                image
            }
            None => {
                let (image, stats) = meshlight_pipeline::render_frame(&prepared, &sc, az)
                    .with_context(|| name.clone())?;
                timings.add("render_ms", t);
                timings.add_ms("render_vertex_ms", stats.vertex_ms);
                timings.add_ms("render_bin_ms", stats.bin_ms);
                timings.add_ms("render_raster_ms", stats.raster_ms);
                timings.add_ms("render_shade_ms", stats.shade_ms);
                if stats.shadow_ms > 0.0 {
                    timings.add_ms("render_shadow_maps_ms", stats.shadow_ms);
                }
                image
            }
        };
        let frame = turntable.map(|_| (k, frames));
        write_frame(&image, &out, frame, image_format, timings)?;
    }
    Ok(())
}

/// `render` of a splat scene: on the CPU, frame after frame, with the
/// renderer's stages in the timings.
#[allow(clippy::too_many_arguments)]
fn render_splats(
    name: &str,
    g: &meshlight_splat::Gaussians,
    sc: &meshlight_scene::Scene,
    output: Option<PathBuf>,
    print_scene: bool,
    turntable: Option<u32>,
    gpu: bool,
    image_format: meshlight_pipeline::ImageFormat,
    timings: &mut Timings,
) -> anyhow::Result<()> {
    eprintln!(
        "note: {name}: a 3D Gaussian Splatting scene ({} splats, SH degree {}): drawn as radiance, so the scene's lights, shadows and ground do not apply",
        g.len(),
        g.sh_degree
    );
    let sphere = meshlight_pipeline::splats::splat_sphere(g);
    if print_scene {
        print!(
            "{}",
            meshlight_pipeline::effective(sc, Some(sphere.radius)).to_toml_every_key()
        );
    }
    let Some(out) = output else {
        return Ok(());
    };
    let frames = turntable.unwrap_or(1);
    // The GPU path opens its device and uploads the scene once; each
    // frame's order is sorted on the CPU.
    let mut on_gpu = if gpu {
        let t = Instant::now();
        let renderer = meshlight_gpu::GpuRenderer::new()?;
        // A scene larger than the device binds is drawn on the CPU, with a note.
        let splats = match meshlight_gpu::GpuSplats::upload(renderer.device(), g) {
            Ok(s) => Some(s),
            Err(e) => {
                eprintln!("note: {name}: drawn on the CPU: {e}");
                None
            }
        };
        timings.add("gpu_setup_ms", t);
        splats.map(|s| (renderer, s))
    } else {
        None
    };
    for k in 0..frames {
        let az = sc.camera.azimuth + 360.0 * k as f32 / frames as f32;
        if let Some((renderer, splats)) = &mut on_gpu {
            let cam = meshlight_pipeline::splats::splat_camera(sc, sphere, az);
            let r = &sc.render;
            let s = r.samples.max(1);
            let t = Instant::now();
            let proj = meshlight_splat::Projection2::new(&cam, r.width * s, r.height * s);
            let order = meshlight_splat::depth_order(g, &proj);
            splats.set_order(renderer.queue(), &order);
            timings.add("splat_sort_ms", t);
            let t = Instant::now();
            let bg = glam::Vec3::from_array(r.background.0);
            let (image, stats) =
                renderer.render_splats(splats, &cam, (r.width, r.height), s, bg)?;
            timings.add("render_ms", t);
            timings.add_ms("gpu_draw_ms", stats.draw_ms);
            timings.add_ms("gpu_readback_ms", stats.readback_ms);
            let frame = turntable.map(|_| (k, frames));
            write_frame(&image, &out, frame, image_format, timings)?;
            continue;
        }
        let t = Instant::now();
        let (image, st) = meshlight_pipeline::splats::render_gaussians(g, sphere, sc, az);
        timings.add("render_ms", t);
        timings.add_ms("splat_preprocess_ms", st.preprocess_ms);
        timings.add_ms("splat_sort_ms", st.sort_ms);
        timings.add_ms("splat_blend_ms", st.blend_ms);
        let frame = turntable.map(|_| (k, frames));
        write_frame(&image, &out, frame, image_format, timings)?;
    }
    Ok(())
}

/// Writes one rendered frame: to `out`, or with `frame` (k of n) to the
/// turntable's numbered file beside it; `-` is stdout.
fn write_frame(
    image: &meshlight_raster::Image,
    out: &Path,
    frame: Option<(u32, u32)>,
    image_format: meshlight_pipeline::ImageFormat,
    timings: &mut Timings,
) -> anyhow::Result<()> {
    let path = match frame {
        Some((k, n)) => meshlight_pipeline::frame_path(out, k, n),
        None => out.to_path_buf(),
    };
    let t = Instant::now();
    if is_stdout(&path) {
        let bytes =
            meshlight_pipeline::encode_image(image, image_format).context("encoding the image")?;
        write_stdout(|w| w.write_all(&bytes).context("writing to stdout"))?;
    } else {
        meshlight_pipeline::write_image(image, &path, image_format)?;
    }
    timings.add("encode_ms", t);
    Ok(())
}
