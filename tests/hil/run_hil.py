#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Run the SocketCAN (vcan0) HIL tests for real: natively where vcan exists, else in a VM.

    .venv/bin/python tests/hil/run_hil.py --build-dir build          # what `make test-hil` runs

Where the host kernel has AF_CAN and a vcan0 can be seen or created, pytest runs here on
``tests/hil -m vcan``. Where it has not (a container on a kernel built without CONFIG_CAN), the
same pytest command runs inside a throwaway QEMU virtual machine booted by virtme-ng on Debian's
stock ``linux-image-amd64`` kernel (which ships can, can-raw and vcan as modules). The guest
sees the host's root filesystem read-only at the same paths (the repository, the venv and its
interpreter), so the very same interpreter, compiled cffi modules and ``tvid-fw`` run there;
results come back through one read-write directory (``--rwdir``).

The run fails (exit 1) unless at least one vcan test ran and every test passed: a VM that did
not boot or timed out, a pytest failure or error, zero tests, any skipped/xfailed test, or any
test deselected by ``-m vcan`` (every test in tests/hil must carry the ``vcan`` marker) is a
failure. Exit 2 is a usage or set-up error (tools missing and not installable).

Everything this needs and finds missing is installed when running as root: the Debian packages
qemu-system-x86 busybox-static kmod can-utils (apt-get, --no-install-recommends), virtme-ng
(pip, into the running venv), and the kernel: the current ``linux-image-amd64`` dependency is
fetched with ``apt-get download`` and unpacked with ``dpkg-deb -x`` into a cache directory
(``$TVID_CACHE_DIR``, default ``~/.cache/tvid``/kernel) -- never installed, so no bootloader or
initramfs hooks run on the host.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
VIRTME_NG_VERSION = "1.42"
APT_TOOLS = {  # Debian package -> a file it provides (checked before installing)
    "qemu-system-x86": "qemu-system-x86_64",
    "busybox-static": "busybox",
    "kmod": "depmod",
    "can-utils": "candump",
}
KERNEL_META = "linux-image-amd64"
CAN_MODULES = ("can", "can_raw", "vcan")
CHANNEL = os.environ.get("TVID_VCAN_CHANNEL", "vcan0")
ARPHRD_CAN = 280
IFF_UP = 0x1


def log(msg: str) -> None:
    print(f"[hil] {msg}", flush=True)


class SetupError(RuntimeError):
    """Something the runner needs is missing and cannot be installed (exit 2)."""


# --------------------------------------------------------------------------------------------
# SocketCAN probing (used on the host and inside the guest)
# --------------------------------------------------------------------------------------------
def af_can_available() -> Tuple[bool, str]:
    if not hasattr(socket, "AF_CAN"):
        return False, "this Python has no socket.AF_CAN"
    try:
        s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    except OSError as exc:
        return False, f"socket(AF_CAN, SOCK_RAW, CAN_RAW): {exc} (errno {exc.errno})"
    s.close()
    return True, "AF_CAN raw sockets work"


def iface_state(name: str) -> Tuple[bool, bool, bool]:
    """(exists, is a CAN interface, is up) from sysfs."""
    base = Path("/sys/class/net") / name
    if not base.exists():
        return False, False, False
    try:
        typ = int((base / "type").read_text().strip())
        flags = int((base / "flags").read_text().strip(), 16)
    except (OSError, ValueError):
        return True, False, False
    return True, typ == ARPHRD_CAN, bool(flags & IFF_UP)


def run_quiet(cmd: Sequence[str], timeout: float = 60) -> Tuple[int, str]:
    try:
        p = subprocess.run(list(cmd), stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, text=True, timeout=timeout, check=False)
    except FileNotFoundError as exc:
        return 127, str(exc)
    except subprocess.TimeoutExpired:
        return 124, f"timed out after {timeout} s"
    return p.returncode, p.stdout.strip()


