"""The fuzzing loop: mutated seeds, run by a pool of worker processes, judged, counted, and the
failures saved as findings.

A case is (format, index): its seed is the format's ``index mod len(seeds)``-th corpus file and
its mutations are drawn from ``random.Random(f"{seed}:{format}:{index}")``, so the same seed and
index give the same bytes on every machine. Formats take turns, so a time budget spreads
evenly over them.

A run **fails** when the worker dies (a signal or an exit), takes longer than the timeout,
raises anything but ``TinfitError``, raises a ``TinfitError`` whose message is not one line,
prints anything to stdout or stderr (the library is silent: the CLI adds its own one line), or
emits a Python warning. Each distinct failure (format, kind, exception type, message with the
numbers taken out) is saved once under ``findings/`` with a ``.txt`` beside it saying what
happened; ``test_findings.py`` replays every one of them.
"""

from __future__ import annotations

import hashlib
import json
import os
import random
import re
import select
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter, defaultdict
from dataclasses import dataclass, field

from .mutate import mutate

HERE = os.path.dirname(os.path.abspath(__file__))
CORPUS = os.path.join(HERE, "corpus")
FINDINGS = os.path.join(HERE, "findings")
WORKER = os.path.join(HERE, "worker.py")
SUFFIX_FORMAT = {".exr": "exr", ".tif": "tiff", ".png": "png", ".hgt": "hgt", ".asc": "asc", ".npy": "npy"}
FORMATS = ("exr", "tiff", "png", "hgt", "asc", "npy")
TIMEOUT = 5.0  # seconds per run, read and fit together
STARTUP_TIMEOUT = 60.0
FAILURE_KINDS = ("crash", "timeout", "exception", "multiline", "printed", "warning")


def seeds(formats=FORMATS) -> dict[str, list[str]]:
    found = defaultdict(list)
    for name in sorted(os.listdir(CORPUS)):
        kind = SUFFIX_FORMAT.get(os.path.splitext(name)[1].lower())
        if kind in formats:
            found[kind].append(os.path.join(CORPUS, name))
    missing = [f for f in formats if not found[f]]
    if missing:
        raise SystemExit(f"no seeds for {', '.join(missing)} in {CORPUS} (run tests/fuzz/make_corpus.py)")
    return dict(found)


def case_bytes(kind: str, index: int, seed_files: list[str], seed: int = 0) -> tuple[str, bytes]:
    """The seed file a case starts from and its mutated bytes."""
    source = seed_files[index % len(seed_files)]
    with open(source, "rb") as f:
        data = f.read()
    return source, mutate(data, kind, random.Random(f"{seed}:{kind}:{index}"))


# --- workers ------------------------------------------------------------------------------------


