"""The ``grainmech`` command line.

Each subcommand lives in its own module and is imported only when it runs,
so ``grainmech identify`` never imports sympy and ``grainmech --help`` imports
nothing heavy.  A subcommand module exposes ``add_arguments(parser)`` and
``run(args) -> int``.
"""

from __future__ import annotations

import argparse
import importlib
import sys

#: subcommand -> (module, one-line help).  Modules are imported lazily.
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "reproduce": ("grainmech.runtime.cli.reproduce", "reproduce the paper's Tables 1-4 and write a report"),
    "derive": ("grainmech.runtime.cli.derive", "regenerate generated/ (or --check it, or derive for a user's density)"),
    "check-appendix": ("grainmech.runtime.cli.appendix", "compare the paper's printed appendix matrices with the derivation"),
    "identify": ("grainmech.runtime.cli.identify", "identify C^M, C^m, A on an assembly by discrete experiments"),
    "invert": ("grainmech.runtime.cli.invert", "invert stiffness tensors to grain-pair constants"),
    "plot-assembly": ("grainmech.runtime.cli.plot", "draw an assembly (needs the 'plot' extra: matplotlib)"),
    "run": ("grainmech.runtime.cli.run", "run a scene file (TOML), or print its --plan"),
    "bench": ("grainmech.runtime.cli.bench", "benchmarks of run time against error"),
    "dispersion": ("grainmech.runtime.cli.dispersion", "Bloch dispersion of an assembly beside the Cauchy, gradient and micromorphic continua"),
}


class _LazyHelpFormatter(argparse.RawDescriptionHelpFormatter):
    pass


def _parser_for(name: str) -> argparse.ArgumentParser:
    module, help_ = SUBCOMMANDS[name]
    p = argparse.ArgumentParser(prog=f"grainmech {name}", description=help_, formatter_class=_LazyHelpFormatter)
    importlib.import_module(module).add_arguments(p)
    return p


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        lines = ["usage: grainmech <command> [options]", "", "commands:"]
        lines += [f"  {name:<15} {help_}" for name, (_, help_) in SUBCOMMANDS.items()]
        lines += ["", "`grainmech <command> --help` shows a command's options."]
        print("\n".join(lines))
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    if name not in SUBCOMMANDS:
        print(f"grainmech: unknown command {name!r}; choose from {', '.join(SUBCOMMANDS)}", file=sys.stderr)
        return 2
    parser = _parser_for(name)
    args = parser.parse_args(rest)
    module = importlib.import_module(SUBCOMMANDS[name][0])
    try:
        return int(module.run(args) or 0)
    except (ValueError, FileNotFoundError, KeyError) as exc:
        # errors meant for the user: say what is wrong without a traceback
        print(f"grainmech {name}: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
