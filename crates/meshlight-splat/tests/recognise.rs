//! Which files are splat scenes, and what a wrong one is told.

use meshlight_ply::{ReadOptions, read};
use meshlight_splat::{Gaussians, SplatError, degree_of_rest, is_gaussians, rest_count};

/// A one-splat ascii file with `rest` f_rest properties (and optionally
/// without `opacity`), every value 0.5.
fn file(rest: usize, opacity: bool) -> Vec<u8> {
    let n = 9 + rest + usize::from(opacity) + 7;
    meshlight_testkit::gaussian_ply(rest, opacity, &[vec![0.5; n]])
}

#[test]
fn the_f_rest_count_gives_the_degree_and_any_other_is_named() {
    assert_eq!(
        [0, 9, 24, 45].map(degree_of_rest),
        [Some(0), Some(1), Some(2), Some(3)]
    );
    for (rest, degree) in [(0, 0), (9, 1), (24, 2), (45, 3)] {
        let data = read(&file(rest, true), &ReadOptions::new()).unwrap();
        let g = Gaussians::from_ply(data).unwrap();
        assert_eq!(
            (g.len(), g.sh_degree, g.sh.len()),
            (1, degree, 3 * (degree as usize + 1).pow(2))
        );
        // exp, sigmoid, and a quaternion (0.5, 0.5, 0.5, 0.5) that is unit already.
        assert!((g.scales[0].x - 0.5f32.exp()).abs() < 1e-6);
        assert!((g.opacities[0] - 1.0 / (1.0 + (-0.5f32).exp())).abs() < 1e-6);
        assert!((g.rotations[0].length() - 1.0).abs() < 1e-6);
    }
    let data = read(&file(10, true), &ReadOptions::new()).unwrap();
    let e = Gaussians::from_ply(data).unwrap_err();
    assert_eq!(e, SplatError::RestCount(10));
    assert!(e.to_string().contains("10 f_rest"), "{e}");
    // Without opacity it is not a splat scene.
    let data = read(&file(0, false), &ReadOptions::new()).unwrap();
    assert!(!is_gaussians(&data.element("vertex").unwrap().def));
    assert_eq!(
        Gaussians::from_ply(data).unwrap_err(),
        SplatError::NotGaussians
    );
}

/// The corpus's 3DGS capture (loaders.gl's 1,000 splats of the Tanks and
/// Temples train, SH degree 3) is a splat scene; the bunny is not.
#[test]
fn a_real_capture_is_recognised() {
    let bytes = std::fs::read(meshlight_testkit::corpus(
        "loaders_gl/gaussian_train-1000.ply",
    ))
    .unwrap();
    let data = read(&bytes, &ReadOptions::new()).unwrap();
    let def = &data.element("vertex").unwrap().def;
    assert!(is_gaussians(def));
    assert_eq!(rest_count(def), 45);
    // f_rest_44 is channel 2's last coefficient.
    let last = match data.element("vertex").unwrap().property("f_rest_44") {
        Some(meshlight_ply::PropertyData::Scalar(c)) => c.get_f64(999) as f32,
        _ => panic!("f_rest_44"),
    };
    let g = Gaussians::from_ply(data).unwrap();
    assert_eq!((g.len(), g.sh_degree), (1000, 3));
    assert_eq!(g.sh_of(999)[15].z, last);
    assert!(g.opacities.iter().all(|o| (0.0..=1.0).contains(o)));
    assert!(g.scales.iter().all(|s| s.min_element() > 0.0));
    assert!(g.rotations.iter().all(|q| (q.length() - 1.0).abs() < 1e-5));
    let bunny = std::fs::read(meshlight_testkit::corpus("stanford/bun_zipper.ply")).unwrap();
    let data = read(&bunny, &ReadOptions::new()).unwrap();
    assert_eq!(
        Gaussians::from_ply(data).unwrap_err(),
        SplatError::NotGaussians
    );
}
