//! Scene files: the documented keys, defaults, errors and round trips.

use meshlight_scene::{
    LightType, ProjectionKind, Rgb, Scene, ShadingKind, SpaceKind, SpecularKind, default_lights,
};

/// The example from the issue, key for key.
const FULL: &str = r#"
[camera]
projection = "perspective"     # or "orthographic"
fov_y = 45.0                   # degrees, perspective
ortho_height = 2.0             # full view height in world units, orthographic
fit = true                     # fit the mesh to the unit view volume first
eye = [0.0, 0.0, 3.0]          # optional
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
azimuth = 0.0                  # degrees around +y
elevation = 0.0                # degrees above the horizon
[material]
ambient = 0.2                  # rho_a: a number, or [r, g, b]
diffuse = [0.8, 0.8, 0.8]      # rho_d
specular = 0.5                 # rho_sp
shininess = 32.0               # f
vertex_colors = true
[render]
width = 1280
height = 960
shading = "phong"              # "flat" | "gouraud" | "phong"
specular_model = "blinn-phong" # "phong" | "blinn-phong"
background = [0.1, 0.1, 0.12]
two_sided = true
cull = false
samples = 1                    # supersampling factor per axis
gamma = 1.0                    # 1.0 writes the equations' linear values
[[light]]
type = "spot"                  # "point" | "directional" | "spot"
position = [0.0, 0.0, 5.0]     # point, spot
direction = [0.0, 0.0, -1.0]   # directional, spot: the way the light travels
intensity = [1.0, 1.0, 1.0]    # I_s
ambient = [0.1, 0.1, 0.1]      # I_a
cutoff = 30.0                  # spot: degrees from the axis
exponent = 8.0                 # spot: e in cos(beta)^e
attenuation = [1.0, 0.0, 0.0]  # constant, linear, quadratic
space = "world"                # "world" | "camera"
"#;

#[test]
fn the_documented_example_parses() {
    let s = Scene::from_toml(FULL).unwrap();
    assert_eq!(s.camera.projection, ProjectionKind::Perspective);
    assert_eq!(s.camera.eye, Some([0.0, 0.0, 3.0]));
    assert_eq!(s.camera.ortho_height, Some(2.0));
    assert_eq!(s.material.ambient, Rgb::grey(0.2));
    assert_eq!(s.render.shading, ShadingKind::Phong);
    assert_eq!(s.render.specular_model, SpecularKind::BlinnPhong);
    let lights = s.lights.as_ref().unwrap();
    assert_eq!(lights.len(), 1);
    assert_eq!(lights[0].kind, LightType::Spot);
    assert_eq!(lights[0].exponent, 8.0);
    assert_eq!(lights[0].space, SpaceKind::World);
    assert_eq!(lights[0].ambient, Rgb::grey(0.1));
}

#[test]
fn empty_file_is_the_default_scene() {
    let s = Scene::from_toml("").unwrap();
    assert_eq!(s, Scene::default());
    assert_eq!(s.light_sections(), default_lights());
    assert_eq!(s.render.width, 1280);
    assert_eq!(s.render.height, 960);
    // An explicit empty list means no lights.
    let s = Scene::from_toml("light = []").unwrap();
    assert!(s.light_sections().is_empty());
}

#[test]
fn integers_and_greys_are_accepted() {
    let s = Scene::from_toml("[camera]\nfov_y = 30\n[material]\nspecular = 1\n").unwrap();
    assert_eq!(s.camera.fov_y, 30.0);
    assert_eq!(s.material.specular, Rgb::grey(1.0));
}

#[test]
fn printed_scenes_read_back_the_same() {
    for text in [
        FULL,
        "",
        "[render]\nshading = \"flat\"\n[[light]]\ntype = \"point\"\n[[light]]\nspace = \"camera\"\n",
    ] {
        let s = Scene::from_toml(text).unwrap();
        let mut full = s.clone();
        full.lights = Some(s.light_sections());
        let printed = full.to_toml();
        let back = Scene::from_toml(&printed).unwrap_or_else(|e| panic!("{e}\n{printed}"));
        assert_eq!(back, full, "{printed}");
    }
}

fn err(text: &str) -> String {
    Scene::from_toml(text).unwrap_err().to_string()
}

