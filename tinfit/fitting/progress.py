"""The fit's progress bar on a terminal, drawn by a thread while the core runs."""

from __future__ import annotations

import math
import time

import numpy as np


def progress_bar(progress, tol: float, stop_event, stream) -> None:
    """Draws a progress bar on `stream` once the fit has run for a second."""
    start = time.monotonic()
    first = None
    while not stop_event.wait(0.2):
        if time.monotonic() - start < 1.0:
            continue
        vertices, worst = progress.read()
        if not np.isfinite(worst) or worst <= 0:
            continue
        first = first or worst
        # Progress in log(error): from the first reported worst error down to tol.
        span = math.log(first / tol) if first > tol else 1.0
        frac = min(max(math.log(first / worst) / span, 0.0), 1.0) if span > 0 else 1.0
        bar = "#" * int(30 * frac)
        stream.write(f"\rfitting [{bar:<30}] {vertices} vertices, max error {worst:.4g} ")
        stream.flush()
    if first is not None:
        stream.write("\r" + " " * 79 + "\r")
        stream.flush()
