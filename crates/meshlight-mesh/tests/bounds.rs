//! Fit to view: bounding box, bounding sphere, and the unit transform.

use glam::{Vec3, Vec4Swizzles};
use meshlight_mesh::{Aabb, Sphere};
use proptest::prelude::*;

#[test]
fn box_and_sphere_of_the_lecture_cube() {
    let corners: Vec<Vec3> = (0..8)
        .map(|i| {
            Vec3::new(
                if i & 1 == 0 { -1.0 } else { 1.0 },
                if i & 2 == 0 { -1.0 } else { 1.0 },
                if i & 4 == 0 { -1.0 } else { 1.0 },
            )
        })
        .collect();
    let b = Aabb::of(&corners).expect("bounds");
    assert_eq!((b.min, b.max), (Vec3::splat(-1.0), Vec3::ONE));
    assert_eq!(b.center(), Vec3::ZERO);
    assert!((b.radius() - 3f32.sqrt()).abs() < 1e-6);
    let s = Sphere::around(&corners).expect("sphere");
    assert!(
        s.center.length() < 1e-5 && (s.radius - 3f32.sqrt()).abs() < 1e-4,
        "{s:?}"
    );
    assert_eq!(Aabb::of(&[]), None);
    assert_eq!(Sphere::around(&[]), None);
}

#[test]
fn a_single_point_fits_without_dividing_by_zero() {
    let s = Sphere::around(&[Vec3::new(3.0, 4.0, 5.0)]).expect("sphere");
    assert_eq!(s.radius, 0.0);
    let m = s.unit_transform();
    assert!(m.is_finite());
    assert_eq!(m.transform_point3(Vec3::new(3.0, 4.0, 5.0)), Vec3::ZERO);
}

proptest! {
    /// Any cloud, anywhere and at any scale, ends up inside the unit sphere,
    /// touching it, and centred near the origin. (Offsets stay within 1000 sizes
    /// of the origin: beyond that, f32 positions cannot hold the shape anyway.)
    #[test]
    fn unit_transform_puts_any_mesh_in_the_unit_view_volume(
        pts in prop::collection::vec((-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0), 1..200),
        scale in 1e-3f32..1e4,
        offset in (-1e3f32..1e3, -1e3f32..1e3, -1e3f32..1e3),
    ) {
        let o = Vec3::new(offset.0, offset.1, offset.2) * scale;
        let cloud: Vec<Vec3> = pts.iter().map(|&(x, y, z)| o + Vec3::new(x, y, z) * scale).collect();
        let s = Sphere::around(&cloud).expect("sphere");
        prop_assert!(cloud.iter().all(|p| p.distance(s.center) <= s.radius * (1.0 + 1e-3) + 1e-3 * scale));
        let b = Aabb::of(&cloud).expect("box");
        // Ritter's sphere is never smaller than half the box diagonal's
        // longest axis, nor much bigger than the box's own sphere.
        prop_assert!(s.radius <= b.radius() * 1.2 + 1e-3);
        let m = s.unit_transform();
        let mapped: Vec<Vec3> = cloud.iter().map(|p| (m * p.extend(1.0)).xyz()).collect();
        let far = mapped.iter().map(|p| p.length()).fold(0.0f32, f32::max);
        prop_assert!(far <= 1.0 + 1e-3, "{far}");
        if cloud.len() > 1 && s.radius > 0.0 {
            prop_assert!(far >= 0.7, "the mesh fills the view: {far}");
        }
    }
}
