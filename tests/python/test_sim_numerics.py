# SPDX-License-Identifier: MIT
"""tvid.sim.numerics: its elementary functions against mpmath (an oracle not written here), and
the guards that keep numpy's vectorised transcendental functions and reductions, whose last
bits follow the CPU, out of every simulation."""
import ast
import math
from pathlib import Path

import mpmath as mp
import numpy as np
import pytest

import tvid.sim
from sim_cases import digest, mixed_batch
from tvid.sim import numerics as nm
from tvid.sim.cohort import COHORT_SPECS, Cohort
from tvid.sim.plant import simulate

SIM_DIR = Path(tvid.sim.__file__).parent
_rng = np.random.default_rng(20261225)


def _points(lo, hi, n, signed=True):
    mag = np.exp(_rng.uniform(math.log(lo), math.log(hi), n))
    return mag * (_rng.choice([-1.0, 1.0], n) if signed else 1.0)


# function, mpmath's, sample points, error bound in ulp (tvsim_math.h's table)
ACCURACY = {
    "exp": (nm.exp, mp.exp, np.r_[_points(1e-20, 700, 600), _rng.uniform(-745, 709, 300)], 2),
    "expm1": (nm.expm1, mp.expm1, np.r_[_points(1e-300, 700, 600), _rng.uniform(-2, 2, 300)], 3),
    "log": (nm.log, mp.log, np.r_[_points(1e-300, 1e300, 600, False), _rng.uniform(0.5, 2, 300),
                                  _points(1e-310, 1e-300, 50, False)], 2),
    "sin": (nm.sin, mp.sin, np.r_[_points(1e-10, 1e8, 600), _rng.uniform(-10, 10, 300)], 2),
    "cos": (nm.cos, mp.cos, np.r_[_points(1e-10, 1e8, 600), _rng.uniform(-10, 10, 300)], 2),
    "sinh": (nm.sinh, mp.sinh, np.r_[_points(1e-20, 710, 600), _rng.uniform(-3, 3, 300)], 3),
    "cosh": (nm.cosh, mp.cosh, np.r_[_points(1e-20, 710, 600), _rng.uniform(-3, 3, 300)], 3),
}


@pytest.mark.parametrize("name", ACCURACY)
def test_elementary_functions_are_within_their_bound_of_mpmath(name):
    f, ref, x, bound = ACCURACY[name]
    y = f(x)
    with mp.workprec(200):
        for xi, yi in zip(x.tolist(), y.tolist()):
            r = ref(mp.mpf(xi))
            rf = float(r)
            if math.isinf(rf):
                assert yi == rf, xi
                continue
            err = abs(mp.mpf(yi) - r)
            # sin/cos near a zero of theirs: the bound is 2^-60 absolute (tvsim_math.h)
            absolute_ok = name in ("sin", "cos") and err <= mp.mpf(2) ** -60
            assert absolute_ok or err <= bound * mp.mpf(math.ulp(rf)), (name, xi, yi, rf)


def test_special_values_and_the_domain():
    inf, nan = math.inf, math.nan
    assert nm.exp(inf) == inf and nm.exp(-inf) == 0.0 and nm.exp(-746.0) == 0.0
    assert nm.exp(0.0) == 1.0 and nm.expm1(0.0) == 0.0 and nm.expm1(-inf) == -1.0
    assert nm.log(1.0) == 0.0 and nm.log(0.0) == -inf and nm.log(inf) == inf
    assert math.isnan(nm.log(-1.0))
    assert nm.sin(0.0) == 0.0 and nm.cos(0.0) == 1.0 and nm.sinh(0.0) == 0.0 and nm.cosh(0.0) == 1.0
    for f in (nm.exp, nm.expm1, nm.log, nm.sin, nm.cos, nm.sinh, nm.cosh):
        assert math.isnan(f(nan))
    # beyond the exact reduction the trigonometric functions refuse (NaN), not guess
    assert math.isnan(nm.sin(1.1e8)) and math.isnan(nm.cos(-inf)) and not math.isnan(nm.sin(1.0e8))
    # shapes: scalar in, float out; arrays keep their shape
    assert isinstance(nm.exp(1.0), float) and nm.exp(np.zeros((2, 3))).shape == (2, 3)


def test_sums_are_compensated_in_index_order():
    """csum is Neumaier's sum in index order: within eps |sum| + n eps^2 sum|x| of the exact
    sum (math.fsum is correctly rounded: the oracle), and on a sum that cancels, where a plain
    left-to-right sum loses everything, exact."""
    eps = np.finfo(np.float64).eps
    x = _rng.standard_normal(10001) * 10.0 ** _rng.integers(-8, 8, 10001)
    exact = math.fsum(x.tolist())
    bound = eps * abs(exact) + x.size * eps * eps * math.fsum(np.abs(x).tolist())
    assert abs(nm.csum(x) - exact) <= bound
    assert abs(nm.dot(x, x) - math.fsum((x * x).tolist())) <= 2 * eps * math.fsum((x * x).tolist())
    assert nm.csum(np.array([1e16, 1.0, -1e16])) == 1.0 != sum([1e16, 1.0, -1e16])
    assert nm.var(x) == pytest.approx(float(np.var(x)), rel=1e-12)
    assert nm.csum(np.zeros(0)) == 0.0 and nm.mean(np.array([2.0, 4.0])) == 3.0


