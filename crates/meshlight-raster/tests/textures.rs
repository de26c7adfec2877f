//! Textures as ρ_d in the rasterizer, by value: a one-texel texture is the
//! vertex colour of that texel in every shading mode (the equation is linear
//! in ρ_a and ρ_d), the image lands the right way up, and a texture far finer
//! than the pixels is seen as its mean (mipmaps), not as aliasing.

use glam::{Vec2, Vec3};
use meshlight_raster::{Image, MeshTexture, RasterMesh, RenderSettings, ShadingMode, render};
use meshlight_shading::{
    Attenuation, Camera, Light, Material, Projection, SpecularModel, Texture, TextureSet,
};

/// A sphere of radius 1 (normals = positions) with uvs by longitude and
/// latitude.
fn sphere() -> (Vec<Vec3>, Vec<u32>, Vec<Vec2>) {
    let (rings, segments) = (24u32, 48u32);
    let (mut p, mut uv) = (Vec::new(), Vec::new());
    for r in 0..=rings {
        let theta = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..=segments {
            let phi = std::f32::consts::TAU * s as f32 / segments as f32;
            p.push(Vec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                -theta.sin() * phi.sin(),
            ));
            uv.push(Vec2::new(
                s as f32 / segments as f32,
                1.0 - r as f32 / rings as f32,
            ));
        }
    }
    let mut idx = Vec::new();
    let w = segments + 1;
    for r in 0..rings {
        for s in 0..segments {
            let a = r * w + s;
            let (b, c, d) = (a + 1, a + w, a + w + 1);
            idx.extend([a, c, b, b, c, d]);
        }
    }
    (p, idx, uv)
}

fn camera(perspective: bool) -> Camera {
    let projection = if perspective {
        Projection::Perspective {
            fov_y_degrees: 40.0,
        }
    } else {
        Projection::Orthographic { height: 2.4 }
    };
    Camera::looking_at(
        Vec3::new(0.4, 0.5, 3.5),
        Vec3::ZERO,
        Vec3::Y,
        projection,
        Vec3::ZERO,
        1.5,
    )
}

/// Two lights whose sum never saturates (so clamping cannot tell the paths
/// apart): a point light and a spot.
fn lights() -> Vec<Light> {
    vec![
        Light {
            ambient: Vec3::new(0.15, 0.1, 0.12),
            intensity: Vec3::new(0.45, 0.4, 0.35),
            attenuation: Attenuation::default(),
            ..Light::point(Vec3::new(2.0, 3.0, 4.0))
        },
        Light {
            ambient: Vec3::ZERO,
            intensity: Vec3::new(0.2, 0.25, 0.3),
            ..Light::directional(Vec3::new(1.0, -0.5, -1.0))
        },
    ]
}

fn settings(shading: ShadingMode, perspective: bool) -> RenderSettings {
    RenderSettings {
        lights: lights(),
        material: Material {
            ambient: Vec3::splat(0.3),
            diffuse: Vec3::splat(0.6),
            specular: Vec3::splat(0.2),
            shininess: 20.0,
        },
        shading,
        specular: SpecularModel::Phong,
        samples: 2,
        ..RenderSettings::plain(96, 96, camera(perspective))
    }
}

fn one_texel(rgba: [u8; 4]) -> TextureSet {
    TextureSet {
        textures: vec![Texture::new("one", 1, 1, &rgba, true).unwrap()],
        per_triangle: None,
    }
}

/// A mesh with normals and one texture set, without vertex colours.
fn textured<'a>(
    positions: &'a [Vec3],
    indices: &'a [u32],
    normals: &'a [Vec3],
    uvs: &'a [Vec2],
    set: &'a TextureSet,
) -> RasterMesh<'a> {
    RasterMesh {
        positions,
        indices,
        normals: Some(normals),
        colors: None,
        flat_normals: None,
        flat_points: None,
        texture: Some(MeshTexture { uvs, set }),
    }
}

/// The image of a mesh and of the same mesh with one colour at every
/// vertex in place of its texture.
fn textured_and_coloured(
    mesh: &RasterMesh<'_>,
    rgba: [u8; 4],
    s: &RenderSettings,
) -> (Image, Image) {
    let colours = vec![rgba; mesh.positions.len()];
    let coloured = RasterMesh {
        colors: Some(&colours),
        texture: None,
        ..*mesh
    };
    let a = render(mesh, s).unwrap();
    let b = render(
        &coloured,
        &RenderSettings {
            vertex_colors: true,
            ..s.clone()
        },
    )
    .unwrap();
    (a, b)
}

fn max_diff(a: &Image, b: &Image) -> u8 {
    a.rgba
        .iter()
        .zip(&b.rgba)
        .map(|(x, y)| x.abs_diff(*y))
        .max()
        .unwrap()
}

