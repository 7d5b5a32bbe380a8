"""A fuzzing worker: a long-lived process that reads file paths (JSON lines on stdin) and answers,
for each, what ``tinfit.read`` followed by ``tinfit.fit`` did (one JSON line on the reply pipe).

File descriptors 1 and 2 point at a capture file while a case runs, so whatever a C library
(libpng, libtiff, OpenEXR) or a Python logger prints is caught and reported with the case; the
replies go through a duplicate of the original stdout. Python warnings are recorded, not
raised, so a warning is reported without changing what the reader does. The parent kills and
restarts a worker that hangs or dies; nothing here tries to survive a crash.

Run as a script (``python worker.py``), not imported: it must not share the parent's state.
"""

import json
import os
import resource
import sys
import tempfile
import time
import traceback
import warnings


def _limit_memory(megabytes: int) -> None:
    # A hostile header must fail as MemoryError (or better, a TinfitError), never push the
    # machine into swap or the OOM killer.
    if megabytes > 0:
        limit = megabytes * 1024 * 1024
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


def _tolerance(raster) -> float:
    """0.5 % of the valid heights' range (a coarse fit: the readers are under test, not the
    core), computed without numpy warnings of its own."""
    import numpy as np

    z = np.asarray(raster.z)
    valid = raster.valid
    if not valid.any():
        return 1.0
    lo, hi = float(z[valid].min()), float(z[valid].max())
    tol = hi / 200 - lo / 200
    return tol if tol > 0 else 1.0


def run_case(path: str) -> dict:
    import tinfit

    start = time.perf_counter()
    reply = {"status": "ok"}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            raster = tinfit.read(path)
            reply["shape"] = list(raster.z.shape)
            tin = tinfit.fit(raster, tol=_tolerance(raster), threads=1)
            reply["vertices"] = int(tin.report.vertices)
        except tinfit.TinfitError as exc:
            reply = {"status": "error", "message": str(exc)}
        except BaseException as exc:  # noqa: BLE001 — reporting it is the point
            reply = {"status": "exception", "type": type(exc).__name__, "message": str(exc)[:500], "traceback": traceback.format_exc()[-3000:]}
    reply["seconds"] = time.perf_counter() - start
    if caught:
        reply["warnings"] = [f"{w.category.__name__}: {w.message} ({os.path.basename(w.filename)}:{w.lineno})" for w in caught[:5]]
    return reply


def main() -> None:
    memory_mb = int(os.environ.get("TINFIT_FUZZ_MEMORY_MB", "2048"))
    import numpy  # noqa: F401 — imported before the limit, with everything tinfit loads
    import tinfit  # noqa: F401

    try:
        import OpenImageIO as oiio

        oiio.attribute("threads", 1)  # one core per worker
    except ImportError:
        pass
    _limit_memory(memory_mb)
    replies = os.fdopen(os.dup(1), "w", buffering=1)
    capture = tempfile.TemporaryFile()
    os.dup2(capture.fileno(), 1)
    os.dup2(capture.fileno(), 2)
    replies.write(json.dumps({"ready": os.getpid()}) + "\n")
    for line in sys.stdin:
        request = json.loads(line)
        capture.seek(0)
        capture.truncate()
        reply = run_case(request["path"])
        sys.stdout.flush()
        sys.stderr.flush()
        capture.seek(0)
        printed = capture.read(4000).decode("utf-8", errors="replace")
        if printed:
            reply["printed"] = printed
        replies.write(json.dumps(reply) + "\n")


if __name__ == "__main__":
    main()
