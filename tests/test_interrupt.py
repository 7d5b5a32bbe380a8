"""Interruption loses nothing: Ctrl-C, SIGTERM and SIGKILL at random moments of `tinfit` and
`tinfit tiles` leave no partial output, no temporary file that the next run does not sweep, a
good existing file untouched, and a rerun that ends with the bytes of an uninterrupted run.
Ctrl-C stops a long fit within a second; pool workers die with their parent; two runs into one
directory cannot mix."""

import json
import os
import random
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from data_synth import heightfields as hf

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="signals and /proc as on Linux")

CLI = [sys.executable, "-m", "tinfit.cli"]


def _default_signals():
    # As from a terminal: a process started with SIGINT ignored keeps ignoring it, which Python
    # and tinfit rightly honour — and a shell starts its background jobs so (`.ci/run &`, then
    # pytest, then this child, all inherit it). Ctrl-C latency is about the other case.
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def start(*args):
    # A session of its own: a signal to the test's group does not reach it, and killpg reaches
    # the run and its workers alike (as Ctrl-C in a terminal does).
    return subprocess.Popen(
        [*CLI, *map(str, args)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True, preexec_fn=_default_signals
    )


def run(*args):
    return subprocess.run([*CLI, *map(str, args)], capture_output=True, text=True)


def temporaries(folder):
    return sorted(os.path.join(r, n) for r, _, files in os.walk(folder) for n in files if n.startswith(".tinfit-"))


def children(pid):
    kids = set()
    try:
        for tid in os.listdir(f"/proc/{pid}/task"):
            with open(f"/proc/{pid}/task/{tid}/children") as f:
                kids |= {int(k) for k in f.read().split()}
    except OSError:
        pass
    return kids


def alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def snapshot(folder):
    return {
        os.path.relpath(os.path.join(r, n), folder): open(os.path.join(r, n), "rb").read()
        for r, _, files in os.walk(folder)
        for n in files
    }


@pytest.fixture(scope="module")
def long_dem(tmp_path_factory):
    """fBm 1025²: the greedy fit at tol 0.5 places a million vertices in several seconds."""
    p = tmp_path_factory.mktemp("long") / "long.npy"
    np.save(p, hf.fbm(1025, seed=3))
    return p


@pytest.fixture(scope="module")
def longer_dem(tmp_path_factory):
    """fBm 2049²: four tiles of 1025² at tol 0.5, each about 5 s of work on one core."""
    p = tmp_path_factory.mktemp("longer") / "longer.npy"
    np.save(p, hf.fbm(2049, seed=3))
    return p


@pytest.fixture(scope="module")
def mid_dem(tmp_path_factory):
    p = tmp_path_factory.mktemp("mid") / "mid.npy"
    np.save(p, hf.fbm(257, seed=5))
    return p


def wait_until_fitting(p, timeout=30.0):
    """Waits until process p runs the core's fit (its thread "tinfit-refine" exists), so that a
    signal sent next lands in the fit, not in the imports (a fixed sleep raced a slow start)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and p.poll() is None:
        try:
            names = [open(f"/proc/{p.pid}/task/{t}/comm").read().strip() for t in os.listdir(f"/proc/{p.pid}/task")]
        except OSError:
            names = []
        if "tinfit-refine" in names:
            time.sleep(0.2)  # well inside the fit (it takes seconds)
            return
        time.sleep(0.02)
    pytest.fail("the fit never started (or ended first)")


def test_ctrl_c_stops_a_long_fit_within_a_second(long_dem, tmp_path):
    out = tmp_path / "long.obj"
    p = start(long_dem, "--tol", 0.5, "--optimize", "none", "-o", out)
    wait_until_fitting(p)
    assert p.poll() is None, "the fit finished before it could be interrupted"
    t0 = time.monotonic()
    p.send_signal(signal.SIGINT)
    err = p.communicate(timeout=30)[1]
    latency = time.monotonic() - t0
    assert p.returncode == 130 and err == "tinfit: interrupted\n", err
    assert latency < 1.0, f"Ctrl-C took {latency:.2f} s"
    assert not out.exists() and temporaries(tmp_path) == []


def test_sigterm_is_handled_like_ctrl_c(long_dem, tmp_path):
    out = tmp_path / "long.obj"
    out.write_bytes(b"a good mesh from before")
    p = start(long_dem, "--tol", 0.5, "--optimize", "remove", "-o", out)
    wait_until_fitting(p)
    t0 = time.monotonic()
    p.send_signal(signal.SIGTERM)
    err = p.communicate(timeout=30)[1]
    assert p.returncode == 128 + signal.SIGTERM and err == "tinfit: stopped by SIGTERM\n", err
    assert time.monotonic() - t0 < 1.0
    assert out.read_bytes() == b"a good mesh from before" and temporaries(tmp_path) == []


def test_fit_killed_at_random_moments(mid_dem, tmp_path):
    """SIGKILL, SIGTERM or SIGINT at a random moment of a fit that replaces a good file: the
    file is the old one or the complete new one, never a part; what SIGKILL leaves the next
    run sweeps; the rerun writes the bytes of an uninterrupted run."""
    out = tmp_path / "mesh.obj"
    args = (mid_dem, "--tol", 0.1, "--optimize", "none", "-o", out, "--report", tmp_path / "report.json")
    t0 = time.monotonic()
    assert run(*args).returncode == 0
    duration = time.monotonic() - t0
    reference = out.read_bytes()
    assert run(mid_dem, "--tol", 5, "-o", out).returncode == 0
    old = out.read_bytes()
    rng = random.Random(12)
    for sig in (signal.SIGKILL, signal.SIGTERM, signal.SIGKILL, signal.SIGINT, signal.SIGKILL):
        left = temporaries(tmp_path)  # what earlier kills left, if no run has reached its sweep since
        p = start(*args)
        time.sleep(rng.uniform(0.3, 1.0) * duration)
        p.send_signal(sig)
        p.communicate(timeout=30)
        assert out.read_bytes() in (old, reference)
        if sig != signal.SIGKILL:
            assert set(temporaries(tmp_path)) <= set(left), sig  # a run that is told to stop removes its own
        if out.read_bytes() == reference:  # it finished before the signal: start from the old file again
            out.write_bytes(old)
    r = run(*args)
    assert r.returncode == 0, r.stderr
    assert out.read_bytes() == reference
    assert temporaries(tmp_path) == []


def test_tiles_killed_at_random_moments_resume_to_the_same_bytes(mid_dem, tmp_path):
    args = ("tiles", mid_dem, "--tol", 0.1, "--tile-size", 64, "--workers", 2, "--optimize", "none")
    t0 = time.monotonic()
    assert run(*args, "-o", tmp_path / "reference").returncode == 0
    duration = time.monotonic() - t0
    reference = snapshot(tmp_path / "reference")
    out = tmp_path / "tiles"
    rng = random.Random(7)
    for sig in (signal.SIGKILL, signal.SIGTERM, signal.SIGKILL, signal.SIGINT):
        left = temporaries(out)
        p = start(*args, "-o", out)
        time.sleep(rng.uniform(0.3, 1.0) * duration)
        workers = children(p.pid)
        os.killpg(p.pid, sig) if sig == signal.SIGINT else p.send_signal(sig)  # Ctrl-C reaches the whole group
        p.communicate(timeout=30)
        deadline = time.monotonic() + 10
        while any(alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not any(alive(w) for w in workers), f"workers outlived their parent ({sig!r})"
        if sig != signal.SIGKILL:
            assert set(temporaries(out)) <= set(left), sig
        for name, data in snapshot(out).items() if out.exists() else ():
            if name.endswith(".obj"):
                assert data == reference[name], name  # a tile is whole or absent
    r = run(*args, "-o", out)
    assert r.returncode == 0, r.stderr
    assert snapshot(out) == reference  # every tile and the manifest, byte for byte; no temporary file


def test_workers_die_with_their_killed_parent_and_a_second_run_is_refused(longer_dem, tmp_path):
    out = tmp_path / "tiles"
    # Four tiles of 1025² samples, each several seconds of work: a worker that only noticed its
    # parent's death at the end of its task would outlive it by seconds. (Four tiles of 513² of
    # fBm 1025² took 1.9 s in all once the scan got faster: the run could end before the checks.)
    p = start("tiles", longer_dem, "--tol", 0.5, "--tile-size", 1024, "--workers", 2, "--optimize", "remove", "-o", out)
    deadline = time.monotonic() + 30
    while len(children(p.pid)) < 3 and time.monotonic() < deadline:  # two workers and the resource tracker
        time.sleep(0.05)
    time.sleep(1.5)  # the workers have started (a worker still starting exits with its pipe) and are fitting
    workers = children(p.pid)
    assert len(workers) >= 3 and p.poll() is None
    # A second run into the same directory, with other options, while the first holds it.
    r = run("tiles", longer_dem, "--tol", 3, "--tile-size", 256, "--workers", 1, "-o", out)
    assert r.returncode == 2 and "another tinfit run is writing into this directory" in r.stderr, r.stderr
    assert r.stderr.count("\n") == 1
    assert p.poll() is None, "the first run ended before the second tried: make it longer"
    p.kill()  # SIGKILL: no chance to stop its workers itself
    p.communicate(timeout=30)
    deadline = time.monotonic() + 1.0
    while any(alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.02)
    assert not any(alive(w) for w in workers), "pool workers outlived their killed parent by more than a second"
    assert temporaries(out) == []  # each cleaned up after itself
    manifest = out / "manifest.json"
    if manifest.exists():
        assert json.loads(manifest.read_text())["options"]["tol"] == 0.5  # the second run wrote nothing


def test_a_held_directory_is_refused_before_anything_is_written(mid_dem, tmp_path):
    from tinfit.io.atomic import locked_folder

    out = tmp_path / "tiles"
    assert run("tiles", mid_dem, "--tol", 2, "--tile-size", 128, "-o", out).returncode == 0
    before = snapshot(out)
    with locked_folder(str(out)):
        r = run("tiles", mid_dem, "--tol", 1, "--tile-size", 128, "-o", out)
    assert r.returncode == 2 and "another tinfit run" in r.stderr and r.stderr.count("\n") == 1, r.stderr
    assert snapshot(out) == before


def test_sweep_removes_what_dead_writers_left_and_spares_live_ones(tmp_path):
    from tinfit.io.atomic import atomic_write, sweep

    stale = tmp_path / ".tinfit-0123456789abcdef.part"
    stale.write_bytes(b"half a mesh")  # no process holds it: a killed run's
    other = tmp_path / "notes.part"
    other.write_bytes(b"not ours")
    with atomic_write(tmp_path / "mesh.obj") as f:
        f.write(b"v 0 0 0\n")
        live = temporaries(tmp_path)
        assert str(stale) in live and len(live) == 2
        assert sweep(str(tmp_path)) == 1  # the live temporary file is locked by its writer
        assert temporaries(tmp_path) == [p for p in live if p != str(stale)]
    assert (tmp_path / "mesh.obj").read_bytes() == b"v 0 0 0\n"
    assert temporaries(tmp_path) == [] and other.exists()


def test_files_written_together_appear_together(tmp_path):
    from tinfit.io.atomic import atomic_write, together

    (tmp_path / "a").write_bytes(b"old a")
    with pytest.raises(RuntimeError):
        with together():
            with atomic_write(tmp_path / "a") as f:
                f.write(b"new a")
            assert (tmp_path / "a").read_bytes() == b"old a"  # not renamed yet
            with atomic_write(tmp_path / "b") as f:
                f.write(b"new b")
            raise RuntimeError("stopped between the two")
    assert (tmp_path / "a").read_bytes() == b"old a" and not (tmp_path / "b").exists()
    assert temporaries(tmp_path) == []
    with together():
        for name in ("a", "b"):
            with atomic_write(tmp_path / name) as f:
                f.write(b"new " + name.encode())
    assert (tmp_path / "a").read_bytes() == b"new a" and (tmp_path / "b").read_bytes() == b"new b"
    assert temporaries(tmp_path) == []


def test_a_cancelled_fit_stops_within_a_step_in_the_greedy_loop_or_the_optimizer():
    """``FitProgress.cancel`` (what Ctrl-C sets) stops the core wherever it is: here a third of
    the way through the greedy loop, and through the optimizer, as timed by an uncancelled fit
    (timed again, and tried again, if the machine got faster and the fit ended first)."""
    import threading

    from tinfit import _core

    z = np.ascontiguousarray(hf.fbm(513, seed=5), dtype=np.float64)

    def fit(progress=None):
        return _core.refine_grid(z, tol=0.5, optimize="relocate", threads=1, progress=progress)

    for phase in ("greedy", "optimize"):
        for attempt in range(3):
            seconds = fit()["report"]["phase_seconds"]
            at = seconds["greedy"] / 3 if phase == "greedy" else seconds["greedy"] + seconds["optimize"] / 3
            handle = _core.FitProgress()
            cancelled = []
            timer = threading.Timer(at, lambda: (cancelled.append(time.monotonic()), handle.cancel()))
            timer.start()
            try:
                fit(handle)
            except KeyboardInterrupt as exc:
                latency = time.monotonic() - cancelled[0]
                assert str(exc) == "fit cancelled"
                assert latency < 0.25, f"the core took {latency:.3f} s to stop ({phase})"
                break
            finally:
                timer.join()
        else:
            pytest.fail(f"three fits ended before their cancel ({phase})")
