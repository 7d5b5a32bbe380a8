"""The ``tinfit`` command: global flags (anywhere on the line), the commands, and how a run ends
(exit status 0; 2 and one line for a user error; 1 for a bug; no traceback unless --debug)."""

from __future__ import annotations

import argparse
import logging
import os
import re
import sys
import time

from tinfit.cli import batch, delaunay, features, fit, options, preview, stats, tiles
from tinfit.cli.options import INTERNAL_ERROR, USAGE_ERROR, version

# One module per command, in the order --help lists them; fit is the default command.
COMMANDS = {"fit": fit, "tiles": tiles, "batch": batch, "features": features, "stats": stats, "preview": preview, "delaunay": delaunay}

EXAMPLES = """\
examples:
  $ tinfit fit dem.tif --tol 1.0 -o tile.obj --report report.json
  $ tinfit dem.tif --tol 1.0 -o tile.obj               # fit is the default command
  $ tinfit tiles big.exr --tol 2 --tile-size 1024 -o tiles/
  $ tinfit stats tile.obj -v                           # global flags go anywhere
  $ tinfit COMMAND --help                              # each command's flags and examples"""


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Examples kept as written; an option's default shown where argparse knows it."""

    def _get_help_string(self, action):
        text = action.help or ""
        if "default" not in text and action.default not in (None, False, argparse.SUPPRESS) and action.option_strings:
            text += " (default: %(default)s)"
        return text


class Parser(argparse.ArgumentParser):
    """argparse with the examples formatter, and usage errors as one line (exit status 2)."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message):
        self.exit(USAGE_ERROR, f"tinfit: {message} (see {self.prog} --help)\n")


def _globals() -> argparse.ArgumentParser:
    """The global flags, listed in every command's help (``split_globals`` takes them anywhere)."""
    g = argparse.ArgumentParser(add_help=False)
    o = g.add_argument_group("global flags (anywhere on the line)")
    o.add_argument("-v", "--verbose", action="count", default=0, help="say more: -v what each phase did, -vv debugging detail")
    o.add_argument("-q", "--quiet", action="count", default=0, help="say nothing but errors (no progress, no summary)")
    o.add_argument("--debug", action="store_true", help="show Python tracebacks")
    o.add_argument("--version", action="version", version=version(), help="tinfit's version and build profile (release or debug)")
    return g


def build_parser() -> Parser:
    """``tinfit``: every command with a one-line summary."""
    parent = _globals()
    p = Parser(
        prog="tinfit",
        description="Terrain TINs with a guaranteed vertical error, on an exact Delaunay core.",
        epilog=EXAMPLES,
        parents=[parent],
    )
    sub = p.add_subparsers(dest="command", title="commands", metavar="COMMAND")
    for module in COMMANDS.values():
        module.add_parser(sub, [parent])
    return p


GLOBAL_FLAGS = {"--debug": "debug", "--verbose": "verbose", "--quiet": "quiet", "--version": "version"}


def split_globals(argv: list[str]) -> tuple[dict, list[str]]:
    """The global flags wherever they stand (before ``--``), and the rest of the line."""
    found = {"debug": False, "verbose": 0, "quiet": 0, "version": False}
    rest: list[str] = []
    for i, a in enumerate(argv):
        if a == "--":
            rest += argv[i:]
            break
        name = GLOBAL_FLAGS.get(a)
        if name in ("debug", "version"):
            found[name] = True
        elif name is not None:
            found[name] += 1
        elif re.fullmatch(r"-[vq]+", a):
            found["verbose"] += a.count("v")
            found["quiet"] += a.count("q")
        else:
            rest.append(a)
    return found, rest


def with_command(rest: list[str]) -> list[str]:
    """The line with its command: ``tinfit IN …`` is ``tinfit fit IN …``."""
    if not rest or rest[0] in COMMANDS or rest[0] in ("-h", "--help"):
        return rest
    return ["fit", *rest]


class _Stderr(logging.Handler):
    """Log lines on whatever ``sys.stderr`` is when they are emitted, as ``tinfit: …``."""

    def emit(self, record):
        try:
            level = "" if record.levelno < logging.WARNING else record.levelname.lower() + ": "
            sys.stderr.write(f"tinfit: {level}{record.getMessage()}\n")
        except Exception:
            self.handleError(record)


def _logging(verbose: int, quiet: int) -> None:
    """-v: info, -vv: debug; -q: errors only; else warnings."""
    logger = logging.getLogger("tinfit")
    for h in [h for h in logger.handlers if isinstance(h, _Stderr)]:
        logger.removeHandler(h)
    logger.addHandler(_Stderr())
    logger.propagate = False
    level = logging.WARNING + 10 * (min(quiet, 1) - min(verbose, 2))
    logger.setLevel(level)


def main(argv=None) -> int:
    # The command's time: from the process's start when this is the ``tinfit`` command, from
    # this call when a program calls main([...]).
    options.STARTED = options.process_start() if argv is None else time.perf_counter()
    argv = list(sys.argv[1:] if argv is None else argv)
    flags, rest = split_globals(argv)
    if flags["version"]:
        print(version())
        return 0
    parser = build_parser()
    if not rest:
        parser.print_usage(sys.stderr)
        return USAGE_ERROR
    args = parser.parse_args(with_command(rest))
    if not getattr(args, "run", None):
        parser.print_usage(sys.stderr)
        return USAGE_ERROR
    args.debug, args.verbose, args.quiet = flags["debug"], flags["verbose"], flags["quiet"] > 0
    _logging(args.verbose, flags["quiet"])
    from tinfit.errors import InternalError, TinfitError
    from tinfit.tiles.executors import Terminated, raise_on_termination

    raise_on_termination()  # SIGTERM is stopped as Ctrl-C is: temporary files removed, one line
    try:
        return args.run(args)
    except InternalError as exc:
        if args.debug:
            raise
        print(f"tinfit: {exc}", file=sys.stderr)
        return INTERNAL_ERROR
    except TinfitError as exc:
        if args.debug:
            raise
        print(f"tinfit: {exc}", file=sys.stderr)
        return USAGE_ERROR
    except Terminated as exc:
        print(f"tinfit: stopped by {exc}", file=sys.stderr)
        return 128 + exc.signum
    except KeyboardInterrupt:
        print("tinfit: interrupted", file=sys.stderr)
        return 130
    except MemoryError:
        print("tinfit: out of memory", file=sys.stderr)
        return INTERNAL_ERROR
    except BrokenPipeError:
        # The reader went away (`tinfit stats m.obj | head`): not an error of ours. Point
        # stdout at /dev/null so the interpreter's final flush does not complain either.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as exc:
        if args.debug:
            raise
        if isinstance(exc, OSError) and exc.filename:  # the file system refused: not a bug of ours
            print(f"tinfit: {exc.filename}: {exc.strerror}", file=sys.stderr)
            return USAGE_ERROR
        # A bug: one line all the same (the traceback with --debug).
        detail = " ".join(str(exc).split())
        print(f"tinfit: internal error: {type(exc).__name__}{': ' + detail if detail else ''} (please report this; --debug shows where)", file=sys.stderr)
        return INTERNAL_ERROR
