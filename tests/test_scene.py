"""Scene files (runtime/scene.py): validation, plans with their skips, runs, the density cache (harmonics as data).

Every expected number is obtained independently of the code under test: eq. (35) by hand,
Table 1 of the paper, or numerical quadrature of eqs. (29)-(31) written out in this file.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from helpers import CLOSED_FORM_SCENE

from grainmech.runtime.scenes import scene as sc

ROOT = Path(__file__).resolve().parent.parent
SCENES = ROOT / "runtime" / "scenes" / "examples"
SQRT3 = math.sqrt(3.0)
KN, KS = 17.5, 8.75  # the paper's runs (Section 4.1)


def _scene(tmp_path, name, text) -> Path:
    p = tmp_path / f"{name}.toml"
    p.write_text(text, encoding="utf-8")
    return p


def _shipped(name, tmp_path) -> sc.Scene:
    """A shipped scene, writing into tmp_path and caching into tmp_path/cache."""
    s = sc.load_scene(SCENES / f"{name}.toml")
    return replace(s, output=replace(s.output, dir=tmp_path / "out", cache_dir=tmp_path / "cache"))


def _M(result, source, kind):
    return np.array(result[source][kind]["matrix"])


# ---------------------------------------------------------------- independent references (quadrature)

_T = np.linspace(0.0, 2 * np.pi, 2048, endpoint=False)  # exact for trigonometric polynomials of degree < 2048


def _avg(f_t, xi_t):
    """<f> = int f xi dt by the periodic trapezoid rule, f_t [..., n]."""
    return np.sum(f_t * xi_t, axis=-1) * (2 * np.pi / _T.size)


def _n_s_K(k_n, k_s, k_ns):
    n = np.stack([np.cos(_T), np.sin(_T)])           # eq. (28)
    s = np.stack([-np.sin(_T), np.cos(_T)])
    K = (k_n * n[:, None] * n[None] + k_s * s[:, None] * s[None]
         + k_ns * (n[:, None] * s[None] + s[:, None] * n[None]))  # eq. (34), [2, 2, n]
    return n, K


def quad_C(k_n, k_s, k_ns, l2N_p, xi_t):
    """Eq. (29): C_ijkl = l^2 N_p <K_ik n_j n_l>, full index [2, 2, 2, 2]."""
    n, K = _n_s_K(k_n, k_s, k_ns)
    f = np.einsum("ikt,jt,lt->ijklt", K, n, n)
    return l2N_p * _avg(f, xi_t)


def C_M_of(C):
    """3x3 over (11, 22, 12), strain (e11, e22, 2 e12): entries of the minor-symmetrised tensor."""
    Cs = (C + C.transpose(1, 0, 2, 3) + C.transpose(0, 1, 3, 2) + C.transpose(1, 0, 3, 2)) / 4
    P = [(0, 0), (1, 1), (0, 1)]
    return np.array([[Cs[a + b] for b in P] for a in P])


def C_m_of(C):
    P = [(0, 0), (1, 1), (0, 1), (1, 0)]
    return np.array([[C[a + b] for b in P] for a in P])


def quad_A(k_n, k_s, k_ns, G, l2N_p, l4N_p, xi_t):
    """Eqs. (31a) + (31b) as the 8x8 matrix, rows (ijk), columns (lmn), order 111..222."""
    n, K = _n_s_K(k_n, k_s, k_ns)
    Ag = l4N_p / 4 * _avg(np.einsum("ilt,jt,kt,mt,nt->ijklmnt", K, n, n, n, n), xi_t)
    e = np.array([[0.0, 1.0], [-1.0, 0.0]])  # e_ij3
    Au = l2N_p * G * _avg(np.einsum("lm,ij,kt,nt->ijklmnt", e, e, n, n), xi_t)
    return (Ag + Au).reshape(8, 8)


def fourier_xi(c):
    xi = np.ones_like(_T)
    for m in (2, 4, 6):
        xi += c.get(f"a{m}", 0.0) * np.cos(m * _T) + c.get(f"b{m}", 0.0) * np.sin(m * _T)
    return xi / (2 * np.pi)


# ---------------------------------------------------------------- shipped scenes run and match

def test_paper_A_scene_C_M_matches_eq_35(tmp_path):
    r = sc.run_scene(_shipped("paper_A", tmp_path))
    C = _M(r, "identified", "C_M")
    # eq. (35) with l^2 N_p = 2 sqrt 3 (6 contacts of length d = 1 mm per cell of area sqrt 3 mm^2)
    l2 = 2 * SQRT3
    assert C[0, 0] == pytest.approx(l2 * (3 * KN + KS) / 8, rel=1e-9)  # 26.52 GPa
    assert C[0, 0] == pytest.approx(26.52, abs=0.005)
    assert C[0, 1] == pytest.approx(l2 * (KN - KS) / 8, rel=1e-9)
    assert C[2, 2] == pytest.approx(l2 * (KN + KS) / 8, rel=1e-9)
    # Table 1: assembly A has only boundary grains, so C^m and A vanish
    assert np.allclose(_M(r, "identified", "C_m"), 0, atol=1e-9)
    assert np.allclose(_M(r, "identified", "A"), 0, atol=1e-9)
    # Table 4 (A): the inversion of C^M returns the input constants
    assert r["inversion"]["C_M"]["constants"]["K_n^M"] == pytest.approx(KN, rel=1e-9)
    assert r["inversion"]["C_M"]["constants"]["K_s^M"] == pytest.approx(KS, rel=1e-9)
    for f in ("results.json", "results.md", "results.csv"):
        assert (tmp_path / "out" / f).is_file()
    assert json.loads((tmp_path / "out" / "results.json").read_text())["scene"] == "paper_A"


@pytest.mark.parametrize("name, frac, table1", [
    # Table 1 of the paper (GPa, printed to one decimal); frac: B and C have 3/4 and 2/3 of A's contacts
    ("B", 3 / 4, {(0, 0): 1.6, (1, 1): 6.6, (2, 2): 4.7, (3, 3): 2.2, (0, 1): 0.0}),
    ("C", 2 / 3, {(0, 0): 7.6, (1, 1): 8.8, (2, 2): 6.3, (3, 3): 7.6, (0, 1): -0.3}),
])
def test_paper_B_C_scenes_match_table_1(tmp_path, name, frac, table1):
    r = sc.run_scene(_shipped(f"paper_{name}", tmp_path))
    C = _M(r, "identified", "C_M")
    assert C[0, 0] == pytest.approx(frac * 2 * SQRT3 * (3 * KN + KS) / 8, rel=1e-9)
    Cm = _M(r, "identified", "C_m")
    for (i, j), v in table1.items():
        assert Cm[i, j] == pytest.approx(v, abs=0.051), (i, j)


def test_closed_form_fourier_scene_matches_quadrature(tmp_path):
    s = _shipped("closed_form_fourier", tmp_path)
    r = sc.run_scene(s)
    c = {"a2": 0.3, "b2": 0.1, "a4": 0.05}                      # the scene's coefficients
    xi = fourier_xi(c)
    l2 = l4 = 2 * SQRT3                                          # l = 1 mm, N_p = 2 sqrt 3
    C = quad_C(KN, KS, 0.0, l2, xi)
    assert np.allclose(_M(r, "closed_form", "C_M"), C_M_of(C), rtol=1e-10, atol=1e-10)
    assert np.allclose(_M(r, "closed_form", "C_m"), C_m_of(C), rtol=1e-10, atol=1e-10)
    assert np.allclose(_M(r, "closed_form", "A"), quad_A(KN, KS, 0.0, 1.0, l2, l4, xi), rtol=1e-10, atol=1e-10)
    # eq. (35) by hand plus the Fourier correction (quadrature of the a2, b2, a4 part of xi alone)
    corr = C_M_of(quad_C(KN, KS, 0.0, l2, xi - 1 / (2 * np.pi)))
    hand = l2 / 8 * np.array([[3 * KN + KS, KN - KS, 0], [KN - KS, 3 * KN + KS, 0], [0, 0, KN + KS]])
    assert np.allclose(_M(r, "closed_form", "C_M"), hand + corr, rtol=1e-10, atol=1e-10)
    # the inversion against the same density recovers the input constants (G = 1 kN mm)
    assert r["inversion"]["A"]["constants"]["G"] == pytest.approx(1.0, rel=1e-8)
    assert r["inversion"]["C_M"]["constants"]["K_n^M"] == pytest.approx(KN, rel=1e-9)


def test_closed_form_von_mises_scene_matches_quadrature(tmp_path):
    r = sc.run_scene(_shipped("closed_form_von_mises", tmp_path))
    kappa, t0 = 2.0, 0.3
    xi = np.exp(kappa * np.cos(2 * (_T - t0))) / (2 * np.pi * np.i0(kappa))
    l2 = l4 = 2 * SQRT3
    C = quad_C(KN, KS, 0.0, l2, xi)
    assert np.allclose(_M(r, "closed_form", "C_M"), C_M_of(C), rtol=1e-9, atol=1e-9)
    assert np.allclose(_M(r, "closed_form", "A"), quad_A(KN, KS, 0.0, 0.0, l2, l4, xi), rtol=1e-9, atol=1e-9)


def test_tridisperse_288_scene_below_voigt_bound(tmp_path):
    from grainmech.runtime.mechanics.contacts import find_contacts
    from grainmech.runtime.packing import tridisperse

    r = sc.run_scene(_shipped("tridisperse_288", tmp_path))
    asm = tridisperse(288, 2015, overlap=1e-2)  # the packing the scene (and the report) builds
    con = find_contacts(asm.centres, asm.radii, asm.cell)
    # affine (Voigt) C^M summed by hand over the contacts: (1/V) sum K_ik l_j l_l
    l = con.l
    L = np.linalg.norm(l, axis=1)
    n = l / L[:, None]
    s = np.stack([-n[:, 1], n[:, 0]], axis=1)
    K = KN * n[:, :, None] * n[:, None] + KS * s[:, :, None] * s[:, None]
    C = np.einsum("cik,cj,cl->ijkl", K, l, l) / asm.area
    aff = C_M_of(C)
    ident = _M(r, "identified", "C_M")
    assert np.linalg.eigvalsh(aff - (ident + ident.T) / 2).min() > -1e-9 * np.abs(aff).max()
    assert np.linalg.eigvalsh((ident + ident.T) / 2).min() > 0


# ---------------------------------------------------------------- closed-form-only scenes never import the solvers

@pytest.mark.parametrize("name, heavy", [
    ("closed_form_fourier", ("sympy", "jinja2")),      # committed module: no symbolic stack at all
    ("closed_form_von_mises", ("jinja2",)),            # validated and reduced to harmonics with sympy; no codegen
])
def test_closed_form_scene_never_imports_sparse_solvers(tmp_path, name, heavy):
    code = (
        "import sys\n"
        "from dataclasses import replace\n"
        "from pathlib import Path\n"
        "from grainmech.runtime.scenes import scene as sc\n"
        f"s = sc.load_scene({str(SCENES / (name + '.toml'))!r})\n"
        f"s = replace(s, output=replace(s.output, dir=Path({str(tmp_path / 'out')!r}), "
        f"cache_dir=Path({str(tmp_path / 'cache')!r})))\n"
        "r = sc.run_scene(s)\n"
        "assert 'closed_form' in r\n"
        f"bad = [m for m in ('scipy.sparse', 'scipy.sparse.linalg', 'grainmech.runtime.mechanics.identify', 'grainmech.runtime.mechanics.experiments') "
        f"+ {heavy!r} if m in sys.modules]\n"
        "print('LOADED', bad)\n")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60,
                         env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert out.returncode == 0, out.stderr
    assert "LOADED []" in out.stdout


# ---------------------------------------------------------------- plans: skips and their reasons

BASE_ASM = """
[assembly]
builder = "paper"
name = "B"
[contacts]
k_n = 17.5
k_s = {k_s}
k_ns = {k_ns}
G = {G}
[tensors]
wanted = {wanted}
"""

BASE_CF = CLOSED_FORM_SCENE


def _steps(tmp_path, text, name="s"):
    return {st.name: st for st in sc.plan(sc.load_scene(_scene(tmp_path, name, text)))}


def test_plan_closed_form_only_skips_assembly_and_solvers(tmp_path):
    st = _steps(tmp_path, BASE_CF)
    for name in ("build assembly", "contacts and fabric", "identification experiments"):
        assert st[name].status == "skip"
        assert "closed-form-only" in st[name].reason and "scipy.sparse" in st[name].reason
    assert st["closed form C_M (eqs. 29, 35)"].status == "run"


def test_plan_isotropic_density_uses_committed_module_and_skips_vrh(tmp_path):
    st = _steps(tmp_path, BASE_CF)
    assert st["derive density module"].status == "skip"
    assert "isotropic" in st["derive density module"].reason
    assert "closed_forms_2d.py" in st["derive density module"].reason
    assert st["VRH rotation average (Section 4.2)"].status == "skip"
    assert "rotation invariant" in st["VRH rotation average (Section 4.2)"].reason


def test_plan_C_M_only_runs_only_its_experiment(tmp_path):
    st = _steps(tmp_path, BASE_ASM.format(k_s=8.75, k_ns=0.0, G=0.0, wanted='["C_M"]'))
    assert st["experiment C_M (eq. 25)"].status == "run"
    for t, eq in (("C_m", 26), ("A", 27)):
        assert st[f"experiment {t} (eq. {eq})"].status == "skip"
        assert "not in [tensors] wanted" in st[f"experiment {t} (eq. {eq})"].reason
    assert st["closed form A (eq. 31)"].status == "skip"


def test_plan_G_zero_drops_A_u(tmp_path):
    st = _steps(tmp_path, BASE_ASM.format(k_s=8.75, k_ns=0.0, G=0.0, wanted='["A"]'))
    assert st["closed form A^u (eqs. 31b, 37)"].status == "skip"
    assert "G = 0" in st["closed form A^u (eqs. 31b, 37)"].reason
    st = _steps(tmp_path, BASE_ASM.format(k_s=8.75, k_ns=0.0, G=0.5, wanted='["A"]'))
    assert st["closed form A^u (eqs. 31b, 37)"].status == "run"


def test_plan_and_run_K_s_zero_G_zero_drop_rotations(tmp_path):
    text = BASE_ASM.format(k_s=0.0, k_ns=0.0, G=0.0, wanted='["C_M"]') + f'[output]\ndir = "{tmp_path / "o"}"\n'
    s = sc.load_scene(_scene(tmp_path, "rot", text))
    st = {x.name: x for x in sc.plan(s)}
    assert st["rotational DOFs"].status == "skip"
    assert "K_s = 0 and G = 0" in st["rotational DOFs"].reason
    r = sc.run_scene(s)
    assert r["identify_diagnostics"]["rotations"] is False        # identify really dropped them
    # B with K_s = 0: C^M_11 = 3/4 of eq. (35)'s 2 sqrt 3 (3 K_n)/8 (affine: every grain of C^M prescribed)
    assert _M(r, "identified", "C_M")[0, 0] == pytest.approx(0.75 * 2 * SQRT3 * 3 * 17.5 / 8, rel=1e-9)
    st = _steps(tmp_path, BASE_ASM.format(k_s=8.75, k_ns=0.0, G=0.0, wanted='["C_M"]'))
    assert st["rotational DOFs"].status == "run"


def test_plan_k_ns_zero_uses_the_pruned_kernels(tmp_path, monkeypatch):
    st = _steps(tmp_path, BASE_CF)
    p = st["prune k_ns terms"]
    assert p.status == "run"
    assert "C_M_no_kns" in p.reason
    # the run really calls the pruned kernel: make the full one unusable and run the scene
    import grainmech.generated.closed_forms_2d as iso

    def refuse(*a, **k):
        raise AssertionError("the full kernel was called although k_ns = 0")

    for name in ("C_M", "C_m", "A_g"):
        monkeypatch.setattr(iso, name, refuse)
    s = sc.load_scene(_scene(tmp_path, "prune", BASE_CF + f'[output]\ndir = "{tmp_path / "p"}"\n'))
    sc.run_scene(s)
    st = _steps(tmp_path, BASE_CF.replace("k_s = 5.0", "k_s = 5.0\nk_ns = 1.0"))
    assert st["prune k_ns terms"].status == "skip" and "needed" in st["prune k_ns terms"].reason


def test_plan_factorisation_shared_by_wanted_experiments(tmp_path):
    st = _steps(tmp_path, BASE_ASM.format(k_s=8.75, k_ns=0.0, G=0.0, wanted='["C_M", "C_m", "A"]'))
    assert "shared by C_M, C_m, A" in st["factorisation"].reason


def test_cli_plan_prints_skips_without_running(tmp_path, capsys):
    from grainmech.runtime.cli import main

    p = _scene(tmp_path, "cf", BASE_CF + f'[output]\ndir = "{tmp_path / "never"}"\n')
    assert main(["run", "--plan", str(p)]) == 0
    out = capsys.readouterr().out
    assert "SKIP  build assembly" in out and "closed-form-only" in out
    assert not (tmp_path / "never").exists()


# ---------------------------------------------------------------- invalid scenes fail before any work

INVALID = [
    ("[contact]\nk_n = 1.0\n", "[contact]", "did you mean 'contacts'"),
    (BASE_CF.replace("k_s = 5.0", "ks = 5.0"), "[contacts] ks", "did you mean 'k_s'"),
    (BASE_CF.replace("k_n = 10.0", 'k_n = "ten"'), "[contacts] k_n", "expected a number"),
    (BASE_CF.replace("k_n = 10.0", "k_n = 0.0"), "[contacts] k_n", "> 0"),
    (BASE_CF.replace("k_s = 5.0", "k_s = -1.0"), "[contacts] k_s", ">= 0"),
    (BASE_CF.replace("k_s = 5.0", "k_s = 5.0\nG = -1.0"), "[contacts] G", ">= 0"),
    (BASE_CF.replace("k_n = 10.0", "k_n = 1.0").replace("k_s = 5.0", "k_s = 1.0\nk_ns = 2.0"),
     "[contacts] k_ns: K_n K_s = 1.0 < K_ns^2 = 4.0; the contact stiffness must be positive semi-definite", ""),
    (BASE_CF + '[density]\nkind = "fourier"\ncoefficients = { a2 = 1.5 }\n', "[density] coefficients", "negative"),
    (BASE_CF + '[density]\nkind = "fourier"\ncoefficients = { a3 = 0.1 }\n', "[density] a3", "unknown key"),
    (BASE_CF + '[density]\nkind = "expression"\nexpr = "cos(2*t)/(2*pi)"\n', "[density] expr", "negative"),
    # a dip 1e-5 rad wide, 6 widths from the nearest of the 4096 samples: found by the refinement
    (BASE_CF + '[density]\nkind = "expression"\n'
     'expr = "(1 + 1e-6 - 1.000002*exp(-((t - 1.0001)/0.00001)**2))/(2*pi)"\nnormalize = true\n',
     "[density] expr", "negative"),
    (BASE_CF + '[density]\nkind = "expression"\nexpr = "(1 + 0.5*cos(2*t))/pi"\n', "[density] expr",
     "normalize = true"),
    (BASE_CF + '[density]\nkind = "expression"\nexpr = "__import__(\'os\').system(\'true\')"\n',
     "[density] expr", "cannot use"),
    (BASE_CF + '[density]\nkind = "expression"\nexpr = "(1 + e*cos(2*t))/(2*pi)"\n', "[density] params",
     "missing value"),
    (BASE_CF + '[density]\nkind = "expression"\nexpr = "(1 + e*cos(2*t))/(2*pi)"\nparams = {e = 0.1, f = 1.0}\n',
     "[density] params.f", "not a parameter"),
    (BASE_CF + '[density]\nkind = "measured"\n', "[density] kind", "no [assembly]"),
    (BASE_CF + '[tensors]\nwanted = ["C_M", "Cm"]\n', "[tensors] wanted", "did you mean 'C_m'"),
    (BASE_CF + '[output]\nformats = ["json", "html"]\n', "[output] formats", "unknown name 'html'"),
    (BASE_CF + '[experiment]\nbc = "paper"\n', "[experiment] bc", "no [assembly]"),
    (BASE_CF.replace("[fabric]\nl = 1.0\nN_p = 3.0\n", ""), "[fabric]", "missing section"),
    (BASE_ASM.format(k_s=1.0, k_ns=0.0, G=0.0, wanted='["C_M"]').replace('name = "B"', 'nx = 3'),
     "[assembly] nx", "does not apply to builder 'paper'"),
    (BASE_ASM.format(k_s=1.0, k_ns=0.0, G=0.0, wanted='["C_M"]') + '[experiment]\nbc = "periodc"\n',
     "[experiment] bc", "did you mean 'periodic'"),
    (BASE_ASM.format(k_s=1.0, k_ns=0.0, G=0.0, wanted='["C_M"]') + "[fabric]\nl = 1.0\nN_p = 1.0\n",
     "[fabric]", "measures its fabric"),
    ("this is = not toml [", "not valid TOML", ""),
]


@pytest.mark.parametrize("text, where, what", INVALID)
def test_invalid_scene_fails_before_any_work_naming_file_and_key(tmp_path, monkeypatch, text, where, what):
    import grainmech.runtime.scenes.execute as mod

    def boom(*a, **k):
        raise AssertionError("work started before validation finished")

    monkeypatch.setattr(mod, "build_assembly", boom)
    import grainmech.runtime.scenes.cache as cache

    monkeypatch.setattr(cache, "compute_entry", boom)
    p = _scene(tmp_path, "bad", text + f'\n[output]\ndir = "{tmp_path / "out"}"\n'
               if "[output]" not in text and "toml [" not in text else text)
    with pytest.raises(ValueError) as exc:
        sc.run_scene(sc.load_scene(p))
    msg = str(exc.value)
    assert msg.startswith("bad.toml:"), msg
    assert where in msg and what in msg, msg
    assert not (tmp_path / "out").exists()


def test_missing_assembly_file_is_named(tmp_path):
    p = _scene(tmp_path, "f", '[assembly]\nbuilder = "file"\npath = "nowhere.npz"\n[contacts]\nk_n = 1.0\nk_s = 0.5\n')
    with pytest.raises(FileNotFoundError, match=r"f\.toml: \[assembly\] path: no such file .*nowhere\.npz"):
        sc.load_scene(p)


def test_solver_names_copy_matches_experiments():
    from grainmech.runtime.mechanics import experiments

    assert sc.solver_names() == tuple(experiments.SOLVERS)


# ---------------------------------------------------------------- the density cache: harmonics as data

CACHE_SCENE = """
[density]
kind = "expression"
expr = "(1 + e*cos(2*(t - t0)))/(2*pi)"
params = {{ e = 0.4, t0 = 0.2 }}
[fabric]
l = 1.0
N_p = 2.0
[contacts]
k_n = 10.0
k_s = 4.0
[tensors]
wanted = ["C_M"]
[output]
dir = "{out}"
cache_dir = "{cache}"
"""


def test_second_run_reads_the_cached_harmonics_without_deriving(tmp_path, monkeypatch):
    import grainmech.runtime.scenes.cache as cache

    p = _scene(tmp_path, "c", CACHE_SCENE.format(out=tmp_path / "out", cache=tmp_path / "cache"))
    s = sc.load_scene(p)
    assert {x.name: x for x in sc.plan(s)}["derive density module"].status == "run"
    r1 = sc.run_scene(s)
    entries = list((tmp_path / "cache" / "densities").iterdir())
    assert [e.suffix for e in entries] == [".json"] and r1["density"]["cache"] == str(entries[0])

    def boom(*a, **k):
        raise AssertionError("derived again")

    monkeypatch.setattr(cache, "compute_entry", boom)
    step = {x.name: x for x in sc.plan(s)}["derive density module"]
    assert step.status == "skip" and step.reason.startswith("cached:")
    r2 = sc.run_scene(s)
    assert r2["plan"][0]["status"] == "skip"
    xi = (1 + 0.4 * np.cos(2 * (_T - 0.2))) / (2 * np.pi)
    expect = C_M_of(quad_C(10.0, 4.0, 0.0, 2.0, xi))
    assert np.allclose(_M(r2, "closed_form", "C_M"), expect, rtol=1e-10, atol=1e-10)
    assert np.allclose(_M(r1, "closed_form", "C_M"), expect, rtol=1e-10, atol=1e-10)
    # the key depends on the normalisation flag and on the parameter values: other entries
    for edit in (lambda t: t.replace("[fabric]", "normalize = true\n[fabric]"),
                 lambda t: t.replace("e = 0.4", "e = 0.5")):
        s2 = sc.load_scene(_scene(tmp_path, "c2", edit(CACHE_SCENE.format(out=tmp_path / "o2",
                                                                           cache=tmp_path / "cache"))))
        assert cache.cache_key(s2.density) != cache.cache_key(s.density)
        assert {x.name: x for x in sc.plan(s2)}["derive density module"].status == "run"


def test_cache_dir_defaults_to_env(tmp_path, monkeypatch):
    monkeypatch.setenv("GRAINMECH_CACHE", str(tmp_path / "envcache"))
    s = sc.load_scene(_scene(tmp_path, "e", BASE_CF))
    assert s.output.cache_dir == tmp_path / "envcache"


# ---------------------------------------------------------------- outputs: atomic, and never in the package

def test_failure_mid_write_leaves_previous_outputs_intact(tmp_path, monkeypatch):
    import grainmech.runtime.scenes.render as mod

    p = _scene(tmp_path, "w", BASE_CF + f'[output]\ndir = "{tmp_path / "out"}"\n')
    sc.run_scene(sc.load_scene(p))
    before = {f.name: f.read_bytes() for f in (tmp_path / "out").iterdir()}
    # the three outputs and grainmech's marker of an output folder (docs/scenes.md)
    assert set(before) == {"results.json", "results.md", "results.csv", ".grainmech-output"}

    def half(fh, text):
        fh.write(text[: len(text) // 2])
        raise OSError("disk full (simulated)")

    monkeypatch.setattr(mod, "_write_text", half)
    p.write_text(p.read_text().replace("k_n = 10.0", "k_n = 12.0"))
    with pytest.raises(OSError, match="simulated"):
        sc.run_scene(sc.load_scene(p))
    after = {f.name: f.read_bytes() for f in (tmp_path / "out").iterdir()}
    assert after == before                        # no half file, no temporary left behind


def test_packaged_scene_writes_relative_to_cwd(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    s = sc.load_scene(SCENES / "closed_form_fourier.toml")
    assert s.output.dir == (tmp_path / "out" / "closed_form_fourier").resolve()
    user = _scene(tmp_path / "", "mine", BASE_CF)
    assert sc.load_scene(user).output.dir == (tmp_path / "out" / "mine").resolve()


def test_docs_full_example_is_a_valid_scene(tmp_path):
    text = (ROOT / "docs" / "scenes.md").read_text(encoding="utf-8")
    block = text.split("```toml\n", 1)[1].split("```", 1)[0]
    # the example has both [assembly] and [fabric] to show every key; a real scene has one of them
    asm = block.replace(block[block.index("[fabric]"):block.index("[contacts]")], "")
    s = sc.load_scene(_scene(tmp_path, "doc", asm))
    assert s.assembly.options["name"] == "B" and s.density.params == {"kappa": 2.0, "t0": 0.3}
    cf = asm.replace(asm[asm.index("[assembly]"):asm.index("[contacts]")],
                     "[fabric]\nl = 1.0\nN_p = 3.0\n")
    cf = cf.replace(cf[cf.index("[experiment]"):cf.index("[average]")], "")
    s = sc.load_scene(_scene(tmp_path, "doc2", cf))
    assert s.closed_form_only and s.output.formats == ("json", "md", "csv")
