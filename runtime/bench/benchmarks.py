"""The benchmarks of ``grainmech bench`` (run time against error), one module each.

* :mod:`.derive`, :mod:`.closed_forms`, :mod:`.identify`, :mod:`.solvers`: the four benchmarks;
* :mod:`.harness`: machine and BLAS description, timing, JSON / PNG output, child processes;
* :mod:`.reference`: the second implementation of eqs. (29)-(31) the errors are measured against;
* :mod:`.evaluators`: the evaluations of the closed forms that are timed;
* :mod:`.assemblies`: the cached tridisperse packings of identify and solvers;
* :mod:`.summary`: ``run_benchmarks`` and ``summary.md``.

This module names them in one place (for ``from grainmech.runtime.bench.benchmarks import ...``).
"""

from grainmech.runtime.bench.harness import (BENCHMARKS, SCHEMA, blas_info, machine_info, run_child,  # noqa: F401
                                             save_png, timed, write_json)
from grainmech.runtime.bench.reference import (SHAPES, integrand_basis, max_rel_error,  # noqa: F401
                                               monomial_coefficients, quad_all, quadrature_all, reference_all)
from grainmech.runtime.bench.summary import run_benchmarks, summary_markdown  # noqa: F401