def _worker_env() -> dict:
    """The parent's environment with the ``tinfit`` it imports first on the path."""
    import tinfit

    env = dict(os.environ)
    root = os.path.dirname(os.path.dirname(os.path.abspath(tinfit.__file__)))
    env["PYTHONPATH"] = os.pathsep.join([root] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    env.setdefault("RAYON_NUM_THREADS", "1")
    return env


class Worker:
    """One worker process (``worker.py``); ``run`` returns its verdict on one file, restarting
    the process after a crash or a timeout."""

    def __init__(self, timeout: float = TIMEOUT, memory_mb: int = 2048):
        self.timeout = timeout
        self.memory_mb = memory_mb
        self.proc = None
        self.restarts = 0

    def _start(self):
        env = _worker_env()
        env["TINFIT_FUZZ_MEMORY_MB"] = str(self.memory_mb)
        self.proc = subprocess.Popen([sys.executable, WORKER], stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env, text=True, bufsize=1)
        ready = self._reply(STARTUP_TIMEOUT)
        if ready is None or "ready" not in ready:
            self.close()
            raise RuntimeError(f"fuzz worker did not start: {ready}")

    def _reply(self, timeout):
        ready, _, _ = select.select([self.proc.stdout], [], [], timeout)
        if not ready:
            return None
        line = self.proc.stdout.readline()
        return json.loads(line) if line else {"eof": True}

    def run(self, path: str) -> dict:
        if self.proc is None or self.proc.poll() is not None:
            self._start()
        start = time.perf_counter()
        try:
            self.proc.stdin.write(json.dumps({"path": path}) + "\n")
            self.proc.stdin.flush()
        except BrokenPipeError:
            pass
        reply = self._reply(self.timeout)
        wall = time.perf_counter() - start
        if reply is None:
            self._kill()
            return {"status": "timeout", "seconds": wall, "message": f"no answer within {self.timeout:g} s"}
        if "eof" in reply:
            code = self.proc.wait()
            self.proc = None
            self.restarts += 1
            how = f"killed by signal {-code}" if code < 0 else f"exited with status {code}"
            return {"status": "crash", "seconds": wall, "message": f"worker {how}"}
        reply["wall"] = wall
        return reply

    def _kill(self):
        if self.proc is not None:
            self.proc.kill()  # our own child, by its handle
            self.proc.wait()
            self.proc = None
            self.restarts += 1

    def close(self):
        if self.proc is not None:
            try:
                self.proc.stdin.close()
                self.proc.wait(timeout=5)
            except (OSError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait()
            self.proc = None


def failure(reply: dict, timeout: float = TIMEOUT) -> str | None:
    """The kind of failure a worker's reply shows, or None for a good run (a valid result or a
    one-line TinfitError, quickly, silently)."""
    status = reply["status"]
    if status in ("crash", "timeout", "exception"):
        return status
    if reply.get("seconds", 0.0) > timeout:
        return "timeout"
    if status == "error" and ("\n" in reply["message"] or not reply["message"].strip()):
        return "multiline"
    if reply.get("printed"):
        return "printed"
    if reply.get("warnings"):
        return "warning"
    return None


def signature(kind: str, how: str, reply: dict) -> str:
    text = reply.get("type", "") + ": " + (reply.get("warnings") or [reply.get("printed") or reply.get("message", "")])[0]
    text = text.strip().splitlines()[0] if text.strip() else text
    if how == "printed":  # libpng names the chunk it choked on: the reason after it is the bug
        text = text.rsplit(": ", 1)[-1]
    text = re.sub(r"/\S+", "PATH", text)
    text = re.sub(r"0x[0-9a-fA-F]+|\d+(\.\d+)?(e[-+]?\d+)?", "N", text)
    return f"{kind} {how} {text[:120]}"


# --- the campaign -------------------------------------------------------------------------------


@dataclass
class Tally:
    runs: int = 0
    ok: int = 0
    errors: int = 0  # TinfitError, one line
    failures: Counter = field(default_factory=Counter)  # kind -> count
    max_seconds: float = 0.0

    def row(self, kind: str) -> str:
        f = self.failures
        return (
            f"{kind:<6} {self.runs:>8} {self.ok:>8} {self.errors:>8} {f['crash']:>6} {f['exception']:>6} {f['timeout']:>6} "
            f"{f['printed'] + f['multiline']:>6} {f['warning']:>6} {self.max_seconds:>7.2f}"
        )


HEADER = f"{'format':<6} {'runs':>8} {'valid':>8} {'error':>8} {'crash':>6} {'except':>6} {'>5s':>6} {'output':>6} {'warn':>6} {'max s':>7}"


@dataclass
class Campaign:
    formats: tuple = FORMATS
    seed: int = 0
    workers: int = 1
    seconds: float | None = 60.0
    runs: int | None = None  # per format; with seconds, whichever ends first
    start_index: int = 0
    timeout: float = TIMEOUT
    memory_mb: int = 2048
    save_to: str | None = None  # a findings folder, or None to keep them in memory only
    progress: bool = False
    tallies: dict = field(default_factory=dict)
    findings: dict = field(default_factory=dict)  # signature -> (kind, index, how, reply, saved path)

    def run(self) -> "Campaign":
        corpus = seeds(self.formats)
        self.tallies = {k: Tally() for k in self.formats}
        lock = threading.Lock()
        counter = iter(range(10**12))
        deadline = None if self.seconds is None else time.monotonic() + self.seconds
        scratch = tempfile.mkdtemp(prefix="tinfit-fuzz-")

        def next_case():
            with lock:
                if broken or (deadline is not None and time.monotonic() >= deadline):
                    return None
                n = next(counter)
            kind = self.formats[n % len(self.formats)]
            index = self.start_index + n // len(self.formats)
            if self.runs is not None and index >= self.start_index + self.runs:
                return None
            return kind, index

        broken = []

        def loop(slot):
            worker = Worker(self.timeout, self.memory_mb)
            try:
                while (case := next_case()) is not None:
                    kind, index = case
                    source, data = case_bytes(kind, index, corpus[kind], self.seed)
                    path = os.path.join(scratch, f"w{slot}-{os.path.basename(source)}")
                    with open(path, "wb") as f:
                        f.write(data)
                    reply = worker.run(path)
                    with lock:
                        self._record(kind, index, source, data, reply)
            except BaseException as exc:  # a bug of the harness: stop every loop and re-raise
                broken.append(exc)
                raise
            finally:
                worker.close()

        threads = [threading.Thread(target=loop, args=(i,), daemon=True) for i in range(self.workers)]
        started = time.monotonic()
        for t in threads:
            t.start()
        last = started
        try:
            while any(t.is_alive() for t in threads):
                for t in threads:
                    t.join(timeout=1.0)
                if self.progress and time.monotonic() - last > 60:
                    last = time.monotonic()
                    runs = sum(t.runs for t in self.tallies.values())
                    bad = sum(sum(t.failures.values()) for t in self.tallies.values())
                    print(f"[{last - started:7.0f} s] {runs} runs, {bad} failures, {len(self.findings)} distinct", file=sys.stderr, flush=True)
        finally:
            shutil.rmtree(scratch, ignore_errors=True)
        if broken:
            raise broken[0]
        return self

    def _record(self, kind, index, source, data, reply):
        tally = self.tallies[kind]
        tally.runs += 1
        tally.max_seconds = max(tally.max_seconds, reply.get("seconds", 0.0))
        how = failure(reply, self.timeout)
        if how is None:
            if reply["status"] == "ok":
                tally.ok += 1
            else:
                tally.errors += 1
            return
        tally.failures[how] += 1
        sig = signature(kind, how, reply)
        if sig in self.findings:
            return
        saved = save_finding(self.save_to, kind, index, self.seed, source, data, how, reply) if self.save_to else None
        self.findings[sig] = (kind, index, how, reply, saved)

    def report(self) -> str:
        lines = [HEADER] + [self.tallies[k].row(k) for k in self.formats]
        total = Tally()
        for t in self.tallies.values():
            total.runs += t.runs
            total.ok += t.ok
            total.errors += t.errors
            total.failures.update(t.failures)
            total.max_seconds = max(total.max_seconds, t.max_seconds)
        lines.append(total.row("all"))
        for sig, (kind, index, how, reply, saved) in sorted(self.findings.items()):
            lines.append(f"  {how:<9} {kind}:{index}  {sig.split(' ', 2)[2]}" + (f"  -> {os.path.relpath(saved)}" if saved else ""))
        return "\n".join(lines)

    def as_dict(self) -> dict:
        return {
            "seed": self.seed,
            "formats": {k: {"runs": t.runs, "valid": t.ok, "tinfit_error": t.errors, "failures": dict(t.failures), "max_seconds": t.max_seconds} for k, t in self.tallies.items()},
            "findings": [{"format": k, "index": i, "kind": how, "reply": r, "file": s} for k, i, how, r, s in self.findings.values()],
        }


def save_finding(folder, kind, index, seed, source, data, how, reply) -> str:
    os.makedirs(folder, exist_ok=True)
    digest = hashlib.sha1(data).hexdigest()[:10]
    base = os.path.basename(source)
    path = os.path.join(folder, f"{kind}-{how}-{digest}-{base}")
    with open(path, "wb") as f:
        f.write(data)
    what = {k: reply[k] for k in ("status", "type", "message", "warnings", "printed", "seconds") if k in reply}
    with open(path + ".txt", "w") as f:
        f.write(f"case {kind}:{index} (seed {seed}) from corpus/{base}\n{json.dumps(what, indent=1)}\n")
    return path


def finding_files(folder: str = FINDINGS) -> list[str]:
    if not os.path.isdir(folder):
        return []
    return sorted(os.path.join(folder, n) for n in os.listdir(folder) if not n.endswith(".txt") and not n.startswith("."))
