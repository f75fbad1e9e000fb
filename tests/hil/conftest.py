# SPDX-License-Identifier: MIT
"""HIL tests over real SocketCAN (vcan0). Run them with ``tests/hil/run_hil.py``.

Every test in this directory must be marked ``vcan`` (``pytestmark = pytest.mark.vcan``): the
runner selects ``-m vcan`` and fails the run when anything was deselected, skipped or xfailed.
Missing prerequisites (no vcan0, no tvid-fw) are failures, never skips.

Fixtures
    ``vcan_channel``        session: the interface name ("vcan0"), asserted to exist, be a CAN
                            interface, be up, and accept a bound AF_CAN raw socket.
    ``build_dir``           session: the CMake build dir (``$TVID_BUILD_DIR``, set by run_hil.py;
                            default ``<repo>/build``).
    ``tvid_fw``             session: path of ``<build>/firmware_sim/tvid-fw`` (fails if absent).
    ``repo_root``           session: the repository root.
    ``hil_where``           session: "native" or "vm" (where the run happens).
    ``vcan_bus_factory``    function: ``make(**kw)`` -> a python-can socketcan Bus on
                            vcan_channel, shut down at teardown.
"""
from __future__ import annotations

import json
import os
import socket
import sys
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO_ROOT / "tests"))  # tests/hil_checks.py, shared with the pipe tests
ARPHRD_CAN = 280
IFF_UP = 0x1

_deselected: list = []


def pytest_configure(config):
    config.addinivalue_line(
        "markers",
        "vcan: needs a real SocketCAN vcan0 (tests/hil/run_hil.py runs these natively where "
        "vcan exists, else inside a throwaway VM)")


def pytest_deselected(items):
    _deselected.extend(items)


def pytest_sessionfinish(session, exitstatus):
    """Tell run_hil.py what was collected/deselected (it fails the run on any deselection)."""
    report = os.environ.get("TVID_HIL_REPORT")
    if not report:
        return
    items = getattr(session, "items", [])
    here = Path(__file__).resolve().parent
    unmarked = [i.nodeid for i in items
                if i.get_closest_marker("vcan") is None and here in Path(str(i.fspath)).parents]
    info = {
        "selected": len(items),
        "deselected": len(_deselected),
        "deselected_ids": [i.nodeid for i in _deselected],
        "deselected_unmarked": [i.nodeid for i in _deselected if i.get_closest_marker("vcan") is None],
        "unmarked": unmarked,
        "exitstatus": int(exitstatus),
        "where": os.environ.get("TVID_HIL_WHERE", "native"),
    }
    try:
        Path(report).write_text(json.dumps(info, indent=1))
    except OSError:
        pass


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO_ROOT


@pytest.fixture(scope="session")
def hil_where() -> str:
    return os.environ.get("TVID_HIL_WHERE", "native")


@pytest.fixture(scope="session")
def build_dir() -> Path:
    return Path(os.environ.get("TVID_BUILD_DIR") or (REPO_ROOT / "build")).resolve()


@pytest.fixture(scope="session")
def tvid_fw(build_dir: Path) -> Path:
    fw = build_dir / "firmware_sim" / "tvid-fw"
    if not (fw.is_file() and os.access(fw, os.X_OK)):
        pytest.fail(f"{fw} missing or not executable: build it first (make build)")
    return fw


@pytest.fixture(scope="session")
def vcan_channel() -> str:
    name = os.environ.get("TVID_VCAN_CHANNEL", "vcan0")
    if not hasattr(socket, "AF_CAN"):
        pytest.fail("this Python has no socket.AF_CAN")
    base = Path("/sys/class/net") / name
    if not base.exists():
        pytest.fail(f"{name} does not exist (run the tests through tests/hil/run_hil.py, or: "
                    f"sudo ip link add dev {name} type vcan && sudo ip link set up {name})")
    typ = int((base / "type").read_text().strip())
    flags = int((base / "flags").read_text().strip(), 16)
    assert typ == ARPHRD_CAN, f"{name} is not a CAN interface (ARPHRD {typ})"
    assert flags & IFF_UP, f"{name} is down (ip link set up {name})"
    try:
        s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
        try:
            s.bind((name,))
        finally:
            s.close()
    except OSError as exc:
        pytest.fail(f"cannot bind an AF_CAN raw socket to {name}: {exc}")
    return name


@pytest.fixture
def vcan_bus_factory(vcan_channel):
    import can

    buses = []

    def make(**kwargs):
        kwargs.setdefault("receive_own_messages", False)
        bus = can.Bus(interface="socketcan", channel=vcan_channel, **kwargs)
        buses.append(bus)
        return bus

    yield make
    for bus in buses:
        bus.shutdown()
