"""Timing and machine facts shared by the benchmark scripts."""

import gc
import platform
import time
from pathlib import Path


def time_once(fn, *args):
    """Wall seconds, CPU seconds of this process and result of one call of ``fn(*args)``
    (gc collected before, off during). The engines are single-threaded, so CPU / wall well
    below 1 means another process had the CPU."""
    gc.collect()
    gc.disable()
    try:
        c0, t0 = time.process_time(), time.perf_counter()
        out = fn(*args)
        t1, c1 = time.perf_counter(), time.process_time()
        return t1 - t0, c1 - c0, out
    finally:
        gc.enable()


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()
