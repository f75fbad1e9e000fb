# SPDX-License-Identifier: MIT
"""The bus node (libtvid/include/tvid/tvid_node.h) through cffi: frames in, bursts and counters out."""
import pytest

from tvid.lib import _libtvid_f32, _libtvid_f64


@pytest.mark.parametrize("mod", [_libtvid_f64, _libtvid_f32], ids=["f64", "f32"])
def test_node_rx_bursts_counters_finish(mod):
    ffi, lib = mod.ffi, mod.lib
    cfg = ffi.new("tvid_node_config_t *")
    lib.tvid_node_config_default(cfg)
    cfg.reorder = 2
    pn = ffi.new("tvid_py_node_t *")
    assert lib.tvid_py_node_init(pn, cfg) == lib.TVID_OK

    def rx(msg, code, v):
        f = ffi.new("tvid_can_frame_t[1]")
        assert lib.tvid_can_encode_float(f, 200, msg, 10, code, v) == lib.TVID_CAN_OK
        return lib.tvid_py_node_rx(pn, f, ffi.new("uint64_t[1]", [code * 10000]), 1)

    assert rx(lib.TVID_CAN_MSG_E, 0, 1.0) == 0 and rx(lib.TVID_CAN_MSG_U, 0, 0.5) == 6  # one burst at once
    assert [pn.out[i].id for i in range(6)] == list(range(210, 216)) and pn.out[5].data[3] == 0
    rx(lib.TVID_CAN_MSG_E, 0, 2.0)                       # a frame of a processed sample: duplicate
    rx(lib.TVID_CAN_MSG_E, 1, 1.0)                       # 1 never completes ...
    rx(lib.TVID_CAN_MSG_E, 2, 1.0)
    assert rx(lib.TVID_CAN_MSG_U, 2, 0.5) == 6           # ... so 2 waits in the window (R = 2)
    assert lib.tvid_py_node_finish(pn) == 12 and lib.tvid_py_node_finish(pn) == 12  # idempotent
    h, code = ffi.new("tvid_can_health_t *"), ffi.new("uint8_t *")
    assert lib.tvid_can_decode_health(ffi.addressof(pn.out, 11), 200, 20, code, h) == lib.TVID_CAN_OK
    assert (code[0], h.lost, h.duplicate) == (2, 1, 1) and pn.out[10].data[7] & lib.TVID_CAN_DET_BRIDGED
    c = lib.tvid_node_counters(ffi.addressof(pn, "node"))
    assert (c.frames, c.samples, c.bursts, c.lost, c.bridged, c.duplicate) == (6, 2, 2, 1, 1, 1)
    dst = ffi.new("tvid_can_frame_t[12]")
    assert lib.tvid_py_node_drain(pn, dst, 12) == 12 and pn.n_out == 0 and dst[6].id == 210


def test_node_ft_frames_foreign_unless_expected():
    """tvid.lib.node.Node with ft: a sample is e, u and ft (PlantFt from the DBC, fast path
    checked against cantools); without it PlantFt is foreign and the frames are unchanged."""
    import numpy as np

    from tvid.bus.protocol import Protocol
    from tvid.lib.node import Node

    proto = Protocol()
    m = proto.messages["PlantFt"]
    data = proto.ft_frame(7, 0.25)
    assert m.decode(data, decode_choices=False) == {"NodeId": 10, "DataType": 2, "ServiceCode": 0, "MessageCode": 7, "ft": 0.25}
    assert proto.ft_id == 202 and m.frame_id == 202
    rng = np.random.default_rng(3)
    plain, with_ft = Node(), Node(ft=True)
    out_plain, out_ft = [], []
    for k in range(400):
        fe, fu = proto.sample_frames(k, float(rng.normal()), float(rng.normal()))
        fft = proto.ft_frame(k, float(rng.normal()))
        for node, out in ((plain, out_plain), (with_ft, out_ft)):
            out += node.rx(proto.e_id, fe, k * 10000)
            out += node.rx(proto.ft_id, fft, k * 10000)
            if node is with_ft:
                assert len(out) == 6 * k          # e and ft alone do not complete a sample
            out += node.rx(proto.u_id, fu, k * 10000)
    assert out_plain == out_ft                     # ft carried, not used
    assert plain.counters["foreign"] == 400 and with_ft.counters["foreign"] == 0
    assert plain.counters["samples"] == with_ft.counters["samples"] == 400
    assert with_ft.ft and not plain.ft


def test_node_sigma_burst_against_cantools_and_the_pipeline(tv12f_run):
    """With Config(sigma=True) every burst is 10 frames, health last; cantools decodes the four
    sigma frames from the DBC to the float32 of the offline pipeline's sigma (same float32 inputs),
    Converging is the pipeline's flag, and the host's burst decoder reads the same."""
    import numpy as np

    import tvid
    from tvid.bus.links import RxFrame
    from tvid.bus.outputs import decode_outputs
    from tvid.bus.protocol import Protocol
    from tvid.lib.node import Node

    proto = Protocol()
    run = tv12f_run
    n = 700
    e32, u32 = run.e[:n].astype(np.float32), run.u[:n].astype(np.float32)
    node = Node(tvid.Config(sigma=True))
    frames = []
    for k in range(n):
        fe, fu = proto.sample_frames(k, float(e32[k]), float(u32[k]))
        assert node.rx(proto.e_id, fe, k * 10000) == []
        burst = node.rx(proto.u_id, fu, k * 10000)
        assert [i for i, _ in burst] == [210, 211, 212, 213, 216, 217, 218, 219, 214, 215]
        frames.append(burst)
    ref = tvid.Pipeline(tvid.Config(sigma=True)).run(e32.astype(float), u32.astype(float))
    names = ("sigma_Ke", "sigma_Kedot", "sigma_zeta_nm", "sigma_omega_nm")
    for k in (350, 500, 699):
        got = {i: proto.decode(i, d) for i, d in frames[k]}
        for j, name in enumerate(names):
            want = 0.0 if np.isnan(ref.sigma[k, j]) else ref.sigma[k, j]
            assert np.float32(got[216 + j][name]) == np.float32(want), (k, name)
        assert got[214]["Converging"] == int(ref.converging[k])
    rx = [RxFrame(0.0, 0.0, i, bytes(d), sample=k) for k, b in enumerate(frames) for i, d in b]
    dec = decode_outputs(proto, rx, n)
    assert dec.bursts == n and dec.stray == 0
    assert np.array_equal(dec.converging, ref.converging)
    ok = np.isfinite(ref.sigma[:, 0])
    assert ok.sum() > 300 and np.array_equal(dec.value("sigma_Ke")[ok], ref.sigma[ok, 0].astype(np.float32))
