"""The eigensolver of the discrete branches chosen from the outside: ``grainmech dispersion --method`` (both
routes, ``--direction`` through ``wave_models.study`` and ``--path``) and the scene's ``[dispersion] method``.

Reference: ``method='dense'`` (numpy ``eigh`` of the full Bloch matrix) on the same assembly, a
hexagonal supercell with central springs, whose lowest branches are folded acoustic waves (the case
the subspace path is made for: it accepts every wave vector there).
"""

import json

import numpy as np
import pytest

from grainmech.errors import InputError
from grainmech.runtime.cli import main
from grainmech.runtime.scenes import scene as sc
from grainmech.runtime.scenes.schema import DISPERSION_METHODS
from grainmech.runtime.mechanics.dispersion import METHODS

KN = 17.5
RHO = 2650.0
#: a hexagonal supercell of 80 grains (d = 1 mm), central springs only: rotations dropped, 160 DOFs
SPEC = "hexagonal:8:10"


def _cli_json(capsys, *args) -> dict:
    assert main(["dispersion", "--assembly", SPEC, "--ks", "0", "--nk", "4", "--branches", "6", "--models", "",
                 "--json", *args]) == 0
    return json.loads(capsys.readouterr().out)


def test_cli_method_reaches_dispersion_along_a_direction_and_a_path(capsys):
    sub = _cli_json(capsys, "--direction", "30", "--method", "subspace")
    dense = _cli_json(capsys, "--direction", "30", "--method", "dense")
    es, ed = sub["directions"][0], dense["directions"][0]
    assert es["method"].startswith("subspace") and ed["method"].startswith("dense")
    ws, wd = np.square(es["omega"]), np.square(ed["omega"])
    np.testing.assert_allclose(ws, wd, rtol=1e-9, atol=1e-12 * wd.max())
    # the --path route: the same choice, and which path each wave vector took
    path = "0.3,0.0;0.9,0.6"
    sub = _cli_json(capsys, "--path", path, "--method", "subspace")
    dense = _cli_json(capsys, "--path", path, "--method", "dense")
    assert sub["diagnostics"]["paths"] == ["subspace"] * 5
    assert dense["diagnostics"]["method"].startswith("dense")
    ws, wd = np.square(sub["omega"]), np.square(dense["omega"])
    np.testing.assert_allclose(ws, wd, rtol=1e-9, atol=1e-12 * wd.max())


def test_cli_unknown_method_is_refused_naming_the_option_and_the_choices(capsys):
    assert main(["dispersion", "--assembly", "A", "--method", "fast"]) != 0
    err = capsys.readouterr().err
    assert "--method" in err and "'fast'" in err
    for m in METHODS:
        assert m in err


def test_study_refuses_an_unknown_method_before_any_work():
    from grainmech.runtime.mechanics.wave_models import study

    with pytest.raises(ValueError, match=r"unknown dispersion method 'fast'; expected one of auto, dense"):
        study(None, k_n=KN, k_s=0.0, method="fast")


SCENE = """
name = "hex"
[assembly]
builder = "hexagonal"
nx = 8
ny = 10
[contacts]
k_n = 17.5
k_s = 0.0
[tensors]
wanted = ["C_M"]
[average]
vrh = false
[output]
dir = "out"
formats = ["json"]
[dispersion]
directions = [0.0, 60.0]
k_max = 2.0
n_k = 4
branches = 6
long_wave = false
"""


def _scene(tmp_path, extra: str, name: str):
    d = tmp_path / name
    d.mkdir()
    p = d / "hex.toml"
    p.write_text(SCENE + extra)
    return sc.load_scene(p)


def test_scene_method_key_reaches_dispersion(tmp_path):
    runs = {}
    for method in ("subspace", "dense"):
        s = _scene(tmp_path, f'method = "{method}"\n', method)
        assert s.dispersion.method == method
        steps = {x.name: x for x in sc.plan(s)}
        assert f"method {method}:" in steps["dispersion (Bloch waves)"].reason
        runs[method] = sc.run_scene(s)["dispersion"]["directions"]
    for a, b in zip(runs["subspace"], runs["dense"]):
        assert a["method"].startswith("subspace") and b["method"].startswith("dense")
        ws, wd = np.square(a["omega_rad_s"]), np.square(b["omega_rad_s"])
        np.testing.assert_allclose(ws, wd, rtol=1e-9, atol=1e-12 * wd.max())
    assert sc.load_scene(_scene(tmp_path, "", "default").path).dispersion.method == "auto"


def test_scene_unknown_method_is_a_clear_error(tmp_path):
    with pytest.raises(InputError, match=r"\[dispersion\] method: unknown value 'fast'; .*expected one of "
                                         r"'auto', 'dense', 'sparse', 'subspace'"):
        _scene(tmp_path, 'method = "fast"\n', "bad")
    with pytest.raises(InputError, match=r"\[dispersion\] method"):
        _scene(tmp_path, "method = 3\n", "bad2")


def test_scene_methods_are_those_of_dispersion():
    assert DISPERSION_METHODS == METHODS
