"""The fuzzing harness under pytest: every saved finding replayed (a regression test each), a short
campaign over every format (marker ``fuzz``; ``TINFIT_FUZZ_SECONDS`` sets its budget, default
60, ``TINFIT_FUZZ_SEED`` its seed), and the harness's own judgement checked."""

import os

import pytest

from .mutate import mutate
from .runner import FORMATS, Campaign, Worker, case_bytes, failure, finding_files, seeds

FINDINGS = finding_files()


@pytest.fixture(scope="module")
def worker():
    w = Worker()
    yield w
    w.close()


@pytest.mark.parametrize("path", FINDINGS, ids=[os.path.basename(p) for p in FINDINGS])
def test_finding_is_now_a_tinfit_error_or_a_raster(worker, path):
    """A file that once crashed, hung, raised a foreign exception, printed or warned: now a
    one-line TinfitError or a valid fit, within the timeout, silently."""
    reply = worker.run(path)
    assert failure(reply) is None, reply


@pytest.mark.fuzz
def test_fuzz_campaign_finds_nothing():
    seconds = float(os.environ.get("TINFIT_FUZZ_SECONDS", "60"))
    seed = int(os.environ.get("TINFIT_FUZZ_SEED", "0"))
    campaign = Campaign(seed=seed, seconds=seconds, workers=1).run()
    assert all(t.runs > 0 for t in campaign.tallies.values()), campaign.report()
    assert not campaign.findings, campaign.report()


def test_cases_are_reproducible_and_differ():
    corpus = seeds()
    for kind in FORMATS:
        a = [case_bytes(kind, i, corpus[kind])[1] for i in range(20)]
        assert a == [case_bytes(kind, i, corpus[kind])[1] for i in range(20)]
        assert len(set(a)) >= 15  # mutations, not one damage repeated
        assert any(case_bytes(kind, i, corpus[kind], seed=1)[1] != case_bytes(kind, i, corpus[kind], seed=2)[1] for i in range(10))


def test_mutations_change_the_bytes():
    import random

    data = bytes(range(256)) * 4
    changed = sum(mutate(data, "tiff", random.Random(i)) != data for i in range(200))
    assert changed >= 190


def test_judgement_of_replies():
    assert failure({"status": "ok", "seconds": 0.1}) is None
    assert failure({"status": "error", "message": "x.tif: damaged", "seconds": 0.1}) is None
    assert failure({"status": "error", "message": "x.tif: two\nlines", "seconds": 0.1}) == "multiline"
    assert failure({"status": "exception", "type": "TypeError", "message": "", "seconds": 0.1}) == "exception"
    assert failure({"status": "ok", "seconds": 6.0}) == "timeout"
    assert failure({"status": "ok", "seconds": 0.1, "printed": "libpng error: CRC"}) == "printed"
    assert failure({"status": "ok", "seconds": 0.1, "warnings": ["RuntimeWarning: overflow"]}) == "warning"
    assert failure({"status": "crash", "message": "worker killed by signal 11", "seconds": 0.1}) == "crash"


def test_worker_is_killed_and_restarted_after_a_timeout(tmp_path):
    corpus = seeds(("npy",))["npy"]
    slow = Worker(timeout=1e-6)
    try:
        slow.run(corpus[0])  # starts the process; the run itself may or may not beat the timeout
        reply = slow.run(corpus[0])
        assert reply["status"] == "timeout" and slow.restarts >= 1 and slow.proc is None
    finally:
        slow.close()
    patient = Worker()
    try:
        assert patient.run(corpus[0])["status"] == "ok"
        patient.proc.kill()  # our own child dies between runs: the next run starts a new one
        patient.proc.wait()
        assert patient.run(corpus[0])["status"] == "ok"
    finally:
        patient.close()
