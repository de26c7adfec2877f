//! `meshlight view`: the mesh in a window.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;

use crate::args::*;
use crate::io::*;
use crate::timings::Timings;

/// `meshlight view`'s flags.
#[derive(clap::Args)]
pub(crate) struct Args {
    /// The mesh file: PLY, OBJ, STL, OFF or glTF (or use --example; with
    /// neither, the window waits for a dropped file).
    pub(crate) mesh: Option<PathBuf>,
    /// Use a built-in example mesh instead of a file.
    #[arg(long, value_enum, conflicts_with = "mesh")]
    pub(crate) example: Option<Example>,
    /// A TOML scene file, as for `render`.
    #[arg(long, value_name = "FILE")]
    pub(crate) scene: Option<PathBuf>,
    /// Window size in pixels, as WIDTHxHEIGHT.
    #[arg(long, value_parser = parse_size, value_name = "WxH")]
    pub(crate) size: Option<(u32, u32)>,
    /// Save a screenshot after FRAMES frames and exit (for tests).
    #[arg(long, num_args = 2, value_names = ["FRAMES", "OUT.png"])]
    pub(crate) screenshot_after: Option<Vec<String>>,
    /// Start with the side panel hidden (L shows it): the 3-D view fills the window.
    #[arg(long)]
    pub(crate) no_panel: bool,
    /// The flags `render` takes too.
    #[command(flatten)]
    pub(crate) shared: Shared,
}

/// Runs `meshlight view`.
pub(crate) fn run(args: Args, timings: &mut Timings) -> anyhow::Result<()> {
    let Args {
        shared,
        mesh,
        example,
        scene,
        size,
        screenshot_after,
        no_panel,
    } = args;
    let mut sc = read_scene(scene.as_deref())?;
    let up_given = shared.flags().up.is_some()
        || scene
            .as_deref()
            .and_then(|p| std::fs::read_to_string(p).ok())
            .is_some_and(|t| meshlight_scene::Scene::text_sets(&t, "camera", "up"));
    let flags = meshlight_scene::RenderFlags {
        width: size.map(|s| s.0),
        height: size.map(|s| s.1),
        ..shared.flags()
    };
    flags.apply(&mut sc).map_err(Usage)?;
    let shot = match screenshot_after {
        Some(v) => {
            let frames: u32 =
                v[0].parse().ok().filter(|&n| n > 0).with_context(|| {
                    format!("--screenshot-after: {:?} is not a frame count", v[0])
                })?;
            let path = PathBuf::from(&v[1]);
            if let Err(why) = meshlight_pipeline::ImageFormat::for_path(&path) {
                return Err(Usage(why).into());
            }
            Some((frames, path))
        }
        None => None,
    };
    let source = match (mesh, example) {
        (Some(path), _) => Some(meshlight_window::Source::File(path)),
        (None, Some(Example::Cube)) => Some(meshlight_window::Source::Static(
            "example:cube".into(),
            EXAMPLE_CUBE,
        )),
        (None, None) => None,
    };
    if shot.is_some() && source.is_none() {
        return Err(Usage(
            "--screenshot-after needs a mesh to draw: give a MESH or --example cube".into(),
        )
        .into());
    }
    let title = format!(
        "meshlight - {}",
        source
            .as_ref()
            .map_or("drop a PLY file".into(), meshlight_window::Source::name)
    );
    let t = Instant::now();
    let report = meshlight_window::run(meshlight_window::ViewArgs {
        title,
        source,
        scene: sc,
        screenshot_after: shot,
        panel: !no_panel,
        strict: shared.strict,
        up_given,
    })?;
    timings.add_ms("load_ms", report.load_ms);
    timings.add_ms("normals_ms", report.normals_ms);
    timings.add("view_ms", t);
    timings.add_ms("view_frames", f64::from(report.frames));
    timings.add_ms("view_mean_frame_ms", report.mean_frame_ms);
    Ok(())
}
