"""Every admissibility bound of the grain-pair constants at its boundary: exactly at, just inside, just outside.

The rules (eqs. 19, 33; runtime/mechanics/admissibility.py): ``K_n > 0``, ``K_s >= 0``, ``G >= 0``
(and ``G_t >= 0`` for spheres), ``K_n K_s >= K_ns^2`` tested as ``|K_ns| <= sqrt(K_n) sqrt(K_s)
(1 + 1e-12)``.  Each verdict below is read off the rule by hand: the strict ``K_n > 0`` refuses 0
and -0.0 and accepts the smallest subnormal; the inclusive ``>= 0`` accepts 0 and -0.0 and refuses
the smallest negative subnormal; the semi-definite bound is inclusive up to 1e-12 relative.  The
same verdicts are checked where the rule is applied: ``contact_stiffness`` (refuses, naming the
rule), the inversion's ``inadmissible_constants`` (2-D) and ``inadmissible_3d`` (flag; continuum/models.py).
"""

import math

import numpy as np
import pytest

from grainmech.runtime.continuum import models
from grainmech.runtime.mechanics import admissibility as adm
from grainmech.runtime.mechanics.stiffness import contact_stiffness

TINY = 5e-324                       # the smallest positive subnormal double
RULE = {"k_n": "K_n > 0", "k_s": "K_s >= 0", "G": "G >= 0",
        "k_ns": "K_n K_s >= K_ns^2 (positive semi-definite contact stiffness)"}

# (K_n, K_s, K_ns, G) -> the rules broken, by hand
CASES = [
    # K_n > 0 (strict)
    ((0.0, 1.0, 0.0, 0.0), ["k_n"]),
    ((-0.0, 1.0, 0.0, 0.0), ["k_n"]),
    ((TINY, 1.0, 0.0, 0.0), []),
    ((-TINY, 1.0, 0.0, 0.0), ["k_n"]),
    ((math.nan, 1.0, 0.0, 0.0), ["k_n"]),            # not > 0
    # K_s >= 0 (inclusive)
    ((1.0, 0.0, 0.0, 0.0), []),
    ((1.0, -0.0, 0.0, 0.0), []),
    ((1.0, -TINY, 0.0, 0.0), ["k_s"]),
    ((1.0, TINY, 0.0, 0.0), []),
    # G >= 0 (inclusive)
    ((1.0, 1.0, 0.0, 0.0), []),
    ((1.0, 1.0, 0.0, -0.0), []),
    ((1.0, 1.0, 0.0, -TINY), ["G"]),
    ((1.0, 1.0, 0.0, TINY), []),
    # |K_ns| <= sqrt(K_n K_s) (1 + 1e-12): sqrt(4) sqrt(9) = 6 exactly
    ((4.0, 9.0, 6.0, 0.0), []),                       # at the bound: a rank-one D_c, admissible
    ((4.0, 9.0, -6.0, 0.0), []),
    ((4.0, 9.0, 6.0 * (1 + 0.5e-12), 0.0), []),      # inside the round-off allowance
    ((4.0, 9.0, -6.0 * (1 + 0.5e-12), 0.0), []),
    ((4.0, 9.0, 6.0 * (1 + 2e-12), 0.0), ["k_ns"]),  # beyond it
    ((4.0, 9.0, -6.0 * (1 + 2e-12), 0.0), ["k_ns"]),
    ((4.0, 9.0, 6.0 * (1 - 1e-15), 0.0), []),
    # K_s = 0: the bound is K_ns = 0 exactly
    ((4.0, 0.0, 0.0, 0.0), []),
    ((4.0, 0.0, TINY, 0.0), ["k_ns"]),
    ((4.0, 0.0, -TINY, 0.0), ["k_ns"]),
    # near the float limit: K_n K_s = 1e400 overflows, the rule does not (sqrt first)
    ((1e200, 1e200, 1e200, 0.0), []),
    ((1e200, 1e200, 1e200 * (1 + 2e-12), 0.0), ["k_ns"]),
    # a negative K_n or K_s breaks its own rule; the semi-definite test then compares with 0
    ((-1.0, 1.0, 0.0, 0.0), ["k_n"]),
    ((-1.0, 1.0, 0.5, 0.0), ["k_n", "k_ns"]),
    ((1.0, -1.0, 0.0, 0.0), ["k_s"]),
    # several at once
    ((0.0, -1.0, 0.0, -1.0), ["k_n", "k_s", "G"]),
]


def test_sqrt_products_at_the_bound_are_exact():
    # the hand verdicts above rely on sqrt(4) sqrt(9) = 6 and on 6 (1 + 2e-12) > 6 (1 + 1e-12) > 6 (1 + 0.5e-12)
    # after rounding (the products differ by ~6e-12, i.e. ~1e4 ulps of 6)
    assert math.sqrt(4.0) * math.sqrt(9.0) == 6.0
    assert 6.0 * (1 + 2e-12) > 6.0 * (1 + adm.PSD_RTOL) > 6.0 * (1 + 0.5e-12) > 6.0
    assert adm.PSD_RTOL == 1e-12


@pytest.mark.parametrize("consts,broken", CASES)
def test_rules_at_each_boundary(consts, broken):
    got = [name for name, bad, _ in adm.rules(*consts) if bool(bad)]
    assert got == broken
    assert adm.violations(*consts) == [RULE[b] for b in broken]


