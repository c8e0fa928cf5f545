"""The printer of generated modules: a NumPyPrinter subclass that writes ``np.`` for numpy,
``_ive`` for the exponentially scaled Bessel function, and records the imports it needs.
"""

from __future__ import annotations

import sympy as sp
from sympy.printing.numpy import NumPyPrinter


class Ive(sp.Function):
    """Exponentially scaled modified Bessel function ``ive(nu, x) = I_nu(x) exp(-|x|)`` (scipy.special.ive)."""

    nargs = 2


def bessel_to_ive(expr: sp.Expr) -> sp.Expr:
    """Write ``besseli(nu, x)`` as ``Ive(nu, x) exp(|x|)`` so that ratios ``I_m/I_0`` cancel the exponentials.

    ``I_m(kappa)/I_0(kappa)`` then prints as ``ive(m, kappa)/ive(0, kappa)``, which stays finite
    where ``iv`` overflows (kappa > ~700) and keeps full relative precision.
    """
    expr = sp.sympify(expr)
    if not expr.has(sp.besseli):
        return expr
    return sp.powsimp(expr.replace(sp.besseli, lambda nu, x: Ive(nu, x) * sp.exp(sp.Abs(x))), combine="exp")


class GrainmechPrinter(NumPyPrinter):
    """NumPyPrinter writing ``np.`` for numpy, ``scipy.special.ive`` for Bessel I, recording imports.

    ``module_imports`` (inherited) maps each module to the names used from it; :meth:`imports`
    turns it into the import statements the template writes at the module head.
    """

    #: Printer settings: part of every generated module's inputs hash.
    SETTINGS = {"fully_qualified_modules": True, "standard": "python3", "precision": 17,
                "inline": True, "strict": True, "allow_unknown_functions": False}
    #: Import aliases.
    ALIASES = {"numpy": "np"}

    def __init__(self):
        super().__init__(dict(self.SETTINGS))
        self.uses_ive = False

    def _module_format(self, fqn, register=True):
        module, _, name = fqn.rpartition(".")
        root = module.split(".")[0]
        if root in self.ALIASES:
            if register:
                self.module_imports[root].add(fqn[len(root) + 1:])
            return self.ALIASES[root] + fqn[len(root):]
        return super()._module_format(fqn, register)

    def _print_Ive(self, expr):
        # _ive is scipy.special.ive with its large-argument expansion where scipy returns NaN
        # (x >= 2**30); the template defines it whenever scipy.special is imported
        nu, x = expr.args
        self.uses_ive = True
        self._module_format('scipy.special.ive')
        return f"_ive({self._print(nu)}, {self._print(x)})"

    def _print_besseli(self, expr):
        # parenthesised: the caller placed a function call here, so the product exp(|x|) * _ive(nu, x)
        # must stay one factor (unbracketed, I_1/I_0 printed as exp*ive/exp*ive, a product of the two ive)
        return f"({self._print(bessel_to_ive(expr))})"

    def require(self, *fqns: str) -> None:
        """Record names the template itself uses (``np.zeros``, ``np.broadcast``, ...)."""
        for fqn in fqns:
            self._module_format(fqn)

    def imports(self) -> list[dict]:
        """``[{"module": "numpy", "alias": "np"}, ...]``, sorted, for the template."""
        return [{"module": m, "alias": self.ALIASES.get(m)} for m in sorted(self.module_imports)]
