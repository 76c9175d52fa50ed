"""Labeled synthetic datasets: a folder of shards, a manifest and the resolved config.

Sample i is a pure function of (seed, i): its staircase comes from
`default_rng([seed, 0, i // views_per_scene])` and its view, noise and point choice from
`default_rng([seed, 1, i])`, so the bytes do not depend on worker count or order.
"""

from __future__ import annotations

import csv
import io
import json
import math
import multiprocessing as mp
import os
import signal
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import OmegaConf

from simstairs.procgen.geometry import build_geometry
from simstairs.procgen.spec import StairRanges, sample_spec, validate_ranges
from simstairs.procgen.truth import stair_truth
from simstairs.config import to_schema
from simstairs.dataset.format import Sample, ShardError, read_shard, shard_bytes, write_shard
from simstairs.io.files import (atomic_write_bytes, ensure_out_dir, remove_stale_temps,
                                temp_path)
from simstairs.sensor.camera import Intrinsics, intrinsics
from simstairs.sensor.cloud import CloudError, ahead_tread_pixels, make_cloud
from simstairs.sensor.config import DrawnSensor, SensorConfig, draw_sensor, sensor_preset
from simstairs.sensor.render import BACKENDS, MultiRayRenderer, make_renderer, scene_model
from simstairs.sensor.viewpoint import APPROACHES, ViewpointConfig, mounted, sample_viewpoint
from simstairs.validation import check_ints, check_numbers, check_pair, check_weights
from simstairs.versions import package_versions


@dataclass
class GenerateConfig:
    """`simstairs generate`: n labeled clouds into `out` (structured-config schema)."""

    #: how many labeled clouds (samples)
    n: int = 64
    #: the dataset folder (shards, manifest.csv, dataset.yaml); a finished one is resumed
    out: str = "dataset"
    #: the seed of every random draw (same seed, same bytes, whatever the worker count)
    seed: int = 0
    #: processes (local) or Ray actors (ray) making shards in parallel
    workers: int = 1
    #: "local" (a process pool on this machine) or "ray" (Ray tasks: a local Ray instance, or
    #: a cluster at `ray_address`; same shards, byte for byte)
    executor: str = "local"
    #: Ray cluster address ("auto", "ray://head:10001"); empty: start a local Ray instance
    ray_address: str = ""
    #: samples per shard file
    shard_size: int = 16
    #: points per cloud (the paper's N), drawn from the valid pixels
    n_points: int = 10000
    #: depth render back end: "mujoco" (OpenGL), "multiray" (mj_multiRay, no GL), "open3d"
    backend: str = "mujoco"
    #: consecutive samples sharing one staircase (different views)
    views_per_scene: int = 1
    #: staircases drawn for a sample before giving up when no view sees a tread
    max_scene_tries: int = 5
    #: store each sample's noisy depth image (uint16 mm) for `simstairs view`
    keep_depth: bool = True
    progress: bool = True
    stairs: StairRanges = field(default_factory=StairRanges)
    sensor: SensorConfig = field(default_factory=SensorConfig)
    viewpoint: ViewpointConfig = field(default_factory=ViewpointConfig)


_PROBE_STRIDE = 8
EXECUTORS = ("local", "ray")


class GenerationError(RuntimeError):
    """A sample that could not be produced (e.g. no view sees a tread)."""


def _validate_viewpoint(v: ViewpointConfig) -> None:
    for name in ("height_m", "pitch_deg", "roll_deg", "yaw_deg", "distance_m", "lateral_frac"):
        check_pair(getattr(v, name), f"viewpoint.{name}")
    w = check_weights(v.approach_weights, "viewpoint.approach_weights", APPROACHES, "approach")
    if not w:
        raise ValueError(f"viewpoint.approach_weights must name an approach, got {w!r}")
    check_ints(v, ("aim_steps", "max_tries"), owner="viewpoint")
    check_ints(v, ("min_tread_pixels",), ge=0, owner="viewpoint")
    check_numbers(v, ("aim_jitter_deg",), ge=0, owner="viewpoint")


