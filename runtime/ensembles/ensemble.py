"""Ensemble scenes: one scene file, an ``[ensemble]`` section, many members.

An ensemble sweeps scalar keys of a scene (dotted paths such as ``"assembly.n_grains"``,
``"contacts.k_s"``, ``"density.params.kappa"``) over lists, as their Cartesian product or zipped
element by element, and runs each combination (a *sweep point*) for several packing seeds::

    [ensemble]
    mode = "product"                # "product" (default) | "zip"
    seeds = 4                       # per point: seeds assembly.seed, +1, +2, +3 (or a list [7, 11])
    store = "out/store"             # the results store (default $GRAINMECH_STORE, else out/store)
    [ensemble.sweep]
    "assembly.n_grains" = [288, 576, 1152]
    "contacts.k_s" = [4.375, 8.75]

Every member is an ordinary scene (the file with the member's values put in), validated by
:func:`grainmech.runtime.scenes.scene.parse_scene`; a member whose values are bad input is recorded
as failed and does not stop the others.  Members that differ only in ``assembly.seed`` form one
sweep point, over which :mod:`grainmech.runtime.ensembles.stats` computes means and intervals.
Schema and examples: ``docs/ensembles.md``.
"""

from __future__ import annotations

import difflib
import itertools
import json
import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path

from grainmech.errors import InputError
from grainmech.runtime.scenes import scene as sc
from grainmech.runtime.ensembles import store as st
from grainmech.runtime.ensembles.spectral_section import spectral_config
from grainmech.runtime.scenes.schema import SEEDED_BUILDERS
from grainmech.runtime.scenes.validate import MAX_SCENE_BYTES, read_toml

ENSEMBLE_KEYS = ("mode", "seeds", "sweep", "store", "spectral")
MODES = ("product", "zip")
SEED_KEY = "assembly.seed"
#: keys whose value is a table of numbers (a third path component picks one entry)
TABLE_KEYS = {("density", "params"), ("density", "coefficients")}
#: sections a sweep may not touch: where outputs go changes no number
NOT_SWEPT = ("output",)


@dataclass
class Member:
    """One member: its place in the sweep, its scene and its store keys.

    point: ((dotted key, value), ...) of the swept keys other than the seed (the sweep point).
    seed: its packing seed (None: the builder takes none).   error: why it is bad input, else None.
    key: the store key of its result; packing_key: of its assembly (None: closed-form scene).
    """

    index: int
    point: tuple
    seed: int | None
    overrides: dict
    doc: dict
    scene: sc.Scene | None = None
    error: str | None = None
    key: str | None = None
    packing_key: str | None = None
    inputs: dict = field(default_factory=dict)
    packing_inputs: dict | None = None

    @property
    def label(self) -> str:
        parts = [f"{k} = {fmt_number(v)}" for k, v in self.overrides.items()]
        return f"#{self.index} " + (", ".join(parts) if parts else "(base scene)")


@dataclass
class Ensemble:
    """A validated ensemble: the base scene, the sweep, the members, the store folder."""

    path: Path
    name: str
    base: sc.Scene
    mode: str
    sweep: dict
    seeds: tuple | None
    store: Path
    members: list[Member]
    #: the command line's --allow-outside: the scene's paths may leave its folder (every member too)
    allow_outside: bool = False

    @property
    def points(self) -> list[tuple]:
        seen = []
        for m in self.members:
            if m.point not in seen:
                seen.append(m.point)
        return seen


def fmt_number(v) -> str:
    return f"{v:g}" if isinstance(v, float) else repr(v) if isinstance(v, str) else str(v).lower() \
        if isinstance(v, bool) else str(v)


def _err(path: Path, key: str | None, msg: str) -> InputError:
    return InputError(f"{path.name}: [ensemble]{' ' + key if key else ''}: {msg}")


def _or(names) -> str:
    """``'a'``, ``'a' or 'b'``, ``'a', 'b' or 'c'``."""
    q = [repr(n) for n in names]
    return q[0] if len(q) == 1 else ", ".join(q[:-1]) + " or " + q[-1]


def _closest(word: str, valid) -> str:
    hit = difflib.get_close_matches(word, list(valid), n=1, cutoff=0.5)
    return f"did you mean {hit[0]!r}? " if hit else ""


# ----------------------------------------------------------------------------- TOML text of a document

