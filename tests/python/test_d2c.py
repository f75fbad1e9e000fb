# SPDX-License-Identifier: MIT
"""Inverse ZOH against oracles not written here (scipy, mpmath).

Double: 10,000 random stable continuous systems (complex pairs, real distinct,
nearly repeated real poles) are discretised by scipy.signal.cont2discrete (state
space: its matrix exponential) and brought back by tvid.d2c. The discrete
transfer function is read off (Ad, Bd) by trace, determinant and adjugate:
cont2discrete's own tf route goes through np.poly of eigenvalues and by itself
loses up to 3e-9 on slow, nearly repeated poles. mpmath's 40-digit matrix
logarithm of the very same theta then bounds the library's own error.
Float: theta rounded to float32, against scipy's logm of the augmented discrete
system on those float32 coefficients, so only the float arithmetic is measured.
"""
import numpy as np
import pytest
import scipy.linalg
import scipy.signal

import tvid

T = 0.01
N_SYSTEMS = 10_000
FIELDS = ("a1c", "a2c", "b0c", "b1c", "Ke", "Kedot", "zeta", "omega")


def random_systems(n, seed=2018):
    """Continuous (b0c, b1c, a1c, a2c) with pilot-like gains and three pole families."""
    rng = np.random.default_rng(seed)
    kind = np.arange(n) % 3
    ke = 10 ** rng.uniform(np.log10(0.02), np.log10(0.5), n)
    tl = 10 ** rng.uniform(-1, np.log10(2.0), n)
    omega = 10 ** rng.uniform(0, np.log10(60.0), n)
    zeta = rng.uniform(0.05, 0.95, n)
    s1 = 10 ** rng.uniform(-1, np.log10(200.0), n)
    s2 = 10 ** rng.uniform(-1, np.log10(200.0), n)
    sep = 10 ** rng.uniform(-7, -3, n)
    a1c = np.where(kind == 0, 2 * zeta * omega, np.where(kind == 1, s1 + s2, 2 * s1))
    a2c = np.where(kind == 0, omega ** 2, np.where(kind == 1, s1 * s2, s1 * s1 * (1 - sep * sep)))
    return kind, ke * tl * a2c, ke * a2c, a1c, a2c


def zoh_theta(b0c, b1c, a1c, a2c):
    """theta of the ZOH equivalents (arrays of systems): observable form, the matrix exponential
    of [[Ac, Bc], [0, 0]] T that scipy.signal.cont2discrete takes (scipy.linalg.expm, batched),
    then H(z) = C adj(zI - Ad) Bd / det(zI - Ad) with C = (1 0)."""
    m = np.zeros((len(a1c), 3, 3))
    m[:, 0, 0], m[:, 0, 1], m[:, 1, 0] = -a1c, 1.0, -a2c
    m[:, 0, 2], m[:, 1, 2] = b0c, b1c
    e = scipy.linalg.expm(m * T)
    ad, bd = e[:, :2, :2], e[:, :2, 2]
    a1 = -(ad[:, 0, 0] + ad[:, 1, 1])
    a2 = ad[:, 0, 0] * ad[:, 1, 1] - ad[:, 0, 1] * ad[:, 1, 0]
    return np.column_stack([a1, a2, bd[:, 0], -ad[:, 1, 1] * bd[:, 0] + ad[:, 0, 1] * bd[:, 1]])


@pytest.fixture(scope="module")
def systems():
    kind, b0c, b1c, a1c, a2c = random_systems(N_SYSTEMS)
    thetas = zoh_theta(b0c, b1c, a1c, a2c)
    truth = np.column_stack([a1c, a2c, b0c, b1c, b1c / a2c, b0c / a2c, a1c / (2 * np.sqrt(a2c)), np.sqrt(a2c)])
    return kind, thetas, truth