def ensure_vcan(name: str, verbose: bool = True) -> Tuple[bool, str]:
    """Make `name` exist and be up (creating it needs root). Returns (ok, why)."""
    exists, is_can, up = iface_state(name)
    notes = []
    if not exists:
        if os.geteuid() != 0:
            return False, f"{name} does not exist and creating it needs root"
        for mod in CAN_MODULES:
            rc, out = run_quiet(["modprobe", mod])
            if rc != 0:
                notes.append(f"modprobe {mod}: rc {rc} {out}")
        rc, out = run_quiet(["ip", "link", "add", "dev", name, "type", "vcan"])
        if rc != 0:
            return False, f"ip link add dev {name} type vcan: rc {rc} {out} {'; '.join(notes)}"
        exists, is_can, up = iface_state(name)
    if not is_can:
        return False, f"{name} exists but is not a CAN interface"
    if not up:
        if os.geteuid() != 0:
            return False, f"{name} is down and bringing it up needs root"
        rc, out = run_quiet(["ip", "link", "set", "up", name])
        if rc != 0:
            return False, f"ip link set up {name}: rc {rc} {out}"
        exists, is_can, up = iface_state(name)
        if not up:
            return False, f"{name} still down after ip link set up"
    return True, f"{name} is up" + (f" ({'; '.join(notes)})" if notes and verbose else "")


# --------------------------------------------------------------------------------------------
# pytest invocation and result checking (identical natively and in the guest)
# --------------------------------------------------------------------------------------------
def pytest_cmd(python: str, results: Path, extra: Sequence[str]) -> List[str]:
    return [python, "-m", "pytest", str(HERE), "-m", "vcan", "-p", "no:cacheprovider",
            f"--junitxml={results / 'junit.xml'}", "-o", "junit_family=xunit1",
            "-q", "-rfEsxX", *extra]


def mpl_config_dir(results: Path) -> Path:
    """matplotlib's cache for the guest: its home is read-only there, so without a writable,
    pre-built cache every `python -m cantools` (which imports pyplot) rebuilds the font cache,
    minutes under TCG (CI stop 23: the cantools decode test timed out at 300 s)."""
    return results / "mplconfig"


def prepare_mpl_cache(results: Path) -> None:
    d = mpl_config_dir(results)
    d.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, MPLCONFIGDIR=str(d))
    try:
        p = subprocess.run([sys.executable, "-c", "import matplotlib.font_manager"], env=env,
                           stdin=subprocess.DEVNULL, capture_output=True, text=True,
                           timeout=300, check=False)
        why = "" if p.returncode == 0 else f"rc {p.returncode}: {p.stderr.strip()[-300:]}"
    except subprocess.TimeoutExpired:
        why = "timed out after 300 s"
    if why:  # not fatal: the guest then builds it itself, slowly
        log(f"matplotlib font cache not pre-built ({why})")


def pytest_env(build_dir: Path, results: Path, where: str) -> Dict[str, str]:
    env = dict(os.environ)
    if where == "vm":
        env["MPLCONFIGDIR"] = str(mpl_config_dir(results))
    env.update({
        "TVID_BUILD_DIR": str(build_dir),
        "TVID_HIL_WHERE": where,
        "TVID_HIL_REPORT": str(results / "collection.json"),
        "TVID_VCAN_CHANNEL": CHANNEL,
        "PYTHONDONTWRITEBYTECODE": "1",
        "PYTHONUNBUFFERED": "1",
    })
    return env


