"""Threads under engines: the pool's size caps, a fork()ed child that
renders after its parent used the pool, and the batch on a Dask cluster."""

import os
import pathlib
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import meshlight

ROOT = pathlib.Path(__file__).resolve().parents[3]
CORPUS = pathlib.Path(os.environ.get("MESHLIGHT_CORPUS", ROOT.parent / "shared" / "corpus"))
BUNNY = CORPUS / "stanford" / "bun_zipper.ply"
GENMESH = ROOT.parent / "shared" / "bench" / "genmesh.py"


def run_py(code, env=None, timeout=60):
    """Runs Python code in a fresh interpreter; returns its stdout."""
    full = dict(os.environ)
    for k in ("MESHLIGHT_NUM_THREADS", "RAYON_NUM_THREADS", "OMP_NUM_THREADS"):
        full.pop(k, None)
    full.update(env or {})
    r = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=timeout, env=full
    )
    assert r.returncode == 0, r.stderr
    return r.stdout.strip()


COUNT = """
import meshlight, os
def threads():
    return len(os.listdir("/proc/self/task"))
before = threads()
mesh = meshlight.read({bunny!r})
meshlight.render(mesh, size=(320, 240))
print(meshlight.get_num_threads(), threads() - before)
"""


@pytest.mark.parametrize(
    "env, want",
    [
        ({"MESHLIGHT_NUM_THREADS": "3"}, 3),
        ({"OMP_NUM_THREADS": "1"}, 1),
        ({"RAYON_NUM_THREADS": "2", "OMP_NUM_THREADS": "1"}, 2),
        ({"MESHLIGHT_NUM_THREADS": "2", "OMP_NUM_THREADS": "1"}, 2),
    ],
)
def test_the_thread_caps_hold(env, want):
    size, added = map(int, run_py(COUNT.format(bunny=str(BUNNY)), env).split())
    assert size == want
    # The threads the process gained are the pool's, no more.
    assert added == want


PEAK = """
import meshlight, os, threading, time
def threads():
    return len(os.listdir("/proc/self/task"))
peak, done = [0], threading.Event()
def watch():
    while not done.is_set():
        peak[0] = max(peak[0], threads())
        time.sleep(0.0005)
w = threading.Thread(target=watch)
w.start()
time.sleep(0.05)
before = threads()  # this one and the watcher
records = meshlight.render_files([{bunny!r}] * 6, {out!r}, size=(320, 240), threads={n})
done.set()
w.join()
# The pool's threads end after the call returns (a dropped rayon pool does
# not wait for them): give them a moment.
for _ in range(200):
    if threads() - before + 1 <= 0:
        break
    time.sleep(0.01)
print(sum(r["ok"] for r in records), peak[0] - before, threads() - before + 1)
"""


@pytest.mark.parametrize("n", [1, 2, 3])
def test_render_files_runs_on_the_threads_it_is_given(tmp_path, n):
    # In a fresh interpreter whose own pool would have 4 threads: the call
    # with threads=n adds exactly n threads while it runs, and the one that
    # writes the files (counted in /proc/self/task by a watcher), none of
    # the process's pool, and they are gone soon after it.
    out = run_py(
        PEAK.format(bunny=str(BUNNY), out=str(tmp_path), n=n),
        {"MESHLIGHT_NUM_THREADS": "4"},
    )
    ok, added, after = map(int, out.split())
    assert ok == 6
    assert added == n + 1
    assert after == 0


def test_set_num_threads_resizes_the_pool():
    out = run_py(
        f"""
        import meshlight, os
        mesh = meshlight.read({str(BUNNY)!r})
        meshlight.set_num_threads(3)
        a = meshlight.get_num_threads()
        img3 = meshlight.render(mesh, size=(200, 150))
        meshlight.set_num_threads(1)
        b = meshlight.get_num_threads()
        img1 = meshlight.render(mesh, size=(200, 150))
        meshlight.set_num_threads(0)
        print(a, b, int((img1 == img3).all()), meshlight.get_num_threads())
        """,
        {"OMP_NUM_THREADS": "5"},
    )
    a, b, same, default = out.split()
    assert (a, b) == ("3", "1")
    assert same == "1"  # the same bytes with any thread count
    assert default == "5"  # 0: back to the environment's cap


def test_a_forked_child_renders_after_the_parent_used_the_pool():
    # The parent renders (its pool's threads start), then a fork child
    # renders the same image: it must not wait for threads it does not have.
    out = run_py(
        f"""
        import multiprocessing as mp, numpy as np, meshlight
        mesh = meshlight.read({str(BUNNY)!r})
        want = meshlight.render_png(mesh, size=(160, 120))

        def child(q):
            q.put(meshlight.render_png(mesh, size=(160, 120)))

        ctx = mp.get_context("fork")
        q = ctx.Queue()
        p = ctx.Process(target=child, args=(q,), daemon=True)
        p.start()
        got = q.get(timeout=10)
        p.join(10)
        print(int(got == want), p.exitcode)
        """,
        timeout=60,
    )
    assert out == "1 0"


def genmesh(tmp_path, n):
    paths = []
    for k in range(n):
        p = tmp_path / f"torus{k:02d}.ply"
        subprocess.run(
            [sys.executable, str(GENMESH), "torus", "--triangles", str(200 + 40 * k), "--seed", str(k), "--out", str(p)],
            check=True,
            capture_output=True,
        )
        paths.append(p)
    return paths


def test_the_dask_batch_equals_render_files(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    import meshlight.dask

    paths = genmesh(tmp_path, 20)
    broken = tmp_path / "broken.ply"
    broken.write_bytes(b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nend_header\n1\n")
    paths.insert(7, broken)
    # The same stem twice, in different partitions.
    paths.append(paths[0])
    local = meshlight.render_files(paths, tmp_path / "local", size=(64, 48))
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        with distributed.Client(c) as client:
            recs = meshlight.dask.render_files(paths, tmp_path / "dask", client=client, size=(64, 48), progress=False)
            # Each task ran in a worker process, not here.
            assert sum(client.nthreads().values()) == 2
    assert [r["path"] for r in recs] == [str(p) for p in paths]
    assert [r["ok"] for r in recs] == [r["ok"] for r in local]
    assert [r["ok"] for r in recs].count(False) == 1 and not recs[7]["ok"]
    assert "broken.ply" in recs[7]["error"]
    assert recs[-1]["out"].endswith("torus00-21.png")
    for a, b in zip(local, recs):
        if a["ok"]:
            assert pathlib.Path(a["out"]).read_bytes() == pathlib.Path(b["out"]).read_bytes()
