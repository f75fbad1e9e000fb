# SPDX-License-Identifier: MIT
"""The C CAN codec (libtvid/include/tvid/tvid_can.h) against protocol/tvid.dbc, with cantools.

Both directions for every message: C encode -> cantools decode and cantools encode -> C decode,
bit-exact, over every boundary of the payloads (float extremes and subnormals, signed zeros,
message codes 0/255, every bit of the detection bytes, health counters 0/255 and every state,
every signal value of the verdict frame), and every rejection (non-finite values, wrong length,
data type, service code, node-id, remote frames, foreign identifiers, undefined health states,
verdict payloads that break its rules) with its own status code. Runs on the double and
the float build of the binding (the codec is the same C in both).
"""
import math
import random
import struct
from pathlib import Path

import cantools
import pytest

from tvid.lib import _libtvid_f32, _libtvid_f64

DBC_PATH = Path(__file__).resolve().parents[2] / "protocol" / "tvid.dbc"
BASE, PLANT, ASC = 200, 10, 20

FLOAT_MSGS = {  # DBC message -> (C enum name, payload signal, transmitter node)
    "PlantE": ("TVID_CAN_MSG_E", "e", PLANT),
    "PlantU": ("TVID_CAN_MSG_U", "u", PLANT),
    "PlantFt": ("TVID_CAN_MSG_FT", "ft", PLANT),
    "AscKe": ("TVID_CAN_MSG_KE", "Ke", ASC),
    "AscKedot": ("TVID_CAN_MSG_KEDOT", "Kedot", ASC),
    "AscZetaNm": ("TVID_CAN_MSG_ZETA", "zeta_nm", ASC),
    "AscOmegaNm": ("TVID_CAN_MSG_OMEGA", "omega_nm", ASC),
    "AscSigmaKe": ("TVID_CAN_MSG_SIGMA_KE", "sigma_Ke", ASC),
    "AscSigmaKedot": ("TVID_CAN_MSG_SIGMA_KEDOT", "sigma_Kedot", ASC),
    "AscSigmaZetaNm": ("TVID_CAN_MSG_SIGMA_ZETA", "sigma_zeta_nm", ASC),
    "AscSigmaOmegaNm": ("TVID_CAN_MSG_SIGMA_OMEGA", "sigma_omega_nm", ASC),
    "AscInnovation": ("TVID_CAN_MSG_INNOV", "innov_stat", ASC),
}
UCHAR4_MSGS = {"AscDetection": "TVID_CAN_MSG_DETECTION", "AscHealth": "TVID_CAN_MSG_HEALTH",
               "AscVerdict": "TVID_CAN_MSG_VERDICT"}
VERDICT_INNOV = ["InnovValid", "InnovRaw", "InnovConfirmed", "InnovConfirmedNow"]   # byte 4, bits 0..3
VERDICT_FLAGS = ["VerdictDetected", "VerdictNow", "Retrieved"]                      # byte 7, bits 0..2
DET_BYTES = [("Det{}Raw", "raw"), ("Det{}Confirmed", "confirmed"), ("Det{}BandValid", "band_valid")]
DET_FLAGS = ["CtValid", "GainsValid", "NmValid", "Estimating", "Stale", "Bridged", "InputRejected",
             "Converging"]
CODES = (0, 1, 127, 128, 254, 255)

# IEEE-754 single bit patterns at every boundary (all finite).
BOUNDARY_BITS = [
    0x00000000, 0x80000000,              # +0, -0
    0x00000001, 0x80000001,              # smallest subnormals
    0x007FFFFF, 0x807FFFFF,              # largest subnormals
    0x00800000, 0x80800000,              # FLT_MIN
    0x3F800000, 0xBF800000,              # +-1
    0x3F7FFFFF, 0x3F800001,              # 1 -+ ulp
    0x461C4000, 0xC61C4000,              # +-1e4: the estimator's input limit
    0x461C4001,                          # just beyond it
    0x7F7FFFFF, 0xFF7FFFFF,              # +-FLT_MAX
    0x3DB851EC, 0x3D1374BC,              # 0.09, 0.036 (Ke, Kedot of the test vector)
]
NONFINITE_BITS = [0x7F800000, 0xFF800000, 0x7FC00000, 0xFFC00000, 0x7F800001, 0xFFFFFFFF]


@pytest.fixture(scope="module")
def db():
    return cantools.database.load_file(str(DBC_PATH))


