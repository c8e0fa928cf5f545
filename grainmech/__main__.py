"""``python -m grainmech``: the command line (same as the ``grainmech`` console script)."""

from grainmech.runtime.cli import main

raise SystemExit(main())
