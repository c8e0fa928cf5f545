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
    "store": ("grainmech.runtime.cli.store", "ls | verify | gc the results store of ensembles"),
    "dispersion": ("grainmech.runtime.cli.dispersion", "Bloch dispersion of an assembly beside the Cauchy, gradient and micromorphic continua"),
}


#: Exit status after Ctrl-C (128 + SIGINT), as shells report it.
INTERRUPTED = 130
#: the shell's status for SIGTERM (128 + 15)
TERMINATED = 143


def _user_errors() -> tuple[type[BaseException], ...]:
    from grainmech.errors import GrainmechError

    # ValueError: bad input throughout the tree; OSError: a path that cannot be read or written
    # (missing, unwritable, a folder where a file is expected, a name too long)
    return (GrainmechError, ValueError, OSError)


USER_ERRORS = _user_errors()


def _message(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.filename is not None and exc.strerror:
        return f"{exc.filename}: {exc.strerror}"
    return str(exc)


def _parser_for(name: str) -> argparse.ArgumentParser:
    module, help_ = SUBCOMMANDS[name]
    p = argparse.ArgumentParser(prog=f"grainmech {name}", description=help_, formatter_class=argparse.RawDescriptionHelpFormatter)
    importlib.import_module(module).add_arguments(p)
    return p


#: the shell's status for SIGPIPE (128 + 13): the reader of the output went away (``grainmech --help | head``)
BROKEN_PIPE = 141


def main(argv: list[str] | None = None) -> int:
    """The ``grainmech`` command: its exit status (a closed pipe on stdout ends it quietly, like SIGPIPE)."""
    try:
        return _main(argv)
    except BrokenPipeError:
        # the reader closed the pipe: point stdout at /dev/null so that the interpreter's final flush
        # does not raise again, and end with the status a program killed by SIGPIPE would have
        import os

        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return BROKEN_PIPE


def _main(argv: list[str] | None) -> int:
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
    from grainmech.runtime import progress

    was_quiet = progress.is_quiet()
    try:
        return _run(name, rest)
    finally:
        # --json / --quiet silence this command only: a second main() in the same process (a test, a
        # notebook) gets its progress back
        progress.set_quiet(was_quiet)


def _on_sigterm(signum, frame):
    from grainmech.errors import Terminated

    raise Terminated()


def _run(name: str, rest: list[str]) -> int:
    import signal
    import threading

    # SIGTERM unwinds like Ctrl-C (a batch system's kill, `timeout`): the handler is the command's only
    old = (signal.signal(signal.SIGTERM, _on_sigterm) if threading.current_thread() is threading.main_thread()
           else None)
    try:
        return _run_command(name, rest)
    finally:
        if old is not None:
            signal.signal(signal.SIGTERM, old)


def _run_command(name: str, rest: list[str]) -> int:
    from grainmech.errors import Terminated

    try:
        parser = _parser_for(name)
        args = parser.parse_args(rest)
        module = importlib.import_module(SUBCOMMANDS[name][0])
        return int(module.run(args) or 0)
    except KeyboardInterrupt as exc:
        # Ctrl-C or SIGTERM: one line and the shell's status; outputs are swapped in whole or not at all
        term = isinstance(exc, Terminated)
        print(f"grainmech {name}: {'terminated' if term else 'interrupted'}", file=sys.stderr)
        return TERMINATED if term else INTERRUPTED
    except BrokenPipeError:
        raise                                    # the reader went away: main() ends quietly
    except USER_ERRORS as exc:
        # errors meant for the user: say what is wrong without a traceback.  A KeyError or any other
        # exception is a bug and keeps its traceback.
        print(f"grainmech {name}: error: {_message(exc)}", file=sys.stderr)
        return 1
    except MemoryError:
        print(f"grainmech {name}: error: out of memory", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