def validate(cfg: GenerateConfig) -> None:
    """Every check of the config, run before anything is written (ValueError naming the
    field and the value)."""
    check_ints(cfg, ("n", "workers", "shard_size", "n_points", "views_per_scene",
                     "max_scene_tries"), owner="GenerateConfig")
    if cfg.executor not in EXECUTORS:
        raise ValueError(f"GenerateConfig.executor must be one of {EXECUTORS}, got {cfg.executor!r}")
    if cfg.backend not in BACKENDS:
        raise ValueError(f"GenerateConfig.backend must be one of {BACKENDS}, got {cfg.backend!r}")
    if not cfg.out:
        raise ValueError("GenerateConfig.out must name a folder, got ''")
    validate_ranges(cfg.stairs)
    cfg.sensor.camera.validate()
    cfg.sensor.noise.validate()
    cfg.sensor.mix.validate()
    cams = ([sensor_preset(n).camera for n in cfg.sensor.mix.presets] if cfg.sensor.mix.presets
            else [cfg.sensor.camera])
    for cam in cams:
        intr = intrinsics(cam)
        if cfg.n_points > intr.width * intr.height:
            raise ValueError(f"GenerateConfig.n_points={cfg.n_points} is more than the "
                             f"{intr.width}x{intr.height} camera {cam.name!r}'s "
                             f"{intr.width * intr.height} pixels")
    _validate_viewpoint(cfg.viewpoint)