def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        return ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return json.dumps(v)   # a JSON string is a TOML basic string (same escapes)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def to_toml(doc: dict) -> str:
    """TOML text of a scene document (top-level scalars, then one [section] per table).

    Values are only written as TOML literals (never code); :func:`tomllib.loads` of the text gives
    ``doc`` back, which is how a member's document reaches :func:`scene.parse_scene`.
    """
    lines = [f"{json.dumps(k)} = {toml_value(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    for k, v in doc.items():
        if isinstance(v, dict):
            lines += ["", f"[{json.dumps(k)}]"] + [f"{json.dumps(kk)} = {toml_value(x)}" for kk, x in v.items()]
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- the [ensemble] section

def is_ensemble(path) -> bool:
    """True when ``path`` is a TOML file with an ``[ensemble]`` section (False for anything unreadable:
    :func:`scene.load_scene` then reports it)."""
    from grainmech.reading import read_text

    try:
        text = read_text(path, "scene", MAX_SCENE_BYTES)
        return isinstance(read_toml(text, Path(path).name).get("ensemble"), dict)
    except (OSError, ValueError):  # unreadable, not a regular file, too large, too deep, not TOML
        return False


def _check_path(path: Path, dotted: str) -> tuple[str, ...]:
    parts = tuple(dotted.split("."))
    if len(parts) < 2 or any(not p for p in parts):
        raise _err(path, f"sweep {dotted!r}", "expected a dotted key 'section.key' (e.g. 'assembly.n_grains', "
                                              "'contacts.k_s', 'density.params.kappa')")
    section, key = parts[0], parts[1]
    valid = [s for s in sc.SECTIONS if s not in NOT_SWEPT]
    if section not in valid:
        why = "outputs change no number; " if section in NOT_SWEPT else ""
        raise _err(path, f"sweep {dotted!r}", f"unknown section {section!r}; {why}{_closest(section, valid)}"
                                              f"sections that can be swept: {', '.join(valid)}")
    keys = sweepable_keys(section)
    if key not in keys:
        raise _err(path, f"sweep {dotted!r}", f"unknown key {key!r} of [{section}]; {_closest(key, keys)}"
                                              f"valid keys: {', '.join(keys)}")
    if len(parts) == 3 and (section, key) not in TABLE_KEYS:
        raise _err(path, f"sweep {dotted!r}", f"[{section}] {key} is not a table; only "
                                              + ", ".join(f"{s}.{k}.NAME" for s, k in sorted(TABLE_KEYS))
                                              + " take a third part")
    if len(parts) > 3 or (len(parts) == 2 and (section, key) in TABLE_KEYS):
        raise _err(path, f"sweep {dotted!r}", f"[{section}] {key} is a table: sweep one entry, "
                                              f"'{section}.{key}.NAME'" if len(parts) == 2 else "too many parts")
    return parts


def sweepable_keys(section: str, builder: str | None = None) -> tuple[str, ...]:
    """The keys of ``[section]`` a sweep may set: those the scene validation accepts, from the same
    source (:func:`scene.section_keys`: the schema dataclass's fields; for ``[assembly]``, ``builder``
    and the parameters of the builder function, :func:`scene.builder_keys`, of ``builder`` or of any
    builder when it is None)."""
    if section != "assembly":
        return sc.section_keys(section)
    names = [builder] if builder is not None else list(sc.BUILDERS)
    keys = ["builder"]
    for b in names:
        keys += [k for k in sc.builder_keys(b) if k not in keys]
    return tuple(keys)


def sweep_values(path: Path, dotted: str, v) -> list:
    if not isinstance(v, list) or not v:
        raise _err(path, f"sweep {dotted!r}", f"expected a non-empty array of values, got {v!r}")
    for x in v:
        if isinstance(x, (list, dict)):
            raise _err(path, f"sweep {dotted!r}", f"expected scalar values (number, string, boolean), got {x!r}")
    # equal after normalisation: 8 and 8.0, 0.0 and -0.0 are one value (Python's == and hash say so), a boolean is
    # not a number; the same member twice would be run and counted twice in the statistics
    seen: dict = {}
    for x in v:
        key = (type(x) is bool, type(x) is str, x)
        if key in seen:
            raise _err(path, f"sweep {dotted!r}", f"{fmt_value(seen[key])} and {fmt_value(x)} are the same value "
                                                  f"(listed twice in {fmt_list(v)}): each sweep value must differ")
        seen[key] = x
    return list(v)


def fmt_value(x) -> str:
    if isinstance(x, int) and not isinstance(x, bool) and abs(x) > 10**20:
        return f"an integer of {len(str(abs(x)))} digits"
    return repr(x)


def fmt_list(v) -> str:
    text = "[" + ", ".join(fmt_value(x) for x in v[:10]) + (", ..." if len(v) > 10 else "") + "]"
    return text


#: Most members of one ensemble (sweep points x seeds), checked before any member is formed.  A study of the
#: paper is a few assemblies x ~10 seeds x a few sweep points (~100 members); each member is validated as a scene
#: when the ensemble is planned (~1-10 ms), runs as one Dask task and leaves one store entry, so 1e4 members
#: plan in well under a minute and 1e6 (or seeds = 10**400) would never finish planning.
MAX_MEMBERS = 10_000
#: Most worker processes of the embedded cluster per core: single-threaded workers beyond the cores only share them.
MAX_WORKERS_PER_CORE = 4


def check_workers(n_workers, what: str = "--workers") -> int | None:
    """``n_workers`` (None: one per core) checked against :data:`MAX_WORKERS_PER_CORE` x the cores, before any
    cluster is started; InputError naming ``what`` otherwise."""
    if n_workers is None:
        return None
    from grainmech.runtime.bounds import count

    cores = os.cpu_count() or 1
    return count(what, n_workers, 1, MAX_WORKERS_PER_CORE * cores,
                 f"{MAX_WORKERS_PER_CORE} single-threaded worker processes per core of this machine's {cores}")


def set_dotted(doc: dict, parts: tuple[str, ...], value) -> None:
    t = doc
    for p in parts[:-1]:
        t = t.setdefault(p, {})
        if not isinstance(t, dict):
            raise InputError(f"{'.'.join(parts)}: {p} is not a table in the scene")
    t[parts[-1]] = value


def parse_seeds(path: Path, v) -> tuple | None:
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, list)):
        raise _err(path, "seeds", f"expected a number of seeds per point (integer >= 1) or an array of seeds, got {v!r}")
    if isinstance(v, int):
        if v < 1:
            raise _err(path, "seeds", f"expected an integer >= 1, got {v}")
        if v > MAX_MEMBERS:
            raise _err(path, "seeds", f"{fmt_value(v)} seeds per point is more than the {MAX_MEMBERS} members an "
                                      "ensemble may have")
        return (v,)
    if not v or any(isinstance(s, bool) or not isinstance(s, int) or s < 0 or s >= 2**63 for s in v) \
            or len(set(v)) != len(v):
        raise _err(path, "seeds", f"expected an array of distinct non-negative integers, got {v!r}")
    return ("list", *v)