#[test]
fn errors_name_the_key_and_the_line() {
    let e = err("[camera]\nfov_y = 45.0\nfovy = 3\n");
    assert!(e.contains("line 3") && e.contains("fovy"), "{e}");
    let e = err("[render]\nwidth = \"wide\"\n");
    assert!(e.contains("line 2") && e.contains("render.width"), "{e}");
    let e = err("[[light]]\ntype = \"point\"\n[[light]]\ntype = \"laser\"\n");
    assert!(e.contains("line 4") && e.contains("light[1].type"), "{e}");
    let e = err("[material]\ndiffuse = [0.5, 0.5]\n");
    assert!(
        e.contains("line 2") && e.contains("material.diffuse"),
        "{e}"
    );
    let e = err("[camera]\nfov_y = 0\n");
    assert!(e.contains("line 2") && e.contains("camera.fov_y"), "{e}");
    let e = err("[rendr]\nwidth = 3\n");
    assert!(e.contains("line 1") && e.contains("rendr"), "{e}");
    let e = err("[render\nwidth = 3\n");
    assert!(e.contains("line 1"), "{e}");
    let e = err("[[light]]\ncutoff = 200\n");
    assert!(e.contains("light[0].cutoff") && e.contains("line 2"), "{e}");
}

#[test]
fn values_that_would_draw_silently_wrong_are_errors_with_key_and_line() {
    for (text, key, line) in [
        ("[camera]\nazimuth = nan\n", "camera.azimuth", 2),
        (
            "[camera]\nelevation = 10\nazimuth = inf\n",
            "camera.azimuth",
            3,
        ),
        ("[camera]\nup = [0, 0, 0]\n", "camera.up", 2),
        ("[camera]\nup = [0, nan, 1]\n", "camera.up", 2),
        (
            "[render]\nbackground = [0.1, 1.5, 0]\n",
            "render.background",
            2,
        ),
        (
            "[render]\nbackground = [-0.1, 0, 0]\n",
            "render.background",
            2,
        ),
        // The second light's direction, on its own line, not the first's.
        (
            "[[light]]\ndirection = [0, 0, -1]\n[[light]]\ntype = \"spot\"\ndirection = [0, 0, 0]\n",
            "light[1].direction",
            5,
        ),
        (
            "[[light]]\ndirection = [nan, 0, -1]\n",
            "light[0].direction",
            2,
        ),
        (
            "[[light]]\ntype = \"point\"\nposition = [0, inf, 0]\n",
            "light[0].position",
            3,
        ),
    ] {
        let e = err(text);
        assert!(
            e.contains(key) && e.contains(&format!("line {line}")),
            "{text:?}: {e}"
        );
    }
    // A point light has no direction to check.
    Scene::from_toml("[[light]]\ntype = \"point\"\ndirection = [0, 0, 0]\n").unwrap();
}

#[test]
fn the_example_in_the_scene_docs_parses() {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/scene.md"))
        .expect("docs/scene.md");
    let example = doc.split("## Example").nth(1).expect("an example section");
    let toml = example
        .split("```toml")
        .nth(1)
        .and_then(|b| b.split("```").next())
        .expect("a toml block");
    let s = Scene::from_toml(toml).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.light_sections().len(), 2);
    // Every key the docs' tables name is a key of the scene: each one, set to
    // the value the printed default scene gives it, parses.
    let printed = {
        let mut d = Scene {
            lights: Some(default_lights()),
            ..Scene::default()
        };
        d.camera.eye = Some([0.0, 0.0, 3.0]);
        d.camera.target = Some([0.0; 3]);
        d.camera.distance = Some(3.0);
        d.camera.ortho_height = Some(2.0);
        d.render.point_size = Some(2.0);
        d.render.point_radius = Some(0.01);
        d.normals.radius = Some(0.1);
        d.normals.viewpoint = Some([0.0, 0.0, 5.0]);
        // Keys written only when they differ from their defaults.
        d.render.shadow_map_size = 1024;
        d.render.shadow_softness = 2;
        d.render.shadow_bias = Some(1.0);
        d.render.ground = true;
        d.render.ground_color = Some(meshlight_scene::Rgb([0.5, 0.5, 0.5]));
        for l in d.lights.iter_mut().flatten() {
            l.shadows = true;
        }
        d.to_toml()
    };
    for line in doc.lines().filter(|l| l.starts_with("| `")) {
        let key = line.split('`').nth(1).unwrap();
        assert!(
            printed.lines().any(|l| l.starts_with(&format!("{key} ="))),
            "documented key {key} is not in the scene:\n{printed}"
        );
    }
}

