"""Issue 38 from Python: a 3D Gaussian Splatting scene reads as one, with
its properties, and renders as the CLI renders it (the same PNG bytes)."""

import os
import pathlib
import subprocess

import numpy as np

import meshlight

from test_meshlight import CORPUS, ROOT, cli

TRAIN = CORPUS / "loaders_gl" / "gaussian_train-1000.ply"
DATA = ROOT / "crates" / "meshlight-splat" / "tests" / "data"


def cli_png(path, tmp_path, *flags):
    out = tmp_path / "cli.png"
    subprocess.run(
        [cli(), "render", str(path), "--size", "96x72", "-o", str(out), *flags],
        check=True,
        capture_output=True,
    )
    return out.read_bytes()


def test_a_capture_reads_as_gaussians_with_its_properties():
    plyfile = __import__("plyfile")
    m = meshlight.read(TRAIN)
    assert m.kind == "gaussians"
    assert "splats" in repr(m)
    ref = plyfile.PlyData.read(str(TRAIN))["vertex"]
    assert len(m.positions) == ref.count == 1000
    for name in ["f_dc_0", "f_dc_2", "f_rest_0", "f_rest_44", "opacity", "scale_1", "rot_0", "rot_3"]:
        assert np.array_equal(m.vertex[name], ref[name]), name
    assert np.array_equal(m.positions[:, 2], ref["z"])
    # The bunny is a mesh, a cloud is points.
    assert meshlight.read(CORPUS / "stanford" / "bun_zipper.ply").kind == "mesh"
    cloud = meshlight.Mesh.from_arrays(np.zeros((4, 3), np.float32) + np.arange(4)[:, None], np.zeros((0, 3), np.uint32))
    assert cloud.kind == "points"


def test_render_png_of_a_capture_is_the_clis_png(tmp_path):
    m = meshlight.read(TRAIN)
    png = meshlight.render_png(m, size=(96, 72))
    assert png == cli_png(TRAIN, tmp_path)
    # Up is -y by default, as the CLI has it; naming it changes the image as the flag does.
    turned = meshlight.render_png(m, size=(96, 72), up="+y")
    assert turned != png
    assert turned == cli_png(TRAIN, tmp_path, "--up", "+y")
    rgba = meshlight.render(m, size=(96, 72))
    assert rgba.shape == (72, 96, 4)
    # Drawn in its colours: many distinct ones, not one grey.
    assert len(np.unique(rgba.reshape(-1, 4), axis=0)) > 50


def test_a_compressed_scene_reads_decoded_and_renders_as_its_decoding(tmp_path):
    packed = meshlight.read(DATA / "sh3.compressed.ply")
    plain = meshlight.read(DATA / "sh3.decompressed.ply")
    assert packed.kind == "gaussians"
    assert np.array_equal(packed.positions, plain.positions)
    for name in plain.vertex:
        assert np.array_equal(packed.vertex[name], plain.vertex[name]), name
    assert meshlight.render_png(packed, size=(96, 72)) == meshlight.render_png(plain, size=(96, 72))


def test_render_files_turns_captures_into_thumbnails(tmp_path):
    paths = [TRAIN, DATA / "sh1.compressed.ply", CORPUS / "stanford" / "bun_zipper.ply"]
    records = meshlight.render_files(paths, tmp_path / "thumbs", size=(96, 72))
    assert [r["ok"] for r in records] == [True, True, True], records
    for r, p in zip(records, paths):
        assert pathlib.Path(r["out"]).read_bytes() == meshlight.render_png(meshlight.read(p), size=(96, 72))
    assert pathlib.Path(records[0]["out"]).read_bytes() == cli_png(TRAIN, tmp_path)
    # A scene file that names up is obeyed for splats too.
    scene = tmp_path / "up.toml"
    scene.write_text('[camera]\nup = "+y"\n')
    rec = meshlight.render_files([TRAIN], tmp_path / "up", scene=scene, size=(96, 72))[0]
    assert rec["ok"], rec
    assert pathlib.Path(rec["out"]).read_bytes() == cli_png(TRAIN, tmp_path, "--scene", str(scene))
    assert pathlib.Path(rec["out"]).read_bytes() != pathlib.Path(records[0]["out"]).read_bytes()


def test_a_bad_f_rest_count_is_named(tmp_path):
    m = meshlight.read(TRAIN)
    props = {k: np.asarray(v) for k, v in m.vertex.items() if k != "f_rest_44"}
    bad = tmp_path / "bad.ply"
    meshlight.write(bad, {"vertex": {"x": m.positions[:, 0], "y": m.positions[:, 1], "z": m.positions[:, 2], **props}})
    m2 = meshlight.read(bad)
    assert m2.kind == "gaussians"
    try:
        meshlight.render(m2, size=(32, 24))
    except ValueError as e:
        assert "44 f_rest" in str(e), e
    else:
        raise AssertionError("a scene of 44 f_rest values rendered")
    rec = meshlight.render_files([bad], tmp_path / "o", size=(32, 24))[0]
    assert not rec["ok"] and "bad.ply" in rec["error"] and "44 f_rest" in rec["error"], rec