def default_store(path: Path) -> Path:
    env = os.environ.get("GRAINMECH_STORE")
    return Path(env).expanduser() if env else base_dir(path) / "out" / "store"


def base_dir(path: Path) -> Path:
    """Relative paths of a scene resolve against its folder, of a packaged scene against the cwd
    (the rule of [output] dir, docs/scenes.md)."""
    pkg = Path(sc.__file__).resolve().parent
    try:
        path.resolve().relative_to(pkg)
        return Path.cwd()
    except ValueError:
        return path.resolve().parent


def parse_ensemble(text: str, path, store=None, out=None, allow_outside: bool = False) -> Ensemble:
    """Validate an ensemble scene (TOML ``text`` of the file ``path``) and expand its members.

    The section itself is validated completely (ValueError naming ``[ensemble]`` and the key);
    the base scene (the file without [ensemble]) must be a valid scene; each member is validated
    as a scene and, if its values are bad input, carries the message in ``Member.error``.
    ``store`` (the command line's --store) overrides ``[ensemble] store``, which, like every path of
    a scene, is relative to the scene's folder and may not leave it unless ``allow_outside``;
    ``out`` (--out) replaces ``[output] dir`` (see :func:`scene.parse_scene`).
    """
    path = Path(path)
    doc = read_toml(text, path.name)      # the base scene's rules: an ensemble is a scene and its [ensemble]
    ens = doc.pop("ensemble", None)
    if not isinstance(ens, dict):
        raise InputError(f"{path.name}: no [ensemble] table")
    for k in ens:
        if k not in ENSEMBLE_KEYS:
            raise _err(path, k, f"unknown key; {_closest(k, ENSEMBLE_KEYS)}valid keys: {', '.join(ENSEMBLE_KEYS)}")
    mode = ens.get("mode", "product")
    if mode not in MODES:
        raise _err(path, "mode", f"unknown value {mode!r}; expected 'product' or 'zip'")
    sweep_t = ens.get("sweep", {})
    if not isinstance(sweep_t, dict):
        raise _err(path, "sweep", f"expected a table of dotted keys -> arrays, got {sweep_t!r}")
    sweep = {k: sweep_values(path, k, v) for k, v in sweep_t.items()}
    parts = {k: _check_path(path, k) for k in sweep}
    seeds = parse_seeds(path, ens.get("seeds"))
    if seeds is not None and SEED_KEY in sweep:
        raise _err(path, "seeds", f"both seeds and a sweep of {SEED_KEY!r}: give the seeds one way")
    if mode == "zip" and len({len(v) for v in sweep.values()}) > 1:
        raise _err(path, "sweep", "mode = 'zip' needs arrays of one length, got "
                   + ", ".join(f"{k}: {len(v)}" for k, v in sweep.items()))
    if not sweep and seeds is None:
        raise _err(path, None, "nothing to sweep: give [ensemble.sweep] keys and/or seeds")
    n_points = (math.prod(len(v) for v in sweep.values()) if mode == "product" else len(next(iter(sweep.values())))) \
        if sweep else 1
    n_members = n_points * (1 if seeds is None else seeds[0] if seeds[0] != "list" else len(seeds) - 1)
    if n_members > MAX_MEMBERS:
        raise _err(path, None, f"{n_points} sweep point(s) x {n_members // n_points} seed(s) = {n_members} members, "
                               f"more than the {MAX_MEMBERS} an ensemble may have (checked before any member is "
                               "formed); split the study into several ensembles")
    if "store" in ens and not isinstance(ens["store"], str):
        raise _err(path, "store", f"expected a folder name, got {ens['store']!r}")
    if store is not None:
        store_dir = Path(store).expanduser().resolve()
    elif "store" in ens:
        from grainmech.runtime.scenes.checks import Where
        from grainmech.runtime.scenes.validate_assembly import scene_path

        store_dir = scene_path(Where(path), "ensemble", "store", ens["store"], base_dir(path), allow_outside)
    else:
        store_dir = default_store(path).resolve()

    asm = doc.get("assembly")
    if seeds is not None and isinstance(asm, dict) and asm.get("builder") in SEEDED_BUILDERS and "seed" not in asm:
        # the seeds of [ensemble] stand for [assembly] seed, which the base scene then needs no more
        asm["seed"] = seeds[1] if seeds[0] == "list" else 0
    base = sc.parse_scene(to_toml(doc), path, out=out, allow_outside=allow_outside)   # valid on its own
    if base.assembly is not None and "assembly.builder" not in sweep:
        own = sweepable_keys("assembly", base.assembly.builder)
        for k, p in parts.items():
            if p[0] == "assembly" and p[1] not in own:
                raise _err(path, f"sweep {k!r}", f"builder {base.assembly.builder!r} has no key {p[1]!r}; "
                                                 f"{_closest(p[1], own)}its keys: {', '.join(own)}")
    if ens.get("spectral") is not None and base.assembly is None:
        raise _err(path, "spectral", "the spectral function is that of an assembly's plane waves; this scene has "
                                     "no [assembly]")
    spectral = spectral_config(path, ens.get("spectral"), 2 if base.assembly is None else base.assembly.dim)
    if seeds is not None and "assembly.builder" not in sweep and (base.assembly is None
                                                                 or base.assembly.builder not in SEEDED_BUILDERS):
        raise _err(path, "seeds", f"only [assembly] builder = {_or(SEEDED_BUILDERS)} takes a seed; this scene's "
                                  "builder is " + (repr(base.assembly.builder) if base.assembly
                                                   else "none (no [assembly])"))
    doc = _resolved(doc, base)
    names = list(sweep)
    combos = (list(itertools.product(*sweep.values())) if mode == "product" else list(zip(*sweep.values()))) \
        if sweep else [()]
    members: list[Member] = []
    for combo in combos:
        values = dict(zip(names, combo))
        point = tuple((k, v) for k, v in values.items() if k != SEED_KEY)
        if seeds is None:
            seed_list = [values.get(SEED_KEY)]
        elif seeds[0] == "list":
            seed_list = list(seeds[1:])
        else:
            first = _base_seed(doc, values)
            seed_list = [first + i for i in range(seeds[0])]
        for seed in seed_list:
            over = dict(values)
            if seeds is not None:
                over[SEED_KEY] = seed
            m = Member(len(members), point, seed, over, json.loads(json.dumps(doc)))
            _member_scene(m, parts | {SEED_KEY: tuple(SEED_KEY.split("."))}, path, allow_outside, spectral,
                          None if out is None else base.output.dir)
            members.append(m)
    name = base.name
    return Ensemble(path=path.resolve(), name=name, base=base, mode=mode, sweep=sweep, seeds=seeds,
                    store=store_dir, members=members, allow_outside=allow_outside)


