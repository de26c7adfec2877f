//! The `meshlight` command line.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::{Parser, Subcommand, ValueEnum};
use meshlight_ply::{FileBytes, Format, ReadOptions};

mod info;
mod meshops;
mod timings;

use timings::Timings;

/// The system allocator, with transparent huge pages for big buffers (see meshlight-alloc).
#[global_allocator]
static ALLOC: meshlight_alloc::HugePages = meshlight_alloc::HugePages;

/// The lecture's cube: 8 vertices and 6 quads, built into the binary.
const EXAMPLE_CUBE: &[u8] = include_bytes!("../../../testdata/ply/lecture_cube.ply");

#[derive(Parser)]
#[command(
    name = "meshlight",
    version,
    about = "Open, inspect, convert and render PLY meshes"
)]
struct Cli {
    /// Print how long each stage took, at exit, on stderr: `--timings` for a table, `--timings json` for JSON.
    #[arg(
        long,
        global = true,
        num_args = 0..=1,
        require_equals = true,
        default_missing_value = "table",
        value_name = "STYLE"
    )]
    timings: Option<TimingsStyle>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum TimingsStyle {
    Table,
    Json,
}

#[derive(Clone, Copy, ValueEnum)]
enum FormatArg {
    Ascii,
    #[value(name = "binary_little_endian", alias = "binary-little-endian")]
    BinaryLittleEndian,
    #[value(name = "binary_big_endian", alias = "binary-big-endian")]
    BinaryBigEndian,
}

impl From<FormatArg> for Format {
    fn from(f: FormatArg) -> Format {
        match f {
            FormatArg::Ascii => Format::Ascii,
            FormatArg::BinaryLittleEndian => Format::BinaryLittleEndian,
            FormatArg::BinaryBigEndian => Format::BinaryBigEndian,
        }
    }
}