def _continuous(lg, theta):
    """(a1c a2c b0c b1c Ke Kedot zeta omega) from log([[Ad, Bd], [0, 1]])/T of the companion
    realisation (rows of systems): den = det(sI - Ac), num = C adj(sI - Ac) Bc, C = (b0 b1)."""
    a, bc, c = lg[:, :2, :2], lg[:, :2, 2], theta[:, 2:4]
    a1c = -(a[:, 0, 0] + a[:, 1, 1])
    a2c = a[:, 0, 0] * a[:, 1, 1] - a[:, 0, 1] * a[:, 1, 0]
    b0c = np.sum(c * bc, axis=1)
    adj_b = np.column_stack([-a[:, 1, 1] * bc[:, 0] + a[:, 0, 1] * bc[:, 1],
                             a[:, 1, 0] * bc[:, 0] - a[:, 0, 0] * bc[:, 1]])
    b1c = np.sum(c * adj_b, axis=1)
    return np.column_stack([a1c, a2c, b0c, b1c, b1c / a2c, b0c / a2c, a1c / (2 * np.sqrt(a2c)), np.sqrt(a2c)])


def _companion(theta):
    m = np.zeros((len(theta), 3, 3))
    m[:, 0, 0], m[:, 0, 1], m[:, 0, 2], m[:, 1, 0], m[:, 2, 2] = -theta[:, 0], -theta[:, 1], 1.0, 1.0, 1.0
    return m


def logm_oracle(theta):
    """Continuous model from scipy's logm of [[Ad, Bd], [0, 1]] (companion realisation)."""
    th = np.asarray(theta, dtype=float).reshape(1, 4)
    lg = np.real(scipy.linalg.logm(_companion(th)[0])) / T
    return _continuous(lg[None], th)[0]


def logm_oracle_many(thetas):
    """logm_oracle of many theta: the logarithm through numpy's batched eigendecomposition,
    V diag(log lambda) V^-1, where V is well conditioned (error ~ eps cond(V)), scipy's logm
    where it is not (nearly repeated poles)."""
    th = np.asarray(thetas, dtype=float)
    lam, v = np.linalg.eig(_companion(th))
    good = np.linalg.cond(v) < 1e6
    lg = np.empty((len(th), 3, 3))
    vg = v[good]
    lg[good] = np.real(vg @ (np.log(lam[good].astype(complex))[:, :, None] * np.linalg.inv(vg))) / T
    out = np.empty((len(th), 8))
    out[good] = _continuous(lg[good], th[good])
    for i in np.flatnonzero(~good):
        out[i] = logm_oracle(th[i])
    return out


def as_row(r):
    return np.array([getattr(r, f) for f in FIELDS])


def test_design_test_vector():
    r = tvid.d2c((-1.91211305, 0.92427096, 0.04427659, -0.04318238), T)
    assert r.ok and r.valid == 7
    # The vector is given to 8 digits, so agreement is to ~1e-6 relative.
    np.testing.assert_allclose([r.Ke, r.Kedot, r.omega, r.zeta], [0.09, 0.036, 11.25, 0.35], rtol=3e-6)


def test_double_round_trip_10000(systems):
    kind, thetas, truth = systems
    worst = np.zeros((3, len(FIELDS)))
    for i in range(N_SYSTEMS):
        r = tvid.d2c(thetas[i], T)
        assert r.ok, (i, thetas[i], r.status_name)
        err = np.abs(as_row(r) - truth[i]) / np.abs(truth[i])
        worst[kind[i]] = np.maximum(worst[kind[i]], err)
    print("worst relative error (complex, real distinct, nearly repeated):\n", worst)
    # CPU-dependent inputs: the systems (10 ** x, np.power: AVX-512 dispatched) and their theta
    # (scipy's batched expm, BLAS) move in the last bits with the CPU, and the error is that
    # rounding times the inverse map's condition. Bound: 5x the measured worst (1.83e-10, the
    # same with NPY_DISABLE_CPU_FEATURES='X86_V3 X86_V4' and OPENBLAS_CORETYPE=Sandybridge).
    assert worst.max() <= 1e-9


def mpmath_oracle(theta):
    """40-digit inverse ZOH of theta itself: mpmath.logm of [[Ad, Bd], [0, 1]]."""
    import mpmath as mp    # a test dependency: its absence must fail, not skip
    mp.mp.dps = 40
    a1, a2, b0, b1 = (mp.mpf(float(x)) for x in theta)
    lg = mp.logm(mp.matrix([[-a1, -a2, 1], [1, 0, 0], [0, 0, 1]])) / T
    a1c = -(lg[0, 0] + lg[1, 1])
    a2c = lg[0, 0] * lg[1, 1] - lg[0, 1] * lg[1, 0]
    b0c = b0 * lg[0, 2] + b1 * lg[1, 2]
    b1c = b0 * (-lg[1, 1] * lg[0, 2] + lg[0, 1] * lg[1, 2]) + b1 * (lg[1, 0] * lg[0, 2] - lg[0, 0] * lg[1, 2])
    return np.array([float(x) for x in (a1c, a2c, b0c, b1c, b1c / a2c, b0c / a2c,
                                         a1c / (2 * mp.sqrt(a2c)), mp.sqrt(a2c))])


