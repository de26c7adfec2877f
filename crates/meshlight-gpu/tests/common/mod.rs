//! What the GPU tests share.

use glam::Vec3;

/// A latitude-longitude sphere of radius 1 (normals = positions).
pub fn globe(stacks: u32, slices: u32) -> (Vec<Vec3>, Vec<u32>) {
    let mut p = Vec::new();
    for i in 0..=stacks {
        let lat = std::f32::consts::FRAC_PI_2 - std::f32::consts::PI * i as f32 / stacks as f32;
        for j in 0..slices {
            let lon = std::f32::consts::TAU * j as f32 / slices as f32;
            p.push(Vec3::new(
                lat.cos() * lon.sin(),
                lat.sin(),
                lat.cos() * lon.cos(),
            ));
        }
    }
    let mut idx = Vec::new();
    for i in 0..stacks {
        for j in 0..slices {
            let k = |a: u32, b: u32| a * slices + b % slices;
            let (a, b, c, d) = (k(i, j), k(i, j + 1), k(i + 1, j), k(i + 1, j + 1));
            idx.extend([a, c, d, a, d, b]);
        }
    }
    (p, idx)
}