@pytest.fixture(params=["double", "float"], scope="module")
def codec(request):
    mod = _libtvid_f64 if request.param == "double" else _libtvid_f32
    if not hasattr(mod.lib, "tvid_can_encode_float"):
        pytest.fail("the tvid binding was built without the CAN codec: host_tools/tvid/_cdef.h needs "
                    "the tvid_can block and tvid/tvid.h must include tvid_can.h; then rebuild")
    return mod.ffi, mod.lib


def f32(bits):
    return struct.unpack(">f", struct.pack(">I", bits))[0]


def bits(value):
    return struct.unpack(">I", struct.pack(">f", value))[0]


def c_frame(ffi, frame_id, data, length=None):
    f = ffi.new("tvid_can_frame_t *")
    f.id = frame_id
    f.len = len(data) if length is None else length
    for i, b in enumerate(bytes(data)[:8]):
        f.data[i] = b
    return f


def frame_bytes(f):
    return bytes(f.data[i] for i in range(f.len))


def status_name(ffi, lib, s):
    return ffi.string(lib.tvid_can_status_name(s)).decode()


def c_decode_float(ffi, lib, frame, node):
    msg, code, value = ffi.new("tvid_can_msg_t *"), ffi.new("uint8_t *"), ffi.new("float *")
    s = lib.tvid_can_decode_float(frame, BASE, node, msg, code, value)
    return s, msg[0], code[0], value[0]


def header(node, dtype, code):
    return {"NodeId": node, "DataType": dtype, "ServiceCode": 0, "MessageCode": code}


# ---------------------------------------------------------------------------------------------


def test_dbc_loads_and_matches_the_c_constants(db, codec):
    ffi, lib = codec
    names = {m.name for m in db.messages}
    assert names == set(FLOAT_MSGS) | set(UCHAR4_MSGS)
    enum = {**{k: v[0] for k, v in FLOAT_MSGS.items()}, **UCHAR4_MSGS}
    for m in db.messages:
        assert m.length == lib.TVID_CAN_DLC == 8
        assert not m.is_extended_frame
        assert m.cycle_time == 10                      # 100 Hz
        assert 200 <= m.frame_id <= 299                # CANaerospace user-defined high priority
        assert m.frame_id == lib.tvid_can_id(BASE, getattr(lib, enum[m.name]))
        dtype = m.dbc.attributes["CANaerospaceDataType"].value
        assert dtype == (lib.TVID_CAN_TYPE_FLOAT if m.name in FLOAT_MSGS else lib.TVID_CAN_TYPE_UCHAR4)
        sig = {s.name: s for s in m.signals}
        for name, start in (("NodeId", 7), ("DataType", 15), ("ServiceCode", 23), ("MessageCode", 31)):
            assert (sig[name].start, sig[name].length, sig[name].byte_order) == (start, 8, "big_endian")
        assert m.get_signal_by_name("DataType").choices[2] == "FLOAT"
        assert m.get_signal_by_name("DataType").choices[16] == "UCHAR4"
        if m.name in FLOAT_MSGS:
            p = sig[FLOAT_MSGS[m.name][1]]
            assert (p.start, p.length, p.byte_order, p.is_float) == (39, 32, "big_endian", True)
    assert {m.senders[0] for m in db.messages if m.name.startswith("Plant")} == {"Plant"}
    assert {m.senders[0] for m in db.messages if m.name.startswith("Asc")} == {"SupportComputer"}
    state = db.get_message_by_name("AscHealth").get_signal_by_name("State").choices
    assert {int(k): str(v) for k, v in state.items()} == {
        lib.TVID_CAN_STATE_WAITING: "WAITING", lib.TVID_CAN_STATE_ESTIMATING: "ESTIMATING",
        lib.TVID_CAN_STATE_STALE: "STALE", lib.TVID_CAN_STATE_INPUT_REJECTED: "INPUT_REJECTED"}
    det = {s.name: s.start for s in db.get_message_by_name("AscDetection").signals if s.length == 1}
    flag_macros = ["CT_VALID", "GAINS_VALID", "NM_VALID", "ESTIMATING", "STALE", "BRIDGED",
                   "INPUT_REJECTED", "CONVERGING"]
    for i, (name, macro) in enumerate(zip(DET_FLAGS, flag_macros)):
        assert det[name] == 56 + i and getattr(lib, "TVID_CAN_DET_" + macro) == 1 << i


