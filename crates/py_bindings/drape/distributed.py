"""Dataset generation on a Ray cluster: the same files as ``drape generate`` and
:func:`drape.generate_dataset`, byte for byte, with the shards drawn and rendered by Ray tasks.

This process is the coordinator: it takes the dataset's lock for the whole run, plans the
shards (checking the manifest, keeping intact shards of an earlier run, removing partial
files), submits one task per shard, longest first, and writes the complete manifest once every
shard is written. The tasks take no lock; each writes its shard atomically (a temporary file,
then a rename), so a task killed on a worker leaves no shard behind, and Ray's retry writes it
again. Every worker must see the output directory at the same path (a shared file system on a
multi-machine cluster) and have the same drape installed.

Needs Ray (``pip install "drape[ray]"``); ``import drape`` does not. From the shell::

    python -m drape.distributed generate --out data --garments shorts --views rotate:8
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from typing import Any, Mapping, Optional, Sequence, Union

from . import _drape
from ._config import config_json as _config_json
from ._drape import DrapeError
from ._types import GenerateReport

__all__ = ["generate", "GenerationFailed", "main"]

_INSTALL = 'pip install "drape[ray]"  (or: pip install "ray>=2")'

# Test hook: when this names an existing directory, the first shard task to claim the file
# `killed` in it leaves a partial file and kills its worker process, as a machine lost
# mid-write would.
_KILL_ONCE = "DRAPE_DISTRIBUTED_TEST_KILL_ONCE"


class GenerationFailed(DrapeError):
    """Shards that could not be made (after Ray's retries): ``failures`` maps each shard file to
    its error. The other shards are written; the manifest is left incomplete, so a rerun redoes
    only the failed ones."""

    def __init__(self, out: str, failures: Mapping[str, str]) -> None:
        self.out = out
        self.failures = dict(failures)
        listed = "; ".join(f"{f}: {e}" for f, e in sorted(self.failures.items()))
        super().__init__(f"{out}: {len(self.failures)} shard(s) failed, the manifest is left incomplete: {listed}")


def _ray() -> Any:
    try:
        import ray
    except ImportError as e:
        raise ImportError(f"drape.distributed needs Ray, which is not installed: {_INSTALL}") from e
    return ray


def _kill_once(out: str, shard: Mapping[str, Any]) -> None:
    armed = os.environ.get(_KILL_ONCE)
    if not armed or not os.path.isdir(armed):
        return
    try:
        fd = os.open(os.path.join(armed, "killed"), os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return
    os.write(fd, str(shard["file"]).encode())
    os.close(fd)
    with open(os.path.join(out, f".{shard['file']}.partial"), "wb") as f:
        f.write(b"half a shard")
    os._exit(1)


def _shard_task(out: str, config: str, render: str, shard: str) -> dict[str, Any]:
    """One shard, in a Ray worker: what ``_drape.generate_one`` returns."""
    _kill_once(out, json.loads(shard))
    return dict(_drape.generate_one(out, config, shard, render))


_remote: Any = None


def _task(ray: Any, max_retries: int) -> Any:
    global _remote
    if _remote is None:
        _remote = ray.remote(_shard_task)
    return _remote.options(max_retries=max_retries, retry_exceptions=False)


def _why(e: BaseException) -> str:
    # A task's own exception arrives wrapped (RayTaskError); its cause is drape's error.
    cause = getattr(e, "cause", None)
    err = cause if isinstance(cause, BaseException) else e
    return f"{type(err).__name__}: {err}"


def generate(config: Optional[Mapping[str, Any]], out: Union[str, os.PathLike[str]], *,
             render: Optional[Mapping[str, Any]] = None, address: Optional[str] = None, force: bool = False,
             max_retries: int = 3, progress: bool = True) -> GenerateReport:
    """Generates (or resumes) the dataset in ``out`` on Ray, writing what
    :func:`drape.generate_dataset` writes for the same ``config`` (the same spelling:
    ``garments``, ``labels``, ``edge_length``, ``views``, ``drape``, ...) and ``render``.

    Connects with ``ray.init(address=address)`` unless Ray is already initialised (``None``: a
    running cluster if there is one, else a new local one). One task per shard, longest first;
    a task whose worker dies is retried up to ``max_retries`` times. A shard that still fails
    does not stop the others: once they are done, :class:`GenerationFailed` names every failed
    shard with its error, and the manifest stays incomplete. ``progress`` prints the shards
    done, of all, and the failures to stderr. Returns the report ``generate_dataset`` returns."""
    ray = _ray()
    from . import _generate_cfg

    cfg = _generate_cfg(config)
    rcfg = _config_json("render", render)
    out_dir = os.path.abspath(os.fspath(out))
    if not ray.is_initialized():
        ray.init(address=address)
    task = _task(ray, int(max_retries))
    started = time.monotonic()
    with _drape.DatasetLock(out_dir) as lock:
        plan_json = _drape.generate_plan(lock, cfg, bool(force))
        plan = json.loads(plan_json)
        todo = plan["todo"]
        total = len(plan["shards"])
        skipped = int(plan["skipped"])
        refs = {task.remote(out_dir, cfg, rcfg, json.dumps(s)): s["file"] for s in todo}

        def say(done: int, failed: int) -> None:
            if progress:
                print(f"drape.distributed: {done}/{len(todo)} shards done, {failed} failed "
                      f"({skipped} of {total} kept from an earlier run, {time.monotonic() - started:.1f} s)",
                      file=sys.stderr, flush=True)

        say(0, 0)
        results: list[dict[str, Any]] = []
        failures: dict[str, str] = {}
        pending = list(refs)
        try:
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                for r in ready:
                    try:
                        results.append(ray.get(r))
                    except Exception as e:  # the shard's error, or its worker lost for good
                        failures[refs[r]] = _why(e)
                        if progress:
                            print(f"drape.distributed: {refs[r]} failed: {failures[refs[r]]}", file=sys.stderr,
                                  flush=True)
                say(len(results), len(failures))
        except BaseException:
            # Interrupted: stop the tasks rather than leave them writing into a directory whose lock
            # is released (a partial file a killed task leaves is removed by the next run).
            for r in pending:
                ray.cancel(r, force=True)
            raise
        if failures:
            raise GenerationFailed(out_dir, failures)
        return _drape.generate_finish(lock, cfg, plan_json, json.dumps(results))


def _labels(s: str) -> list[int]:
    out: list[int] = []
    for part in s.split(","):
        part = part.strip()
        if "-" in part:
            a, b = part.split("-", 1)
            out.extend(range(int(a), int(b) + 1))
        elif part:
            out.append(int(part))
    return out


def _views(s: str) -> Union[str, dict[str, int]]:
    if s == "dome":
        return s
    kind, _, n = s.partition(":")
    if kind in ("rotate", "random") and n.isdigit():
        return {kind: int(n)}
    raise argparse.ArgumentTypeError(f"invalid views {s!r}: expected `dome`, `rotate:N` or `random:N`")


def main(argv: Optional[Sequence[str]] = None) -> int:
    """``python -m drape.distributed generate --out DIR ...``: the options of ``drape generate``
    that :func:`drape.generate_dataset` takes, with the same names and defaults, plus
    ``--address`` (the Ray cluster) and ``--max-retries``."""
    p = argparse.ArgumentParser(prog="python -m drape.distributed",
                                description="drape dataset generation on Ray (the files of `drape generate`)")
    sub = p.add_subparsers(dest="command", required=True)
    g = sub.add_parser("generate", help="generate (or resume) a dataset on a Ray cluster")
    g.add_argument("--out", required=True, help="output dataset directory (seen by every worker)")
    g.add_argument("--garments", type=lambda s: [x for x in s.split(",") if x],
                   help="comma-separated garments (default: sweater,jeans,shorts)")
    g.add_argument("--labels", type=_labels, help="grasp point labels, e.g. 1,5,10-20 (default: all)")
    g.add_argument("--views", type=_views, help="dome, rotate:N or random:N (default: dome)")
    g.add_argument("--sensor", help="ideal or kinect (default: ideal)")
    g.add_argument("--seed", type=int)
    g.add_argument("--size", help="garment size (default: M)")
    g.add_argument("--edge-length", type=float, help="mesh edge length, metres (default: 0.015)")
    g.add_argument("--backend", help="renderer: auto, wgpu or reference (default: auto)")
    g.add_argument("--force", action="store_true",
                   help="regenerate even if the directory holds a dataset of another configuration")
    g.add_argument("--address", help="Ray cluster address (default: a running cluster, else a local one)")
    g.add_argument("--max-retries", type=int, default=3, help="retries of a task whose worker dies (default: 3)")
    a = p.parse_args(argv)
    cfg = {k: v for k, v in {"garments": a.garments, "labels": a.labels, "views": a.views, "sensor": a.sensor,
                             "seed": a.seed, "size": a.size, "edge_length": a.edge_length}.items() if v is not None}
    render = {"backend": a.backend} if a.backend else None
    # Through the imported module (not this __main__ copy), so workers find the task by name.
    from drape import distributed

    try:
        rep = distributed.generate(cfg, a.out, render=render, address=a.address, force=a.force,
                                   max_retries=a.max_retries)
    except (DrapeError, ValueError, OSError, ImportError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    print(json.dumps(rep))
    return 0


if __name__ == "__main__":
    sys.exit(main())
