#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Write the committed seed corpus of the libFuzzer harnesses (fuzz/corpus/<harness>/).

Seeds follow each harness's input format (see the comments at the top of fuzz_*.c):
  pipeline  the paper's configuration and detector banks, then the recorded TV12F run
            (targets/cortex-m/recorded_run.h) as samples, plus a constant and a zero stream
  run       pipeline configurations, then the recorded run in chunks of every size, with
            and without ft, outputs left out and every argument-failure probe
  detector  every kind and side on a Kedot-like trace with a step, with invalid samples
  d2c       the d2c test vectors of the target run (docs/DESIGN.md vector, every domain failure)
  innov     the innovation detector with short bins on the recorded run, one direction and a bank
  can       one valid frame of each kind of message (the innovation and verdict frames too),
            and one per decoder rejection
  node      frame sequences for the bus node: in order, a reorder tail at the end of input,
            loss runs (bridged, gap), every rejection and foreign frames, timeout and
            past-code resyncs, R = 16 with finish() in between, the health guard, an id base
Deterministic: rerunning it rewrites the same files.
"""
import re
import struct
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT / "tools"))
from make_recorded_run import RECORDED, d2c_vectors, read_recorded  # noqa: E402


def real(x: float) -> bytes:
    """fuzz_real() selector 2: m * 10^e with m = int16/32768 (non-finite: selector 3 specials)."""
    if x != x:
        return bytes([3 | (7 << 2)])
    if x in (float("inf"), float("-inf")):
        return bytes([3 | (6 << 2)])
    if x == 0.0:
        return bytes([3])
    e = 0
    while abs(x) / 10.0 ** e >= 0.99:
        e += 1
    while abs(x) / 10.0 ** e < 0.099 and e > -39:
        e -= 1
    m = int(round(x / 10.0 ** e * 32768.0))
    m = max(-32768, min(32767, m))
    return bytes([2, e & 0xFF]) + struct.pack(">h", m)


def pipeline_config(n_det, kinds, params, sides, dwell, ma_len, ud=False):
    a = 0 | (0 << 3) | (1 << 5) | (int(ud) << 7)  # lambda 0.99609, p0 1e4, input limit 1e4; bit 7: UD form
    b = bytes([a, 27, 44, 0])    # nk 28, start 44, trace factor 1
    b += bytes([0, n_det])       # detect start, detectors
    for i in range(n_det):
        b += bytes([params[i] | (kinds[i] << 2) | (sides[i] << 4), 10, 2, 19, dwell, ma_len - 1])
    return b


def node_seeds():
    """fuzz_node: a configuration, then operations (see fuzz_node.c for the byte layout)."""
    def config(reorder=0, hold=2, gap=100, nk=27, start=20, dets=((1, 40, 30),)):
        b = bytes([reorder, hold, gap, len(dets) << 3, nk, start])
        for d in dets:
            b += bytes(d)
        return b

    E, U, ANY, RUN, NOW, HALF_STEP = 0x00, 0x01, 0x04, 0x08, 0x40, 0x60

    def fr(kind, code, v, time=0x00):
        return bytes([kind | ANY | time, code & 0xFF, v & 0xFF])

    def sample(k, u_first=False, step=0x00):
        v1, v2 = (k * 37) % 200 - 100, (k * 11) % 50 - 25
        a, b = (fr(U, k, v2, NOW), fr(E, k, v1, step)) if u_first else (fr(E, k, v1, NOW), fr(U, k, v2, step))
        return a + b

    def finish():
        return bytes([0x07])

    def silence(tenths):
        return bytes([0x03, tenths])

    out = {}
    out["node/in-order"] = config() + b"".join(sample(k, k % 3 == 1) for k in range(600))
    # an odd start's bit 1 switches the innovation detector on (fuzz_node.c), bit 0 the sigmas
    out["node/innov"] = config(start=22) + b"".join(sample(k) for k in range(600))
    out["node/innov-sigma"] = config(start=23) + b"".join(sample(k) for k in range(600))
    seq = b"".join(sample(k) for k in range(60))
    seq += fr(E, 60, 5) + sample(61) + sample(62)          # 60 incomplete, 61 and 62 wait (R = 3)
    out["node/reorder-tail"] = config(reorder=3) + seq      # the end of input resolves them
    seq = b""
    k = 0
    for run in (1, 2, 3, 40):
        seq += b"".join(sample(k + i) for i in range(100))
        k += 100
        seq += fr(E, k, 1)
        k += run
    seq += b"".join(sample(k + i) for i in range(60))
    out["node/loss-bridge-gap"] = config() + seq
    bad = b""
    for w in range(8):
        bad += bytes([0xE0 | E | ANY, 10, 3, w | (w << 4)])  # e frame, one field corrupted
    bad += bytes([0x02]) + struct.pack(">I", 0x123) + bytes([8]) + bytes(8)                 # foreign
    bad += bytes([0x02]) + struct.pack(">I", 0x800000C8) + bytes([8]) + bytes(8)            # extended
    bad += bytes([0x06, 0, 0, 0, 0x00, 8, 10, 2, 0, 11, 0x7F, 0xC0, 0, 0])                  # NaN e
    bad += bytes([0x10 | E | ANY, 12]) + struct.pack(">f", float("inf"))                    # +Inf bits
    out["node/rejects"] = config() + b"".join(sample(k) for k in range(10)) + bad + \
        b"".join(sample(k) for k in range(10, 30))
    out["node/timeout-resync"] = config(gap=20) + b"".join(sample(k) for k in range(50)) + silence(30) + \
        fr(E, 50, 1) + silence(30) + b"".join(sample(k) for k in range(51, 120))
    seq = b"".join(sample(k) for k in range(200))
    seq += b"".join(sample(k) for k in range(100, 140))     # a restarted plant node: codes in the past
    out["node/past-resync"] = config(gap=0) + seq
    seq = b""
    for k in range(0, 300, 3):                              # pairs completed out of order, R = 16
        seq += fr(E, k + 2, 1) + fr(E, k, 2) + fr(U, k + 2, 3) + fr(E, k + 1, 4) + fr(U, k, 5)
        if k % 30:
            seq += fr(U, k + 1, 6)
        if k % 90 == 0:
            seq += finish()
    out["node/reorder-16-finish"] = config(reorder=16, hold=100, dets=((1, 40, 30), (0x04, 10, 5))) + seq
    flood = b"".join(sample(k) for k in range(20))
    for i in range(300):
        flood += bytes([0xE0 | E | ANY, 20, 0, 0x02]) + fr(E, 20, 9, NOW)  # rejected + duplicate floods
    out["node/health-guard"] = config() + flood + fr(U, 20, 1) + b"".join(sample(k) for k in range(21, 40))
    out["node/id-base"] = bytes([0, 2, 100, 0x07, 125, 1, 2, 27, 20]) + bytes(
        b for k in range(50) for b in (bytes([0x02]) + struct.pack(">I", 1000 + (k & 1)) +
                                       bytes([8, 1, 2, 0, k // 2, 0x3F, 0x80, 0, 0])))
    return out


def main() -> int:
    corpus = HERE / "corpus"
    e, u = read_recorded(RECORDED)
    files = {}
    samples = b"".join(real(x) + real(y) for x, y in zip(e, u))
    files["pipeline/recorded-ma"] = pipeline_config(2, [1, 1], [0, 1], [0, 0], 30, 64) + samples
    files["pipeline/recorded-all-kinds"] = pipeline_config(4, [0, 1, 2, 1], [1, 1, 1, 0], [1, 0, 1, 2], 5, 40) + samples
    files["pipeline/constant"] = pipeline_config(1, [2], [1], [0], 3, 8) + (real(1.0) + real(0.2)) * 400
    # The UD form on the float findings: the stuck input (F4) and large start-up inputs (F1).
    files["pipeline/ud-constant"] = pipeline_config(1, [2], [1], [0], 3, 8, ud=True) + (real(1.0) + real(0.2)) * 400
    files["pipeline/ud-large"] = pipeline_config(2, [1, 1], [0, 1], [0, 0], 30, 64, ud=True) + b"".join(
        real(((k * 7919) % 201 - 100) * 0.4) + real(((k * 104729) % 201 - 100) * 0.3) for k in range(600))
    files["pipeline/zeros-then-run"] = pipeline_config(1, [1], [0], [0], 3, 16) + (real(0.0) * 2) * 300 + samples[:4000]
    # fuzz_run.c: chunks (count | ft << 6 | probe << 7, [probe], 2 mask bytes, samples)
    rec = [real(x) + real(y) for x, y in zip(e, u)]

    def chunks(pairs, sizes, ft=False, probe=None, mask=0):
        out, at, i = b"", 0, 0
        while at < len(pairs):
            n = min(sizes[i % len(sizes)], len(pairs) - at)
            head = bytes([n | (int(ft) << 6) | ((probe is not None) << 7)])
            head += bytes([probe]) if probe is not None else b""
            out += head + bytes([mask & 0xFF, mask >> 8])
            out += b"".join(p + (real(0.25) if ft else b"") for p in pairs[at:at + n])
            at, i = at + n, i + 1
        return out
    cfg_ma = pipeline_config(2, [1, 1], [0, 1], [0, 0], 30, 64)
    files["run/recorded-ma"] = cfg_ma + bytes([0]) + chunks(rec[:3000], [63, 1, 17, 40])
    files["run/recorded-ft-masked"] = cfg_ma + bytes([0]) + chunks(rec[:2000], [63, 5], ft=True, mask=0x155)
    files["run/all-kinds-sigma"] = (pipeline_config(4, [0, 1, 2, 1], [1, 1, 4, 0], [1, 0, 1, 2], 5, 40)[:2]
                                    + bytes([45]) + pipeline_config(4, [0, 1, 2, 1], [1, 1, 4, 0], [1, 0, 1, 2], 5, 40)[3:]
                                    + bytes([2 << 3]) + chunks(rec[:2500], [63, 30, 2]))
    for probe in range(5):
        files[f"run/probe-{probe}"] = cfg_ma + bytes([0]) + chunks(rec[:200], [20], probe=probe, mask=probe)
    for kind in range(7):          # fuzz_detector.c: kind = kinds[b % 7], side = (b >> 3) % 3
        for side in range(3):
            b0 = next(b for b in range(256) if b % 7 == kind and (b >> 3) % 3 == side)
            head = bytes([b0, 5, 9, 16, 10, 0, 50])
            trace = b""
            for k in range(400):
                p = 0.036 if k < 200 else 0.08
                trace += bytes([0 if k % 37 == 0 else 1]) + real(p + 0.001 * ((k * 7919) % 13 - 6))
            files[f"detector/kind{kind}-side{side}"] = head + trace
    # fuzz_innov.c: a, ref lambda, nk-1, start, n_dirs, 4 reals, bin, delay, ref_warm, v_warm,
    # lambda_s, lambda_v, threshold x16, dwell, detect_start; then the recorded run
    innov = bytes([1, 254, 15, 20, 1]) + b"".join(real(x) for x in (0.114, -0.13, 0.695, -0.698))
    innov += bytes([5, 3, 10, 20, 230, 250, 40, 5, 0])
    files["innov/recorded"] = innov + samples[:12000]
    files["innov/recorded-ud-two-dirs"] = (bytes([3, 254, 15, 20, 2]) + b"".join(
        real(x) for x in (0.114, -0.13, 0.695, -0.698, -0.114, 0.13, -0.695, 0.698)) + innov[21:] + samples[:12000])
    for i, th in enumerate(d2c_vectors([])):
        files[f"d2c/vector{i:02d}"] = b"".join(real(x) for x in th) + bytes([0])

    def frame(msg, dtype, payload, node=10, code=7, length=8, flags=0):
        ident = (200 + msg) | flags
        sel = 16 | 4  # raw identifier, explicit length; header bytes as given
        sel |= 32
        return bytes([sel]) + struct.pack(">I", ident) + bytes([length, node, dtype, 0, code]) + payload

    f32 = lambda v: struct.pack(">f", v)  # noqa: E731
    for m in (0, 1, 10, 11, 12, 13):
        files[f"can/float-{m}"] = frame(m, 2, f32(0.5 + m))
    files["can/detection"] = frame(14, 16, bytes([1, 2, 3, 0x0F]))
    files["can/health"] = frame(15, 16, bytes([1, 4, 5, 6]))
    files["can/nan"] = frame(0, 2, f32(float("nan")))
    files["can/rtr"] = frame(1, 2, f32(1.0), flags=0x40000000)
    files["can/ext"] = frame(1, 2, f32(1.0), flags=0x80000000)
    files["can/short"] = frame(10, 2, f32(1.0), length=7)
    files["can/wrong-type"] = frame(14, 2, bytes(4))
    files["can/wrong-node"] = frame(15, 16, bytes([1, 0, 0, 0]), node=99)
    files["can/reserved-bit"] = frame(14, 16, bytes([0, 0, 0, 0x80]))
    files["can/bad-state"] = frame(15, 16, bytes([9, 0, 0, 0]))
    files["can/float-20"] = frame(20, 2, f32(6.5))                        # AscInnovation
    files["can/verdict"] = frame(21, 16, bytes([0x0F, 1, 0x80, 0x07]))   # confirmed now, innov verdict
    files["can/verdict-none"] = frame(21, 16, bytes([0x01, 0, 0xFF, 0x04]))
    files["can/verdict-raw-invalid"] = frame(21, 16, bytes([0x02, 0, 0xFF, 0]))   # a rule broken
    files["can/verdict-reserved"] = frame(21, 16, bytes([0x10, 0, 0xFF, 0]))
    files.update(node_seeds())
    for name, data in files.items():
        p = corpus / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(data)
    print(f"wrote {len(files)} seeds under {corpus.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