class SampleMaker:
    """Makes samples by index; holds one renderer (one GL context) for its process."""

    def __init__(self, cfg: GenerateConfig):
        validate(cfg)
        self.cfg = cfg
        self.intr = intrinsics(cfg.sensor.camera)
        self._renderer = None
        self._scene_key: tuple | None = None

    def _scene(self, scene_index: int, attempt: int = 0, intr: Intrinsics | None = None):
        intr = self.intr if intr is None else intr
        if self._scene_key != (scene_index, attempt, intr):
            key = [self.cfg.seed, 0, scene_index] + ([attempt] if attempt else [])
            rng = np.random.default_rng(key)
            spec = sample_spec(self.cfg.stairs, rng)
            geom = build_geometry(spec)
            sm = scene_model(geom, intr)
            if self._renderer is None:
                self._renderer = make_renderer(self.cfg.backend, sm)
            else:  # a renderer takes scenes of any image size (sensor=mixed)
                self._renderer.set_scene(sm)
            # GL-free coarse probe (every 8th pixel) to reject views that see no tread cheaply
            s = _PROBE_STRIDE
            i = sm.intr
            coarse = Intrinsics(max(1, i.width // s), max(1, i.height // s), i.fx / s, i.fy / s,
                                (i.cx + 0.5) / s - 0.5, (i.cy + 0.5) / s - 0.5)
            self._probe = MultiRayRenderer(replace(sm, intr=coarse))
            self._cur = (spec, sm, stair_truth(spec))
            self._scene_key = (scene_index, attempt, intr)
        return self._cur

    def _view(self, sm, truth, rng, drawn: DrawnSensor):
        """A viewpoint that sees enough treads ahead and its render, or None."""
        need = self.cfg.viewpoint.min_tread_pixels
        noise = drawn.sensor.noise
        span = (noise.min_range_m, noise.max_range_m)  # treads outside it give no points
        for tries in range(1, self.cfg.viewpoint.max_tries + 1):
            vp = mounted(sample_viewpoint(truth, self.cfg.viewpoint, rng),
                         drawn.pitch_offset_rad, drawn.roll_offset_rad)
            probe = self._probe.render(vp.T_world_cam)
            if ahead_tread_pixels(probe, sm, vp, span) * _PROBE_STRIDE**2 < 0.5 * need:
                continue
            out = self._renderer.render(vp.T_world_cam)
            if ahead_tread_pixels(out, sm, vp, span) >= need:
                return vp, out, tries
        return None

    def make(self, index: int) -> Sample:
        cfg = self.cfg
        rng = np.random.default_rng([cfg.seed, 1, index])
        # its own stream: a mixture's draws leave the views and noise of the rest unchanged
        drawn = draw_sensor(cfg.sensor, np.random.default_rng([cfg.seed, 3, index]))
        intr = intrinsics(drawn.sensor.camera)
        # a staircase no view can see enough of (e.g. one narrow tread) is redrawn, seeded
        for attempt in range(cfg.max_scene_tries):
            spec, sm, truth = self._scene(index // cfg.views_per_scene, attempt, intr)
            found = self._view(sm, truth, rng, drawn)
            if found is None:
                continue
            vp, out, tries = found
            try:
                cloud = make_cloud(out, sm, truth, vp, drawn.sensor.noise,
                                   drawn.sensor.camera.baseline_m, cfg.n_points, rng,
                                   keep_depth=cfg.keep_depth)
                break
            except CloudError:  # the noise left fewer valid pixels than n_points
                continue
        else:
            raise GenerationError(
                f"sample {index}: no view out of viewpoint.max_tries={cfg.viewpoint.max_tries} "
                f"on {cfg.max_scene_tries} staircases saw >= viewpoint.min_tread_pixels="
                f"{cfg.viewpoint.min_tread_pixels} tread pixels and kept n_points={cfg.n_points} "
                f"valid pixels after the noise; widen the viewpoint ranges or lower n_points")
        meta = {"index": index, "seed": cfg.seed, "scene_index": index // cfg.views_per_scene,
                "spec": spec.to_dict(), "viewpoint": vp.to_dict(), "view_tries": tries,
                "scene_attempt": attempt,
                "backend": cfg.backend, "sensor": drawn.sensor.camera.name}
        if cfg.sensor.mix.presets:
            meta["sensor_preset"] = drawn.preset
        return Sample(cloud, meta)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def shard_path(out: Path, shard: int) -> Path:
    return out / f"shard-{shard:05d}.npz"


def _shard_ranges(cfg: GenerateConfig) -> list[range]:
    k = math.ceil(cfg.n / cfg.shard_size)
    return [range(s * cfg.shard_size, min(cfg.n, (s + 1) * cfg.shard_size)) for s in range(k)]


_WORKER: SampleMaker | None = None
_IN_POOL = False

#: testing only: "K" or "K:ONCE_FILE" makes the pool worker that takes shard K write part of
#: the shard's temporary file and then kill itself with SIGKILL (as the kernel's OOM killer
#: would); with ONCE_FILE only the first time (the file marks it done)
FAULT_KILL_ENV = "SIMSTAIRS_FAULT_KILL_SHARD"


def _init_worker(cfg_yaml: str, single_thread_gl: bool = False, in_pool: bool = False) -> None:
    global _WORKER, _IN_POOL
    _IN_POOL = in_pool
    if single_thread_gl:
        # one llvmpipe thread per worker process: the workers already fill the cores
        os.environ["LP_NUM_THREADS"] = "1"
    # (not merged into the defaults: a mapping such as stairs.kind_weights stays as given)
    _WORKER = SampleMaker(to_schema(GenerateConfig, OmegaConf.create(cfg_yaml)))


def _fault_hook(shard: int, out: Path) -> None:
    spec = os.environ.get(FAULT_KILL_ENV, "")
    if not spec or not _IN_POOL:
        return
    k, _, once = spec.partition(":")
    if int(k) != shard:
        return
    if once:
        try:
            os.close(os.open(once, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        except FileExistsError:
            return
    temp_path(shard_path(out, shard)).write_bytes(b"PK\x03\x04 half a shard")
    os.kill(os.getpid(), signal.SIGKILL)


def _make_shard(args: tuple[int, int, int, str]) -> int:
    shard, start, stop, out = args
    assert _WORKER is not None
    _fault_hook(shard, Path(out))
    samples = [_WORKER.make(i) for i in range(start, stop)]
    write_shard(shard_path(Path(out), shard), samples)
    return stop - start


def _shard_name(task) -> str:
    shard, start, stop, out = task
    return f"{shard_path(Path(out), shard)} (samples {start}-{stop - 1})"


def _run_pool(cfg: GenerateConfig, cfg_yaml: str, tasks: list, bar) -> None:
    """The shards on a pool of `cfg.workers` spawned processes, at most one shard per worker
    in flight, so that when a worker dies (kill -9, the OOM killer, a crash in a native
    library) the pool breaks with the shards it was running known. Those shards are retried
    once each, alone in a fresh one-worker pool, after the others are done; a shard whose
    worker dies again fails the run with a GenerationError naming it. The shards written
    stay, so a re-run resumes."""
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    ctx = mp.get_context("spawn")  # each worker starts clean and creates its own GL context

    def pool(k: int) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(k, mp_context=ctx, initializer=_init_worker,
                                   initargs=(cfg_yaml, True, True))

    todo = list(tasks)
    suspects: list = []
    while todo:
        k = min(cfg.workers, len(todo))
        ex = pool(k)
        try:
            running: dict = {}
            broken = False
            while (todo and not broken) or running:
                while todo and not broken and len(running) < k:
                    t = todo.pop(0)
                    running[ex.submit(_make_shard, t)] = t
                done, _ = wait(running, return_when=FIRST_COMPLETED)
                for f in done:
                    t = running.pop(f)
                    try:
                        bar.update(f.result())
                    except BrokenProcessPool:
                        broken = True  # every shard in flight fails with it: retry each later
                        suspects.append(t)
        finally:
            ex.shutdown(wait=True, cancel_futures=True)
    failed = []
    for t in sorted(suspects):
        ex = pool(1)
        try:
            bar.update(ex.submit(_make_shard, t).result())
        except BrokenProcessPool:
            failed.append(t)
        finally:
            ex.shutdown(wait=True, cancel_futures=True)
    if failed:
        names = "; ".join(_shard_name(t) for t in failed)
        raise GenerationError(
            f"the worker process making shard {names} died twice (killed, e.g. by the "
            f"out-of-memory killer, or crashed); the other shards are written: re-run the same "
            f"command to resume (with fewer workers if memory is short)")


def _complete(path: Path, expected: int) -> bool:
    """A shard is complete when it has its final name and reads back with all its samples."""
    if not path.is_file():
        return False
    try:
        return len(read_shard(path)) == expected
    except ShardError:
        return False


MANIFEST_FIELDS = ("index", "shard", "seed", "kind", "num_steps", "rise_m", "going_m", "width_m",
                   "nosing_m", "open_risers", "approach", "stand_k", "on_stair", "height_m",
                   "pitch_deg", "roll_deg", "yaw_deg", "distance_m", "num_treads_ahead",
                   "num_visible_treads", "first_visible_center_cam", "step_height_m", "step_depth_m")


def _manifest_row(shard: int, s: Sample) -> dict[str, Any]:
    m, c = s.meta, s.cloud
    sp, vp = m["spec"], m["viewpoint"]
    t = c.truth
    treads = ~t.is_landing
    vis = np.flatnonzero(c.visible_count > 0)
    first = c.visible_center[vis[0]].round(4).tolist() if len(vis) else None
    return {"index": m["index"], "shard": shard, "seed": m["seed"], "kind": sp["kind"],
            "num_steps": sp["num_steps"], "rise_m": round(sp["rise_m"], 5),
            "going_m": round(sp["going_m"], 5), "width_m": round(sp["width_m"], 4),
            "nosing_m": round(sp["nosing_m"], 4), "open_risers": sp["open_risers"],
            "approach": c.approach, "stand_k": c.stand_k, "on_stair": vp["on_stair"],
            "height_m": round(vp["height_m"], 4), "pitch_deg": round(vp["pitch_deg"], 3),
            "roll_deg": round(vp["roll_deg"], 3), "yaw_deg": round(vp["yaw_deg"], 3),
            "distance_m": round(vp["distance_m"], 4), "num_treads_ahead": int(treads.sum()),
            "num_visible_treads": c.num_visible_treads, "first_visible_center_cam": json.dumps(first),
            "step_height_m": round(float(np.nanmean(t.rise_m[treads])), 5) if treads.any() else "",
            "step_depth_m": round(float(np.nanmean(t.going_m[treads])), 5)
            if treads.any() and np.isfinite(t.going_m[treads]).any() else ""}


def _run_ray(cfg: GenerateConfig, cfg_yaml: str, tasks, out: Path, bar) -> None:
    """Shards as Ray tasks on `cfg.workers` actors (one renderer each). Actors return the shard
    bytes and this process writes them (write, then rename), so a cluster needs no shared
    file system and the output equals the local pool's byte for byte."""
    try:
        import ray
    except ImportError:
        raise ValueError("executor=ray needs Ray: pip install 'simstairs[ray]'") from None

    started = not ray.is_initialized()
    if started:
        kw = {"address": cfg.ray_address} if cfg.ray_address else {"num_cpus": cfg.workers}
        ray.init(include_dashboard=False, log_to_driver=False, **kw)
    try:
        @ray.remote(num_cpus=1)
        class ShardActor:
            def __init__(self, yaml: str):
                os.environ["LP_NUM_THREADS"] = "1"
                self.maker = SampleMaker(to_schema(GenerateConfig, OmegaConf.create(yaml)))

            def make(self, start: int, stop: int) -> bytes:
                return shard_bytes([self.maker.make(i) for i in range(start, stop)])

        # A worker imports mujoco (which reads MUJOCO_GL then) as it unpickles this class, and
        # a cluster's workers do not inherit this process's environment: their GL back end is
        # set here, the driver's MUJOCO_GL, egl (headless) when unset.
        gl = {"env_vars": {"MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}}
        actors = [ShardActor.options(runtime_env=gl).remote(cfg_yaml)
                  for _ in range(min(cfg.workers, len(tasks)))]
        pending = {actors[j % len(actors)].make.remote(start, stop): (shard, stop - start)
                   for j, (shard, start, stop, _) in enumerate(tasks)}
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            shard, count = pending.pop(done[0])
            atomic_write_bytes(shard_path(out, shard), ray.get(done[0]))
            bar.update(count)
    finally:
        if started:
            ray.shutdown()


def _flat(d: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(d, dict):
        out: dict[str, Any] = {}
        for k, v in d.items():
            out.update(_flat(v, f"{prefix}{k}."))
        return out if out else {prefix[:-1]: d}
    return {prefix[:-1]: d}


#: config keys that do not change the samples: a resume may change them
RESUME_FREE_KEYS = ("workers", "progress", "out", "executor", "ray_address")


def config_differences(old: dict[str, Any], new: dict[str, Any]) -> list[str]:
    """`key: old -> new` for every (dotted) config key whose value differs, keys that do
    not change the samples (`RESUME_FREE_KEYS`) left out."""
    a = {k: v for k, v in _flat(old).items() if k.split(".")[0] not in RESUME_FREE_KEYS}
    b = {k: v for k, v in _flat(new).items() if k.split(".")[0] not in RESUME_FREE_KEYS}
    missing = object()
    return [f"{k}: {a.get(k, '(absent)')!r} -> {b.get(k, '(absent)')!r}"
            for k in sorted(set(a) | set(b)) if a.get(k, missing) != b.get(k, missing)]


def _remove_temps(out: Path) -> list[Path]:
    """Temporary files of shards, the manifest and dataset.yaml that a killed run left (only
    one command writes a dataset folder, so any pid but ours is gone or reused)."""
    return [p for pat in (".shard-*.npz.tmp*", ".manifest.csv.tmp*", ".dataset.yaml.tmp*")
            for p in remove_stale_temps(out, pat, only_dead=False)]


def run(cfg: GenerateConfig) -> dict[str, Any]:
    """Generate (or resume) the dataset; returns counts and paths.

    Every config check runs before anything is written; a run that fails before any shard
    is complete removes the dataset.yaml (and the folder) it created, so the folder does
    not then refuse another config."""
    from tqdm import tqdm

    validate(cfg)
    cfg_yaml = OmegaConf.to_yaml(OmegaConf.structured(cfg))
    info = {"format": "simstairs-shards", "format_version": 1, "seed": cfg.seed, "n": cfg.n,
            "versions": package_versions(), "config": OmegaConf.to_container(OmegaConf.create(cfg_yaml))}
    out_given = Path(cfg.out)
    prev = out_given / "dataset.yaml"
    if prev.is_file():
        try:
            old = OmegaConf.to_container(OmegaConf.load(prev))
        except Exception as e:
            raise ValueError(f"out={cfg.out!r}: its dataset.yaml is unreadable ({e}); remove it "
                             f"or use a new folder") from e
        diff = config_differences(old.get("config", {}) if isinstance(old, dict) else {},
                                  info["config"])
        if diff:
            shown = "; ".join(diff[:8]) + (f"; and {len(diff) - 8} more" if len(diff) > 8 else "")
            raise ValueError(f"out={cfg.out!r} holds a dataset made with another config "
                             f"(dataset.yaml differs in {shown}); use a new folder to generate "
                             f"with this one, or the same values to resume")
    created_dir = not out_given.exists()
    created_yaml = not prev.is_file()
    out = ensure_out_dir(cfg.out)
    _remove_temps(out)
    ranges = _shard_ranges(cfg)
    try:
        atomic_write_bytes(prev, OmegaConf.to_yaml(OmegaConf.create(info)).encode())
        todo = [(i, r) for i, r in enumerate(ranges) if not _complete(shard_path(out, i), len(r))]
        skipped = len(ranges) - len(todo)
        tasks = [(i, r.start, r.stop, str(out)) for i, r in todo]
        bar = tqdm(total=sum(len(r) for _, r in todo), desc="generate", unit="cloud",
                   disable=not cfg.progress)
        if cfg.executor == "ray" and tasks:
            _run_ray(cfg, cfg_yaml, tasks, out, bar)
        elif cfg.workers == 1 or len(tasks) <= 1:
            _init_worker(cfg_yaml)
            try:
                for t in tasks:
                    bar.update(_make_shard(t))
            finally:
                _WORKER.close()  # type: ignore[union-attr]
        else:
            _run_pool(cfg, cfg_yaml, tasks, bar)
        bar.close()
    except BaseException:
        _remove_temps(out)
        if created_yaml and not any(shard_path(out, i).is_file() for i in range(len(ranges))):
            prev.unlink(missing_ok=True)
            if created_dir:
                try:
                    out.rmdir()  # only when empty
                except OSError:
                    pass
        raise
    rows = [_manifest_row(i, s) for i in range(len(ranges)) for s in read_shard(shard_path(out, i))]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=MANIFEST_FIELDS, lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    atomic_write_bytes(out / "manifest.csv", buf.getvalue().encode())
    _remove_temps(out)
    return {"out": str(out), "samples": len(rows), "shards": len(ranges),
            "shards_skipped": skipped}