/// `estimate` is "auto" (the default), true or false, and prints back as
/// it was read; anything else is an error that names the key.
#[test]
fn estimate_is_auto_true_or_false() {
    use meshlight_scene::Auto;
    assert_eq!(Scene::default().normals.estimate, Auto::Auto);
    for (text, want) in [
        ("\"auto\"", Auto::Auto),
        ("true", Auto::On),
        ("false", Auto::Off),
    ] {
        let s = Scene::from_toml(&format!("[normals]\nestimate = {text}\n")).unwrap();
        assert_eq!(s.normals.estimate, want, "{text}");
        assert!(
            s.to_toml().contains(&format!("estimate = {text}\n")),
            "{}",
            s.to_toml()
        );
        assert_eq!(Scene::from_toml(&s.to_toml()).unwrap(), s);
    }
    for bad in ["\"yes\"", "1"] {
        let e = Scene::from_toml(&format!("[normals]\nestimate = {bad}\n"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("estimate") && e.contains("\"auto\", true or false"),
            "{bad}: {e}"
        );
    }
    // "auto": a cloud with neither normals nor colours, and nothing else.
    let n = Scene::default().normals;
    assert!(n.estimates(0, false, false));
    assert!(
        !n.estimates(0, true, false)
            && !n.estimates(0, false, true)
            && !n.estimates(5, false, false)
    );
}

#[test]
fn point_and_estimation_keys_are_checked() {
    let s = Scene::from_toml(
        "[render]\nprimitive = \"points\"\npoint_size = 3.5\n[normals]\nestimate = true\nneighbours = 24\nviewpoint = [0.0, 1.0, 2.0]\n",
    )
    .unwrap();
    assert_eq!(s.render.primitive, meshlight_scene::PrimitiveKind::Points);
    assert_eq!(s.render.point_size, Some(3.5));
    assert_eq!(s.normals.estimate, meshlight_scene::Auto::On);
    assert_eq!(s.normals.neighbours, 24);
    assert_eq!(s.normals.viewpoint, Some([0.0, 1.0, 2.0]));
    // The printed scene reads back the same.
    assert_eq!(Scene::from_toml(&s.to_toml()).unwrap(), s);
    for (text, key) in [
        ("[render]\npoint_size = 0.0\n", "render.point_size"),
        ("[render]\npoint_size = 300.0\n", "render.point_size"),
        ("[render]\npoint_radius = -1.0\n", "render.point_radius"),
        ("[render]\nprimitive = \"lines\"\n", "render.primitive"),
        ("[normals]\nneighbours = 2\n", "normals.neighbours"),
        ("[normals]\nneighbours = 65\n", "normals.neighbours"),
        ("[normals]\nradius = 0.0\n", "normals.radius"),
    ] {
        let e = err(text);
        assert!(e.contains(key), "{text}: {e}");
    }
}

#[test]
fn up_takes_an_axis_name_or_a_vector_and_orient_a_mode() {
    for (text, want) in [
        ("\"+z\"", [0.0, 0.0, 1.0]),
        ("\"-y\"", [0.0, -1.0, 0.0]),
        ("\"X\"", [1.0, 0.0, 0.0]),
        ("[0, 0, -1]", [0.0, 0.0, -1.0]),
    ] {
        let s = Scene::from_toml(&format!("[camera]\nup = {text}\n")).unwrap();
        assert_eq!(s.camera.up, want, "{text}");
    }
    let e = Scene::from_toml("[camera]\nup = \"+w\"\n").unwrap_err();
    assert_eq!(e.key.as_deref(), Some("camera.up"), "{e}");
    assert_eq!(e.line, Some(2));
    assert_eq!(
        Scene::default().normals.orient,
        meshlight_scene::OrientKind::Auto
    );
    let s = Scene::from_toml("[normals]\norient = \"keep\"\n").unwrap();
    assert_eq!(s.normals.orient, meshlight_scene::OrientKind::Keep);
    assert!(Scene::from_toml("[normals]\norient = \"flip\"\n").is_err());
    // A printed scene reads back the same.
    assert_eq!(Scene::from_toml(&s.to_toml()).unwrap(), s);
}