def check_results(results: Path, rc: Optional[int],
                  allow_deselect: bool = False) -> Tuple[bool, str, Dict[str, int]]:
    """Parse junit.xml + collection.json; decide pass/fail. Returns (ok, reason, counts).

    Tests deselected because they lack the vcan marker always fail the run; other
    deselections (a -k given to the runner by hand) only when allow_deselect is False.
    """
    counts = {"tests": 0, "passed": 0, "failed": 0, "errors": 0, "skipped": 0, "deselected": 0}
    junit = results / "junit.xml"
    if not junit.is_file():
        return False, f"no {junit.name} came back (pytest rc {rc})", counts
    try:
        root = ET.parse(junit).getroot()
    except ET.ParseError as exc:
        return False, f"unreadable {junit.name}: {exc}", counts
    suites = [root] if root.tag == "testsuite" else list(root.iter("testsuite"))
    problems: List[str] = []
    for suite in suites:
        for case in suite.iter("testcase"):
            counts["tests"] += 1
            name = f"{case.get('classname', '')}::{case.get('name', '')}"
            kinds = [c.tag for c in case if c.tag in ("failure", "error", "skipped")]
            if "failure" in kinds:
                counts["failed"] += 1
                problems.append(f"FAILED {name}")
            elif "error" in kinds:
                counts["errors"] += 1
                problems.append(f"ERROR {name}")
            elif "skipped" in kinds:
                counts["skipped"] += 1
                msg = next(c for c in case if c.tag == "skipped").get("message", "")
                problems.append(f"SKIPPED {name}: {msg}")
            else:
                counts["passed"] += 1
        # Errors outside any test case (e.g. collection errors) are counted on the suite.
        suite_err = int(suite.get("errors", "0") or 0)
        if suite_err > counts["errors"]:
            problems.append(f"{suite_err - counts['errors']} error(s) outside test cases")
            counts["errors"] = suite_err
    coll = results / "collection.json"
    if coll.is_file():
        try:
            info = json.loads(coll.read_text())
            counts["deselected"] = int(info.get("deselected", 0))
            unmarked = info.get("deselected_unmarked", [])
            if unmarked:
                problems.append(f"{len(unmarked)} test(s) deselected by -m vcan (mark them vcan, "
                                "or move them out of tests/hil): " + ", ".join(unmarked[:20]))
            elif counts["deselected"] and not allow_deselect:
                problems.append(f"{counts['deselected']} test(s) deselected: "
                                + ", ".join(info.get("deselected_ids", [])[:20]))
            for nid in info.get("unmarked", []):
                problems.append(f"not marked vcan: {nid}")
        except (OSError, ValueError) as exc:
            problems.append(f"unreadable collection.json: {exc}")
    else:
        problems.append("collection.json missing: tests/hil/conftest.py did not run")
    if rc is None:
        problems.append("pytest exit code missing")
    elif rc != 0:
        problems.append(f"pytest exited {rc}")
    if counts["passed"] == 0:
        problems.append("no vcan test passed")
    ok = not problems
    return ok, "; ".join(problems) if problems else "all vcan tests passed", counts


def print_properties(results: Path) -> None:
    """Figures the tests recorded with record_property (latency, throughput...)."""
    try:
        root = ET.parse(results / "junit.xml").getroot()
    except (OSError, ET.ParseError):
        return
    for case in root.iter("testcase"):
        props = [(p.get("name"), p.get("value")) for p in case.iter("property")]
        if props:
            log(f"{case.get('name')}: " + ", ".join(f"{k}={v}" for k, v in props))


def summary_line(counts: Dict[str, int]) -> str:
    # 'N passed, N failed' alone on a line (the CI's plain closing line).
    return (f"HIL: {counts['passed']} passed, {counts['failed'] + counts['errors']} failed, "
            f"{counts['skipped']} skipped")


# --------------------------------------------------------------------------------------------
# Native run
# --------------------------------------------------------------------------------------------
def run_native(build_dir: Path, results: Path, extra: Sequence[str], timeout: float) -> int:
    log(f"running natively on {CHANNEL} (host kernel {os.uname().release})")
    t0 = time.monotonic()
    try:
        p = subprocess.run(pytest_cmd(sys.executable, results, extra), cwd=REPO,
                           stdin=subprocess.DEVNULL, env=pytest_env(build_dir, results, "native"),
                           timeout=timeout, check=False)
        rc: Optional[int] = p.returncode
    except subprocess.TimeoutExpired:
        log(f"pytest timed out after {timeout:.0f} s")
        rc = None
    test_s = time.monotonic() - t0
    ok, why, counts = check_results(results, rc, allow_deselect=bool(extra))
    print_properties(results)
    log(f"where: native ({os.uname().release}); tests {test_s:.1f} s; results in {results}")
    return finish(ok, why, counts)


def finish(ok: bool, why: str, counts: Dict[str, int]) -> int:
    """Verdict, then the summary as the very last line ('N passed, N failed, N skipped')."""
    log(f"FAIL: {why}" if not ok else "PASS: every vcan test ran and passed")
    print(summary_line(counts), flush=True)
    return 0 if ok else 1


# --------------------------------------------------------------------------------------------
# Tool installation (host side of the VM path)
# --------------------------------------------------------------------------------------------
def is_root() -> bool:
    return os.geteuid() == 0


def apt_env() -> Dict[str, str]:
    env = dict(os.environ)
    env["DEBIAN_FRONTEND"] = "noninteractive"
    return env


