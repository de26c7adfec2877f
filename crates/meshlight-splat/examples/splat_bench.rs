//! Reads a splat scene and draws it on the CPU, printing a table of where
//! the time went: `cargo run --release -p meshlight-splat --example
//! splat_bench -- scene.ply [WIDTHxHEIGHT] [runs]`.

use glam::Vec3;
use meshlight_shading::{Camera, Projection};
use meshlight_splat::Gaussians;

fn main() {
    let mut args = std::env::args().skip(1);
    let path = args.next().expect("a splat scene (PLY)");
    let size = args.next().unwrap_or_else(|| "1920x1080".into());
    let runs: usize = args.next().map_or(3, |r| r.parse().expect("a run count"));
    let (w, h) = size.split_once('x').expect("WIDTHxHEIGHT");
    let (w, h): (u32, u32) = (w.parse().expect("a width"), h.parse().expect("a height"));
    let t = std::time::Instant::now();
    // Mapped, as the command line reads it.
    let bytes = meshlight_ply::FileBytes::open(std::path::Path::new(&path)).expect("the file");
    let data = meshlight_ply::read(&bytes, &meshlight_ply::ReadOptions::new()).expect("a PLY");
    let read_ms = t.elapsed().as_secs_f64() * 1000.0;
    let t = std::time::Instant::now();
    let g = Gaussians::from_ply(data).expect("a splat scene");
    let activate_ms = t.elapsed().as_secs_f64() * 1000.0;
    // The centres' box, seen from its front at a distance that holds it.
    let (lo, hi) = g.means.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    let (center, radius) = ((lo + hi) / 2.0, (hi - lo).length() / 2.0);
    let cam = Camera::looking_at(
        center + Vec3::new(0.0, -0.3, 1.0).normalize() * radius * 2.5,
        center,
        Vec3::NEG_Y,
        Projection::Perspective {
            fov_y_degrees: 45.0,
        },
        center,
        radius,
    );
    println!(
        "{} splats, SH degree {}, {w}x{h}, {} threads",
        g.len(),
        g.sh_degree,
        rayon::current_num_threads()
    );
    println!("| stage | ms |\n|---|---:|");
    println!("| read the PLY | {read_ms:.0} |");
    println!("| activate | {activate_ms:.0} |");
    for run in 0..runs {
        let t = std::time::Instant::now();
        let (img, st) = meshlight_splat::render(&g, &cam, w, h, Vec3::ZERO);
        let all = t.elapsed().as_secs_f64() * 1000.0;
        // The image's bits, folded (FNV-1a), to compare builds.
        let sum = img
            .rgb
            .iter()
            .flat_map(|c| c.to_array())
            .fold(0xcbf2_9ce4_8422_2325u64, |h, v| {
                (h ^ u64::from(v.to_bits())).wrapping_mul(0x100_0000_01b3)
            });
        println!(
            "| run {run}: preprocess {:.0}, sort and lists {:.0}, blend {:.0} (image {sum:016x}) | {all:.0} |",
            st.preprocess_ms, st.sort_ms, st.blend_ms
        );
    }
}
