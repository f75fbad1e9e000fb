# SPDX-License-Identifier: MIT
"""``tvid bench``: per-sample cost of the C pipeline against padasip and a numpy RLS loop.

One run, one machine, the same data for everyone: one simulated TV12F run (run-in 10 s,
seed 1: 9192 samples at 100 Hz) is fed to

- the C benchmark ``tvid_bench`` (``bench/tvid_bench.c``): the full ``tvid_pipeline_step``
  (RLS + inverse ZOH + two MA detectors, default config) in double and, when the float build
  exists, in float; ``tvid_rls_step``, ``tvid_d2c`` and the two detector steps alone;
- padasip's ``FilterRLS`` (one ``adapt`` call per sample) and a plain numpy RLS loop (textbook
  equations, numpy 4x4 operations per sample), on the regressors the C estimator uses,
  ``phi(k) = (-u(k-1), -u(k-2), e(k-nk), e(k-nk-1))``, target ``u(k)``, over the samples the
  C estimator updates at (k >= 300).

All of it runs in rounds (default 5), back to back. It prints medians over the rounds of each
round's median (and minima), the ratio of each method to the C full step (the median of the
rounds' ratios for padasip), the full step by round, a cross-check that padasip and numpy end at
the C pipeline's theta, and the machine and date. Shared machines are noisy: compare the
figures of one run, not figures from different runs.

The C binary is taken from the CMake build directory (``--build-dir``, default
``$TVID_BUILD_DIR`` or ``<source>/build``: ``bench/tvid_bench`` and ``bench/tvid_bench_f32``)
when it is there, up to date with the sources and built with optimisation; otherwise it is
compiled here with ``cc -O2`` from the source tree into a cache directory (keyed by a hash of
the sources and flags, so it is rebuilt only when they change).
"""
from __future__ import annotations

import datetime as _dt
import gc
import hashlib
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from tvid import bench_report
from tvid.lib.pipeline import PAPER_RLS
from tvid.sim import plant as _sim

# The paper's settings, from libtvid's defaults.
LAMBDA = PAPER_RLS["lam"]
THETA0 = PAPER_RLS["theta0"]
P0 = PAPER_RLS["p0"]
NK = PAPER_RLS["nk"]
START_SAMPLE = PAPER_RLS["start_sample"]

TARGET_NS = 60.0        # issue: full C step in double, per sample
TARGET_RATIO = 130.0    # issue: padasip RLS alone / C full step

BENCH_SOURCE = Path("bench") / "tvid_bench.c"
MARKER = Path("libtvid") / "include" / "tvid" / "tvid.h"
UNOPTIMISED_BUILD_TYPES = ("", "debug", "none")


class BenchError(RuntimeError):
    """A benchmark that cannot run: no binary, no compiler, a failing subprocess."""


# --- locating or building the C benchmark --------------------------------------------------

def _is_source_dir(p: Path) -> bool:
    return (p / MARKER).is_file() and (p / BENCH_SOURCE).is_file()


def _cache_source_dir(build_dir: Path) -> Optional[Path]:
    cache = build_dir / "CMakeCache.txt"
    try:
        for line in cache.read_text(errors="replace").splitlines():
            if line.startswith(("tvid_SOURCE_DIR:", "CMAKE_HOME_DIRECTORY:")):
                return Path(line.split("=", 1)[1].strip())
    except OSError:
        pass
    return None


def _installed_from() -> Optional[Path]:
    """The directory pip installed this package from (PEP 610 direct_url.json), if local."""
    try:
        from importlib.metadata import PackageNotFoundError, distribution
        text = distribution("tvid").read_text("direct_url.json")
    except (ImportError, PackageNotFoundError, OSError):
        return None
    try:
        url = json.loads(text or "{}").get("url", "")
    except ValueError:
        return None
    return Path(url[len("file://"):]) if url.startswith("file://") else None


def find_source_dir(explicit: Optional[str], build_dir: Optional[str]) -> Optional[Path]:
    """The libtvid source tree: --source-dir, $TVID_SOURCE_DIR, the build dir's CMakeCache,
    the parents of the working directory and of this file, then the tree pip installed
    this package from."""
    candidates: List[Path] = []
    if explicit:
        candidates.append(Path(explicit))
    if os.environ.get("TVID_SOURCE_DIR"):
        candidates.append(Path(os.environ["TVID_SOURCE_DIR"]))
    for b in filter(None, (build_dir, os.environ.get("TVID_BUILD_DIR"))):
        s = _cache_source_dir(Path(b))
        if s is not None:
            candidates.append(s)
    for start in (Path.cwd(), Path(__file__).resolve().parent):
        candidates.extend([start, *start.parents])
    installed_from = _installed_from()
    if installed_from is not None:
        candidates.extend([installed_from, installed_from.parent])
    for c in candidates:
        if _is_source_dir(c):
            return c.resolve()
    if explicit:
        raise BenchError(f"{explicit} is not a libtvid source tree "
                         f"(no {MARKER} and {BENCH_SOURCE})")
    return None