#[test]
fn a_one_texel_texture_is_that_vertex_colour_in_every_mode() {
    let (p, idx, uv) = sphere();
    // Bytes 0 and 255 decode from sRGB to exactly 0 and 1, which vertex
    // colours (byte / 255) give too.
    let rgba = [255, 0, 255, 255];
    let set = one_texel(rgba);
    for shading in [ShadingMode::Flat, ShadingMode::Gouraud, ShadingMode::Phong] {
        for perspective in [false, true] {
            let s = settings(shading, perspective);
            let textured = textured(&p, &idx, &p, &uv, &set);
            let (a, b) = textured_and_coloured(&textured, rgba, &s);
            let d = max_diff(&a, &b);
            assert!(d <= 1, "{shading:?} perspective {perspective}: {d}");
            // Not a picture of nothing: the texture's colour is there, and
            // with textures off the material's grey comes back.
            let off = render(
                &textured,
                &RenderSettings {
                    textures: false,
                    ..s.clone()
                },
            )
            .unwrap();
            assert!(
                max_diff(&a, &off) > 40,
                "{shading:?}: textures off changed nothing"
            );
            // ρ_a kept from the material: only the ambient part changes.
            let kept = render(
                &textured,
                &RenderSettings {
                    texture_ambient: false,
                    ..s.clone()
                },
            )
            .unwrap();
            let d = max_diff(&a, &kept);
            assert!(d > 5, "{shading:?}: texture_ambient off changed nothing");
        }
    }
}

#[test]
fn texture_ambient_off_keeps_the_materials_rho_a_by_value() {
    // Ambient light only: the sample is I_a ρ_a, with ρ_a the material's
    // (0.3) when the texture does not take the ambient term, else the texel.
    let (p, idx, uv) = sphere();
    let set = one_texel([255, 0, 0, 255]);
    for shading in [ShadingMode::Flat, ShadingMode::Gouraud, ShadingMode::Phong] {
        let mut s = settings(shading, false);
        s.samples = 1;
        s.lights = vec![Light {
            ambient: Vec3::splat(1.0),
            intensity: Vec3::ZERO,
            ..Light::directional(Vec3::NEG_Z)
        }];
        let mesh = textured(&p, &idx, &p, &uv, &set);
        let centre = |img: &Image| img.pixel(48, 48);
        assert_eq!(
            centre(&render(&mesh, &s).unwrap())[..3],
            [255, 0, 0],
            "{shading:?}"
        );
        s.texture_ambient = false;
        let grey = (0.3f32 * 255.0).round() as u8;
        assert_eq!(
            centre(&render(&mesh, &s).unwrap())[..3],
            [grey, grey, grey],
            "{shading:?}"
        );
    }
}