@pytest.mark.parametrize("name", list(FLOAT_MSGS))
def test_float_c_encode_cantools_decode(db, codec, name):
    ffi, lib = codec
    enum, sig, node = FLOAT_MSGS[name]
    m = db.get_message_by_name(name)
    rng = random.Random(7)
    patterns = BOUNDARY_BITS + [rng.getrandbits(32) & 0xFF7FFFFF for _ in range(300)]
    for i, b in enumerate(patterns):
        code = CODES[i % len(CODES)]
        f = ffi.new("tvid_can_frame_t *")
        assert lib.tvid_can_encode_float(f, BASE, getattr(lib, enum), node, code, f32(b)) == lib.TVID_CAN_OK
        assert f.id == m.frame_id and f.len == 8
        d = m.decode(frame_bytes(f), decode_choices=False, scaling=False)
        assert (d["NodeId"], d["DataType"], d["ServiceCode"], d["MessageCode"]) == (node, 2, 0, code)
        assert bits(d[sig]) == b, f"{name}: {b:08X} -> {bits(d[sig]):08X}"


@pytest.mark.parametrize("name", list(FLOAT_MSGS))
def test_float_cantools_encode_c_decode(db, codec, name):
    ffi, lib = codec
    enum, sig, node = FLOAT_MSGS[name]
    m = db.get_message_by_name(name)
    rng = random.Random(8)
    patterns = BOUNDARY_BITS + [rng.getrandbits(32) & 0xFF7FFFFF for _ in range(300)]
    for i, b in enumerate(patterns):
        code = CODES[i % len(CODES)]
        # beyond the DBC's physical range (|e| > 1e4) is still a valid frame: strict=False
        data = m.encode({**header(node, 2, code), sig: f32(b)}, strict=False)
        s, msg, c, v = c_decode_float(ffi, lib, c_frame(ffi, m.frame_id, data), node)
        assert s == lib.TVID_CAN_OK, status_name(ffi, lib, s)
        assert (msg, c, bits(v)) == (getattr(lib, enum), code, b)


@pytest.mark.parametrize("name", list(FLOAT_MSGS))
def test_float_nonfinite_rejected_both_ways(db, codec, name):
    ffi, lib = codec
    enum, sig, node = FLOAT_MSGS[name]
    m = db.get_message_by_name(name)
    for b in NONFINITE_BITS:
        f = ffi.new("tvid_can_frame_t *")
        f.id = 0x5A5A
        assert lib.tvid_can_encode_float(f, BASE, getattr(lib, enum), node, 3, f32(b)) == \
            lib.TVID_CAN_ERR_NONFINITE
        assert f.id == 0x5A5A                           # untouched
        raw = bytes([node, 2, 0, 3]) + struct.pack(">I", b)
        s, *_ = c_decode_float(ffi, lib, c_frame(ffi, m.frame_id, raw), node)
        assert s == lib.TVID_CAN_ERR_NONFINITE
    for v in (math.inf, -math.inf, math.nan):
        data = m.encode({**header(node, 2, 9), sig: v}, strict=False)
        s, *_ = c_decode_float(ffi, lib, c_frame(ffi, m.frame_id, data), node)
        assert s == lib.TVID_CAN_ERR_NONFINITE


def test_float_header_rejections(db, codec):
    ffi, lib = codec
    m = db.get_message_by_name("PlantE")
    good = m.encode({**header(PLANT, 2, 5), "e": 1.0})
    assert c_decode_float(ffi, lib, c_frame(ffi, 200, good), PLANT)[0] == lib.TVID_CAN_OK
    for length in range(16):
        s = c_decode_float(ffi, lib, c_frame(ffi, 200, good, length), PLANT)[0]
        assert s == (lib.TVID_CAN_OK if length == 8 else lib.TVID_CAN_ERR_LENGTH)
    for v in range(256):
        for field, ok, err in (("DataType", 2, lib.TVID_CAN_ERR_DATA_TYPE),
                               ("ServiceCode", 0, lib.TVID_CAN_ERR_SERVICE),
                               ("NodeId", PLANT, lib.TVID_CAN_ERR_NODE)):
            data = m.encode({**header(PLANT, 2, 5), "e": 1.0, field: v})
            s = c_decode_float(ffi, lib, c_frame(ffi, 200, data), PLANT)[0]
            assert s == (lib.TVID_CAN_OK if v == ok else err), (field, v)
    assert c_decode_float(ffi, lib, c_frame(ffi, 200 | lib.TVID_CAN_FLAG_RTR, good), PLANT)[0] == \
        lib.TVID_CAN_ERR_RTR
    for frame_id in (199, 203, 209, 214, 215, 221, 222, 200 | lib.TVID_CAN_FLAG_EXT):  # 202 is PlantFt
        assert c_decode_float(ffi, lib, c_frame(ffi, frame_id, good), PLANT)[0] == lib.TVID_CAN_ERR_ID
    # the node-id asked for is the transmitter's: an output frame decodes with the ASC's id only
    ke = db.get_message_by_name("AscKe").encode({**header(ASC, 2, 0), "Ke": 0.09})
    assert c_decode_float(ffi, lib, c_frame(ffi, 210, ke), ASC)[0] == lib.TVID_CAN_OK
    assert c_decode_float(ffi, lib, c_frame(ffi, 210, ke), PLANT)[0] == lib.TVID_CAN_ERR_NODE