def test_kernels_refuse_bad_arguments():
    one = np.ones(3)
    with pytest.raises(ValueError, match="delay is below one sample"):
        nm.closed_loop(one, None, np.zeros((3, 4)), (one, one, one, one), np.array([1, 0, 1]))
    with pytest.raises(ValueError, match="one value per sample"):
        nm.closed_loop(one, None, np.zeros((2, 4)), (one, one, one, one), np.ones(3))
    with pytest.raises(ValueError, match="out of range"):
        nm.fourier_series(8, np.array([8]), np.ones(1), np.ones(1))     # bin = n
    with pytest.raises(ValueError, match="out of range"):
        nm.iir(np.ones(9), [1.0], one)                                   # order above 8
    with pytest.raises(ValueError, match="one length"):
        nm.sum_of_sines(one, [1.0], [1.0, 2.0], [0.0])


# --- the guards ------------------------------------------------------------------------------
# numpy functions whose float64 results may follow the CPU (SIMD dispatch) or the BLAS kernel.
VECTORISED = ("exp", "exp2", "expm1", "log", "log2", "log10", "log1p", "sin", "cos", "tan",
              "arcsin", "arccos", "arctan", "arctan2", "sinh", "cosh", "tanh", "arcsinh",
              "arccosh", "arctanh", "power", "float_power", "hypot", "sum", "mean", "std", "var",
              "nansum", "nanmean", "nanstd", "nanvar", "average", "dot", "vdot", "inner",
              "matmul", "einsum", "prod", "trapezoid", "convolve", "correlate", "polymul",
              "poly", "polyval")
REDUCING_METHODS = ("sum", "mean", "std", "var", "dot", "prod")
MODULES = ("numerics", "np", "numpy")          # module functions, not array methods
LIBM = ("exp", "expm1", "log", "log1p", "log2", "log10", "sin", "cos", "tan", "atan", "atan2",
        "asin", "acos", "sinh", "cosh", "tanh", "pow", "hypot", "erf", "erfc", "gamma", "lgamma")


def _raiser(name):
    def stand_in(*args, **kwargs):
        raise AssertionError(f"numpy.{name} feeds a simulation")
    return stand_in


def test_no_vectorised_transcendental_or_reduction_feeds_a_simulation(monkeypatch):
    """The simulator and the cohorts run with numpy's vectorised functions replaced by stand-ins
    that raise, and give the same bits as with them: none of them feeds a result."""
    pairs = mixed_batch()
    want = [digest(simulate(sc, pp)) for sc, pp in pairs]
    want_p = [[p.as_dict() for p in Cohort(s, spec=n).participants] for s in (1, 2) for n in COHORT_SPECS]
    for name in VECTORISED:
        monkeypatch.setattr(np, name, _raiser(name))
    monkeypatch.setattr(np, "fft", None)
    monkeypatch.setattr(np, "linalg", None)
    assert [digest(simulate(sc, pp)) for sc, pp in pairs] == want
    assert [[p.as_dict() for p in Cohort(s, spec=n).participants] for s in (1, 2) for n in COHORT_SPECS] == want_p


def _forbidden(tree):
    """(line, what) of every use in the tree of a call whose result may follow the CPU."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.MatMult):
            found.append((node.lineno, "@"))
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name):
            mod, attr = node.value.id, node.attr
            if mod in ("np", "numpy") and (attr in VECTORISED or attr in ("fft", "linalg")):
                found.append((node.lineno, f"{mod}.{attr}"))
            if mod in ("math", "cmath") and attr in LIBM:
                found.append((node.lineno, f"{mod}.{attr}"))
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and \
                node.func.attr in REDUCING_METHODS and not (
                    isinstance(node.func.value, ast.Name) and node.func.value.id in MODULES):
            found.append((node.lineno, f".{node.func.attr}()"))
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            names = [a.name for a in node.names] + [getattr(node, "module", None) or ""]
            if any(n.split(".")[0] == "scipy" for n in names):
                found.append((node.lineno, "scipy"))
    return found


def test_the_simulator_source_calls_no_machine_dependent_arithmetic():
    """What the stand-ins cannot catch (array methods, the @ operator, libm through math):
    none of it in the simulator's modules but numerics.py, which holds the replacements."""
    mods = sorted(p for p in SIM_DIR.glob("*.py") if p.name not in ("numerics.py", "_build.py"))
    assert {p.name for p in mods} >= {"plant.py", "cohort.py"}
    bad = {p.name: _forbidden(ast.parse(p.read_text())) for p in mods}
    assert not any(bad.values()), bad


def test_the_guard_sees_what_it_forbids():
    src = ("import scipy.signal\ny = np.exp(x)\nz = a @ b\nw = x.mean()\nv = math.log(2)\n"
           "n = np.fft.irfft(X)\nok = numerics.mean(x) + math.sqrt(2.0) + np.cumsum(x)\n")
    assert sorted(w for _, w in _forbidden(ast.parse(src))) == sorted(
        ["scipy", "np.exp", "@", ".mean()", "math.log", "np.fft"])
