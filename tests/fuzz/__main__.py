"""Command line of the fuzzing harness: ``python -m tests.fuzz --help``."""

import argparse
import json
import os
import sys

from .runner import FINDINGS, FORMATS, TIMEOUT, Campaign, Worker, case_bytes, failure, seeds


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tests.fuzz", description="Mutation fuzzing of tinfit.read + tinfit.fit over every reader format.")
    ap.add_argument("--minutes", type=float, default=1.0, help="time budget of the campaign (default 1)")
    ap.add_argument("--runs", type=int, help="at most this many runs per format")
    ap.add_argument("--workers", type=int, default=1, help="worker processes, one core each (default 1)")
    ap.add_argument("--formats", default=",".join(FORMATS), help=f"comma-separated subset of {','.join(FORMATS)}")
    ap.add_argument("--seed", type=int, default=0, help="campaign seed: the same seed replays the same cases")
    ap.add_argument("--start", type=int, default=0, help="first case index per format (to continue a campaign)")
    ap.add_argument("--timeout", type=float, default=TIMEOUT, help=f"seconds a run may take (default {TIMEOUT:g})")
    ap.add_argument("--memory-mb", type=int, default=2048, help="address-space limit of a worker (default 2048)")
    ap.add_argument("--findings", default=FINDINGS, help="folder for new findings (default tests/fuzz/findings)")
    ap.add_argument("--no-save", action="store_true", help="count failures without saving them")
    ap.add_argument("--json", help="also write the figures as JSON to this file")
    ap.add_argument("--replay", nargs="+", metavar="FILE", help="run these files instead of a campaign")
    ap.add_argument("--case", help="FORMAT:INDEX — write that case's bytes to -o and run it")
    ap.add_argument("-o", "--output", help="where --case writes the bytes")
    args = ap.parse_args(argv)

    if args.replay or args.case:
        files = list(args.replay or [])
        if args.case:
            kind, index = args.case.split(":")
            source, data = case_bytes(kind, int(index), seeds((kind,))[kind], args.seed)
            out = args.output or f"case-{kind}-{index}-{os.path.basename(source)}"
            with open(out, "wb") as f:
                f.write(data)
            files.append(out)
        worker = Worker(args.timeout, args.memory_mb)
        bad = 0
        try:
            for path in files:
                if path.endswith(".txt"):
                    continue
                reply = worker.run(os.path.abspath(path))
                how = failure(reply, args.timeout)
                bad += how is not None
                print(f"{'FAIL ' + how if how else 'ok':<16} {path}: {json.dumps({k: v for k, v in reply.items() if k != 'traceback'})}")
                if how and "traceback" in reply:
                    print(reply["traceback"])
        finally:
            worker.close()
        return 1 if bad else 0

    formats = tuple(f for f in args.formats.split(",") if f)
    unknown = set(formats) - set(FORMATS)
    if unknown:
        ap.error(f"--formats: unknown {', '.join(sorted(unknown))}")
    campaign = Campaign(
        formats=formats,
        seed=args.seed,
        workers=args.workers,
        seconds=args.minutes * 60,
        runs=args.runs,
        start_index=args.start,
        timeout=args.timeout,
        memory_mb=args.memory_mb,
        save_to=None if args.no_save else args.findings,
        progress=True,
    ).run()
    print(campaign.report())
    if args.json:
        with open(args.json, "w") as f:
            json.dump(campaign.as_dict(), f, indent=1)
    return 1 if campaign.findings else 0


if __name__ == "__main__":
    sys.exit(main())