#[derive(Subcommand)]
enum Command {
    /// Describe a PLY file: format, elements, properties, comments, warnings and a mesh summary.
    Info {
        /// The PLY file (or use --example).
        #[arg(required_unless_present = "example")]
        file: Option<PathBuf>,
        /// Use a built-in example mesh instead of a file.
        #[arg(long, value_enum, conflicts_with = "file")]
        example: Option<Example>,
        /// Print one JSON object (the stable interface for scripts).
        #[arg(long)]
        json: bool,
        /// Treat every warning as an error.
        #[arg(long)]
        strict: bool,
    },
    /// Rewrite a PLY file, keeping every element and property.
    Convert {
        /// Input PLY file.
        input: PathBuf,
        /// Output PLY file (written to a temporary name, then renamed).
        output: PathBuf,
        /// Output format (default: the input's).
        #[arg(long, value_enum)]
        format: Option<FormatArg>,
        /// Treat every warning as an error.
        #[arg(long)]
        strict: bool,
        /// Write a triangle mesh: polygons are tessellated, degenerate faces dropped.
        #[arg(long)]
        triangulate: bool,
        /// Which normals to write (keep: the file's, else smooth ones; with
        /// --weighting or --crease and no --normals: smooth, recomputed, as in
        /// render). Giving --normals, --weighting or --crease writes the mesh
        /// (vertex and face elements) instead of copying every element.
        #[arg(long, value_enum)]
        normals: Option<meshops::NormalsMode>,
        /// How face normals are weighted into vertex normals [default: area].
        #[arg(long, value_enum)]
        weighting: Option<meshops::WeightingArg>,
        /// Crease angle in degrees: faces meeting at a sharper angle do not share
        /// a normal (0 = flat, 180 = fully smooth).
        #[arg(long, value_name = "DEGREES", value_parser = parse_angle)]
        crease: Option<f32>,
        /// With --normals estimate: neighbours per point (3 to 64).
        #[arg(long, value_name = "N", default_value_t = 16, value_parser = clap::value_parser!(u32).range(3..=64))]
        neighbours: u32,
        /// auto: make the winding consistent in every piece and turn each
        /// closed piece outwards (open ones follow the file's normals), and
        /// write the mesh so; keep (the default): the file's winding.
        #[arg(long, value_enum)]
        orient: Option<OrientArg>,
    },
    /// Render a mesh to PNG with the CPU rasterizer (no GPU or display needed).
    ///
    /// Settings come from the scene file (see docs/scene.md), then the flags,
    /// which override it.
    Render {
        /// The PLY file (or use --example).
        #[arg(required_unless_present_any = ["example", "print_scene"])]
        mesh: Option<PathBuf>,
        /// Use a built-in example mesh instead of a file.
        #[arg(long, value_enum, conflicts_with = "mesh")]
        example: Option<Example>,
        /// The image to write, PNG or JPEG by its extension (.png, .jpg,
        /// .jpeg; `-` is a PNG on stdout; with --turntable N: OUT-000.png,
        /// OUT-001.png, ...).
        #[arg(short = 'o', long = "output", required_unless_present = "print_scene")]
        output: Option<PathBuf>,
        /// A TOML scene file: camera, material, render settings, lights.
        #[arg(long, value_name = "FILE")]
        scene: Option<PathBuf>,
        /// Image size in pixels, as WIDTHxHEIGHT.
        #[arg(long, value_parser = parse_size, value_name = "WxH")]
        size: Option<(u32, u32)>,
        /// Shading mode.
        #[arg(long, value_enum)]
        shading: Option<ShadingArg>,
        /// Specular model.
        #[arg(long, value_enum)]
        specular: Option<SpecularArg>,
        /// Projection.
        #[arg(long, value_enum)]
        projection: Option<ProjectionArg>,
        /// Orbit angle around the up axis, degrees (0 looks from +z when +y
        /// is up, from -y when +z is).
        #[arg(long, allow_negative_numbers = true, value_name = "DEG", value_parser = parse_finite)]
        azimuth: Option<f32>,
        /// Orbit angle above the horizon, degrees.
        #[arg(long, allow_negative_numbers = true, value_name = "DEG", value_parser = parse_finite)]
        elevation: Option<f32>,
        /// Background colour, linear RGB in [0, 1], as R,G,B.
        #[arg(long, value_parser = parse_rgb, value_name = "R,G,B")]
        background: Option<[f32; 3]>,
        /// Supersampling factor per axis (anti-aliasing).
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=16))]
        samples: Option<u32>,
        /// Output gamma (1 writes the equation's linear values).
        #[arg(long, value_parser = parse_positive)]
        gamma: Option<f32>,
        /// Vertex normals: keep the file's (computed when it has none), smooth
        /// (always computed), flat (computed with a crease of 0), none (each
        /// face lit with its own normal: flat shading), or estimate.
        #[arg(long, value_enum)]
        normals: Option<meshops::NormalsMode>,
        /// How face normals are weighted into computed vertex normals.
        #[arg(long, value_enum)]
        weighting: Option<meshops::WeightingArg>,
        /// Crease angle for computed normals, degrees (180 = fully smooth).
        #[arg(long, value_name = "DEGREES", value_parser = parse_angle)]
        crease: Option<f32>,
        /// With --normals estimate: neighbours per point (3 to 64).
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(3..=64))]
        neighbours: Option<u32>,
        /// Draw every vertex as a point (a file without faces is drawn as
        /// points anyway).
        #[arg(long)]
        points: bool,
        /// Points: the splat's diameter in pixels (default: from the point density).
        #[arg(long, value_name = "PIXELS", value_parser = parse_point_size)]
        point_size: Option<f32>,
        /// Orientation at load: auto (the default) makes the winding consistent
        /// in every piece and turns each piece outwards; keep draws the
        /// file's winding as it is.
        #[arg(long, value_enum)]
        orient: Option<OrientArg>,
        /// Which axis of the file points up: +x, -x, +y, -y, +z or -z (Z-up
        /// is what most scanners and CAD tools write). The orbit turns around it.
        #[arg(long, value_parser = parse_up, value_name = "AXIS", allow_hyphen_values = true)]
        up: Option<[f32; 3]>,
        /// Print the complete effective scene as TOML on stdout (it can be fed
        /// back with --scene). Without -o, nothing is rendered.
        #[arg(long)]
        print_scene: bool,
        /// Write N frames orbiting the mesh: OUT-000.png ...
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=100_000))]
        turntable: Option<u32>,
        /// Treat every PLY warning as an error.
        #[arg(long)]
        strict: bool,
        /// Render offscreen through the GPU pipeline (wgpu; on a machine
        /// without a GPU, Mesa's lavapipe) instead of the CPU rasterizer.
        #[arg(long)]
        gpu: bool,
        /// Every light casts shadows (shadow maps; an extension of the
        /// lecture's local model: each light's diffuse and specular terms
        /// are scaled by its visibility), with the CPU rasterizer and --gpu.
        #[arg(long)]
        shadows: bool,
        /// A ground plane under the model, across the up axis, which
        /// receives shadows (its colour: the scene's ground_color, else the
        /// material's).
        #[arg(long)]
        ground: bool,
    },
    /// Open the mesh in a window (wgpu + winit): orbit, pan, zoom, shading keys.
    ///
    /// Left drag orbits (T: turntable/trackball), or moves a light's handle;
    /// right or middle drag pans, the wheel zooms to the cursor, a click
    /// inspects the lighting at a point, a double click centres there. R
    /// resets, 1-6 standard views, U the up axis, F flat/Gouraud/Phong, B Phong/Blinn-Phong,
    /// W wireframe, N normals, G light gizmos, A adds a spot light, O
    /// orthographic, L the panel, H help, S or F12 screenshot (with its scene
    /// as TOML), Esc quits. Drop a PLY file on the window to open it, or a
    /// .toml scene to load it.
    View {
        /// The PLY file (or use --example; with neither, the window waits for
        /// a dropped file).
        mesh: Option<PathBuf>,
        /// Use a built-in example mesh instead of a file.
        #[arg(long, value_enum, conflicts_with = "mesh")]
        example: Option<Example>,
        /// A TOML scene file, as for `render`.
        #[arg(long, value_name = "FILE")]
        scene: Option<PathBuf>,
        /// Window size in pixels, as WIDTHxHEIGHT.
        #[arg(long, value_parser = parse_size, value_name = "WxH")]
        size: Option<(u32, u32)>,
        /// Save a screenshot after FRAMES frames and exit (for tests).
        #[arg(long, num_args = 2, value_names = ["FRAMES", "OUT.png"])]
        screenshot_after: Option<Vec<String>>,
        /// Start with the side panel hidden (L shows it): the 3-D view fills the window.
        #[arg(long)]
        no_panel: bool,
        /// Orientation at load: auto (the default) makes the winding consistent
        /// in every piece and turns each piece outwards; keep draws the
        /// file's winding as it is.
        #[arg(long, value_enum)]
        orient: Option<OrientArg>,
        /// Which axis of the file points up: +x, -x, +y, -y, +z or -z (Z-up
        /// is what most scanners and CAD tools write). The orbit turns around it.
        #[arg(long, value_parser = parse_up, value_name = "AXIS", allow_hyphen_values = true)]
        up: Option<[f32; 3]>,
        /// Every light casts shadows, as `render --shadows` (the panel has a
        /// checkbox per light).
        #[arg(long)]
        shadows: bool,
        /// A ground plane under the model that receives shadows, as `render
        /// --ground` (the panel toggles it).
        #[arg(long)]
        ground: bool,
        /// Treat every PLY warning as an error.
        #[arg(long)]
        strict: bool,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum ShadingArg {
    Flat,
    Gouraud,
    Phong,
}

#[derive(Clone, Copy, ValueEnum)]
enum SpecularArg {
    Phong,
    #[value(name = "blinn-phong", alias = "blinn")]
    BlinnPhong,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum OrientArg {
    Auto,
    Keep,
}

impl From<OrientArg> for meshlight_scene::OrientKind {
    fn from(o: OrientArg) -> meshlight_scene::OrientKind {
        match o {
            OrientArg::Auto => meshlight_scene::OrientKind::Auto,
            OrientArg::Keep => meshlight_scene::OrientKind::Keep,
        }
    }
}

/// An up axis: +x, -x, +y, -y, +z or -z.
fn parse_up(s: &str) -> Result<[f32; 3], String> {
    meshlight_scene::up_axis(s)
        .ok_or_else(|| format!("expected one of +x, -x, +y, -y, +z, -z, got {s:?}"))
}

#[derive(Clone, Copy, ValueEnum)]
enum ProjectionArg {
    Perspective,
    Orthographic,
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WIDTHxHEIGHT, like 1280x960, got {s:?}"))?;
    let num = |v: &str| {
        v.trim()
            .parse::<u32>()
            .ok()
            .filter(|&n| (1..=16384).contains(&n))
            .ok_or_else(|| format!("{v:?} is not a size from 1 to 16384"))
    };
    Ok((num(w)?, num(h)?))
}

/// A number, for the range parsers below.
fn parse_number(s: &str) -> Result<f32, String> {
    s.trim()
        .parse::<f32>()
        .map_err(|_| format!("expected a number, got {s:?}"))
}

/// A finite number (an angle): out-of-range flag values are usage errors,
/// exit 2, like every other flag clap refuses.
fn parse_finite(s: &str) -> Result<f32, String> {
    let v = parse_number(s)?;
    v.is_finite()
        .then_some(v)
        .ok_or_else(|| format!("must be a finite number, got {s:?}"))
}

/// An angle of 0 to 180 degrees (a crease).
fn parse_angle(s: &str) -> Result<f32, String> {
    let v = parse_number(s)?;
    (0.0..=180.0)
        .contains(&v)
        .then_some(v)
        .ok_or_else(|| format!("must be 0 to 180 degrees, got {s:?}"))
}

/// A positive finite number (gamma).
fn parse_positive(s: &str) -> Result<f32, String> {
    let v = parse_number(s)?;
    (v > 0.0 && v.is_finite())
        .then_some(v)
        .ok_or_else(|| format!("must be a positive number, got {s:?}"))
}

/// A splat diameter: above 0 and at most 256 pixels (the scene's rule).
/// `--shadows` (every light casts them) and `--ground`, on a scene.
fn shadows_and_ground(sc: &mut meshlight_scene::Scene, shadows: bool, ground: bool) {
    if ground {
        sc.render.ground = true;
    }
    if shadows {
        let mut lights = sc.light_sections();
        for l in &mut lights {
            l.shadows = true;
        }
        sc.lights = Some(lights);
    }
}

fn parse_point_size(s: &str) -> Result<f32, String> {
    let v = parse_number(s)?;
    (v > 0.0 && v <= 256.0)
        .then_some(v)
        .ok_or_else(|| format!("must be a number of pixels above 0 and at most 256, got {s:?}"))
}

fn parse_rgb(s: &str) -> Result<[f32; 3], String> {
    let parts: Vec<&str> = s.split(',').collect();
    let [r, g, b] = parts.as_slice() else {
        return Err(format!("expected R,G,B like 0.1,0.1,0.12, got {s:?}"));
    };
    let num = |v: &str| {
        v.trim()
            .parse::<f32>()
            .ok()
            .filter(|x| (0.0..=1.0).contains(x))
            .ok_or_else(|| format!("{v:?} is not a number from 0 to 1"))
    };
    Ok([num(r)?, num(g)?, num(b)?])
}

impl Command {
    /// What the command works on, for an error that has no better place:
    /// its input file, or the example.
    fn subject(&self) -> String {
        let file = match self {
            Command::Info { file, .. } => file.as_deref(),
            Command::Convert { input, .. } => Some(input.as_path()),
            Command::Render { mesh, .. } | Command::View { mesh, .. } => mesh.as_deref(),
        };
        file.map_or_else(|| "the example".to_owned(), |f| f.display().to_string())
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum Example {
    /// The lecture's cube: 8 vertices, 6 quads.
    Cube,
}

/// The command line, with `--timings json` and `--timings table` (a space
/// before the style) joined into `--timings=STYLE`, so that a bare `--timings`
/// never takes the next word (`meshlight --timings info ...`) as its style.
fn args() -> Vec<std::ffi::OsString> {
    let mut out = Vec::new();
    let mut it = std::env::args_os().peekable();
    while let Some(a) = it.next() {
        if a == "--timings"
            && let Some(style) = it.next_if(|n| n == "json" || n == "table")
        {
            let mut joined = std::ffi::OsString::from("--timings=");
            joined.push(style);
            out.push(joined);
            continue;
        }
        out.push(a);
    }
    out
}

fn main() -> ExitCode {
    meshlight_alloc::keep_freed_memory();
    quiet_vulkan_layers();
    let cli = Cli::parse_from(args());
    if !matches!(cli.command, Command::View { .. }) {
        default_sigpipe();
    }
    let mut timings = Timings::new();
    let subject = cli.command.subject();
    let result = guarded(&subject, || run(cli.command, &mut timings));
    timings.finish();
    if let Some(style) = cli.timings {
        timings::print(&timings, matches!(style, TimingsStyle::Json));
    }
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            // 0 ok, 1 bad input or failed work, 2 usage (as clap's own).
            ExitCode::from(if e.is::<Usage>() { 2 } else { 1 })
        }
    }
}

/// Runs the command; a panic inside it (a bug of meshlight's: no input
/// may cause one) becomes an error that names the file, exit 1, instead
/// of a stack trace and exit 101. The panic's message and place are kept
/// by a hook that prints nothing, and said once, in the error.
fn guarded(subject: &str, f: impl FnOnce() -> anyhow::Result<()>) -> anyhow::Result<()> {
    static PANIC: std::sync::Mutex<Option<String>> = std::sync::Mutex::new(None);
    std::panic::set_hook(Box::new(|info| {
        let what = meshlight_pipeline::panic_message(info.payload());
        let at = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        if let Ok(mut slot) = PANIC.lock() {
            slot.get_or_insert(format!("{what}{at}"));
        }
    }));
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(result) => result,
        Err(_) => {
            let what = PANIC
                .lock()
                .ok()
                .and_then(|mut s| s.take())
                .unwrap_or_else(|| "unknown cause".to_owned());
            bail!(
                "{subject}: internal error (a bug in meshlight; please report it with the file): {what}"
            )
        }
    }
}

/// Rust starts with SIGPIPE ignored, so a closed pipe on stdout (`| head`,
/// quitting `less` early) is a write error ("Broken pipe") or a panic in
/// `print!`. A command-line tool ends quietly instead, as cat and grep do:
/// the signal's default action, status 141 in the shell, nothing on
/// stderr. Not for `view`, whose connection to the window system is a
/// socket whose loss the window reports itself.
fn default_sigpipe() {
    #[cfg(unix)]
    // SAFETY: called in main before any other thread exists; it only sets
    // the signal's disposition back to the default.
    #[allow(unsafe_code)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// Mesa's Vulkan device-select layer connects to Wayland while it lists the
/// GPUs, and libwayland prints "error: XDG_RUNTIME_DIR is invalid or not
/// set" when there is no session, though nothing failed (twice, for a
/// successful `render --gpu`). Without a Wayland session the layer has
/// nothing to choose by, so it is switched off (`NODEVICE_SELECT=1`),
/// unless the user set that variable.
fn quiet_vulkan_layers() {
    let unset = |v: &str| std::env::var_os(v).is_none();
    if unset("XDG_RUNTIME_DIR") && unset("WAYLAND_DISPLAY") && unset("NODEVICE_SELECT") {
        // SAFETY: the first thing main does, before any thread exists, so
        // nothing reads the environment at the same time.
        #[allow(unsafe_code)]
        unsafe {
            std::env::set_var("NODEVICE_SELECT", "1");
        }
    }
}

/// A usage error found after parsing (flags that do not go together):
/// exit 2, like the ones clap finds.
#[derive(Debug)]
struct Usage(String);

impl std::fmt::Display for Usage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Usage {}

/// `-o -`: the output is stdout.
fn is_stdout(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// Writes bytes to stdout (`-o -`), all of them or an error.
fn write_stdout(
    write: impl FnOnce(&mut dyn std::io::Write) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    use std::io::Write;
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::with_capacity(1 << 20, stdout.lock());
    write(&mut out)?;
    out.flush().context("writing to stdout")
}

/// Input bytes with a display name.
struct Input {
    name: String,
    bytes: InputBytes,
}

enum InputBytes {
    File(FileBytes),
    Static(&'static [u8]),
}

impl Input {
    fn release(&self, start: usize, end: usize) {
        if let InputBytes::File(f) = &self.bytes {
            f.release(start, end);
        }
    }

    fn bytes(&self) -> &[u8] {
        match &self.bytes {
            InputBytes::File(f) => f,
            InputBytes::Static(s) => s,
        }
    }
}

fn open(path: &Path, timings: &mut Timings) -> anyhow::Result<Input> {
    let t = Instant::now();
    let bytes = FileBytes::open(path)?;
    timings.add("read_ms", t);
    Ok(Input {
        name: path.display().to_string(),
        bytes: InputBytes::File(bytes),
    })
}

/// A progress bar on stderr for big inputs, only when stderr is a terminal.
fn progress_bar(len: usize) -> Option<indicatif::ProgressBar> {
    if len < (32 << 20) || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(len as u64);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {bytes}/{total_bytes} {eta}")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message("reading");
    Some(bar)
}

fn print_warnings(name: &str, warnings: &[meshlight_ply::Warning]) {
    for w in warnings {
        eprintln!("warning: {name}: {w}");
    }
}

fn run(command: Command, timings: &mut Timings) -> anyhow::Result<()> {
    match command {
        Command::Info {
            file,
            example,
            json,
            strict,
        } => {
            let input = match (file, example) {
                (Some(path), _) => open(&path, timings)?,
                (None, Some(Example::Cube)) => Input {
                    name: "example:cube".into(),
                    bytes: InputBytes::Static(EXAMPLE_CUBE),
                },
                (None, None) => bail!("no input file"),
            };
            let report = read_with_progress(&input, strict, timings, |b, o| {
                info::Report::read(&input.name, b, o)
            })?;
            if json {
                println!("{}", serde_json::to_string_pretty(&report.to_json())?);
            } else {
                print_warnings(&input.name, &report.warnings);
                print!("{}", report.to_text());
            }
            Ok(())
        }
        Command::Convert {
            input,
            output,
            format,
            strict,
            triangulate,
            normals,
            weighting,
            crease,
            neighbours,
            orient,
        } => {
            let orient = orient == Some(OrientArg::Auto);
            if same_file(&input, &output) {
                bail!(
                    "{}: refusing to overwrite the input file; choose another output path",
                    output.display()
                );
            }
            let src = open(&input, timings)?;
            let mesh_job = triangulate
                || normals.is_some()
                || crease.is_some()
                || weighting.is_some()
                || orient;
            // Asking for a weighting or a crease means computing normals,
            // here as in render.
            // Orienting alone changes only the winding: no normals are
            // added to a file that has none.
            let as_is =
                normals.is_none() && crease.is_none() && weighting.is_none() && !triangulate;
            let normals = normals.unwrap_or(if crease.is_some() || weighting.is_some() {
                meshops::NormalsMode::Smooth
            } else {
                meshops::NormalsMode::Keep
            });
            let data = if mesh_job {
                let (header, mesh, rest, warnings) =
                    read_with_progress(&src, strict, timings, |b, o| {
                        meshlight_ply::read_mesh_with_rest(b, o)
                    })?;
                print_warnings(&src.name, &warnings);
                let args = meshlight_pipeline::MeshArgs {
                    triangulate,
                    normals: if as_is {
                        meshlight_pipeline::NormalsChoice::AsIs
                    } else {
                        normals.choice(neighbours)
                    },
                    weighting: weighting.unwrap_or(meshops::WeightingArg::Area).into(),
                    crease,
                    orient,
                };
                let (data, report) =
                    meshlight_pipeline::convert(mesh, &header, rest, args, timings)
                        .with_context(|| format!("{}: mesh", src.name))?;
                print_mesh_report(&src.name, &report);
                data
            } else {
                let data = read_with_progress(&src, strict, timings, meshlight_ply::read)?;
                print_warnings(&src.name, &data.warnings);
                data
            };
            let format = format.map_or(data.header.format, Format::from);
            let t = Instant::now();
            if is_stdout(&output) {
                if format != Format::Ascii && std::io::stdout().is_terminal() {
                    return Err(Usage(
                        "refusing to write a binary PLY to a terminal: redirect stdout, name a file or give --format ascii".into(),
                    )
                    .into());
                }
                write_stdout(|w| {
                    meshlight_ply::write(&data, format, w).context("writing to stdout")
                })?;
            } else {
                meshlight_ply::write_file(&data, format, &output)
                    .with_context(|| format!("writing {}", output.display()))?;
            }
            timings.add("write_ms", t);
            Ok(())
        }
        Command::View {
            mesh,
            example,
            scene,
            size,
            screenshot_after,
            no_panel,
            strict,
            orient,
            up,
            shadows,
            ground,
        } => {
            let mut sc = read_scene(scene.as_deref())?;
            shadows_and_ground(&mut sc, shadows, ground);
            if let Some(o) = orient {
                sc.normals.orient = o.into();
            }
            if let Some(u) = up {
                sc.camera.up = u;
            }
            if let Some((w, h)) = size {
                sc.render.width = w;
                sc.render.height = h;
            }
            let shot = match screenshot_after {
                Some(v) => {
                    let frames: u32 = v[0].parse().ok().filter(|&n| n > 0).with_context(|| {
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
                strict,
            })?;
            timings.add_ms("load_ms", report.load_ms);
            timings.add_ms("normals_ms", report.normals_ms);
            timings.add("view_ms", t);
            timings.add_ms("view_frames", f64::from(report.frames));
            timings.add_ms("view_mean_frame_ms", report.mean_frame_ms);
            Ok(())
        }
        Command::Render {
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
            strict,
            gpu,
            orient,
            up,
            shadows,
            ground,
        } => {
            let mut sc = read_scene(scene.as_deref())?;
            use meshlight_scene::{
                NormalsFlag, ProjectionKind, ShadingKind, SpecularKind, WeightingKind,
            };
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
                orient: orient.map(Into::into),
                up,
                shadows: shadows.then_some(true),
                ground: ground.then_some(true),
                ..Default::default()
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
                return Err(
                    Usage(format!("{key} {why} (from the flags or the scene file)")).into(),
                );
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
            let (_, prepared) = load_prepared(mesh, example, strict, &sc, timings)?;
            if print_scene {
                print!(
                    "{}",
                    meshlight_pipeline::effective(&sc, Some(prepared.sphere.radius))
                        .to_toml_every_key()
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
                    bail!("nothing to draw: every face of the mesh is degenerate");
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
                        let (image, stats) = if prepared.primitive
                            == meshlight_pipeline::Primitive::Points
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
                        let (image, stats) = meshlight_pipeline::render_frame(&prepared, &sc, az)?;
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
                let path = if turntable.is_some() {
                    meshlight_pipeline::frame_path(&out, k, frames)
                } else {
                    out.clone()
                };
                let t = Instant::now();
                if is_stdout(&path) {
                    let bytes = meshlight_pipeline::encode_image(&image, image_format)
                        .context("encoding the image")?;
                    write_stdout(|w| w.write_all(&bytes).context("writing to stdout"))?;
                } else {
                    meshlight_pipeline::write_image(&image, &path, image_format)?;
                }
                timings.add("encode_ms", t);
            }
            Ok(())
        }
    }
}

fn print_mesh_report(name: &str, r: &meshlight_pipeline::MeshReport) {
    if let Some(o) = &r.orientation {
        eprintln!(
            "note: {name}: oriented {} pieces: {} faces flipped, {} non-orientable pieces left as they are, {} with non-manifold edges, {} whose normals point against their winding",
            o.pieces,
            o.flipped_faces,
            o.inconsistent_pieces,
            o.non_manifold_pieces,
            o.normals_disagree
        );
    }
    if r.non_finite.0 > 0 {
        eprintln!(
            "warning: {name}: {} vertices with a non-finite position skipped, with the {} faces that use them",
            r.non_finite.0, r.non_finite.1
        );
    }
    if let Some(t) = &r.tessellation {
        eprintln!(
            "note: {name}: {} faces -> {} triangles; {} degenerate faces dropped ({} with fewer than 3 distinct vertices, {} with zero area), {} zero-area slivers dropped",
            t.faces,
            t.triangles,
            t.dropped_faces(),
            t.dropped_too_few_vertices,
            t.dropped_zero_area,
            t.dropped_slivers
        );
    }
    if r.fallbacks > 0 {
        eprintln!(
            "note: {name}: {} vertices touch no face with area; they got the fallback normal +z",
            r.fallbacks
        );
    }
    if r.split_vertices > 0 {
        eprintln!(
            "note: {name}: normals {}: {} vertices added by splitting along creases",
            r.normals, r.split_vertices
        );
    }
    if !r.not_written.is_empty() {
        eprintln!(
            "note: {name}: not written: {} (convert without mesh options keeps everything)",
            r.not_written.join(", ")
        );
    }
    if !r.changed.is_empty() {
        eprintln!(
            "note: {name}: written differently from the file: {}",
            r.changed.join("; ")
        );
    }
}

/// Reads the input with `read` (a reader of `meshlight_ply`), with a progress bar on a terminal.
fn read_with_progress<T>(
    src: &Input,
    strict: bool,
    timings: &mut Timings,
    read: impl FnOnce(&[u8], &ReadOptions<'_>) -> Result<T, meshlight_ply::Error>,
) -> anyhow::Result<T> {
    let bar = progress_bar(src.bytes().len());
    let cb = |done: u64, _total: u64| {
        if let Some(b) = &bar {
            b.set_position(done);
        }
    };
    let release = |a: usize, b: usize| src.release(a, b);
    let mut opts = ReadOptions::new()
        .with_strict(strict)
        .with_release(&release);
    if bar.is_some() {
        opts = opts.with_progress(&cb);
    }
    let t = Instant::now();
    let result = read(src.bytes(), &opts);
    timings.add("parse_ms", t);
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    Ok(result.map_err(|e| e.with_path(&src.name))?)
}

/// The scene file, or the default scene.
fn read_scene(path: Option<&Path>) -> anyhow::Result<meshlight_scene::Scene> {
    match path {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            meshlight_scene::Scene::from_toml(&text)
                .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
        }
        None => Ok(meshlight_scene::Scene::default()),
    }
}

/// Reads the mesh (a file or a built-in example) and prepares it for the
/// scene: normals, flat data, tessellation. Returns its display name too.
fn load_prepared(
    mesh: Option<PathBuf>,
    example: Option<Example>,
    strict: bool,
    sc: &meshlight_scene::Scene,
    timings: &mut Timings,
) -> anyhow::Result<(String, meshlight_pipeline::Prepared)> {
    let input = match (mesh, example) {
        (Some(path), _) => open(&path, timings)?,
        (None, Some(Example::Cube)) => Input {
            name: "example:cube".into(),
            bytes: InputBytes::Static(EXAMPLE_CUBE),
        },
        (None, None) => bail!("no input mesh"),
    };
    let t = Instant::now();
    let (_, ply, warnings) = read_with_progress(&input, strict, timings, |b, o| {
        meshlight_ply::read_mesh(b, o)
    })?;
    print_warnings(&input.name, &warnings);
    let (poly, skipped) = meshlight_mesh::PolyMesh::from_ply_skipping_non_finite(ply)
        .with_context(|| format!("{}: building the mesh", input.name))?;
    if skipped.vertices > 0 {
        eprintln!(
            "warning: {}: {} vertices with a non-finite position skipped, with the {} faces that use them",
            input.name, skipped.vertices, skipped.faces
        );
    }
    let name = input.name.clone();
    drop(input);
    timings.add("load_ms", t);
    let prepared = meshlight_pipeline::prepare(poly, sc, timings).with_context(|| name.clone())?;
    if prepared.primitive == meshlight_pipeline::Primitive::Points && prepared.normals.is_none() {
        eprintln!(
            "note: {name}: the points have no normals, so they are drawn unlit in their colour"
        );
    }
    if let Some(note) = prepared
        .report
        .orientation
        .as_ref()
        .and_then(meshlight_pipeline::orientation_note)
    {
        eprintln!("note: {name}: {note}");
    }
    let tess = &prepared.report.tessellation;
    if tess.dropped_faces() > 0 {
        eprintln!(
            "note: {name}: {} degenerate faces dropped ({} with fewer than 3 distinct vertices, {} with zero area)",
            tess.dropped_faces(),
            tess.dropped_too_few_vertices,
            tess.dropped_zero_area
        );
    }
    Ok((name, prepared))
}

/// Whether two paths name the same existing file.
fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

/// Checks that the output can be written before the work starts.
fn check_output(out: &Path, inputs: &[&Path]) -> anyhow::Result<()> {
    for input in inputs {
        if same_file(input, out) {
            bail!(
                "{}: refusing to overwrite an input file; choose another output path",
                out.display()
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::guarded;

    #[test]
    fn a_panic_in_a_command_is_an_error_naming_the_file() {
        let e = guarded("scan.ply", || panic!("index 9 out of range")).expect_err("a panic");
        let text = format!("{e:#}");
        assert!(text.starts_with("scan.ply: internal error"), "{text}");
        assert!(text.contains("index 9 out of range"), "{text}");
        // The command's own result passes through.
        assert!(guarded("scan.ply", || Ok(())).is_ok());
        let own = guarded("scan.ply", || anyhow::bail!("bad header")).expect_err("its error");
        assert_eq!(own.to_string(), "bad header");
    }
}
