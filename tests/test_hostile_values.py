"""Hostile values: out-of-range and non-finite inputs are refused before work, naming the input; a
non-finite result is a NonFiniteResultError; every --json output is strict JSON.

The rules pinned here are those of ``runtime/bounds.py`` (inputs 0 or of magnitude in [1e-30, 1e30],
results finite), ``grainmech/strict_json.py`` (no NaN/Infinity literals; absent values null with a
reason) and ``runtime/assembly/core.py`` (a grain no wider than its periodic cell).  Each CLI case
asserts exit status 1, one ``grainmech <cmd>: error:`` line naming the input, and no traceback.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from grainmech import strict_json
from grainmech.errors import InputError, NonFiniteResultError
from grainmech.runtime.cli import main

BIG = 10**400   # an integer with no float64 (float(BIG) raises OverflowError)


def strict_loads(text: str):
    """A strict JSON parser: the literals NaN, Infinity and -Infinity are not JSON (RFC 8259) and raise."""
    def refuse(name):
        raise ValueError(f"{name} is not JSON")
    return json.loads(text, parse_constant=refuse)


def _error(capsys, argv: list[str], *needles: str) -> str:
    """Run ``grainmech argv`` in-process: exit 1, one error line naming every needle, no traceback."""
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 1, err
    assert f"grainmech {argv[0]}: error:" in err and "Traceback" not in err, err
    for n in needles:
        assert n in err, (n, err)
    return err


# ------------------------------------------------------------------------------ CLI numbers

#: values beyond the range (magnitude > 1e30) or not finite; for a positive quantity also below 1e-30
HOSTILE = st.one_of(st.floats(min_value=1.001e30, max_value=1.7e308), st.floats(min_value=-1.7e308, max_value=-1.001e30),
                    st.sampled_from([math.inf, -math.inf, math.nan]))
TINY = st.sampled_from([1e-31, 1e-300, 5e-324, -1e-300])


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(case=st.one_of(st.tuples(st.sampled_from(["--kn", "--ks", "--kns", "--G"]), HOSTILE),
                     st.tuples(st.sampled_from(["--kn", "--diameter"]), TINY)))
def test_identify_refuses_every_out_of_range_number_naming_the_option(capsys, case):
    opt, value = case
    _error(capsys, ["identify", "--assembly", "A", f"{opt}={value!r}"], opt)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(case=st.one_of(st.tuples(st.sampled_from(["--kn", "--ks", "--G", "--rho", "--kmax"]), HOSTILE),
                     st.tuples(st.sampled_from(["--kn", "--rho", "--kmax"]), TINY)))
def test_dispersion_refuses_every_out_of_range_number_naming_the_option(capsys, case):
    opt, value = case
    _error(capsys, ["dispersion", "--assembly", "A", f"{opt}={value!r}"], opt)


def test_identify_kn_1e308_is_refused_not_a_tensor_of_infinities(capsys):
    # before: exit 0 with Infinity and -3.8e290 in C^M
    err = _error(capsys, ["identify", "--assembly", "A", "--kn", "1e308", "--json"], "--kn", "out of range", "1e+30")
    assert "Infinity" not in err


def test_G_and_kmax_of_1e308_are_refused_before_any_eigensolver(capsys):
    # before: "Eigenvalues did not converge", naming no input
    _error(capsys, ["identify", "--assembly", "A", "--G", "1e308"], "--G", "out of range")
    _error(capsys, ["dispersion", "--assembly", "A", "--kmax", "1e308"], "--kmax", "out of range")


# ------------------------------------------------------------------------------ API inputs

def test_api_stiffness_radius_density_and_wave_number_ranges():
    from grainmech.runtime.assembly import Assembly, paper_assembly
    from grainmech.runtime.mechanics.dispersion import bloch_system, dispersion
    from grainmech.runtime.mechanics.identify import identify

    A = paper_assembly("A")
    with pytest.raises(InputError, match=r"^k_n \(contact 0\) = 1e\+308 is out of range"):
        identify(A, k_n=1e308, k_s=1.0, tensors=("C_M",))
    with pytest.raises(InputError, match=r"^G \(contact 0\) = 1e\+308 is out of range"):
        identify(A, k_n=1.0, k_s=1.0, G=1e308, tensors=("C_M",))
    # radius 1e308: before, NaN C^M with exit 0
    with pytest.raises(InputError, match=r"^radius \(mm\) \(grain 0\) = 1e\+308 is out of range"):
        Assembly(centres=[[0.5, 0.5]], radii=[1e308], cell=np.eye(2))
    for rho, what in ((True, "rho must be a grain density"), (1e-300, r"rho = 1e-300 kg/m\^3 is out of range"),
                      (1e300, "out of range")):
        with pytest.raises(ValueError, match=what):
            bloch_system(A, k_n=17.5, k_s=8.75, rho=rho)
    with pytest.raises(InputError, match=r"wavevectors \(1/mm\) \(wave vector \[0, 0\]\) = 1e\+308 is out of range"):
        dispersion(A, [[1e308, 0.0]], k_n=17.5, k_s=8.75, n_branches=2)


def test_a_bool_or_a_huge_integer_is_not_a_number():
    from grainmech.runtime.bounds import count, number

    with pytest.raises(InputError, match=r"^rho must be a real number, got True"):
        number("rho", True)
    with pytest.raises(InputError, match=r"^k_n = an integer of 401 digits is out of range"):
        number("k_n", BIG)
    with pytest.raises(InputError, match=r"^seeds = an integer of 401 digits is more than the 10 "):
        count("seeds", BIG, 1, 10)
    assert number("k_n", 17) == 17.0 and number("k_s", 0) == 0.0 and number("x", -1e30) == -1e30
    assert number("k_ns", 1e-40) == 1e-40        # a tiny unsigned value underflows towards 0: allowed
    with pytest.raises(InputError, match=r"^rho = 1e-40 is out of range"):
        number("rho", 1e-40, positive=True)      # a positive quantity that divides: refused


@pytest.mark.parametrize("section, key, value", [
    ("contacts", "k_n", str(BIG)),          # before: OverflowError
    ("contacts", "k_n", "1e308"),
    ("contacts", "G", "1e308"),             # before, with [invert]: "Eigenvalues did not converge"
    ("fabric", "N_p", "1e31"),
    ("contacts", "k_s", "-1e300"),
])
def test_scene_numbers_out_of_range_are_refused_naming_section_and_key(tmp_path, section, key, value):
    from grainmech.runtime.scenes import scene as sc

    base = {"fabric": {"l": "1.0", "N_p": "3.0"}, "contacts": {"k_n": "10.0", "k_s": "5.0"}}
    base[section][key] = value
    text = "".join(f"[{s}]\n" + "".join(f"{k} = {v}\n" for k, v in t.items()) for s, t in base.items())
    p = tmp_path / "s.toml"
    p.write_text(text + "[invert]\nenabled = true\n")
    with pytest.raises(InputError, match=rf"^s\.toml: \[{section}\] {key}: .*out of range"):
        sc.load_scene(p)


def test_fabric_harmonic_a2_of_1e308_is_refused_before_the_svd():
    # before: "SVD did not converge"
    from grainmech.runtime.continuum.invert import as_fabric
    from grainmech.runtime.mechanics.contacts import fabric, find_contacts
    from grainmech.runtime.assembly import paper_assembly

    A = paper_assembly("B")
    d = fabric(find_contacts(A.centres, A.radii, A.cell), A.area).to_dict()
    d["harmonics"] = dict(d["harmonics"], a2=1e308)
    with pytest.raises(InputError, match=r"^fabric\['harmonics'\]\['a2'\] = 1e\+308 is out of range"):
        as_fabric(d)


def test_a_tensors_file_with_a_huge_integer_or_1e400_is_an_input_error(tmp_path, capsys):
    for i, entry in enumerate((str(BIG), "1e400", "NaN")):
        p = tmp_path / f"t{i}.json"
        p.write_text('{"C_M": [[%s, 0, 0], [0, 1, 0], [0, 0, 1]], "fabric": {}}' % entry)
        _error(capsys, ["invert", "--tensors", str(p)], f"--tensors {p}")


# ------------------------------------------------------------------------------ non-finite results

def test_the_finiteness_check_names_the_quantity_the_entry_and_the_inputs():
    from grainmech.runtime.bounds import describe, finite_result

    finite_result("C_M", np.eye(3))                         # finite: nothing
    finite_result("shares", {"a": None, "b": [1.0, 2.0]})  # None is an absent value
    M = np.eye(3)
    M[1, 2] = np.inf
    with pytest.raises(NonFiniteResultError, match=r"^identify\['C_M'\] has 1 non-finite entry \(inf at \[1, 2\]\) "
                                                   r"for assembly='A', k_n=17\.5"):
        finite_result("identify", {"C_M": M}, describe(assembly="A", k_n=17.5))


def test_identify_refuses_to_return_a_non_finite_tensor(monkeypatch):
    import grainmech.runtime.mechanics.identify as idm
    from grainmech.runtime.assembly import paper_assembly

    real = idm.ex.condensation

    def poisoned(*a, **k):   # a condensation that overflowed: the tensor is NaN
        M = real(*a, **k)
        return np.full_like(M, np.nan)
    monkeypatch.setattr(idm.ex, "condensation", poisoned)
    with pytest.raises(NonFiniteResultError, match=r"^identify\['C_M'\] has \d+ non-finite entr.*for assembly='B'"):
        idm.identify(paper_assembly("B"), k_n=17.5, k_s=8.75, tensors=("C_M",), bc="periodic")


def test_vrh_refuses_a_tensor_out_of_range_and_returns_finite_averages():
    from grainmech.runtime.continuum.averaging import vrh

    with pytest.raises(InputError, match=r"^vrh: C_M .* = 1e\+308 is out of range"):
        vrh(np.eye(3) * 1e308, "C_M")
    # the isotropic tensor of lambda = 1, mu = 1 is its own rotation average (Voigt = Reuss = Hill)
    iso = np.array([[3.0, 1.0, 0.0], [1.0, 3.0, 0.0], [0.0, 0.0, 1.0]])
    r = vrh(iso, "C_M")
    np.testing.assert_allclose(r.hill, iso, atol=1e-12)


# ------------------------------------------------------------------------------ strict JSON

def test_the_strict_writer_names_a_non_finite_key_and_states_why_a_value_is_null():
    with pytest.raises(NonFiniteResultError, match=r"^a\.b\.1 is nan"):
        strict_json.dumps({"a": {"b": [1.0, float("nan")]}})
    with pytest.raises(NonFiniteResultError, match=r"^x is inf"):
        strict_json.dumps({"x": np.float64(np.inf)})
    doc = strict_loads(strict_json.dumps({"k": [0.0], "shares": strict_json.absent("no direction at k = 0")}))
    assert doc == {"k": [0.0], "shares": None, "null_reasons": {"shares": "no direction at k = 0"}}
    with pytest.raises(InputError, match="Infinity is not JSON"):
        strict_json.loads('{"a": Infinity}', "f.json")


@pytest.mark.parametrize("argv", [
    ["identify", "--assembly", "A", "--json"],
    ["identify", "--assembly", "B", "--bc", "periodic", "--json"],
    ["invert", "--assembly", "B", "--json"],
    ["check-appendix", "--json"],
    ["dispersion", "--assembly", "A", "--nk", "4", "--direction", "0", "--json"],
    ["dispersion", "--assembly", "A", "--path", "0,0;1,0", "--nk", "2", "--models", "", "--json"],
], ids=lambda a: " ".join(a[:3]))
def test_every_json_output_is_strict_json(capsys, argv):
    assert main(argv) == 0
    out = capsys.readouterr().out
    doc = strict_loads(out)                     # raises on NaN / Infinity
    assert "NaN" not in out and "Infinity" not in out
    if argv[0] == "dispersion":
        # k = 0 is sampled (both directions and paths start there): its L and T shares are null, with the reason
        shares = doc["directions"][0]["shares"] if "directions" in doc else doc["shares"]["values"]
        assert shares[0][0][:2] == [None, None] and shares[0][0][2] is not None
        reason = doc["directions"][0]["shares_null"] if "directions" in doc else doc["shares"]["null"]
        assert "k = 0" in reason


def test_dispersion_json_file_is_strict_too(tmp_path, capsys):
    assert main(["dispersion", "--assembly", "A", "--nk", "3", "--direction", "0", "--models", "cauchy",
                 "--json", "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    strict_loads((tmp_path / "dispersion.json").read_text())


# ------------------------------------------------------------------------------ periodic images

def test_a_grain_wider_than_its_cell_is_refused():
    from grainmech.runtime.assembly import Assembly
    from grainmech.runtime.mechanics.contacts import find_contacts

    # a grain of radius 3 in a 1 x 1 cell touches every image within 2R = 6: the lattice points of Z^2 in that
    # disk, counted here by brute force, far more than the 8 neighbouring cells the search looks at
    g = np.arange(-6, 7)
    images = sum(1 for i in g for j in g if 0 < i * i + j * j <= 36)
    assert images > 100
    with pytest.raises(ValueError, match=r"^assembly: grain 0 has diameter 6 mm, more than the periodic cell's "
                                         r"smallest width 1 mm"):
        Assembly(centres=[[0.5, 0.5]], radii=[3.0], cell=np.eye(2))
    with pytest.raises(ValueError, match=r"^find_contacts: grain 0 has diameter 6 mm"):
        find_contacts(np.array([[0.5, 0.5]]), np.array([3.0]), np.eye(2))
    # an oblique cell: the smallest width of the cell with columns (1, 0), (0.9, 0.1) is 0.1/|(0.9, 0.1)|... no:
    # width_i = 1 / |row i of cell^-1|; for [[1, 0.9], [0, 0.1]] the rows of the inverse are (1, -9), (0, 10): 0.1
    with pytest.raises(ValueError, match=r"smallest width 0\.1 mm"):
        Assembly(centres=[[0.5, 0.05]], radii=[0.06], cell=[[1.0, 0.9], [0.0, 0.1]])
    # a grain that just touches its own images (diameter = width) is a valid one-grain lattice
    a = Assembly(centres=[[0.5, 0.5]], radii=[0.5], cell=np.eye(2))
    assert find_contacts(a.centres, a.radii, a.cell).n_contacts == 2      # its right and upper images


# ------------------------------------------------------------------------------ derive --xi and --name

def test_derive_refuses_a_density_with_poles(capsys):
    # tan(t) has poles at pi/2 and 3 pi/2: tan(t)**2 is not integrable there, whatever its small factor
    _error(capsys, ["derive", "--xi", "1/(2*pi) + 1e-12*tan(t)**2", "--json"], "not integrable",
           "{pi/2, 3*pi/2}")


@pytest.mark.parametrize("name", ["test", "numpy", "grainmech", "math", "json"])
def test_derive_name_may_not_shadow_a_module(capsys, tmp_path, name):
    _error(capsys, ["derive", "--xi", "1/(2*pi)", "--name", name, "--out", str(tmp_path)], f"--name {name!r}",
           "shadow")
    assert not (tmp_path / f"{name}.py").exists()


# ------------------------------------------------------------------------------ ensemble sweeps

@pytest.mark.parametrize("key, values, shown", [
    ("assembly.n_grains", "[64, 64.0]", "64 and 64.0"),
    ("contacts.k_s", "[0.0, -0.0]", "0.0 and -0.0"),
    ("contacts.k_s", "[0.5, 0.25, 0.5]", "0.5 and 0.5"),
])
def test_equal_sweep_values_after_normalisation_are_an_error(tmp_path, key, values, shown):
    from grainmech.runtime.ensembles import ensemble as en

    p = tmp_path / "e.toml"
    p.write_text('[assembly]\nbuilder = "tridisperse"\nn_grains = 64\nseed = 1\n[contacts]\nk_n = 1.0\nk_s = 0.5\n'
                 f'[output]\ndir = "out"\n[ensemble]\nseeds = 2\n[ensemble.sweep]\n"{key}" = {values}\n')
    with pytest.raises(InputError, match=rf"^e\.toml: \[ensemble\] sweep '{key}': {shown} are the same value"):
        en.load_ensemble(p, store=tmp_path / "store")


def test_scene_rho_of_1e_300_is_refused_when_the_scene_is_read(tmp_path):
    # before: FloatingPointError when the masses 1e-300 * R^2 were inverted
    from grainmech.runtime.scenes import scene as sc

    p = tmp_path / "d.toml"
    p.write_text('[assembly]\nbuilder = "paper"\nname = "A"\n[contacts]\nk_n = 17.5\nk_s = 8.75\n'
                 "[dispersion]\nrho = 1e-300\n")
    with pytest.raises(InputError, match=r"^d\.toml: \[dispersion\] rho: 1e-300 \(kg/m\^3\) is out of range"):
        sc.load_scene(p)