def det_signals(db, **ones):
    m = db.get_message_by_name("AscDetection")
    values = {s.name: 0 for s in m.signals}
    values.update(header(ASC, 16, 0))
    values.update(ones)
    return m, values


def test_detection_every_bit_both_ways(db, codec):
    ffi, lib = codec
    cases = [(byte, name.format(i), field, i) for byte, (name, field) in enumerate(DET_BYTES)
             for i in range(8)]
    cases += [(3, name, "flags", i) for i, name in enumerate(DET_FLAGS)]
    for n, (byte, signal, field, bit) in enumerate(cases):
        code = CODES[n % len(CODES)]
        # C -> cantools: exactly that signal is 1
        d = ffi.new("tvid_can_detection_t *")
        setattr(d, field, 1 << bit)
        f = ffi.new("tvid_can_frame_t *")
        assert lib.tvid_can_encode_detection(f, BASE, ASC, code, d) == lib.TVID_CAN_OK
        m, _ = det_signals(db)
        assert f.id == m.frame_id == 214
        got = m.decode(frame_bytes(f), decode_choices=False)
        assert got["MessageCode"] == code and got["DataType"] == 16 and got["NodeId"] == ASC
        assert {k for k, v in got.items() if v and k not in header(0, 0, 0)} == {signal}
        # cantools -> C: exactly that bit is set
        m, values = det_signals(db, MessageCode=code, **{signal: 1})
        out, c = ffi.new("tvid_can_detection_t *"), ffi.new("uint8_t *")
        s = lib.tvid_can_decode_detection(c_frame(ffi, 214, m.encode(values)), BASE, ASC, c, out)
        assert s == lib.TVID_CAN_OK
        assert c[0] == code
        assert [out.raw, out.confirmed, out.band_valid, out.flags] == \
            [(1 << bit) if k == byte else 0 for k in range(4)]
    # all ones: every bit is defined since the reserved one became Converging
    m, values = det_signals(db, **{s.name: 1 for s in db.get_message_by_name("AscDetection").signals
                                   if s.length == 1})
    out, c = ffi.new("tvid_can_detection_t *"), ffi.new("uint8_t *")
    assert lib.tvid_can_decode_detection(c_frame(ffi, 214, m.encode(values)), BASE, ASC, c, out) == \
        lib.TVID_CAN_OK
    assert [out.raw, out.confirmed, out.band_valid, out.flags] == [255, 255, 255, 255]
    d = ffi.new("tvid_can_detection_t *", {"flags": 255})
    f = ffi.new("tvid_can_frame_t *")
    assert lib.tvid_can_encode_detection(f, BASE, ASC, 0, d) == lib.TVID_CAN_OK
    assert m.decode(frame_bytes(f))["Converging"] == 1


def test_health_boundaries_both_ways(db, codec):
    ffi, lib = codec
    m = db.get_message_by_name("AscHealth")
    for state in range(4):
        for n, (rej, lost, dup) in enumerate([(0, 0, 0), (255, 255, 255), (255, 0, 0), (0, 255, 0),
                                               (0, 0, 255), (1, 128, 254)]):
            code = CODES[n]
            h = ffi.new("tvid_can_health_t *", {"state": state, "rejected": rej, "lost": lost,
                                                "duplicate": dup})
            f = ffi.new("tvid_can_frame_t *")
            assert lib.tvid_can_encode_health(f, BASE, ASC, code, h) == lib.TVID_CAN_OK
            assert f.id == m.frame_id == 215
            got = m.decode(frame_bytes(f))
            assert str(got["State"]) == ("WAITING", "ESTIMATING", "STALE", "INPUT_REJECTED")[state]
            assert (got["RejectedFrames"], got["LostSamples"], got["DuplicateFrames"]) == (rej, lost, dup)
            assert (got["NodeId"], got["MessageCode"], got["ServiceCode"]) == (ASC, code, 0)
            assert str(got["DataType"]) == "UCHAR4"
            data = m.encode({**header(ASC, 16, code), "State": state, "RejectedFrames": rej,
                             "LostSamples": lost, "DuplicateFrames": dup})
            out, c = ffi.new("tvid_can_health_t *"), ffi.new("uint8_t *")
            assert lib.tvid_can_decode_health(c_frame(ffi, 215, data), BASE, ASC, c, out) == lib.TVID_CAN_OK
            assert (out.state, out.rejected, out.lost, out.duplicate, c[0]) == (state, rej, lost, dup, code)
    for state in (4, 5, 128, 255):  # undefined states: refused both ways
        data = m.encode({**header(ASC, 16, 0), "State": state, "RejectedFrames": 0, "LostSamples": 0,
                         "DuplicateFrames": 0}, strict=False)
        out, c = ffi.new("tvid_can_health_t *"), ffi.new("uint8_t *")
        assert lib.tvid_can_decode_health(c_frame(ffi, 215, data), BASE, ASC, c, out) == lib.TVID_CAN_ERR_VALUE
        h = ffi.new("tvid_can_health_t *", {"state": state})
        assert lib.tvid_can_encode_health(ffi.new("tvid_can_frame_t *"), BASE, ASC, 0, h) == \
            lib.TVID_CAN_ERR_VALUE