def _base_seed(doc: dict, values: dict) -> int:
    a = doc.get("assembly", {})
    return int(values.get(SEED_KEY, a.get("seed", 0)))


def _resolved(doc: dict, base: sc.Scene) -> dict:
    """The document with its relative paths made absolute (members are parsed elsewhere)."""
    doc = json.loads(json.dumps(doc))
    # absolute paths that the base scene's validation accepted (inside the scene's folder, or for a
    # shipped scene's output the cwd): a member revalidates them under the same rule; a cache_dir the
    # file does not give stays the default ($GRAINMECH_CACHE) of wherever the member runs
    if base.assembly is not None and base.assembly.path is not None:
        doc["assembly"]["path"] = str(base.assembly.path)
    out = doc.setdefault("output", {})
    out["dir"] = str(base.output.dir)
    if "cache_dir" in out:
        out["cache_dir"] = str(base.output.cache_dir)
    return doc


def _member_scene(m: Member, parts: dict, path: Path, allow_outside: bool, spectral: dict | None = None,
                  out: Path | None = None) -> None:
    """Validate member ``m``'s document as a scene (``m.error`` if it is bad input), then its keys.  ``out``:
    the command line's --out, which reaches the members as it reached the base scene: a folder the user
    named may be anywhere, while an ``[output] dir`` of the scene file stays inside the scene's folder."""
    for k, v in m.overrides.items():
        set_dotted(m.doc, parts[k], v)
    if SEED_KEY in m.overrides and m.doc.get("assembly", {}).get("builder") not in SEEDED_BUILDERS:
        m.error = (f"bad input: {SEED_KEY} = {m.overrides[SEED_KEY]} but builder "
                   f"{m.doc.get('assembly', {}).get('builder')!r} takes no seed (only {_or(SEEDED_BUILDERS)} do)")
        return
    try:
        m.scene = sc.parse_scene(to_toml(m.doc), path, out=out, allow_outside=allow_outside)
    except (ValueError, FileNotFoundError) as exc:
        m.error = f"bad input: {exc}"
        return
    m.packing_inputs = packing_inputs(m.scene)
    m.packing_key = None if m.packing_inputs is None else st.key_of(m.packing_inputs)
    m.inputs = member_inputs(m.scene, m.packing_key, spectral)
    m.key = st.key_of(m.inputs)


