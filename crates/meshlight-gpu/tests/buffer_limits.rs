//! A mesh over the device's buffer limit is refused with the sizes, not
//! handed to wgpu (which would fail validation, or lose the device). A
//! browser's WebGPU device stops at 256 MiB by default.
//!
//! Needs a wgpu adapter (CI installs Mesa's lavapipe); fails without one.

use glam::Vec3;
use meshlight_gpu::{GpuError, GpuMesh};
use meshlight_raster::RasterPoints;

#[test]
fn points_over_the_buffer_limit_are_refused_with_the_sizes() {
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = pollster::block_on(instance.request_adapter(&Default::default()))
        .expect("a wgpu adapter (CI installs Mesa's lavapipe)");
    // A device whose buffers hold at most 64 KiB.
    let limit = 1u64 << 16;
    let (device, _queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        required_limits: wgpu::Limits {
            max_buffer_size: limit,
            ..wgpu::Limits::downlevel_defaults()
        },
        ..Default::default()
    }))
    .expect("a device");
    let cloud = |n: usize| -> Vec<Vec3> { (0..n).map(|i| Vec3::new(i as f32, 0.0, 0.0)).collect() };
    let upload = |p: &[Vec3]| {
        GpuMesh::upload_points(
            &device,
            &RasterPoints {
                positions: p,
                normals: None,
                colors: None,
            },
        )
    };
    // Small enough: a few hundred points.
    assert!(upload(&cloud(200)).is_ok());
    // Far over: 100,000 points need megabytes in one buffer.
    let Err(GpuError::Unsupported(why)) = upload(&cloud(100_000)) else {
        panic!("100,000 points fit in 64 KiB buffers");
    };
    assert!(
        why.contains("too big to draw here")
            && why.contains("this GPU allows 0.1 MB")
            && why.contains(&limit.to_string()),
        "{why}"
    );
}