APT_OPTS = ["-o", "DPkg::Lock::Timeout=900", "-o", "Acquire::Retries=3"]


def apt_update() -> None:
    log("apt-get update")
    subprocess.run(["apt-get", *APT_OPTS, "update", "-qq"], stdin=subprocess.DEVNULL,
                   env=apt_env(), check=False, timeout=900)


def ensure_apt_tools() -> None:
    missing = [pkg for pkg, tool in APT_TOOLS.items() if not shutil.which(tool)
               and not Path("/usr/sbin", tool).exists() and not Path("/sbin", tool).exists()]
    if not (shutil.which("file") or shutil.which("strings")):
        missing.append("file")  # virtme-ng reads the kernel version with file(1) or strings(1)
    if not missing:
        return
    if not is_root():
        raise SetupError(f"missing Debian packages: {' '.join(missing)} "
                         f"(run: sudo apt-get install {' '.join(missing)})")
    cmd = ["apt-get", *APT_OPTS, "install", "-y", "-qq", "--no-install-recommends", *missing]
    log("installing " + " ".join(missing))
    for attempt in (1, 2):
        p = subprocess.run(cmd, stdin=subprocess.DEVNULL, env=apt_env(), check=False,
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                           timeout=1800)
        if p.returncode == 0:
            return
        if attempt == 1:
            apt_update()  # stale or absent package lists: refresh once and retry
    sys.stdout.write(p.stdout[-4000:])
    raise SetupError(f"apt-get install {' '.join(missing)} failed (rc {p.returncode})")


def venv_bin() -> Path:
    return Path(sys.executable).parent


def ensure_virtme_ng() -> Path:
    vng = venv_bin() / "vng"
    if vng.exists():
        return vng
    log(f"installing virtme-ng=={VIRTME_NG_VERSION} into {sys.prefix}")
    p = subprocess.run([sys.executable, "-m", "pip", "install", "-q",
                        f"virtme-ng=={VIRTME_NG_VERSION}"], stdin=subprocess.DEVNULL,
                       check=False, timeout=900)
    if p.returncode != 0 or not vng.exists():
        raise SetupError(f"pip install virtme-ng=={VIRTME_NG_VERSION} failed (rc {p.returncode})")
    return vng


def cache_dir() -> Path:
    env = os.environ.get("TVID_CACHE_DIR")
    if env:
        return Path(env).expanduser().resolve()
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "tvid"


def kernel_package() -> Optional[str]:
    """The linux-image-<abi>-amd64 package that linux-image-amd64 currently depends on."""
    rc, out = run_quiet(["apt-cache", "depends", "--important", KERNEL_META])
    if rc == 0:
        m = re.search(r"Depends:\s*(linux-image-\S+)", out)
        if m:
            return m.group(1)
    return None


def find_kernel_in(root: Path) -> Optional[Tuple[Path, str]]:
    for img in sorted((root / "boot").glob("vmlinuz-*")):
        kver = img.name[len("vmlinuz-"):]
        if (root / "lib/modules" / kver / "modules.dep").is_file():
            return img, kver
    return None


def cached_kernels(base: Path) -> List[Tuple[Path, str]]:
    found = []
    if base.is_dir():
        for d in sorted(base.iterdir()):
            if d.is_dir() and not d.name.startswith("."):
                k = find_kernel_in(d)
                if k:
                    found.append(k)
    return found