/// A unit quad facing the camera, corners (±1, ±1, 0), with uvs 0..1.
fn quad() -> (Vec<Vec3>, Vec<u32>, Vec<Vec2>, Vec<Vec3>) {
    let p = vec![
        Vec3::new(-1.0, -1.0, 0.0),
        Vec3::new(1.0, -1.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(-1.0, 1.0, 0.0),
    ];
    let uv = vec![
        Vec2::new(0.0, 0.0),
        Vec2::new(1.0, 0.0),
        Vec2::new(1.0, 1.0),
        Vec2::new(0.0, 1.0),
    ];
    (p, vec![0, 1, 2, 0, 2, 3], uv, vec![Vec3::Z; 4])
}

/// The texel itself as the colour: ambient light 1 on ρ_a = texel, gamma 1.
fn unlit(size: u32) -> RenderSettings {
    RenderSettings {
        lights: vec![Light {
            ambient: Vec3::ONE,
            intensity: Vec3::ZERO,
            ..Light::directional(Vec3::NEG_Z)
        }],
        ..RenderSettings::plain(
            size,
            size,
            Camera::looking_at(
                Vec3::new(0.0, 0.0, 3.0),
                Vec3::ZERO,
                Vec3::Y,
                Projection::Orthographic { height: 2.0 },
                Vec3::ZERO,
                1.5,
            ),
        )
    }
}

#[test]
fn the_image_lands_the_right_way_up() {
    // Image rows from the top: red green / blue white. With v up (OBJ,
    // PLY), the image's top row is at v = 1, the top of the quad.
    let rgba = [
        255, 0, 0, 255, 0, 255, 0, 255, //
        0, 0, 255, 255, 255, 255, 255, 255,
    ];
    let (p, idx, uv, n) = quad();
    for v_up in [true, false] {
        let set = TextureSet {
            textures: vec![Texture::new("t", 2, 2, &rgba, v_up).unwrap()],
            per_triangle: None,
        };
        let mesh = textured(&p, &idx, &n, &uv, &set);
        let img = render(&mesh, &unlit(64)).unwrap();
        let at = |x, y| -> [u8; 3] {
            let c = img.pixel(x, y);
            [c[0], c[1], c[2]]
        };
        // Near the texel centres (the quarter points of the quad; the pixel
        // centres are half a pixel off them, so a little of the neighbours
        // is blended in).
        let near = |got: [u8; 3], want: [u8; 3]| {
            assert!(
                got.iter().zip(want).all(|(g, w)| g.abs_diff(w) <= 12),
                "v_up {v_up}: {got:?} where {want:?}"
            );
        };
        let (top_left, bottom_left) = (at(16, 16), at(16, 48));
        if v_up {
            near(top_left, [255, 0, 0]);
            near(at(48, 16), [0, 255, 0]);
            near(bottom_left, [0, 0, 255]);
            near(at(48, 48), [255, 255, 255]);
        } else {
            // glTF: v = 0 is the image's top row, at the quad's bottom.
            near(top_left, [0, 0, 255]);
            near(bottom_left, [255, 0, 0]);
        }
    }
}

#[test]
fn a_texture_finer_than_the_pixels_is_seen_as_its_mean() {
    // 256 by 256 texels of a one-texel checkerboard on a quad of 36 by 36
    // pixels: 7.1 texels per pixel, between levels 2 and 3. Every texel is 0
    // or 1 (linear), so the mipmaps hold 0.5, which the output writes as 128
    // (gamma 1); level 0 alone would show each sample's nearest texels.
    // (At a whole number of texels per pixel every sample would fall
    // between four texels, and bilinear filtering alone would give 0.5.)
    let n = 256usize;
    let rgba: Vec<u8> = (0..n * n)
        .flat_map(|i| {
            let v = if (i % n + i / n).is_multiple_of(2) {
                0
            } else {
                255
            };
            [v, v, v, 255]
        })
        .collect();
    let set = TextureSet {
        textures: vec![Texture::new("checks", n as u32, n as u32, &rgba, true).unwrap()],
        per_triangle: None,
    };
    let (p, idx, uv, normals) = quad();
    let mesh = textured(&p, &idx, &normals, &uv, &set);
    for shading in [ShadingMode::Flat, ShadingMode::Gouraud, ShadingMode::Phong] {
        let img = render(
            &mesh,
            &RenderSettings {
                shading,
                ..unlit(36)
            },
        )
        .unwrap();
        for y in 2..34 {
            for x in 2..34 {
                let c = img.pixel(x, y)[0];
                assert!(
                    c.abs_diff(128) <= 2,
                    "{shading:?} pixel ({x}, {y}): {c} where the mean is 128"
                );
            }
        }
    }
}

#[test]
fn untextured_triangles_of_a_textured_mesh_keep_their_colour() {
    let (p, idx, uv, n) = quad();
    let set = TextureSet {
        textures: vec![Texture::new("red", 1, 1, &[255, 0, 0, 255], true).unwrap()],
        // The first triangle (below the diagonal) is textured.
        per_triangle: Some(vec![0, TextureSet::NONE]),
    };
    let colours = vec![[0, 0, 255, 255]; 4];
    let mesh = RasterMesh {
        positions: &p,
        indices: &idx,
        normals: Some(&n),
        colors: Some(&colours),
        flat_normals: None,
        flat_points: None,
        texture: Some(MeshTexture {
            uvs: &uv,
            set: &set,
        }),
    };
    for shading in [ShadingMode::Flat, ShadingMode::Gouraud, ShadingMode::Phong] {
        let img = render(
            &mesh,
            &RenderSettings {
                shading,
                ..unlit(32)
            },
        )
        .unwrap();
        // Below the diagonal from (-1, -1) to (1, 1): bottom right.
        assert_eq!(img.pixel(28, 28)[..3], [255, 0, 0], "{shading:?}");
        assert_eq!(img.pixel(4, 4)[..3], [0, 0, 255], "{shading:?}");
    }
}

#[test]
fn shadows_fall_on_textured_faces_as_on_coloured_ones() {
    // A small sphere between the point light and the big one shadows it;
    // a one-texel texture and the same vertex colour give the same image,
    // shadow included, in every mode.
    let (p0, idx0, uv0) = sphere();
    let n0 = p0.len() as u32;
    let centre = Vec3::new(2.0, 3.0, 4.0) * 0.3;
    let mut p: Vec<Vec3> = p0.clone();
    p.extend(p0.iter().map(|&q| centre + q * 0.25));
    let mut normals = p0.clone();
    normals.extend(p0.iter().copied());
    let mut idx = idx0.clone();
    idx.extend(idx0.iter().map(|&i| i + n0));
    let mut uv = uv0.clone();
    uv.extend(uv0.iter().copied());
    let rgba = [255, 255, 0, 255];
    let set = one_texel(rgba);
    for shading in [ShadingMode::Flat, ShadingMode::Gouraud, ShadingMode::Phong] {
        let mut s = settings(shading, true);
        s.shadows = Some(meshlight_raster::Shadows {
            casting: vec![true, false],
            map_size: 1024,
            softness: 1,
            bias: None,
            bounds: (Vec3::ZERO, 2.0),
            casters: usize::MAX,
            closed: false,
        });
        let textured = textured(&p, &idx, &normals, &uv, &set);
        let (a, b) = textured_and_coloured(&textured, rgba, &s);
        let d = max_diff(&a, &b);
        assert!(d <= 1, "{shading:?}: {d}");
        // The shadow is there: without it the image is brighter somewhere.
        let lit = render(
            &textured,
            &RenderSettings {
                shadows: None,
                ..s.clone()
            },
        )
        .unwrap();
        assert!(max_diff(&a, &lit) > 20, "{shading:?}: no shadow");
    }
}