def test_uchar4_header_rejections(db, codec):
    ffi, lib = codec
    out_d, out_h, c = ffi.new("tvid_can_detection_t *"), ffi.new("tvid_can_health_t *"), ffi.new("uint8_t *")
    m, values = det_signals(db)
    good_d = m.encode(values)
    good_h = db.get_message_by_name("AscHealth").encode(
        {**header(ASC, 16, 0), "State": 1, "RejectedFrames": 0, "LostSamples": 0, "DuplicateFrames": 0})
    for frame_id, good, decode, out in ((214, good_d, lib.tvid_can_decode_detection, out_d),
                                        (215, good_h, lib.tvid_can_decode_health, out_h)):
        assert decode(c_frame(ffi, frame_id, good), BASE, ASC, c, out) == lib.TVID_CAN_OK
        other = 215 if frame_id == 214 else 214          # the other UCHAR4 message
        assert decode(c_frame(ffi, other, good), BASE, ASC, c, out) == lib.TVID_CAN_ERR_ID
        assert decode(c_frame(ffi, 210, good), BASE, ASC, c, out) == lib.TVID_CAN_ERR_ID
        assert decode(c_frame(ffi, frame_id | lib.TVID_CAN_FLAG_RTR, good), BASE, ASC, c, out) == \
            lib.TVID_CAN_ERR_RTR
        assert decode(c_frame(ffi, frame_id, good, 7), BASE, ASC, c, out) == lib.TVID_CAN_ERR_LENGTH
        for i, ok, err in ((1, 16, lib.TVID_CAN_ERR_DATA_TYPE), (2, 0, lib.TVID_CAN_ERR_SERVICE),
                           (0, ASC, lib.TVID_CAN_ERR_NODE)):
            for v in (0, 2, 16, 20, 255):
                data = bytearray(good)
                data[i] = v
                s = decode(c_frame(ffi, frame_id, data), BASE, ASC, c, out)
                assert s == (lib.TVID_CAN_OK if v == ok else err), (frame_id, i, v)
        # a UCHAR4 frame is no FLOAT frame
        assert c_decode_float(ffi, lib, c_frame(ffi, frame_id, good), ASC)[0] == lib.TVID_CAN_ERR_ID


def test_id_base_shift(codec):
    ffi, lib = codec
    assert lib.TVID_CAN_ID_SPAN == 21                  # the innovation frames end at base + 21
    assert lib.tvid_can_base_check(2026) == lib.TVID_CAN_OK
    assert lib.tvid_can_base_check(2027) == lib.TVID_CAN_ERR_ARGUMENT
    f = ffi.new("tvid_can_frame_t *")
    assert lib.tvid_can_encode_float(f, 1000, lib.TVID_CAN_MSG_U, PLANT, 0, 1.0) == lib.TVID_CAN_OK
    assert f.id == 1001
    msg = ffi.new("tvid_can_msg_t *")
    assert lib.tvid_can_classify(1000, 1015, msg) == lib.TVID_CAN_OK and msg[0] == lib.TVID_CAN_MSG_HEALTH
    assert lib.tvid_can_classify(1000, 215, msg) == lib.TVID_CAN_ERR_ID
    assert lib.tvid_can_classify(1000, 1019, msg) == lib.TVID_CAN_OK and msg[0] == lib.TVID_CAN_MSG_SIGMA_OMEGA
    assert lib.tvid_can_classify(1000, 1020, msg) == lib.TVID_CAN_OK and msg[0] == lib.TVID_CAN_MSG_INNOV
    assert lib.tvid_can_classify(1000, 1021, msg) == lib.TVID_CAN_OK and msg[0] == lib.TVID_CAN_MSG_VERDICT
    assert lib.tvid_can_classify(1000, 1022, msg) == lib.TVID_CAN_ERR_ID