def ensure_kernel(explicit: Optional[str]) -> Tuple[Path, str]:
    """A stock Debian kernel image with its modules; unpacked, never installed."""
    if explicit:
        img = Path(explicit).resolve()
        if not img.is_file():
            raise SetupError(f"--kernel {img}: no such file")
        return img, "(given)"
    base = cache_dir() / "kernel"
    pkg = kernel_package()
    if pkg is None and is_root():
        apt_update()
        pkg = kernel_package()
    if pkg is None:
        have = cached_kernels(base)
        if have:
            log(f"cannot resolve {KERNEL_META} (no apt lists); using cached {have[-1][1]}")
            return have[-1]
        raise SetupError(f"cannot resolve {KERNEL_META}: run apt-get update (as root)")
    target = base / pkg
    k = find_kernel_in(target)
    if k:
        return k
    log(f"fetching {pkg} (apt-get download + dpkg-deb -x into {target})")
    base.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=".dl-", dir=base) as tmp:
        tmpd = Path(tmp)
        os.chmod(tmpd, 0o755)  # lets apt's sandbox user write there when run as root
        for attempt in (1, 2):
            p = subprocess.run(["apt-get", *APT_OPTS, "-o", "APT::Sandbox::User=root",
                                "download", pkg], cwd=tmpd,
                               stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True, check=False, timeout=900)
            debs = list(tmpd.glob("*.deb"))
            if p.returncode == 0 and debs:
                break
            if attempt == 1 and is_root():
                apt_update()
            else:
                sys.stdout.write(p.stdout[-3000:])
                raise SetupError(f"apt-get download {pkg} failed (rc {p.returncode})")
        unpack = tmpd / "root"
        subprocess.run(["dpkg-deb", "-x", str(debs[0]), str(unpack)], check=True, timeout=900)
        imgs = sorted((unpack / "boot").glob("vmlinuz-*"))
        if not imgs:
            raise SetupError(f"{debs[0].name} has no boot/vmlinuz-*")
        kver = imgs[0].name[len("vmlinuz-"):]
        depmod = shutil.which("depmod") or "/sbin/depmod"
        subprocess.run([depmod, "-a", "-b", str(unpack), kver], check=True, timeout=600)
        try:
            os.rename(unpack, target)  # atomic: concurrent runs never see half a kernel
        except OSError:
            if not find_kernel_in(target):
                raise
    k = find_kernel_in(target)
    if not k:
        raise SetupError(f"unpacked kernel in {target} is incomplete")
    for old in base.iterdir():  # superseded kernels (a new ABI came in): ~400 MB each
        if old != target and old.name.startswith("linux-image-") and \
                time.time() - old.stat().st_mtime > 3600:
            shutil.rmtree(old, ignore_errors=True)
    return k


# --------------------------------------------------------------------------------------------
# VM run
# --------------------------------------------------------------------------------------------
def vm_path_env() -> Dict[str, str]:
    """PATH for vng and the guest: the venv, the venv's real interpreter dir, pyenv's bin."""
    env = dict(os.environ)
    dirs = [str(venv_bin()), str(Path(os.path.realpath(sys.executable)).parent)]
    pyenv_root = os.environ.get("PYENV_ROOT") or str(Path.home() / ".pyenv")
    if Path(pyenv_root, "bin").is_dir():
        dirs.append(str(Path(pyenv_root, "bin")))
    dirs += ["/usr/local/sbin", "/usr/local/bin", "/usr/sbin", "/usr/bin", "/sbin", "/bin"]
    seen: List[str] = []
    for d in dirs + env.get("PATH", "").split(os.pathsep):
        if d and d not in seen:
            seen.append(d)
    env["PATH"] = os.pathsep.join(seen)
    env.pop("PYTHONHOME", None)
    return env


def _sigterm(signum, frame):
    raise KeyboardInterrupt(f"signal {signum}")


def kill_group(proc: subprocess.Popen) -> None:
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=10)
            return
        except subprocess.TimeoutExpired:
            continue


