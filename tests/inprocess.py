"""The ``tinfit`` command line run in the test's own process (``tinfit.cli.main``), which saves
an interpreter start: exit status, stdout and stderr as a ``CompletedProcess``."""

import contextlib
import io
import subprocess


def cli(*args):
    from tinfit.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in args])
        except SystemExit as exc:
            code = exc.code
    return subprocess.CompletedProcess(args, code, out.getvalue(), err.getvalue())