def _sources(source_dir: Path) -> List[Path]:
    lib = source_dir / "libtvid"
    return sorted([source_dir / BENCH_SOURCE, *(lib / "src").glob("*.c"), *(lib / "src").glob("*.h"),
                   *(lib / "include" / "tvid").glob("*.h")])


def _newest_source(source_dir: Path) -> float:
    return max(p.stat().st_mtime for p in _sources(source_dir))


def _find_built(build_dir: Path, name: str) -> Optional[Path]:
    for rel in (Path("bench") / name, Path(name)):
        if (build_dir / rel).is_file():
            return build_dir / rel
    # multi-config generators: bench/<Config>/tvid_bench
    hits = sorted((build_dir / "bench").glob(f"*/{name}")) if (build_dir / "bench").is_dir() else []
    return hits[0] if hits else None


def _compile(source_dir: Path, cache_root: Path, use_float: bool, verbose: bool) -> Path:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if cc is None:
        raise BenchError("no C compiler (set CC) to build the benchmark")
    flags = ["-std=c99", "-O2", "-DNDEBUG", "-Wall", "-Wextra",
             f"-DTVID_REAL_FLOAT={1 if use_float else 0}",
             '-DTVID_BENCH_BUILD_TYPE="cc -O2"']
    srcs = [source_dir / BENCH_SOURCE, *sorted((source_dir / "libtvid" / "src").glob("*.c"))]
    h = hashlib.sha256()
    for part in (cc, *flags):
        h.update(part.encode() + b"\0")
    for p in _sources(source_dir):
        h.update(str(p.relative_to(source_dir)).encode() + b"\0" + p.read_bytes())
    out_dir = cache_root / h.hexdigest()[:16]
    exe = out_dir / ("tvid_bench_f32" if use_float else "tvid_bench")
    if exe.is_file():
        return exe
    out_dir.mkdir(parents=True, exist_ok=True)
    tmp = exe.with_name(exe.name + f".tmp{os.getpid()}")
    cmd = [cc, *flags, "-I", str(source_dir / "libtvid" / "include"), *map(str, srcs), "-lm",
           "-o", str(tmp)]
    if verbose:
        print("building:", " ".join(cmd), file=sys.stderr)
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        raise BenchError(f"building the C benchmark failed:\n{' '.join(cmd)}\n{res.stderr}")
    os.replace(tmp, exe)
    return exe


def _default_cache_root() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "tvid" / "bench"


@dataclass
class Binaries:
    double: Path
    single: Optional[Path]
    origin: str                      # how they were found
    notes: List[str] = field(default_factory=list)


def _build_type_of(exe: Path) -> Optional[str]:
    """The build type a tvid_bench binary reports (runs it on a few samples)."""
    data = "\n".join("0 0" for _ in range(40)) + "\n"
    try:
        res = subprocess.run([str(exe), "--reps", "1", "--warmup", "0"], input=data,
                             capture_output=True, text=True, timeout=30)
        for line in res.stdout.splitlines():
            obj = json.loads(line)
            if obj.get("type") == "meta":
                return str(obj.get("build_type", ""))
    except (OSError, ValueError, subprocess.SubprocessError):
        pass
    return None