def verdict_signals(db, **values):
    m = db.get_message_by_name("AscVerdict")
    sig = {s.name: 0 for s in m.signals}
    sig.update(header(ASC, 16, 0))
    sig["VerdictSource"] = 255
    sig.update(values)
    return m, sig


def verdict_rule(sig) -> bool:
    """The rules of tvid_can_verdict_t (tvid_can.h), on cantools' signal values."""
    valid, raw, conf, now = (sig[n] for n in VERDICT_INNOV)
    det, vnow = sig["VerdictDetected"], sig["VerdictNow"]
    src = sig["VerdictSource"]
    return ((not raw or valid) and (not now or (conf and raw)) and sig["InnovDirection"] <= 7
            and (valid or sig["InnovDirection"] == 0) and (src <= 7 or src in (128, 255))
            and ((src == 255) == (not det)) and (src != 128 or conf) and (not vnow or det))


def test_verdict_dbc_layout_and_value_table(db, codec):
    ffi, lib = codec
    m = db.get_message_by_name("AscVerdict")
    bit = {s.name: s.start for s in m.signals if s.length == 1}
    macros = ["VALID", "RAW", "CONFIRMED", "CONFIRMED_NOW"]
    for i, (name, macro) in enumerate(zip(VERDICT_INNOV, macros)):
        assert bit[name] == 32 + i and getattr(lib, "TVID_CAN_INNOV_" + macro) == 1 << i
    for i, (name, macro) in enumerate(zip(VERDICT_FLAGS, ["DETECTED", "NOW", "RETRIEVED"])):
        assert bit[name] == 56 + i and getattr(lib, "TVID_CAN_VERDICT_" + macro) == 1 << i
    assert lib.TVID_CAN_INNOV_DEFINED == 0x0F and lib.TVID_CAN_VERDICT_DEFINED == 0x07
    sig = {s.name: s for s in m.signals}
    assert (sig["InnovDirection"].start, sig["InnovDirection"].length) == (47, 8)
    assert (sig["VerdictSource"].start, sig["VerdictSource"].length) == (55, 8)
    choices = {int(k): str(v) for k, v in sig["VerdictSource"].choices.items()}
    assert choices == {**{i: f"Detector{i}" for i in range(lib.TVID_CAN_SOURCE_DETECTORS)},
                       lib.TVID_CAN_SOURCE_INNOV: "Innovation", lib.TVID_CAN_SOURCE_NONE: "None"}
    assert sig["InnovDirection"].maximum == lib.TVID_CAN_INNOV_DIRS - 1
    # every signal of both new messages is documented (CM_)
    for name in ("AscInnovation", "AscVerdict"):
        msg = db.get_message_by_name(name)
        assert msg.comment and all(s.comment for s in msg.signals), name


