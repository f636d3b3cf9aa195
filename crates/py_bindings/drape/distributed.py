"""drape on a Ray cluster: dataset generation with the same files as ``drape generate``, byte
for byte, and training with the same model as ``drape train``, with the per-shard work — draping
and rendering, dense SIFT and sparse coding — done by Ray tasks.

:func:`generate`: this process is the coordinator. It takes the dataset's lock for the whole
run, plans the shards (checking the manifest, keeping intact shards of an earlier run, removing
partial files), submits one task per shard, longest first, and writes the complete manifest
once every shard is written. The tasks take no lock; each writes its shard atomically (a
temporary file, then a rename), so a task killed on a worker leaves no shard behind, and Ray's
retry writes it again.

:func:`train`: two rounds of one task per shard — the codebook draw (crops, dense SIFT, a seeded
draw per view), then the pooled features (Lasso codes over the codebook, pyramid max pooling) —
with the codebook learned and the two SVM layers fitted here in between and after. Every view is
drawn and coded on its own, seeded by its shard and rank, so the model is ``drape train``'s
(equal ``Recognizer.fingerprint``; only the timings differ). :func:`dataset_features` is the
second round for a trained model (what ``drape eval`` computes).

Every worker must see the dataset directory at the same path (a shared file system on a
multi-machine cluster) and have the same drape installed. Needs Ray (``pip install
"drape[ray]"``); ``import drape`` does not. From the shell::

    python -m drape.distributed generate --out data --garments shorts --views rotate:8
    python -m drape.distributed train --data data --out model.drape
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from typing import Any, Mapping, Optional, Sequence, Union, cast

from . import _drape
from ._config import config_json as _config_json
from ._drape import DrapeError, Recognizer
from ._types import DatasetFeatures, GenerateReport

__all__ = ["generate", "train", "dataset_features", "GenerationFailed", "TrainingFailed", "main"]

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


class TrainingFailed(DrapeError):
    """Shards whose training task failed (after Ray's retries): ``failures`` maps each shard
    file to its error. No model is written."""

    def __init__(self, data: str, failures: Mapping[str, str]) -> None:
        self.data = data
        self.failures = dict(failures)
        listed = "; ".join(f"{f}: {e}" for f, e in sorted(self.failures.items()))
        super().__init__(f"{data}: {len(self.failures)} shard task(s) failed, no model written: {listed}")


def _ray() -> Any:
    try:
        import ray
    except ImportError as e:
        raise ImportError(f"drape.distributed needs Ray, which is not installed: {_INSTALL}") from e
    return ray


def _kill_once(out: str, file: str) -> None:
    armed = os.environ.get(_KILL_ONCE)
    if not armed or not os.path.isdir(armed):
        return
    try:
        fd = os.open(os.path.join(armed, "killed"), os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return
    os.write(fd, file.encode())
    os.close(fd)
    with open(os.path.join(out, f".{file}.partial"), "wb") as f:
        f.write(b"half a shard")
    os._exit(1)


def _shard_task(out: str, config: str, render: str, shard: bytes, file: str) -> bytes:
    """One shard (``file``, a message of ``_drape.plan_todo``), in a Ray worker: its outcome, as
    the message ``_drape.generate_one`` returns."""
    _kill_once(out, file)
    return bytes(_drape.generate_one(out, config, shard, render))


def _sample_task(data: str, config: str, shard: int, garments: list[str]) -> bytes:
    """Training's first pass over one shard, in a Ray worker."""
    return bytes(_drape.train_sample_shard(data, config, shard, garments))


def _features_task(data: str, config: str, shard: int, garments: list[str], codebook: bytes) -> bytes:
    """One shard's pooled features, in a Ray worker."""
    return bytes(_drape.train_features_shard(data, config, shard, garments, codebook))


_remotes: dict[Any, Any] = {}


def _task(ray: Any, max_retries: int, fn: Any = _shard_task) -> Any:
    if fn not in _remotes:
        _remotes[fn] = ray.remote(fn)
    return _remotes[fn].options(max_retries=max_retries, retry_exceptions=False)


def _gather(ray: Any, refs: Mapping[Any, Any], done: Any, say: Any) -> dict[Any, str]:
    """Waits for every task of ``refs`` (ref → key), calling ``done(key, value)`` as each
    finishes and ``say(finished, failed)`` after; returns the failures (key → error). Stops the
    tasks still running when interrupted."""
    failures: dict[Any, str] = {}
    finished = 0
    pending = list(refs)
    say(0, 0)
    try:
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for r in ready:
                try:
                    value = ray.get(r)
                except Exception as e:  # the task's error, or its worker lost for good
                    failures[refs[r]] = _why(e)
                    say(finished, len(failures), f"{refs[r]} failed: {failures[refs[r]]}")
                    continue
                done(refs[r], value)
                finished += 1
            say(finished, len(failures))
    except BaseException:
        # Interrupted: stop the tasks rather than leave them running for nobody (a partial
        # file a killed generation task leaves is removed by the next run).
        for r in pending:
            ray.cancel(r, force=True)
        raise
    return failures


def _sayer(progress: bool, what: str, total: int, started: float, extra: str = "") -> Any:
    def say(done: int, failed: int, line: Optional[str] = None) -> None:
        if not progress:
            return
        if line is not None:
            print(f"drape.distributed: {line}", file=sys.stderr, flush=True)
            return
        print(f"drape.distributed: {done}/{total} {what} done, {failed} failed{extra} "
              f"({time.monotonic() - started:.1f} s)", file=sys.stderr, flush=True)
    return say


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
    _drape.check_generate_config(cfg)  # before the directory is made and locked
    _connect(ray, address)
    task = _task(ray, int(max_retries))
    started = time.monotonic()
    with _drape.DatasetLock(out_dir) as lock:
        # The plan, its shards and their outcomes cross as the core's checksummed messages.
        plan = bytes(_drape.generate_plan(lock, cfg, bool(force)))
        todo, total, skipped = _drape.plan_todo(plan)
        refs = {task.remote(out_dir, cfg, rcfg, bytes(s), f): f for f, s in todo}
        results: list[bytes] = []
        say = _sayer(progress, "shards", len(todo), started,
                     f" ({skipped} of {total} kept from an earlier run)")
        failures = _gather(ray, refs, lambda _f, r: results.append(r), say)
        if failures:
            raise GenerationFailed(out_dir, failures)
        return _drape.generate_finish(lock, cfg, plan, results)


def _connect(ray: Any, address: Optional[str]) -> None:
    if not ray.is_initialized():
        ray.init(address=address)


def _shard_files(data: str) -> list[str]:
    with open(os.path.join(data, "manifest.json"), "rb") as f:
        return [str(s["file"]) for s in json.load(f)["shards"]]


def _in_order(add: Any) -> Any:
    """``done(shard, value)`` for :func:`_gather` that hands the values to ``add`` in shard
    order as soon as they are contiguous, so that only the out-of-order ones wait in memory."""
    waiting: dict[int, Any] = {}
    state = {"next": 0}

    def done(shard: int, value: Any) -> None:
        waiting[shard] = value
        while state["next"] in waiting:
            add(state["next"], waiting.pop(state["next"]))
            state["next"] += 1
    return done


def train(data: Union[str, os.PathLike[str]], out: Union[str, os.PathLike[str], None] = None,
          config: Optional[Mapping[str, Any]] = None, small: bool = False, *, seed: Optional[int] = None,
          n_atoms: Optional[int] = None, crop_size_px: Optional[int] = None,
          train_groups: Optional[Sequence[int]] = None, address: Optional[str] = None, max_retries: int = 3,
          progress: bool = True) -> Recognizer:
    """Trains on Ray what :func:`drape.train` trains (the same arguments, the same model: equal
    ``fingerprint``), with the codebook draw and the pooled features of each shard computed by a
    Ray task; the codebook and the SVMs are fitted in this process. ``address``, ``max_retries``
    and ``progress`` as for :func:`generate`. A shard whose task still fails after its retries
    stops the training once the round is done: :class:`TrainingFailed` names every failed shard
    and no model is written. Writes the model file to ``out`` (atomically) when given."""
    from . import _train_cfg

    cfg = _train_cfg(config, small, seed=seed, n_atoms=n_atoms, crop_size_px=crop_size_px,
                     train_groups=train_groups)
    return _train(cfg, data, out, address=address, max_retries=max_retries, progress=progress)


def _train(cfg: str, data: Union[str, os.PathLike[str]], out: Union[str, os.PathLike[str], None], *,
           address: Optional[str], max_retries: int, progress: bool) -> Recognizer:
    """:func:`train` with the full pipeline configuration (JSON)."""
    ray = _ray()
    path = os.fspath(data)
    run = _drape._Training(path, cfg)
    files = _shard_files(path)
    shared = os.path.abspath(path)
    garments = run.garments
    _connect(ray, address)
    started = time.monotonic()
    def round_(fn: Any, extra: tuple[Any, ...], add: Any, what: str) -> None:
        # One task per shard; the parts reach the training in shard order.
        task = _task(ray, int(max_retries), fn)
        refs = {task.remote(shared, cfg, i, garments, *extra): i for i in range(run.shards)}
        failures = _gather(ray, refs, _in_order(add), _sayer(progress, what, run.shards, started))
        if failures:
            raise TrainingFailed(path, {files[i]: e for i, e in failures.items()})

    def say(line: str) -> None:
        if progress:
            print(f"drape.distributed: {line}", file=sys.stderr, flush=True)

    round_(_sample_task, (), run.add_sample, "codebook draws")
    say("learning the codebook")
    codebook = ray.put(bytes(run.learn_codebook()))
    round_(_features_task, (codebook,), run.add_features, "shard features")
    say("fitting the two SVM layers")
    return run.finish(None if out is None else os.fspath(out))


def dataset_features(model: Union[Recognizer, str, os.PathLike[str]], data: Union[str, os.PathLike[str]], *,
                     address: Optional[str] = None, max_retries: int = 3, progress: bool = True) -> DatasetFeatures:
    """``model.dataset_features(data)`` (what ``drape eval`` computes: every view's pooled
    features with the model's codebook) with one Ray task per shard; the same arrays."""
    ray = _ray()
    from . import load_model

    rec = model if isinstance(model, Recognizer) else load_model(model)
    cfg, garments, cb = _drape.features_task_args(rec)
    path = os.fspath(data)
    files = _shard_files(path)
    shared = os.path.abspath(path)
    _connect(ray, address)
    started = time.monotonic()
    codebook = ray.put(bytes(cb))
    feats = _task(ray, int(max_retries), _features_task)
    refs = {feats.remote(shared, cfg, i, garments, codebook): i for i in range(len(files))}
    parts: dict[int, bytes] = {}
    failures = _gather(ray, refs, parts.__setitem__, _sayer(progress, "shard features", len(files), started))
    if failures:
        raise TrainingFailed(path, {files[i]: e for i, e in failures.items()})
    return cast(DatasetFeatures, _drape.merge_features([parts[i] for i in range(len(files))]))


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


def _grasps(s: str) -> Union[str, dict[str, int]]:
    if s == "labels":
        return s
    kind, _, n = s.partition(":")
    if kind == "random" and n.isdigit():
        return {kind: int(n)}
    raise argparse.ArgumentTypeError(f"invalid grasps {s!r}: expected `labels` or `random:N`")


def _generate_args(a: argparse.Namespace) -> dict[str, Any]:
    cfg: dict[str, Any] = {k: v for k, v in {
        "garments": a.garments, "labels": a.labels, "views": a.views, "grasps": a.grasps, "sensor": a.sensor,
        "seed": a.seed, "perturb_material": a.perturb_material, "size": a.size, "edge_length": a.edge_length,
    }.items() if v is not None}
    if a.vary is not None or a.drapes_per_label is not None:
        variation = json.loads(_drape.variation_preset(a.vary or "none"))
        if a.drapes_per_label is not None:
            variation["drapes_per_label"] = a.drapes_per_label
        cfg["variation"] = variation
    if a.all_edge_pairs:
        cfg["drape"] = {"all_edge_pairs": True}
    return cfg


def _train_args(a: argparse.Namespace) -> str:
    """The configuration `drape train` makes of the same options (the same code)."""
    return str(_drape.train_options_config(a.config, a.small, a.seed, a.codebook_size, a.lambda_, a.step, a.bin,
                                           a.crop_size, a.groups))


def main(argv: Optional[Sequence[str]] = None) -> int:
    """``python -m drape.distributed generate --out DIR ...`` and ``... train --data DIR ...``:
    the options of ``drape generate`` and ``drape train``, with the same names and defaults,
    plus ``--address`` (the Ray cluster) and ``--max-retries``."""
    p = argparse.ArgumentParser(prog="python -m drape.distributed",
                                description="drape on Ray: the dataset of `drape generate`, the model of `drape train`")
    sub = p.add_subparsers(dest="command", required=True)
    g = sub.add_parser("generate", help="generate (or resume) a dataset on a Ray cluster")
    g.add_argument("--out", required=True, help="output dataset directory (seen by every worker)")
    g.add_argument("--garments", type=lambda s: [x for x in s.split(",") if x],
                   help="comma-separated garments (default: sweater,jeans,shorts)")
    g.add_argument("--labels", type=_labels, help="grasp point labels, e.g. 1,5,10-20 (default: all)")
    g.add_argument("--views", type=_views, help="dome, rotate:N or random:N (default: dome)")
    g.add_argument("--grasps", type=_grasps, help="labels or random:N (default: labels)")
    g.add_argument("--vary", choices=["none", "paper", "train", "test"],
                   help="what varies from drape to drape, as `drape generate --vary` (default: none)")
    g.add_argument("--drapes-per-label", type=int, help="drapes per grasp (default: the --vary preset's)")
    g.add_argument("--sensor", help="ideal or kinect (default: ideal)")
    g.add_argument("--seed", type=int)
    g.add_argument("--perturb-material", type=float, help="± fraction of stiffness and density per shard")
    g.add_argument("--size", help="garment size (default: M)")
    g.add_argument("--edge-length", type=float, help=f"mesh edge length, metres (default: {_drape.DEFAULT_EDGE_LENGTH})")
    g.add_argument("--all-edge-pairs", action="store_true", help="edge–edge contacts between every two edges")
    g.add_argument("--backend", help="renderer: auto, wgpu or reference (default: auto)")
    g.add_argument("--force", action="store_true",
                   help="regenerate even if the directory holds a dataset of another configuration")
    t = sub.add_parser("train", help="train a model on a Ray cluster (the model of `drape train`)")
    t.add_argument("--data", required=True, help="dataset directory (seen by every worker)")
    t.add_argument("--out", default="model.drape", help="model file to write (default: model.drape)")
    t.add_argument("--config", help="a JSON file with the pipeline configuration (fields not given keep their defaults)")
    t.add_argument("--seed", type=int, help="seed of descriptor sampling, dictionary learning and the SVMs")
    t.add_argument("--codebook-size", type=int, help="codebook size k")
    t.add_argument("--lambda", dest="lambda_", type=float, help="Lasso λ")
    t.add_argument("--step", type=int, help="dense SIFT step, pixels of the resized crop")
    t.add_argument("--bin", type=int, help="dense SIFT bin size, pixels")
    t.add_argument("--crop-size", type=int, help="longer side of the resized crop, pixels")
    t.add_argument("--groups", type=_labels, help="train on these height groups only, e.g. 2,3,4 (default: all)")
    t.add_argument("--small", action="store_true", help="the small configuration of `drape train --small`")
    for s in (g, t):
        s.add_argument("--address", help="Ray cluster address (default: a running cluster, else a local one)")
        s.add_argument("--max-retries", type=int, default=3,
                       help="retries of a task whose worker dies (default: 3)")
    a = p.parse_args(argv)
    # Through the imported module (not this __main__ copy), so workers find the task by name.
    from drape import distributed

    try:
        if a.command == "generate":
            render = {"backend": a.backend} if a.backend else None
            rep = distributed.generate(_generate_args(a), a.out, render=render, address=a.address, force=a.force,
                                       max_retries=a.max_retries)
            print(json.dumps(rep))
        else:
            model = distributed._train(_train_args(a), a.data, a.out, address=a.address, max_retries=a.max_retries,
                                       progress=True)
            print(json.dumps({"out": a.out, "fingerprint": model.fingerprint, "training": model.training}))
    except (DrapeError, ValueError, OSError, ImportError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