def locate_binaries(args) -> Binaries:
    notes: List[str] = []
    if args.bench_bin:
        exe = Path(args.bench_bin)
        if not exe.is_file():
            raise BenchError(f"--bench-bin {exe}: no such file")
        f32 = exe.with_name(exe.name + "_f32")
        return Binaries(exe, f32 if f32.is_file() else None, f"--bench-bin {exe}")

    source_dir = find_source_dir(args.source_dir, args.build_dir)
    build_dir = Path(args.build_dir or os.environ.get("TVID_BUILD_DIR") or
                     ((source_dir / "build") if source_dir else "build"))
    if not args.self_build:
        exe = _find_built(build_dir, "tvid_bench")
        if exe is None:
            notes.append(f"no tvid_bench under {build_dir}")
        else:
            stale = source_dir is not None and exe.stat().st_mtime < _newest_source(source_dir)
            bt = _build_type_of(exe)
            if stale:
                notes.append(f"{exe} is older than the sources (run cmake --build {build_dir})")
            elif bt is None:
                notes.append(f"{exe} does not run")
            elif bt.lower() in UNOPTIMISED_BUILD_TYPES:
                notes.append(f"{exe} was built without optimisation (CMAKE_BUILD_TYPE "
                             f"'{bt}'); configure with -DCMAKE_BUILD_TYPE=RelWithDebInfo or Release")
            else:
                f32 = _find_built(build_dir, "tvid_bench_f32")
                if f32 is not None and source_dir is not None and \
                        f32.stat().st_mtime < _newest_source(source_dir):
                    f32 = None
                return Binaries(exe, f32, f"CMake build {build_dir} ({bt})", notes)
    if args.no_build:
        raise BenchError("no usable C benchmark and --no-build given: " + "; ".join(notes))
    if source_dir is None:
        raise BenchError("cannot find the libtvid source tree to build the benchmark "
                         "(give --source-dir, or --build-dir of a configured CMake build)")
    cache_root = Path(args.cache_dir) if args.cache_dir else _default_cache_root()
    exe = _compile(source_dir, cache_root, False, args.verbose)
    f32 = None if args.no_float else _compile(source_dir, cache_root, True, args.verbose)
    return Binaries(exe, f32, f"built here with cc -O2 from {source_dir} (cache {exe.parent})", notes)


# --- running the C benchmark --------------------------------------------------------------

def run_c(exe: Path, eu_path: Path, reps: int, warmup: int, theta_out: Optional[Path]) -> Dict:
    cmd = [str(exe), "--binary", "--reps", str(reps), "--warmup", str(warmup)]
    if theta_out is not None:
        cmd += ["--theta-out", str(theta_out)]
    cmd.append(str(eu_path))
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        raise BenchError(f"{' '.join(cmd)} failed ({res.returncode}):\n{res.stderr}")
    out: Dict = {"results": {}}
    for line in res.stdout.splitlines():
        obj = json.loads(line)
        kind = obj.pop("type")
        if kind == "result":
            out["results"][obj["name"]] = obj
        else:
            out[kind] = obj
    return out


# --- the Python implementations -----------------------------------------------------------

def regressors(e: np.ndarray, u: np.ndarray, nk: int = NK, start: int = START_SAMPLE):
    """phi(k) and u(k) at every sample the C estimator updates at: k >= max(start, nk + 1)."""
    k = np.arange(max(start, nk + 1), len(u))
    phi = np.column_stack([-u[k - 1], -u[k - 2], e[k - nk], e[k - nk - 1]])
    return k, np.ascontiguousarray(phi), np.ascontiguousarray(u[k])


def numpy_rls(phi: np.ndarray, y: np.ndarray, lam: float = LAMBDA, theta0=THETA0,
              p0: float = P0) -> np.ndarray:
    """Textbook RLS with exponential forgetting, numpy 4x4 operations per sample:
    K = P phi/(lam + phi' P phi), theta += K (y - phi' theta), P = (P - K phi' P)/lam.
    Returns theta after every sample."""
    n = phi.shape[1]
    theta = np.array(theta0, dtype=float)
    P = p0 * np.eye(n)
    out = np.empty_like(phi)
    for i in range(len(y)):
        x = phi[i]
        Px = P @ x
        K = Px / (lam + x @ Px)
        theta = theta + K * (y[i] - x @ theta)
        P = (P - np.outer(K, x @ P)) / lam
        out[i] = theta
    return out


def padasip_rls(phi: np.ndarray, y: np.ndarray, lam: float = LAMBDA, theta0=THETA0,
                p0: float = P0) -> np.ndarray:
    """padasip's FilterRLS, one adapt() call per sample; its R(0) = I/eps, so eps = 1/p0."""
    import padasip as pa  # optional dependency (host_tools[test])
    f = pa.filters.FilterRLS(n=phi.shape[1], mu=lam, eps=1.0 / p0, w=np.array(theta0, dtype=float))
    out = np.empty_like(phi)
    for i in range(len(y)):
        f.adapt(y[i], phi[i])
        out[i] = f.w
    return out


def _time_python(fn, phi, y, reps: int) -> Tuple[List[float], np.ndarray]:
    """ns per sample of each repetition (gc off, as timeit does) and the last result."""
    per_sample: List[float] = []
    result = None
    gc_was = gc.isenabled()
    try:
        for _ in range(reps):
            gc.collect()
            gc.disable()
            t0 = time.perf_counter_ns()
            result = fn(phi, y)
            t1 = time.perf_counter_ns()
            if gc_was:
                gc.enable()
            per_sample.append((t1 - t0) / len(y))
    finally:
        if gc_was:
            gc.enable()
    return per_sample, result