def run_vm(args: argparse.Namespace, build_dir: Path, results: Path, why_not_native: str) -> int:
    log(f"host cannot run SocketCAN natively ({why_not_native}): booting a throwaway VM")
    t_setup = time.monotonic()
    try:
        ensure_apt_tools()
        vng = ensure_virtme_ng()
        kimg, kver = ensure_kernel(args.kernel)
    except SetupError as exc:
        log(f"SETUP ERROR: {exc}")
        finish(False, "set-up failed, no test ran", {"passed": 0, "failed": 0, "errors": 1, "skipped": 0})
        return 2
    prepare_mpl_cache(results)
    setup_s = time.monotonic() - t_setup
    log(f"setup {setup_s:.1f} s: kernel {kimg} ({kver}), {vng}")

    guest_cmd = [sys.executable, str(Path(__file__).resolve()), "--guest", str(results),
                 "--build-dir", str(build_dir), "--timeout", str(int(args.timeout)),
                 "--", *args.pytest_args]
    # virtme-ng hands --exec to a shell; quote every word.
    script = " ".join(shlex.quote(w) for w in guest_cmd)
    cmd = [str(vng), "--run", str(kimg), "--disable-kvm", "--cpus", str(args.cpus),
           "--memory", args.memory, "--rwdir", str(results), "--cwd", str(REPO),
           "--verbose", "--exec", script]
    if not is_root():
        cmd[1:1] = ["--user", "root"]
    console = results / "console.log"
    log(f"vng: {' '.join(shlex.quote(c) for c in cmd[:-2])} --exec '<guest stage>'")
    t0 = time.monotonic()
    started = results / "guest-started"
    boot_s: Optional[float] = None
    timed_out = False
    with open(console, "wb") as out:
        proc = subprocess.Popen(cmd, cwd=REPO, stdin=subprocess.DEVNULL, stdout=out,
                                stderr=subprocess.STDOUT, env=vm_path_env(),
                                start_new_session=True)
        deadline = t0 + args.timeout
        previous = signal.signal(signal.SIGTERM, _sigterm)
        try:
            while proc.poll() is None:
                now = time.monotonic()
                if boot_s is None and started.exists():
                    boot_s = now - t0
                    log(f"guest up after {boot_s:.1f} s; running pytest in the VM")
                if now > deadline:
                    timed_out = True
                    log(f"TIMEOUT: VM still running after {args.timeout:.0f} s; killing it")
                    break
                time.sleep(0.2)
        finally:  # the VM is in its own session: never leave it behind (timeout, ^C, SIGTERM)
            if proc.poll() is None:
                kill_group(proc)
            signal.signal(signal.SIGTERM, previous)
    total_s = time.monotonic() - t0
    vng_rc = proc.returncode
    guest: Dict[str, object] = {}
    gfile = results / "guest.json"
    if gfile.is_file():
        try:
            guest = json.loads(gfile.read_text())
        except ValueError:
            pass
    gerr = results / "guest-error.txt"
    if gerr.is_file():
        log("the guest stage crashed:\n" + gerr.read_text(errors="replace"))
    plog = results / "pytest.log"
    if plog.is_file():
        sys.stdout.write(plog.read_text(errors="replace"))
        sys.stdout.flush()
    rc_file = results / "rc"
    rc: Optional[int] = None
    if rc_file.is_file():
        try:
            rc = int(rc_file.read_text().strip())
        except ValueError:
            rc = None
    ok, why, counts = check_results(results, rc, allow_deselect=bool(args.pytest_args))
    if not started.exists():
        ok = False
        why = "the VM did not boot (guest never started the test stage); " + why
    if timed_out:
        ok = False
        why = f"timed out after {args.timeout:.0f} s; " + why
    for note in guest.get("notes", []) if isinstance(guest.get("notes"), list) else []:
        log(f"guest: {note}")
    if isinstance(guest.get("tools"), dict):
        log("guest tools: " + ", ".join(f"{k}={v or 'MISSING'}" for k, v in guest["tools"].items()))
    if not ok:
        log(f"--- last lines of {console} (vng exit {vng_rc}) ---")
        lines = console.read_text(errors="replace").splitlines()
        for line in lines[-40:]:
            print("    " + line)
    test_s = guest.get("pytest_s")
    print_properties(results)
    log(f"where: VM (QEMU TCG, {args.cpus} vCPU, {args.memory}, kernel {guest.get('kernel', kver)}); "
        f"setup {setup_s:.1f} s, boot {boot_s if boot_s is None else round(boot_s, 1)} s, "
        f"tests {test_s if test_s is None else round(float(test_s), 1)} s, "
        f"VM total {total_s:.1f} s; results in {results}")
    return finish(ok, why, counts)


