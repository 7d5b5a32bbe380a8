"""Mutation fuzzing of tinfit's heightfield readers (``tinfit.read`` followed by ``tinfit.fit``).

    python -m tests.fuzz --minutes 30 --workers 1        # a campaign; findings saved in findings/
    python -m tests.fuzz --replay tests/fuzz/findings/*  # what each file does now
    python -m tests.fuzz --case tiff:1234 -o case.tif    # write one case's bytes

``corpus/`` holds the seeds (``make_corpus.py`` wrote them), ``mutate.py`` the mutations,
``worker.py`` the process that runs a case, ``runner.py`` the loop and the judgement.
``test_findings.py`` runs a short campaign (marker ``fuzz``; ``TINFIT_FUZZ_SECONDS`` sets its
budget) and replays every saved finding.
"""