# --- machine description ------------------------------------------------------------------

def machine() -> Dict[str, object]:
    info: Dict[str, object] = {"cpu": platform.processor() or platform.machine(),
                               "logical_cpus": os.cpu_count()}
    try:
        text = Path("/proc/cpuinfo").read_text(errors="replace")
        fields: Dict[str, str] = {}
        for line in text.splitlines():
            if ":" in line:
                k, v = (s.strip() for s in line.split(":", 1))
                fields.setdefault(k, v)
        info["cpu"] = fields.get("model name", info["cpu"])
        if "cpu MHz" in fields:
            info["cpu_mhz"] = float(fields["cpu MHz"])
        if "cpu cores" in fields:
            info["cores"] = int(fields["cpu cores"])
        info["virtualised"] = "hypervisor" in fields.get("flags", "").split()
    except (OSError, ValueError):
        pass
    try:
        info["loadavg"] = [round(x, 2) for x in os.getloadavg()]
    except OSError:
        pass
    info["os"] = f"{platform.system()} {platform.release()}"
    info["python"] = platform.python_version()
    info["numpy"] = np.__version__
    try:
        import padasip
        info["padasip"] = getattr(padasip, "__version__", None) or _dist_version("padasip") or "?"
    except ImportError:
        info["padasip"] = None
    return info


def _load1() -> float:
    try:
        return os.getloadavg()[0]
    except OSError:
        return float("nan")


def _dist_version(name: str) -> Optional[str]:
    try:
        from importlib.metadata import version
        return version(name)
    except Exception:  # noqa: BLE001 - metadata is optional decoration
        return None