def test_double_against_40_digit_logm(systems):
    kind, thetas, _ = systems
    worst = 0.0
    for i in range(0, N_SYSTEMS, 50):     # 200 systems: mpmath is slow
        ref = mpmath_oracle(thetas[i])
        worst = max(worst, float(np.max(np.abs(as_row(tvid.d2c(thetas[i], T)) - ref) / np.abs(ref))))
    print(f"worst relative error against the exact inverse: {worst:.3g}")
    assert worst <= 1e-10


@pytest.mark.parametrize("precision, bound", [("double", 2e-15), ("float", 5e-7)])   # float: 2.94e-7
def test_pole_angle_over_the_upper_half_plane(precision, bound):
    """Complex pairs at every angle in (0, pi), through each range of the library's own
    arctangent (|tan th| <= tan(pi/8), up to tan(3 pi/8), beyond, and th > pi/2 where a1 > 0):
    omega and zeta of theta itself against mpmath, omega T = |ln z|, zeta = -ln|z|/|ln z|."""
    import mpmath as mp
    mp.mp.dps = 40
    worst = {"omega": 0.0, "zeta": 0.0}
    rng = np.random.default_rng(8)
    for th in np.linspace(0.02, np.pi - 0.02, 2000):
        r = rng.uniform(0.3, 0.999)
        theta = np.array((-2 * r * np.cos(th), r * r, 0.08, -0.07))
        if precision == "float":
            theta = theta.astype(np.float32).astype(np.float64)
        a1, a2 = mp.mpf(theta[0]), mp.mpf(theta[1])
        ang = mp.atan2(mp.sqrt(4 * a2 - a1 * a1), -a1)      # of the rounded theta
        ln_r = mp.log(a2) / 2
        mag = mp.sqrt(ln_r ** 2 + ang ** 2)
        got = tvid.d2c(theta, T, precision=precision)
        assert got.ok, (th, got.status_name)
        worst["omega"] = max(worst["omega"], float(abs(got.omega - mag / T) / (mag / T)))
        worst["zeta"] = max(worst["zeta"], float(abs(got.zeta + ln_r / mag) / abs(ln_r / mag)))
    print(f"pole angle sweep ({precision}), worst relative error:", worst)
    assert max(worst.values()) <= bound


def test_float_against_logm_10000(systems):
    kind, thetas, _ = systems
    th32 = thetas.astype(np.float32).astype(np.float64)
    disc = th32[:, 0] ** 2 - 4 * th32[:, 1]
    z_real_ok = (disc < 0) | (-th32[:, 0] - np.sqrt(np.abs(disc)) > 0)
    use = (th32[:, 1] > 0) & z_real_ok      # float32 rounding may move a pole off the positive axis
    ref = np.full((len(th32), 8), np.nan)
    ref[use] = logm_oracle_many(th32[use])
    worst = 0.0
    checked = 0
    for i in np.flatnonzero(use & np.all(np.isfinite(ref), axis=1) & (ref[:, 1] > 0)):
        r = tvid.d2c(th32[i], T, precision="float")
        assert r.ok, (i, th32[i], r.status_name)
        worst = max(worst, float(np.max(np.abs(as_row(r) - ref[i]) / np.abs(ref[i]))))
        checked += 1
    print(f"float: {checked} systems, worst relative error {worst:.3g}")
    assert checked >= 0.95 * N_SYSTEMS
    # README's claim; measured 4.23e-7 (x86-64, glibc). Invariant inputs: the verdict is on th32,
    # which a last-bit change of theta (CPU, BLAS) moves only at a float32 rounding tie (~2^-29
    # per coefficient); the float64 oracle's own error (~1e-15) is 8 orders below the bound.
    assert worst <= 5e-7