def test_verdict_both_ways(db, codec):
    """Every combination of the flag bits with each kind of source and some directions: cantools
    encode -> C decode and C encode -> cantools decode agree bit for bit where the rules hold;
    both C directions refuse (TVID_CAN_ERR_VALUE) exactly where they do not."""
    ffi, lib = codec
    n_ok = n_bad = 0
    for inn in range(16):
        for fl in range(8):
            for src in (0, 3, 7, 8, 127, 128, 129, 254, 255):
                for direction in (0, 1, 7, 8):
                    code = CODES[(inn + fl + src) % len(CODES)]
                    values = {**{n: (inn >> i) & 1 for i, n in enumerate(VERDICT_INNOV)},
                              **{n: (fl >> i) & 1 for i, n in enumerate(VERDICT_FLAGS)},
                              "InnovDirection": direction, "VerdictSource": src, "MessageCode": code}
                    m, sig = verdict_signals(db, **values)
                    ok = verdict_rule(sig)
                    data = m.encode(sig, strict=False)
                    assert data[4:] == bytes([inn, direction, src, fl])
                    out, c = ffi.new("tvid_can_verdict_t *"), ffi.new("uint8_t *")
                    s = lib.tvid_can_decode_verdict(c_frame(ffi, 221, data), BASE, ASC, c, out)
                    v = ffi.new("tvid_can_verdict_t *", {"innov": inn, "direction": direction, "source": src,
                                                         "flags": fl})
                    f = ffi.new("tvid_can_frame_t *")
                    se = lib.tvid_can_encode_verdict(f, BASE, ASC, code, v)
                    if ok:
                        n_ok += 1
                        assert s == lib.TVID_CAN_OK and se == lib.TVID_CAN_OK, status_name(ffi, lib, s)
                        assert (out.innov, out.direction, out.source, out.flags, c[0]) == (inn, direction, src, fl, code)
                        got = m.decode(frame_bytes(f), decode_choices=False)
                        assert got == sig and f.id == 221
                    else:
                        n_bad += 1
                        assert s == lib.TVID_CAN_ERR_VALUE and se == lib.TVID_CAN_ERR_VALUE, (inn, fl, src, direction)
    assert n_ok > 100 and n_bad > 1000
    # the reserved bits of bytes 4 and 7, one at a time over a valid frame: refused
    m, sig = verdict_signals(db)
    good = bytearray(m.encode(sig))
    out, c = ffi.new("tvid_can_verdict_t *"), ffi.new("uint8_t *")
    assert lib.tvid_can_decode_verdict(c_frame(ffi, 221, good), BASE, ASC, c, out) == lib.TVID_CAN_OK
    for byte, bits in ((4, range(4, 8)), (7, range(3, 8))):
        for b in bits:
            d = bytearray(good)
            d[byte] |= 1 << b
            assert lib.tvid_can_decode_verdict(c_frame(ffi, 221, d), BASE, ASC, c, out) == lib.TVID_CAN_ERR_VALUE
    # the source's value table decodes to its names
    m, sig = verdict_signals(db, InnovValid=1, InnovRaw=1, InnovConfirmed=1, InnovConfirmedNow=1,
                             VerdictDetected=1, VerdictNow=1, VerdictSource=128)
    assert str(m.decode(m.encode(sig))["VerdictSource"]) == "Innovation"
    assert str(m.decode(m.encode(verdict_signals(db)[1]))["VerdictSource"]) == "None"


def test_status_names_distinct(codec):
    ffi, lib = codec
    codes = [lib.TVID_CAN_OK, lib.TVID_CAN_ERR_ARGUMENT, lib.TVID_CAN_ERR_NONFINITE, lib.TVID_CAN_ERR_ID,
             lib.TVID_CAN_ERR_RTR, lib.TVID_CAN_ERR_LENGTH, lib.TVID_CAN_ERR_DATA_TYPE,
             lib.TVID_CAN_ERR_SERVICE, lib.TVID_CAN_ERR_NODE, lib.TVID_CAN_ERR_VALUE]
    assert len(set(codes)) == len(codes) and codes[0] == 0 and all(c < 0 for c in codes[1:])
    names = [status_name(ffi, lib, c) for c in codes]
    assert len(set(names)) == len(names) and "unknown status" not in names


# --- the host side's decoding (tvid.bus.protocol) against the DBC through cantools ------------

def test_health_state_names_are_the_dbc_value_table(db):
    from tvid.bus.protocol import Protocol
    choices = db.get_message_by_name("AscHealth").get_signal_by_name("State").choices
    proto = Protocol()
    assert proto.health_states == {int(v): str(name) for v, name in choices.items()}
    assert proto.health_states == {0: "WAITING", 1: "ESTIMATING", 2: "STALE", 3: "INPUT_REJECTED"}
    assert proto.state_name(2) == "STALE" and proto.state_name(None) == "-" and proto.state_name(9) == "9"


def test_health_and_detection_fields_match_cantools(db):
    from tvid.bus.protocol import Protocol
    m = db.get_message_by_name("AscHealth")
    for state, rej, lost, dup in ((0, 0, 0, 0), (3, 255, 1, 128), (2, 7, 255, 255)):
        data = m.encode({**header(ASC, 16, 9), "State": state, "RejectedFrames": rej, "LostSamples": lost,
                         "DuplicateFrames": dup})
        f = Protocol.health_fields(int.from_bytes(data[4:], "big"))
        assert (f["state"], f["rejected"], f["lost"], f["duplicates"]) == (state, rej, lost, dup)
    m = db.get_message_by_name("AscDetection")
    rng = random.Random(3)
    for _ in range(50):
        sig = {**header(ASC, 16, 1)}
        for i in range(8):
            for pat, _key in DET_BYTES:
                sig[pat.format(i)] = rng.randint(0, 1)
        for name in DET_FLAGS:
            sig[name] = rng.randint(0, 1)
        data = m.encode(sig, strict=False)
        f = Protocol.detection_fields(int.from_bytes(data[4:], "big"))
        for pat, key in DET_BYTES:
            assert f[key] == sum(sig[pat.format(i)] << i for i in range(8))
        assert f["flags"] == sum(sig[name] << i for i, name in enumerate(DET_FLAGS))
        assert (f["gains_valid"], f["stale"], f["bridged"]) == (sig["GainsValid"], sig["Stale"], sig["Bridged"])


