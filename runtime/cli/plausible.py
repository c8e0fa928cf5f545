"""Warnings for command-line values outside the plausible range of their unit.

A number typed in another unit than the option's runs without error and gives a wrong answer
that looks like an answer: ``--kn 17500000`` (N/mm typed where kN/mm is meant), ``--rho 2.65``
(g/cm^3 for kg/m^3), ``--direction 1.5708`` (radians for degrees).  Each option here has the range
its unit makes plausible for grains; a value outside it is run as given, with one line on stderr
that names the option, the unit, the range and the likely slip.  ``--no-unit-warnings`` silences
them.  (Decision: a warning, not an error: the ranges are judgement, and a study of extreme values
is legitimate.)

The ranges: contact stiffnesses ``1e-6 ... 1e4 kN/mm`` (1 mN/mm to 10 MN/mm: from soft gels to
steel spheres of centimetres; the paper's 17.5 kN/mm sits in the middle); the moment stiffnesses
``G, G_t`` up to ``1e4 kN mm``; grain densities ``100 ... 25000 kg/m^3`` (expanded polymers to
tungsten); directions: a value of magnitude at most 2 pi that is not a whole number of degrees
looks like radians.
"""

from __future__ import annotations

import math
import sys

#: option -> (unit, lowest plausible magnitude, highest, the slip a value outside suggests)
RANGES = {
    "--kn": ("kN/mm", 1e-6, 1e4, "a stiffness in N/mm is 1000 times its value in kN/mm"),
    "--ks": ("kN/mm", 1e-6, 1e4, "a stiffness in N/mm is 1000 times its value in kN/mm"),
    "--kns": ("kN/mm", 1e-6, 1e4, "a stiffness in N/mm is 1000 times its value in kN/mm"),
    "--G": ("kN mm", 1e-9, 1e4, "a moment stiffness in N mm is 1000 times its value in kN mm"),
    "--G-t": ("kN mm", 1e-9, 1e4, "a moment stiffness in N mm is 1000 times its value in kN mm"),
    "--rho": ("kg/m^3", 100.0, 25000.0, "a density in g/cm^3 is 1000 times smaller than in kg/m^3"),
}


def add_argument(parser) -> None:
    parser.add_argument("--no-unit-warnings", dest="unit_warnings", action="store_false",
                        help="do not warn about values outside the plausible range of their unit")


def warnings_for(values: dict, directions=()) -> list[str]:
    """The warnings for ``values`` (option -> number; zero and None are not judged) and the
    ``directions`` in degrees."""
    out = []
    for opt, v in values.items():
        if v is None or v == 0 or opt not in RANGES:
            continue
        unit, lo, hi, slip = RANGES[opt]
        if not (lo <= abs(v) <= hi):
            out.append(f"warning: {opt} {v:g} is outside the plausible range {lo:g} ... {hi:g} {unit} of the "
                       f"option's unit ({slip}); it is used as given (--no-unit-warnings silences this)")
    for d in directions or ():
        if 0 < abs(d) <= 2 * math.pi and d != round(d):
            out.append(f"warning: --direction {d:g} is in degrees; {d:g} looks like radians ({math.degrees(d):.4g} "
                       "degrees); it is used as given (--no-unit-warnings silences this)")
    return out


def warn(args, values: dict, directions=()) -> None:
    """Print :func:`warnings_for` on stderr unless ``args.unit_warnings`` is false."""
    if getattr(args, "unit_warnings", True):
        for line in warnings_for(values, directions):
            print(line, file=sys.stderr)