def test_logm_oracle_agrees_with_cont2discrete(systems):
    """The float test's oracles are checked against the double round trip, and the batched
    one against scipy's logm on every 97th system."""
    _, thetas, truth = systems
    sample = np.arange(0, N_SYSTEMS, 97)
    many = logm_oracle_many(thetas[sample])
    for j, i in enumerate(sample):
        one = logm_oracle(thetas[i])
        np.testing.assert_allclose(one, truth[i], rtol=1e-7)
        np.testing.assert_allclose(many[j], one, rtol=1e-9)


@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("theta, status, valid", [
    ((-1.85, 0.85, 0.08, -0.08), "TVID_ERR_INTEGRATOR", 1),      # paper theta0: poles 1 and 0.85
    ((1.5, 0.56, 0.04, -0.04), "TVID_ERR_POLE_NEGATIVE", 0),     # poles -0.7, -0.8
    ((-0.2, -0.48, 0.04, -0.04), "TVID_ERR_POLE_NEGATIVE", 0),   # poles 0.8, -0.6
    ((-0.9, 0.0, 0.04, -0.04), "TVID_ERR_POLE_ZERO", 0),
    ((-2.15, 1.14, 0.04, -0.04), "TVID_ERR_UNSTABLE_NM", 3),     # poles 1.2 and 0.95: a2c < 0
    ((float("nan"), 0.9, 0.04, -0.04), "TVID_ERR_ARGUMENT", 0),
    ((-1.9, float("inf"), 0.04, -0.04), "TVID_ERR_ARGUMENT", 0),
])
def test_domain_failures_are_flagged_never_nan(precision, theta, status, valid):
    lib = tvid.lib.backend.backend(precision)[1]
    r = tvid.d2c(theta, T, precision=precision)
    assert r.status == getattr(lib, status) and r.valid == valid and not r.ok
    row = as_row(r)
    assert np.all(np.isfinite(row))
    if not valid & 2:
        assert r.Ke == 0 and r.Kedot == 0
    if not valid & 4:
        assert r.zeta == 0 and r.omega == 0


@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("theta", [
    (-2 * 1.02 * np.cos(0.3), 1.02 ** 2, 0.05, -0.02),     # complex pair at |z| = 1.02: zeta < 0
    (-2 * np.cos(0.3), 1.0, 0.05, -0.02),                  # on the unit circle: zeta = 0
    (-(1.2 + 1.1), 1.2 * 1.1, 0.05, -0.02),                # real poles 1.2 and 1.1: zeta < -1
])
def test_unstable_nm_pair_is_flagged(precision, theta):
    """Both poles on or outside the unit circle give a2c > 0 but a1c <= 0: a finite omega and a
    zeta <= 0 of no neuromuscular system. Flagged (once reported fully valid): no NM bit,
    zeta = omega = 0, TVID_ERR_UNSTABLE_NM; the model and the gains stay valid."""
    lib = tvid.lib.backend.backend(precision)[1]
    r = tvid.d2c(theta, T, precision=precision)
    assert r.status == lib.TVID_ERR_UNSTABLE_NM and r.nm_unstable and not r.ok
    assert r.valid == lib.TVID_D2C_VALID_CT | lib.TVID_D2C_VALID_GAINS
    assert r.gains_valid and not r.nm_valid
    assert r.zeta == 0 and r.omega == 0
    assert r.a2c > 0 and r.a1c <= 0
    a1, a2, b0, b1 = theta
    rtol = 1e-12 if precision == "double" else 1e-5
    np.testing.assert_allclose(r.Ke, (b0 + b1) / (1 + a1 + a2), rtol=rtol)    # the DC gain
    np.testing.assert_allclose(r.Kedot, r.b0c / r.a2c, rtol=rtol)


@pytest.mark.parametrize("precision", ["double", "float"])
def test_stable_pair_next_to_the_unit_circle_is_valid(precision):
    r = tvid.d2c((-2 * 0.999 * np.cos(0.3), 0.999 ** 2, 0.05, -0.02), T, precision=precision)
    assert r.ok and r.nm_valid and r.gains_valid and not r.nm_unstable
    assert r.zeta > 0 and r.omega > 0


def test_bad_sample_time():
    assert tvid.d2c((-1.9, 0.92, 0.04, -0.04), 0.0).status == tvid.lib.backend.backend("double")[1].TVID_ERR_ARGUMENT
    assert tvid.d2c((-1.9, 0.92, 0.04, -0.04), -0.01).valid == 0
