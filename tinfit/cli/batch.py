"""``tinfit batch``: many heightfield files (or a TOML job file) fitted with matching shared borders."""

from __future__ import annotations

import os

from tinfit.cli.options import (
    ALIASES,
    BATCH_KEYS,
    TASK_OPTIONS,
    add_knobs,
    add_preset_options,
    as_flags,
    check_tol,
    checked,
    given,
    options,
    read_toml,
)
from tinfit.cli.tiles import PER_TILE, executor, run_batch, task_options

SUMMARY = "fit many DEMs (or a TOML job file) with matching shared borders"
EXAMPLES = """\
examples:
  $ tinfit batch N37W122.hgt N37W123.hgt N38W122.hgt --tol 5 -o out/ --format glb
  $ tinfit batch job.toml -o out/                 # job.toml: inputs = ["a.tif", "b.tif"], tol = 5, ...
  $ tinfit batch *.tif --preset flightsim-glb --tol 2 -o out/ --workers 2
  $ tinfit batch heightmaps/*.png --tol 1 --pixel-size 30 -o out/   # one pixel size for every file

A job file takes inputs = [files] (relative to it) and any of these options as keys; flags
override the job, the job overrides --config and --preset."""

JOB_KEYS = ("inputs", *BATCH_KEYS)

# Help that differs from the knob's own for a batch.
PER_FILE = {
    "max_vertices": "stop refining each file at this many vertices",
    "max_triangles": "stop refining each file at this many triangles",
    "pixel_size": "ground size of a sample, DX or DX DY, for every file (as tinfit fit takes it: a georeferenced file's own "
    "is replaced; files on one grid are scaled together, so they still meet)",
    "origin": "world position of the top-left sample; one input only (for several it would stack them all at one point)",
    "threads": "threads of each file's fit (default: 1, the parallelism being --workers; the TIN is the same for any number)",
}


def add_parser(sub, parents) -> None:
    b = sub.add_parser("batch", help=SUMMARY, description=SUMMARY[0].upper() + SUMMARY[1:] + ".", epilog=EXAMPLES, parents=parents)
    b.add_argument("inputs", nargs="+", help="heightfield files, or one job.toml")
    b.add_argument("-o", "--output", required=True, help="output directory")
    per_file = {k: v for k, v in PER_TILE.items() if k not in ("tol", "pixel_size", "origin")}
    add_knobs(b, BATCH_KEYS, {**per_file, **PER_FILE})
    add_preset_options(b, "configs/flightsim-glb.toml")
    b.set_defaults(run=run)


def run(args) -> int:
    from tinfit.tiles.runner import check_outdir
    from tinfit.tiles.tasks import batch_tasks

    opts = options(args, BATCH_KEYS, ())  # the preset and the config file
    inputs = list(args.inputs)
    if len(inputs) == 1 and inputs[0].endswith(".toml"):
        job = load_job(inputs[0])
        inputs = job.pop("inputs")
        opts.update(job)
    opts.update(checked(given(args, BATCH_KEYS)))
    opts.setdefault("format", "obj")
    tol = check_tol(opts.get("tol"))
    check_outdir(args.output)
    with as_flags(*TASK_OPTIONS, paths=[*inputs, args.output]):
        tasks, run_options = batch_tasks(inputs, args.output, tol, opts["format"], **task_options(opts))
    return run_batch(args, tasks, run_options, executor(opts))


def load_job(path: str) -> dict:
    """A batch job file: inputs = [...] (relative to the file), and any option of the command."""
    from tinfit.errors import TinfitError

    job = {ALIASES.get(k.replace("-", "_"), k.replace("-", "_")): v for k, v in read_toml(path, "job file").items()}
    unknown = set(job) - set(JOB_KEYS)
    if unknown:
        raise TinfitError(f"{path}: unknown job key {sorted(unknown)[0]!r} (known: {', '.join(JOB_KEYS)})")
    inputs = job.pop("inputs", None)
    if not isinstance(inputs, list) or not inputs or not all(isinstance(p, str) and p for p in inputs):
        raise TinfitError(f"{path}: expected inputs = [list of files]")
    job = checked(job, path)
    base = os.path.dirname(os.path.abspath(path))
    job["inputs"] = [os.path.join(base, p) for p in inputs]
    return job
