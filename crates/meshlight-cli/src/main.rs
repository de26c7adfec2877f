//! The `meshlight` command line.

use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};

use args::Usage;

mod args;
mod convert;
mod info;
mod io;
mod meshops;
mod process;
mod render;
mod timings;
mod view;

use timings::Timings;

/// The system allocator, with transparent huge pages for big buffers (see meshlight-alloc).
#[global_allocator]
static ALLOC: meshlight_alloc::HugePages = meshlight_alloc::HugePages;

#[derive(Parser)]
#[command(
    name = "meshlight",
    version,
    about = "Open, inspect, convert and render meshes: PLY, OBJ, STL, OFF and glTF"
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

#[derive(Subcommand)]
enum Command {
    /// Describe a mesh file (PLY, OBJ, STL, OFF, glTF): format, elements, properties, comments, warnings and a mesh summary.
    Info(info::Args),
    /// Rewrite a mesh file: PLY to PLY keeps every element and property; any format to PLY, OBJ, STL or OFF.
    Convert(convert::Args),
    /// Render a mesh to PNG with the CPU rasterizer (no GPU or display needed).
    ///
    /// Settings come from the scene file (see docs/scene.md), then the flags,
    /// which override it.
    Render(render::Args),
    /// Open the mesh in a window (wgpu + winit): orbit, pan, zoom, shading keys.
    ///
    /// Left drag orbits (T: turntable/trackball), or moves a light's handle;
    /// right or middle drag pans, the wheel zooms to the cursor, a click
    /// inspects the lighting at a point, a double click centres there. R
    /// resets, 1-6 standard views, U the up axis, F flat/Gouraud/Phong, B Phong/Blinn-Phong,
    /// W wireframe, N normals, G light gizmos, A adds a spot light, O
    /// orthographic, L the panel, H help, S or F12 screenshot (with its scene
    /// as TOML), Esc quits. Drop a mesh file (PLY, OBJ, STL, OFF, glTF) on
    /// the window to open it, or a .toml scene to load it.
    View(view::Args),
}

impl Command {
    /// What the command works on, for an error that has no better place:
    /// its input file, or the example.
    fn subject(&self) -> String {
        let file = match self {
            Command::Info(a) => a.file.as_deref(),
            Command::Convert(a) => Some(a.input.as_path()),
            Command::Render(a) => a.mesh.as_deref(),
            Command::View(a) => a.mesh.as_deref(),
        };
        file.map_or_else(|| "the example".to_owned(), |f| f.display().to_string())
    }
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
    process::quiet_vulkan_layers();
    let cli = Cli::parse_from(args());
    if !matches!(cli.command, Command::View(_)) {
        process::default_sigpipe();
    }
    let mut timings = Timings::new();
    let subject = cli.command.subject();
    let result = process::guarded(&subject, || run(cli.command, &mut timings));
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

fn run(command: Command, timings: &mut Timings) -> anyhow::Result<()> {
    match command {
        Command::Info(a) => info::run(a, timings),
        Command::Convert(a) => convert::run(a, timings),
        Command::Render(a) => render::run(a, timings),
        Command::View(a) => view::run(a, timings),
    }
}