def _git_state(source_dir: Optional[Path]) -> Optional[str]:
    if source_dir is None or shutil.which("git") is None:
        return None
    try:
        rev = subprocess.run(["git", "-C", str(source_dir), "rev-parse", "--short", "HEAD"],
                             capture_output=True, text=True, timeout=10)
        if rev.returncode != 0:
            return None
        dirty = subprocess.run(["git", "-C", str(source_dir), "status", "--porcelain", "--",
                                "libtvid"], capture_output=True, text=True, timeout=10)
        return rev.stdout.strip() + (" with uncommitted changes" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


# --- the command --------------------------------------------------------------------------

def _merge_rounds(per_round: List[Dict]) -> Dict:
    """One C result from several rounds: each benchmark's median over the rounds' medians,
    its minimum over all; the metadata and theta of the first round."""
    out = dict(per_round[0])
    out["results"] = {}
    for name, first in per_round[0]["results"].items():
        merged = dict(first)
        medians = [r["results"][name]["median_ns"] for r in per_round]
        merged["median_ns"] = _median(medians)
        merged["median_ns_by_round"] = medians
        merged["min_ns"] = min(r["results"][name]["min_ns"] for r in per_round)
        out["results"][name] = merged
    return out


def _median(xs: Sequence[float]) -> float:
    return float(np.median(np.asarray(xs, dtype=float)))


def run(args) -> int:
    """``tvid bench`` with its parsed options (tvid.cli.bench); the exit status."""
    reps = args.reps if args.reps is not None else (5 if args.quick else 21)
    py_reps = args.py_reps if args.py_reps is not None else (1 if args.quick else 3)
    rounds = args.rounds if args.rounds is not None else (1 if args.quick else 5)
    if reps < 1 or py_reps < 1 or rounds < 1:
        raise BenchError("--rounds, --reps and --py-reps must be >= 1")
    if args.update_doc:  # before a run of minutes, not after it
        page = Path(args.update_doc)
        if not page.is_file() or bench_report.BEGIN not in page.read_text(encoding="utf-8"):
            raise BenchError(f"{page}: no report block to update (a line {bench_report.BEGIN!r})")
    t_wall = time.perf_counter()
    started = _dt.datetime.now().astimezone()
    mach = machine()

    def status(msg: str) -> None:
        print(f"[{time.perf_counter() - t_wall:5.1f} s] {msg}", file=sys.stderr, flush=True)

    scenario = _sim.Scenario("TV12F", run_in=args.run_in, seed=args.seed)
    status(f"simulating TV12F, run-in {args.run_in:g} s, seed {args.seed}")
    run = _sim.simulate(scenario, _sim.PilotParams.default("TV12F"))
    e = np.ascontiguousarray(run.e, dtype=np.float64)
    u = np.ascontiguousarray(run.u, dtype=np.float64)
    # The simulator evolves; the fingerprint tells whether two reports timed the same data.
    data_id = hashlib.sha256(np.column_stack([e, u]).astype("<f8").tobytes()).hexdigest()[:12]

    bins = locate_binaries(args)
    for n in bins.notes:
        status("note: " + n)
    status(f"C benchmark: {bins.origin}")
    source_dir = None
    try:
        source_dir = find_source_dir(args.source_dir, args.build_dir)
    except BenchError:
        pass

    impls = [] if args.no_python else [("numpy", numpy_rls)]
    if impls and mach.get("padasip"):
        impls.insert(0, ("padasip", padasip_rls))
    elif impls:
        status("note: padasip is not installed (pip install padasip): skipping it")
    c64_rounds: List[Dict] = []
    c32_rounds: List[Dict] = []
    py_times: Dict[str, List[List[float]]] = {name: [] for name, _ in impls}
    py_theta: Dict[str, np.ndarray] = {}
    k = phi = y = theta_c = None
    with tempfile.TemporaryDirectory(prefix="tvid-bench-") as tmp:
        eu_path = Path(tmp) / "eu.f64"
        np.column_stack([e, u]).astype("=f8").tofile(eu_path)
        theta_path = Path(tmp) / "theta.f64"
        for rnd in range(rounds):
            tag = f"round {rnd + 1}/{rounds}: " if rounds > 1 else ""
            status(f"{tag}running {bins.double.name} (double), {reps} repetitions")
            c64_rounds.append(run_c(bins.double, eu_path, reps, 2, theta_path if rnd == 0 else None))
            if rnd == 0:
                theta_c = np.fromfile(theta_path, dtype="=f8").reshape(-1, 4)
                meta0 = c64_rounds[0]["meta"]
                k, phi, y = regressors(e, u, int(meta0["nk"]), int(meta0["first_estimating"]))
                if impls and len(y) == 0:
                    status("note: the run is too short for any RLS update: skipping padasip and numpy")
                    impls, py_times = [], {}
            if bins.single is not None and not args.no_float:
                status(f"{tag}running {bins.single.name} (float), {reps} repetitions")
                c32_rounds.append(run_c(bins.single, eu_path, reps, 2, None))
            for name, fn in impls:
                status(f"{tag}timing {name} RLS, {py_reps} repetition(s) of {len(y)} samples")
                times, py_theta[name] = _time_python(fn, phi, y, py_reps)
                py_times[name].append(times)
    c64 = _merge_rounds(c64_rounds)
    c32 = _merge_rounds(c32_rounds) if c32_rounds else None
    full_by_round = [c["results"]["pipeline_est"]["median_ns"] for c in c64_rounds]
    py: Dict[str, Dict] = {}
    for name, per_round in py_times.items():
        diff = np.abs(py_theta[name] - theta_c[k])
        medians = [_median(t) for t in per_round]
        py[name] = {"median_ns": _median(medians), "min_ns": float(min(min(t) for t in per_round)),
                    "max_ns": float(max(max(t) for t in per_round)), "reps": py_reps * rounds,
                    "calls": int(len(y)), "median_ns_by_round": medians,
                    "ratio_by_round": [m / f for m, f in zip(medians, full_by_round)],
                    "max_abs_theta_diff": float(np.max(diff)),
                    "final_abs_theta_diff": float(np.max(diff[-1])),
                    "theta_final": py_theta[name][-1].tolist()}

    doc = {"date": started.isoformat(timespec="seconds"), "machine": mach, "load_at_end": round(_load1(), 2),
           "binary": bins.origin, "libtvid": _git_state(source_dir),
           "scenario": {"condition": "TV12F", "run_in": args.run_in, "seed": args.seed, "sha256_12": data_id},
           "rounds": rounds, "reps": reps, "py_reps": py_reps, "c_double": c64, "c_float": c32, "python": py,
           "targets": {"full_step_ns": TARGET_NS, "padasip_ratio": TARGET_RATIO}}
    ok_ns, ok_ratio = bench_report.verdicts(doc)
    doc["targets"].update(full_step_met=ok_ns, padasip_ratio_met=ok_ratio)
    print(bench_report.render(doc))
    status("done")
    if args.json:
        Path(args.json).write_text(json.dumps(doc, indent=2) + "\n")
    if args.update_doc:
        bench_report.update_doc(Path(args.update_doc), doc)
        status(f"{args.update_doc}: results written, with the run's figures in "
               f"{bench_report.record_path(Path(args.update_doc))}")
    return 1 if (args.strict and not (ok_ns and ok_ratio is not False)) else 0