def test_health_counter_unwrapping_recovers_exact_counts():
    from tvid.bus.protocol import HealthCounts
    rng = random.Random(7)
    hc, exact = HealthCounts(), [0, 0, 0]
    for _ in range(2000):
        for i in range(3):
            exact[i] += rng.randint(0, 255)          # at most 255 between two health frames
        bits = (1 << 24) | (exact[0] & 255) << 16 | (exact[1] & 255) << 8 | (exact[2] & 255)
        hc.update(bits)
    assert [hc.totals[k] for k in ("rejected", "lost", "duplicates")] == exact and hc.state == 1
    hc.restart()                                      # a new firmware lifetime starts from 0
    hc.update((5 << 16) | (1 << 8) | 2)
    assert [hc.totals[k] for k in ("rejected", "lost", "duplicates")] == [exact[0] + 5, exact[1] + 1, exact[2] + 2]


def test_candump_lines_round_trip():
    from tvid.bus.candump import format_frame, parse_line
    for ident, data, ext in ((0x0C8, bytes.fromhex("0A02000542280000"), False), (0x1ABCDEF, b"", True),
                             (0x7FF, b"\x01", False)):
        line = format_frame(ident, data, 1_700_000_000_123_456, "vcan0", ext)
        m = parse_line(line.rstrip("\n").encode())
        assert (m.arbitration_id, bytes(m.data), m.is_extended_id) == (ident, data, ext)
        assert line.startswith("(1700000000.123456) vcan0 ") and m.timestamp == 1700000000.123456


def test_verdict_fields_and_source_names_match_cantools(db):
    """tvid.bus.protocol's fast path for AscVerdict (and its AscInnovation kind) against cantools'
    decoding of the DBC; the source names from the DBC's value table; the ids a monitor passes;
    the bus load with the optional frames."""
    from tvid.bus.protocol import SOURCE_INNOV, SOURCE_NONE, Protocol
    proto = Protocol()
    m = db.get_message_by_name("AscVerdict")
    rng = random.Random(11)
    for _ in range(200):
        sig = {**header(ASC, 16, rng.randint(0, 255)), "InnovDirection": rng.randint(0, 7),
               "VerdictSource": rng.choice([0, 5, 7, 128, 255])}
        sig.update({n: rng.randint(0, 1) for n in VERDICT_INNOV + VERDICT_FLAGS})
        data = m.encode(sig, strict=False)
        f = Protocol.verdict_fields(int.from_bytes(data[4:], "big"))
        names = dict(zip(VERDICT_INNOV + VERDICT_FLAGS, ("innov_valid", "innov_raw", "innov_confirmed",
                                                          "innov_confirmed_now", "detected", "detected_now",
                                                          "retrieved")))
        assert all(f[k] == sig[n] for n, k in names.items())
        assert (f["direction"], f["source"]) == (sig["InnovDirection"], sig["VerdictSource"])
        o = proto.decode_output(221, data)
        assert o.kind == "verdict" and o.value is None and o.code == sig["MessageCode"]
    t = db.get_message_by_name("AscInnovation").encode({**header(ASC, 2, 4), "innov_stat": 7.25})
    o = proto.decode_output(220, t)
    assert (o.kind, o.value, o.code) == ("innov_stat", 7.25, 4)
    assert (SOURCE_INNOV, SOURCE_NONE) == (128, 255)
    assert proto.source_name(SOURCE_INNOV) == "Innovation" and proto.source_name(SOURCE_NONE) == "None"
    assert proto.source_name(1, ["MA-Ke", "MA-Kedot"]) == "MA-Kedot" and proto.source_name(3) == "Detector3"
    assert proto.source_name(None) == "-"
    assert set(proto.all_output_ids) == set(range(210, 222)) and set(proto.output_ids) == set(range(210, 216))
    per = 135 * 100 / 1e6
    assert proto.bus_load() == pytest.approx(8 * per)
    assert proto.bus_load(innov=True) == pytest.approx(10 * per)
    assert proto.bus_load(ft=True, sigma=True, innov=True) == pytest.approx(15 * per)