def test_rules_broadcast_over_contacts():
    # the same verdicts contact by contact (arrays), in the order of the rules
    cols = np.array([c for c, _ in CASES]).T
    out = {name: bad for name, bad, _ in adm.rules(*cols)}
    for i, (_, broken) in enumerate(CASES):
        assert [n for n in ("k_n", "k_s", "G", "k_ns") if out[n][i]] == broken, CASES[i]


# contact_stiffness refuses magnitudes above 1e30 before the rule (the range of its inputs), so the cases
# near the float limit are the rule's alone
@pytest.mark.parametrize("consts,broken", [c for c in CASES if not any(map(math.isnan, c[0]))
                                           and max(map(abs, c[0])) <= 1e30])
def test_contact_stiffness_refuses_exactly_what_the_rule_breaks(consts, broken):
    k_n, k_s, k_ns, G = consts
    if not broken:
        k = contact_stiffness(1, k_n, k_s, k_ns, G)
        assert (k.k_n[0], k.k_s[0], k.k_ns[0], k.G[0]) == consts
        return
    with pytest.raises(ValueError) as err:
        contact_stiffness(1, k_n, k_s, k_ns, G)
    # the first broken rule, in the order k_n, k_s, G, k_ns, is named
    assert err.value.args[0].startswith(f"{broken[0]}: the contact stiffness must satisfy {RULE[broken[0]]}")


@pytest.mark.parametrize("G_t,ok", [(0.0, True), (-0.0, True), (TINY, True), (-TINY, False)])
def test_twisting_stiffness_bound_of_spheres(G_t, ok):
    if ok:
        assert contact_stiffness(1, 1.0, 1.0, 0.0, 1.0, G_t=G_t, dim=3).G_t[0] == G_t
    else:
        with pytest.raises(ValueError, match=r"^G_t: the contact stiffness must satisfy G_t >= 0"):
            contact_stiffness(1, 1.0, 1.0, 0.0, 1.0, G_t=G_t, dim=3)


def _flags_2d(kind, values):
    return models.inadmissible_constants(kind, dict(zip(models.NAMES[2][kind], values)))


def test_2d_inversion_flags_at_each_boundary():
    for (k_n, k_s, k_ns, G), broken in CASES:
        if math.isnan(k_n):
            continue
        flags = _flags_2d("A", (k_n, k_s, k_ns, G))
        named = [f for f in flags]
        assert len(named) == len(broken), ((k_n, k_s, k_ns, G), flags)
        for b, text in zip(broken, named):
            assert text.endswith(RULE[b]), text
        flags_M = _flags_2d("C_M", (k_n, k_s, k_ns))          # the C^M kind has no G
        assert len(flags_M) == len([b for b in broken if b != "G"])
    # the words: the constant and its value, or the product against the square
    assert _flags_2d("C_M", (0.0, 1.0, 0.0)) == ["K_n^M = 0 breaks K_n > 0"]
    assert _flags_2d("C_m", (4.0, 9.0, 6.0 * (1 + 2e-12))) == [
        f"K_n^m K_s^m = {36.0:.6g} < K_ns^m^2 = {(6.0 * (1 + 2e-12)) ** 2:.6g}: {RULE['k_ns']}"]
    # an undetermined (NaN) constant is not judged, nor the semi-definite bound it enters
    assert _flags_2d("A", (math.nan, -1.0, 5.0, 0.0)) == ["K_s^g = -1 breaks K_s >= 0"]
    assert _flags_2d("A", (4.0, 9.0, math.nan, -TINY)) == [f"G = {-TINY:.6g} breaks G >= 0"]


@pytest.mark.parametrize("name", ["K_s^M", "K_s^g", "G", "G_t"])
def test_3d_inversion_flags_the_inclusive_bounds(name):
    # K_s, G, G_t >= 0: 0 and -0.0 pass, the smallest negative subnormal is flagged
    for v, flagged in ((0.0, False), (-0.0, False), (TINY, False), (-TINY, True), (math.nan, False)):
        got = models.inadmissible_3d({name: v})
        assert got == ([f"{name} = {v:.6g} breaks {name.split('^')[0]} >= 0"] if flagged else []), (name, v)


@pytest.mark.parametrize("name", ["K_n^M", "K_n^m", "K_n^g"])
def test_3d_inversion_flags_the_strict_normal_bound(name):
    for v, flagged in ((0.0, True), (-0.0, True), (TINY, False), (-TINY, True), (math.nan, False)):
        got = models.inadmissible_3d({name: v})
        assert got == ([f"{name} = {v:.6g} breaks K_n > 0"] if flagged else []), (name, v)


def test_an_infinite_stiffness_against_a_zero_one_is_judged_without_a_warning():
    # sqrt(inf) sqrt(0) = inf 0 is NaN: |K_ns| > NaN is False, so K_ns = 0 passes (as it must: 0 <= anything),
    # and the NaN is no floating-point warning (contact_stiffness refuses the infinity itself, as not finite)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert adm.violations(math.inf, 0.0, 0.0, 0.0) == []
        assert adm.violations(0.0, math.inf, 0.0, 0.0) == [RULE["k_n"]]
    with pytest.raises(ValueError, match="must be finite"):
        contact_stiffness(1, math.inf, 0.0)