def _plain(x):
    return json.loads(json.dumps(x, default=str))


def packing_inputs(scene: sc.Scene) -> dict | None:
    """What a member's assembly depends on: its builder's keys (a file: the file's sha256)."""
    a = scene.assembly
    if a is None:
        return None
    d = {"kind": "packing", "builder": a.builder}
    if a.builder == "file":
        d["path"] = {"sha256": st.sha256_file(a.path)}
        return d
    # every parameter of the builder, defaults included, so that the key names the packing fully
    for k, default in sc.builder_keys(a.builder).items():
        v = a.options.get(k, default)
        if k not in ("verbose",):      # verbosity changes no number
            d[k] = _plain(v)
    return d


def member_inputs(scene: sc.Scene, packing_key: str | None, spectral: dict | None = None) -> dict:
    """What a member's result depends on: every computing section of its scene and its packing, and the
    ensemble's ``[ensemble.spectral]`` (:func:`spectral_config`).

    ``dispersion`` and ``spectral`` enter only when they compute something (and ``dispersion.models`` only
    when it names a continuum), so the keys of members without them are those they always had (a store
    keeps them)."""
    d = {"kind": "member", "packing": packing_key}
    for name in ("density", "contacts", "fabric", "tensors", "experiment", "average", "invert"):
        v = getattr(scene, name)
        d[name] = None if v is None else _plain(asdict(v))
    if scene.dispersion.enabled:
        disp = asdict(scene.dispersion)
        if not disp["models"]:   # the key of a [dispersion] without continua is the one it had before they existed
            del disp["models"]
        d["dispersion"] = _plain(disp)
    if spectral is not None:
        d["spectral"] = _plain(spectral)
    return d


