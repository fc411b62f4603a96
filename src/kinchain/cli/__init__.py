"""``kinchain`` command line: argparse front end over the public API.

Each subcommand lives in a module of this package that defines
``register(subparsers)``; the handler it sets as ``func`` parses nothing
itself, calls the public API and formats the result (no maths here).
``main`` turns kinchain's errors into one line on stderr and a non-zero exit.
"""

from __future__ import annotations

import argparse
import importlib
import sys

__all__ = ["main"]

# subcommand modules, in the order `kinchain --help` lists them
_MODULES = ("fk", "rot", "ik", "traj", "plot", "convert", "view", "compile", "workspace", "collide",
            "plan")


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, no usage dump
        self.exit(2, f"{self.prog}: error: {message} (see `{self.prog} --help`)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="kinchain", description="Robot kinematics from the shell: "
                     "rotations, forward and inverse kinematics, trajectories, plots.")
    parser.add_argument("--version", action="version", version=_version())
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in _MODULES:
        try:
            mod = importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"{__name__}.{name}":
                continue  # that command is not built yet
            raise
        mod.register(sub)
    return parser


def _version() -> str:
    from kinchain import __version__
    return f"kinchain {__version__}"


# optional dependency -> the extra that installs it
_EXTRAS = {"matplotlib": "plot", "PIL": "plot", "mpl_toolkits": "plot", "sympy": "symbolic",
           "scipy": "traj", "yaml": "files", "tqdm": "progress", "numba": "fast", "xacro": "xacro",
           "meshcat": "view", "dask": "dask", "distributed": "dask"}


def _missing(exc: ModuleNotFoundError) -> str:
    top = (exc.name or "").split(".")[0]
    if top in _EXTRAS:
        return f"this needs {top}, which is not installed: pip install 'kinchain[{_EXTRAS[top]}]'."
    return str(exc)


def _quiet_stdout() -> None:
    """Point stdout at /dev/null, so that Python's final flush does not raise again."""
    import os
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status (0 on success).

    Examples
    --------
    >>> main(["fk", "lecture_arm", "15", "-75", "15", "15", "--deg"])    # the lecture's T6
    lecture_arm: q1 = 15, q2 = -75, q3 = 15, q4 = 15 (deg)
    T6 =
         0.3995    -0.3750    -0.8365  -157.0575
         0.3750     0.8995    -0.2241   -13.0957
         0.8365    -0.2241     0.5000   379.5481
         0.0000     0.0000     0.0000     1.0000
    end point in the base frame (mm): [-157.0575 -13.0957 379.5481 1]
    0
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    from ._common import _WARNED
    _WARNED.clear()            # each warning once per command (also when main runs several in one process)
    try:
        status = args.func(args)
        sys.stdout.flush()     # inside the try: a closed pipe shows up here, not at interpreter exit
    except BrokenPipeError:    # `kinchain robots | head -1`: the reader has gone; stop quietly
        _quiet_stdout()
        return 141             # 128 + SIGPIPE, what a shell reports for a process killed by it
    except KeyboardInterrupt:
        print("kinchain: interrupted", file=sys.stderr)
        return 130
    except ModuleNotFoundError as exc:
        print(f"kinchain {args.command}: error: {_missing(exc)}", file=sys.stderr)
        return 1
    except (ValueError, TypeError, KeyError, OSError, NotImplementedError, ImportError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        print(f"kinchain {args.command}: error: {msg}", file=sys.stderr)
        return 1
    return 0 if status is None else int(status)