# --------------------------------------------------------------------------------------------
# Guest stage: runs as init's script inside the VM
# --------------------------------------------------------------------------------------------
def guest_main(results: Path, build_dir: Path, timeout: float, extra: Sequence[str]) -> int:
    t0 = time.monotonic()
    (results / "guest-started").write_text(f"{time.time()}\n")
    notes: List[str] = []
    info: Dict[str, object] = {"kernel": os.uname().release, "notes": notes}
    for mod in CAN_MODULES:
        rc, out = run_quiet(["modprobe", mod])
        if rc != 0:
            notes.append(f"modprobe {mod}: rc {rc}: {out}")
    ok, why = ensure_vcan(CHANNEL)
    notes.append(why)
    afc_ok, afc_why = af_can_available()
    if not afc_ok:
        notes.append(afc_why)
    info["tools"] = {t: shutil.which(t) for t in ("ip", "candump", "cansend", "cangen", "canplayer")}
    rc: Optional[int] = None
    try:  # the host's --timeout counts from VM start: leave room for boot and power-off
        uptime = float(Path("/proc/uptime").read_text().split()[0])
    except (OSError, ValueError, IndexError):
        uptime = 0.0
    budget = max(60.0, timeout - uptime - (time.monotonic() - t0) - 60)
    with open(results / "pytest.log", "w") as plog:
        t1 = time.monotonic()
        try:
            p = subprocess.run(pytest_cmd(sys.executable, results, extra), cwd=REPO,
                               stdin=subprocess.DEVNULL, stdout=plog, stderr=subprocess.STDOUT,
                               env=pytest_env(build_dir, results, "vm"),
                               timeout=budget, check=False)
            rc = p.returncode
        except subprocess.TimeoutExpired:
            plog.write(f"\n[hil] pytest timed out inside the VM after {budget:.0f} s\n")
            rc = 124
        info["pytest_s"] = time.monotonic() - t1
    info["rc"] = rc
    (results / "guest.json").write_text(json.dumps(info, indent=1))
    (results / "rc").write_text(f"{rc}\n")
    return 0


# --------------------------------------------------------------------------------------------
def main(argv: Optional[Sequence[str]] = None) -> int:
    ap = argparse.ArgumentParser(
        description="Run tests/hil (-m vcan) over real SocketCAN: natively where vcan0 "
                    "exists, else inside a throwaway QEMU VM with a stock Debian kernel.")
    ap.add_argument("--build-dir", default="build",
                    help="CMake build dir (relative to the repo root); default: build")
    ap.add_argument("--mode", choices=("auto", "native", "vm"),
                    default=os.environ.get("TVID_HIL_MODE", "auto"),
                    help="auto (default): native when the host has vcan, else VM")
    # A backstop against a hung VM, never a check: measured 692 s for the whole VM run (TCG, no
    # KVM, 2 vCPUs) on two host cores at load 6; 3600 s leaves 5x that.
    ap.add_argument("--timeout", type=float, default=3600.0,
                    help="bound on the whole VM (or native pytest) run, seconds; default 3600")
    ap.add_argument("--cpus", type=int, default=2, help="guest vCPUs (default 2)")
    ap.add_argument("--memory", default="1G", help="guest memory (default 1G)")
    ap.add_argument("--kernel", help="boot this kernel image instead of the cached Debian one "
                                     "(its modules must sit in <root>/lib/modules/<kver>)")
    ap.add_argument("--results", help="results directory (default <build-dir>/hil)")
    ap.add_argument("--guest", metavar="RESULTS", help=argparse.SUPPRESS)
    ap.add_argument("pytest_args", nargs="*", help="extra pytest arguments (after --)")
    args = ap.parse_args(argv)

    build_dir = Path(args.build_dir)
    if not build_dir.is_absolute():
        build_dir = REPO / build_dir
    build_dir = build_dir.resolve()

    if args.guest:
        try:
            return guest_main(Path(args.guest), build_dir, args.timeout, args.pytest_args)
        except BaseException:  # leave the reason where the host will print it
            import traceback
            Path(args.guest, "guest-error.txt").write_text(traceback.format_exc())
            raise

    results = Path(args.results).resolve() if args.results else build_dir / "hil"
    if results.exists():
        shutil.rmtree(results)
    results.mkdir(parents=True)

    native_ok, why = False, "forced --mode vm"
    if args.mode != "vm":
        native_ok, why = af_can_available()
        if native_ok:
            native_ok, why = ensure_vcan(CHANNEL)
    if native_ok:
        return run_native(build_dir, results, args.pytest_args, args.timeout)
    if args.mode == "native":
        return finish(False, f"--mode native but {why}",
                      {"passed": 0, "failed": 0, "errors": 1, "skipped": 0})
    return run_vm(args, build_dir, results, why)


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt as exc:
        log(f"interrupted ({exc or 'SIGINT'}); the VM, if any, was stopped")
        print(summary_line({"passed": 0, "failed": 0, "errors": 1, "skipped": 0}), flush=True)
        sys.exit(130)
