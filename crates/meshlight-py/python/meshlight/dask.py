"""The batch of :func:`meshlight.render_files`, spread over a Dask cluster.

>>> from meshlight.dask import render_files
>>> recs = render_files(paths, "thumbs", size=(256, 256))            # doctest: +SKIP
>>> recs = render_files(paths, "thumbs", client="tcp://sched:8786")   # doctest: +SKIP

The files are cut into partitions, and each partition is one task that runs
the Rust batch with one thread: one meshlight thread per Dask worker thread,
so nothing is oversubscribed. Outputs are named over the whole batch (as
``render_files`` names them), so partitions never write over each other.
``out_dir`` must be a path the workers can write (a shared file system on a
real cluster).

Needs ``dask[distributed]``; it is imported only when this module is.
"""

from __future__ import annotations

import os
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

from . import _meshlight, _out_names, _scene_args

__all__ = ["render_files"]


def _render_part(paths: List[str], outs: List[str], scene: tuple, threads: int) -> List[Dict[str, Any]]:
    toml, js, extra = scene
    return _meshlight.render_files_impl(paths, outs, toml, js, extra, threads)


def render_files(
    paths: Sequence[Union[str, "os.PathLike[str]"]],
    out_dir: Union[str, "os.PathLike[str]"],
    client: Any = None,
    scene: Any = None,
    size: Optional[Tuple[int, int]] = None,
    *,
    partitions: Optional[int] = None,
    progress: bool = True,
    **overrides: Any,
) -> List[Dict[str, Any]]:
    """Renders ``paths`` to PNGs in ``out_dir`` on a Dask cluster and returns
    the same records as :func:`meshlight.render_files`, in order.

    ``client`` is a ``dask.distributed.Client``, a scheduler address, or
    None for a ``LocalCluster`` made for this call (and closed after it).
    ``partitions`` defaults to four per worker thread. ``progress`` shows
    Dask's progress bar. A partition whose task fails (a worker lost) is
    recorded file by file as an error; the rest of the batch goes on.
    """
    from dask.distributed import Client, LocalCluster
    from dask.distributed import progress as show_progress

    own: List[Any] = []
    if client is None:
        cluster = LocalCluster()
        client = Client(cluster)
        own = [client, cluster]
    elif isinstance(client, str):
        client = Client(client)
        own = [client]
    try:
        if size is not None:
            overrides = dict(overrides, size=size)
        # The scene travels as text: the workers need not see its file.
        scene_args = _scene_args(scene, overrides)
        paths = [os.fspath(p) for p in paths]
        outs = _out_names(paths, os.fspath(out_dir))
        slots = max(1, sum(client.nthreads().values()))
        parts = max(1, min(len(paths), partitions or 4 * slots))
        bounds = [len(paths) * k // parts for k in range(parts + 1)]
        futures = [
            client.submit(
                _render_part,
                paths[a:b],
                outs[a:b],
                scene_args,
                1,
                pure=False,
                key=f"meshlight-render-{k}-{os.getpid()}-{id(paths)}",
            )
            for k, (a, b) in enumerate(zip(bounds, bounds[1:]))
            if b > a
        ]
        if progress:
            show_progress(futures)
        records: List[Dict[str, Any]] = []
        spans = [(a, b) for a, b in zip(bounds, bounds[1:]) if b > a]
        for fut, (a, b) in zip(futures, spans):
            try:
                records.extend(fut.result())
            except Exception as e:  # a lost worker, a killed task
                for p, o in zip(paths[a:b], outs[a:b]):
                    records.append(
                        {"path": p, "out": o, "ok": False, "ms": 0.0, "error": f"{p}: the task failed: {e!r}"}
                    )
        return records
    finally:
        for thing in own:
            thing.close()
