"""Ensembles: one scene run for many seeds and sweep points on Dask, with a results store (``docs/ensembles.md``).

Owns the ``[ensemble]`` section and its members (``ensemble``), one member as a Dask task
(``member``), the cluster (``cluster``), the hashed results store (``store``), the statistics over
seeds (``stats``), the run of a whole ensemble (``run``) and its outputs (``report``).

May import: ``grainmech`` (errors, atomic), ``grainmech.runtime``'s ``assembly``, ``packing``,
``progress``, and ``grainmech.runtime.scenes`` through the public names of its modules only.  Never
``report``, ``bench`` or ``cli`` (``docs/architecture.md``).
"""