def load_ensemble(path, store=None, out=None, allow_outside: bool = False) -> Ensemble:
    from grainmech.reading import read_text

    path = Path(path)
    text = read_text(path, "scene", MAX_SCENE_BYTES)  # a regular file of bounded size, as every scene
    return parse_ensemble(text, path, store=store, out=out, allow_outside=allow_outside)


# ----------------------------------------------------------------------------- plan

def _computes(scene: sc.Scene) -> list[str]:
    return [s.name for s in sc.plan(scene) if s.status == "run" and s.name != "write outputs"]


def member_status(ens: Ensemble, store: st.Store) -> list[dict]:
    """Per member: label, status in the store (done / failed / interrupted / corrupt / todo / bad input),
    detail, packing status, and the steps it computes."""
    rows = []
    for m in ens.members:
        if m.error is not None:
            rows.append({"index": m.index, "label": m.label, "status": "bad input", "detail": m.error,
                         "packing": "-", "computes": [], "key": None})
            continue
        status, detail = store.status(m.key)
        pk, pdetail = store.packing_status(m.packing_key) if m.packing_key else ("-", "")
        if status == "done" and pk == "corrupt":   # the store heals: rebuild the packing, recompute the member
            status, detail = "corrupt", pdetail
        rows.append({"index": m.index, "label": m.label, "status": status, "detail": detail, "packing": pk,
                     "computes": _computes(m.scene), "key": m.key})
    return rows


def format_plan(ens: Ensemble, rows: list[dict]) -> str:
    """The ``--plan`` text: the sweep, the first member's full plan, then one line per member."""
    n = len(ens.members)
    sweep = ", ".join(f"{k} = [{', '.join(fmt_number(x) for x in v)}]" for k, v in ens.sweep.items()) or "(none)"
    seeds = ("-" if ens.seeds is None else f"{ens.seeds[0]} per point" if ens.seeds[0] != "list"
             else f"{list(ens.seeds[1:])} per point")
    lines = [f"ensemble {ens.name} ({ens.path})", f"  sweep ({ens.mode}): {sweep}; seeds: {seeds}",
             f"  {n} members at {len(ens.points)} sweep point(s); store {ens.store}", ""]
    first = next((m for m in ens.members if m.scene is not None), None)
    ref = _computes(first.scene) if first else []
    if first is not None:
        lines += ["each member runs the scene plan (member " + f"#{first.index}):"]
        steps = [x for x in sc.plan(first.scene) if x.name != "write outputs"]
        lines += ["  " + x for x in sc.format_plan(first.scene, steps).splitlines()[1:]]
        lines += ["  (each member writes its packing (npz) and result (JSON) into the store; the ensemble writes "
                  f"ensemble.json, ensemble.md, ensemble.csv into {ens.base.output.dir})", ""]
    w = max([len(r["label"]) for r in rows] + [10])
    todo = {"done": "skip", "failed": "rerun", "interrupted": "rerun", "corrupt": "recompute", "todo": "run",
            "bad input": "fail"}
    lines.append(f"  {'member':<{w}}  {'store':<11}  {'packing':<7}  action     computes")
    for r in rows:
        diff = set(r["computes"]) ^ set(ref)
        comp = ("as #%d" % first.index if not diff else
                "; ".join(("+" if x in r["computes"] else "-") + x for x in sorted(diff))) if r["computes"] else ""
        line = f"  {r['label']:<{w}}  {r['status']:<11}  {r['packing']:<7}  {todo[r['status']]:<9}  {comp}"
        if r["detail"]:
            line += f"  ({r['detail']})"
        lines.append(line)
    count = {s: sum(r["status"] == s for r in rows) for s in todo}
    lines.append("")
    lines.append(f"{count['done']} done (skipped), {n - count['done'] - count['bad input']} to run "
                 f"({count['interrupted']} interrupted, {count['failed']} failed before, {count['corrupt']} corrupt), "
                 f"{count['bad input']} bad input")
    return "\n".join(lines)
