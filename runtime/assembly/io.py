"""Assembly files: ``.npz`` and ``.json``, with a format tag and version, written atomically."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

from grainmech import strict_json
from grainmech.atomic import atomic_write
from grainmech.runtime.assembly.core import Assembly
from grainmech.runtime.assembly.limits import MAX_GRAINS, check_grains, npz_members

FORMAT = "grainmech-assembly"
FORMAT_VERSION = 1
_REQUIRED = ("format", "version", "name", "centres", "radii", "cell")
#: Largest JSON text per grain (centre, radius, boundary, anchor at 17 digits: ~150 bytes) with room to spare.
JSON_BYTES_PER_GRAIN = 400


def _atomic_write(path: Path, write) -> None:
    """Call ``write(fileobj)`` on a temporary file beside ``path``, then rename it into place."""
    atomic_write(path, write, "wb")


def _suffix(path: Path) -> str:
    s = path.suffix.lower()
    if s not in (".npz", ".json"):
        raise ValueError(f"{path}: unknown assembly file type {path.suffix!r}; expected .npz or .json")
    return s


def save(assembly: Assembly, path) -> Path:
    """Write ``assembly`` to ``path`` (``.npz`` or ``.json``, by suffix), atomically.

    Both forms hold ``format``, ``version``, ``name``, ``centres`` [n, dim],
    ``radii`` [n], ``cell`` [dim, dim] and, where the assembly has them,
    ``boundary`` [n] and ``anchor_branch`` [n, dim] (JSON writes NaN as null).
    Floats round-trip exactly in both forms.
    """
    path = Path(path)
    kind = _suffix(path)
    if not path.parent.exists():
        raise FileNotFoundError(f"{path}: directory {path.parent} does not exist")
    if kind == ".npz":
        arrays = dict(format=np.array(FORMAT), version=np.array(FORMAT_VERSION), name=np.array(assembly.name),
                      centres=assembly.centres, radii=assembly.radii, cell=assembly.cell)
        if assembly.boundary is not None:
            arrays["boundary"] = assembly.boundary
        if assembly.anchor_branch is not None:
            arrays["anchor_branch"] = assembly.anchor_branch
        _atomic_write(path, lambda fh: np.savez(fh, **arrays))
    else:
        doc = dict(format=FORMAT, version=FORMAT_VERSION, name=assembly.name,
                   centres=assembly.centres.tolist(), radii=assembly.radii.tolist(), cell=assembly.cell.tolist())
        if assembly.boundary is not None:
            doc["boundary"] = assembly.boundary.tolist()
        if assembly.anchor_branch is not None:
            doc["anchor_branch"] = [[None if np.isnan(v) else float(v) for v in row]
                                    for row in assembly.anchor_branch]
        text = strict_json.dumps(doc)
        _atomic_write(path, lambda fh: fh.write(text.encode("utf-8")))
    return path


def load(path) -> Assembly:
    """Read an assembly written by :func:`save` (``.npz`` without pickles, or ``.json``).

    Raises FileNotFoundError for a missing file and ValueError naming the file
    and the missing or bad key.
    """
    from grainmech.reading import checked_file, read_text

    path = Path(path)
    kind = _suffix(path)
    checked_file(path, "assembly")  # a regular file (not a FIFO, a device, a folder) of bounded size
    if kind == ".npz":
        members = npz_members(path)   # declared shapes and dtypes, before anything is decompressed
        for k, (shape, dtype) in members.items():
            if dtype.kind == "c":
                raise ValueError(f"{path}: key {k!r} holds complex numbers; an assembly is real")
        if "radii" in members and members["radii"][0] and members["radii"][0][0] > MAX_GRAINS:
            check_grains(members["radii"][0][0], str(path), identify=False)
        try:
            with np.load(path, allow_pickle=False) as z:
                doc = {k: z[k] for k in z.files}
        except (ValueError, OSError, EOFError, zipfile.BadZipFile) as exc:
            raise ValueError(f"{path}: not a readable .npz assembly file ({exc})") from None
        for k in ("format", "name"):
            if k in doc:
                if doc[k].dtype.kind != "U" or doc[k].ndim != 0:
                    raise ValueError(f"{path}: key {k!r} must be a string")
                doc[k] = str(doc[k])
        if "version" in doc:
            doc["version"] = doc["version"].tolist()
    else:
        size = path.stat().st_size
        if size > JSON_BYTES_PER_GRAIN * MAX_GRAINS:
            raise ValueError(f"{path}: {size / 2**30:.3g} GiB is more than a JSON assembly of {MAX_GRAINS:.3g} "
                             "grains can hold; use .npz")
        doc = strict_json.loads(read_text(path, "assembly", limit=JSON_BYTES_PER_GRAIN * MAX_GRAINS),
                                f"{path} (JSON assembly file)")
        if not isinstance(doc, dict):
            raise ValueError(f"{path}: the JSON document must be an object with keys {', '.join(_REQUIRED)}")
        if doc.get("anchor_branch") is not None:
            try:
                doc["anchor_branch"] = [[np.nan if v is None else v for v in row] for row in doc["anchor_branch"]]
            except TypeError:
                raise ValueError(f"{path}: key 'anchor_branch' must be a list of [x, y] rows") from None
    missing = [k for k in _REQUIRED if k not in doc]
    if missing:
        raise ValueError(f"{path}: missing key(s) {', '.join(repr(k) for k in missing)}")
    if doc["format"] != FORMAT:
        raise ValueError(f"{path}: key 'format' is {doc['format']!r}, expected {FORMAT!r}")
    if not isinstance(doc["version"], int) or isinstance(doc["version"], bool) or doc["version"] > FORMAT_VERSION \
            or doc["version"] < 1:
        raise ValueError(f"{path}: key 'version' is {doc['version']!r}; this grainmech reads versions 1..{FORMAT_VERSION}")
    if not isinstance(doc["name"], str):
        raise ValueError(f"{path}: key 'name' must be a string")
    boundary = doc.get("boundary")
    if boundary is not None:
        boundary = np.asarray(boundary)
        if boundary.dtype != bool:
            raise ValueError(f"{path}: key 'boundary' must hold booleans, got dtype {boundary.dtype}")
    try:
        return Assembly(centres=doc["centres"], radii=doc["radii"], cell=doc["cell"], name=doc["name"],
                        boundary=boundary, anchor_branch=doc.get("anchor_branch"))
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
