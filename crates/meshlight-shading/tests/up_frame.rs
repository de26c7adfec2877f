//! `up_frame` by value (issue 35: a +x that turned the wrong way passed
//! every test): the frame takes the orbit's +y to the asked-for up, for
//! each axis and for any vector, and keeps the documented front views.

use glam::Vec3;
use meshlight_shading::up_frame;

fn close(a: Vec3, b: Vec3) -> bool {
    (a - b).length() < 1e-5
}

#[test]
fn the_frame_turns_the_orbits_up_onto_the_given_up() {
    for up in [
        Vec3::X,
        Vec3::NEG_X,
        Vec3::Y,
        Vec3::NEG_Y,
        Vec3::Z,
        Vec3::NEG_Z,
    ] {
        let f = up_frame(up);
        assert!(close(f * Vec3::Y, up), "{up}: +y goes to {}", f * Vec3::Y);
        // Scaled: only the direction counts.
        assert!(close(up_frame(up * 7.5) * Vec3::Y, up), "{up} scaled");
    }
    // Any other direction, along the shortest arc.
    let mut s = 0x2545_f491u32;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 17;
        s ^= s << 5;
        (s as f32 / u32::MAX as f32) * 2.0 - 1.0
    };
    for _ in 0..200 {
        let v = Vec3::new(next(), next(), next());
        if v.length() < 1e-3 {
            continue;
        }
        assert!(close(up_frame(v) * Vec3::Y, v.normalize()), "{v}");
    }
    // No direction: no turn.
    assert_eq!(up_frame(Vec3::ZERO), glam::Quat::IDENTITY);
    assert_eq!(up_frame(Vec3::NAN), glam::Quat::IDENTITY);
}

#[test]
fn the_axes_keep_their_front_views() {
    // The orbit's eye at azimuth 0 lies on +z. With +z up it looks from -y
    // (CAD's front view); -y up turns half around z, so z stays; +x and -x
    // turn a quarter around z, so z stays too.
    let eye = |up: Vec3| up_frame(up) * Vec3::Z;
    assert!(close(eye(Vec3::Z), Vec3::NEG_Y), "{}", eye(Vec3::Z));
    assert!(close(eye(Vec3::NEG_Z), Vec3::Y), "{}", eye(Vec3::NEG_Z));
    for up in [Vec3::NEG_Y, Vec3::X, Vec3::NEG_X] {
        assert!(close(eye(up), Vec3::Z), "{up}: {}", eye(up));
    }
    // -y up mirrors the file's x (a half turn around z).
    assert!(close(up_frame(Vec3::NEG_Y) * Vec3::X, Vec3::NEG_X));
}
