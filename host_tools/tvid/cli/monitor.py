# SPDX-License-Identifier: MIT
"""``tvid monitor``: the live outputs of a running tvid-fw on a bus, or of a recorded log."""
from __future__ import annotations

import sys
import time

from tvid.bus.protocol import HealthCounts, Protocol
from tvid.cli.common import CliError


def _monitor_source(args):
    import can
    if args.replay:
        return can.LogReader(args.replay), None
    proto = Protocol(id_base=args.id_base)
    flt = [{"can_id": i, "can_mask": 0x7FF, "extended": False} for i in proto.all_output_ids]
    bus = can.Bus(interface="socketcan", channel=args.bus, can_filters=flt)
    return None, bus


def _cmd_monitor(args) -> int:
    """Live view of the firmware's outputs on a bus (or of a recorded log with --replay)."""
    proto = Protocol(id_base=args.id_base)
    try:
        reader, bus = _monitor_source(args)
    except (OSError, ValueError, ImportError) as exc:
        raise CliError(f"cannot open {args.replay or args.bus}: {exc}") from None
    tty = sys.stdout.isatty() and not args.lines
    last = {}
    state = {"bursts": 0, "frames": 0}
    health = HealthCounts()
    hc = health.totals
    t_start = time.monotonic()
    t_print = 0.0
    names = ("Ke", "Kedot", "zeta", "omega")
    printed = 0

    def line() -> str:
        d = last.get("detection")
        fl = Protocol.detection_fields(d) if d is not None else None
        vals = " ".join(f"{n} {last[n]:.4g}" if n in last else f"{n} -" for n in names)
        det = (f"raw {fl['raw']:02b} confirmed {fl['confirmed']:02b} valid {'G' if fl['gains_valid'] else '-'}"
               f"{'N' if fl['nm_valid'] else '-'}{'S' if fl['stale'] else ''}{'B' if fl['bridged'] else ''}"
               if fl else "raw - confirmed -")
        st = proto.state_name(health.state)
        rate = state["bursts"] / max(time.monotonic() - t_start, 1e-9)
        v = last.get("verdict")
        if v is not None:          # tvid-fw --innov-dir: T, its bits (Valid Raw Confirmed), the verdict
            vf = Protocol.verdict_fields(v)
            t = f"T {last['innov_stat']:.3g}" if vf["innov_valid"] and "innov_stat" in last else "T -"
            bits = "".join(c if vf[k] else "-" for c, k in (("V", "innov_valid"), ("R", "innov_raw"),
                                                           ("C", "innov_confirmed")))
            det += f"  {t} {bits} verdict {proto.source_name(vf['source'])}"
        return (f"code {last.get('code', '-'):>3}  {vals}  {det}  {st}  rejected {hc['rejected']} lost "
                f"{hc['lost']} dup {hc['duplicates']}  {state['bursts']} bursts ({rate:.0f}/s)")

    deadline = None if args.duration is None else time.monotonic() + args.duration
    it = iter(reader) if reader is not None else None
    try:
        while True:
            if deadline is not None and time.monotonic() > deadline:
                break
            if args.count and state["bursts"] >= args.count:
                break
            if it is not None:
                msg = next(it, None)
                if msg is None:
                    break
            else:
                msg = bus.recv(0.1)
                if msg is None:
                    continue
            o = proto.decode_output(msg.arbitration_id, bytes(msg.data))
            if o is None:
                continue
            state["frames"] += 1
            last["code"] = o.code
            if o.value is not None:
                last[o.kind] = o.value
            elif o.kind in ("detection", "verdict"):
                last[o.kind] = o.bits
            elif o.kind == "health":
                state["bursts"] += 1
                health.update(o.bits)
                now = time.monotonic()
                if now - t_print >= args.interval:
                    t_print = now
                    if tty:
                        sys.stdout.write("\r" + line()[:200] + "\x1b[K")
                        sys.stdout.flush()
                    else:
                        print(line(), flush=True)
                    printed += 1
    except KeyboardInterrupt:
        pass
    finally:
        if bus is not None:
            bus.shutdown()
    if tty:
        sys.stdout.write("\n")
    print(line() if state["bursts"] else f"tvid monitor: no output frames of tvid-fw seen on "
          f"{args.replay or args.bus}", flush=True)
    return 0 if state["bursts"] else 1


def add_parser(subparsers) -> None:
    """Register ``tvid monitor``."""
    m = subparsers.add_parser("monitor", help="show the live parameters of a running tvid-fw",
                              description="Decode the firmware's output frames on a SocketCAN bus "
                                          "(or in a recorded candump log) and show Ke, Kedot, "
                                          "zeta_nm, omega_nm, the detection bits, the estimator "
                                          "state and the health counters as they change; with the "
                                          "innovation detector (tvid-fw --innov-dir) also its "
                                          "statistic T, its valid/raw/confirmed bits (VRC) and the "
                                          "verdict's source.")
    m.add_argument("--bus", default="vcan0", metavar="IFNAME", help="SocketCAN interface (default: %(default)s)")
    m.add_argument("--replay", metavar="LOG", help="read a recorded log instead of a bus (any python-can log format)")
    m.add_argument("--id-base", type=int, default=200, help="identifier base of the firmware (default: %(default)s)")
    m.add_argument("--duration", type=float, metavar="S", help="stop after S seconds (default: until Ctrl-C)")
    m.add_argument("--count", type=int, default=0, metavar="N", help="stop after N output bursts")
    m.add_argument("--interval", type=float, default=0.2, metavar="S", help="refresh period (default: %(default)s)")
    m.add_argument("--lines", action="store_true", help="print one line per refresh (default on a non-terminal)")
    m.set_defaults(func=_cmd_monitor)
