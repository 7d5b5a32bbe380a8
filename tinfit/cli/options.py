"""What every command shares, defined once: the knobs (one name each, as ``fit()`` keyword,
TOML key and flag ``--the-name``; the old spellings kept as aliases), their checks, presets
(TOML files, or the ones shipped in ``tinfit/presets/``), the checks on outputs, and the
translation of the library's keywords into flags in its messages."""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import re
import time
from dataclasses import dataclass, field
from importlib import resources
from typing import Any, Callable

from tinfit.fitting.fit import DEFAULT_OPTIMIZE, OPTIMIZE_LEVELS
from tinfit.fitting.seeding import FEATURE_MODES

USAGE_ERROR = 2
INTERNAL_ERROR = 1
# When the command started, on the perf_counter clock (``main`` sets it): the wall time it
# prints at the end.
STARTED = time.perf_counter()
# When this module loaded (the imports before it take well under this many seconds).
LOADED = STARTED
PLAUSIBLE_STARTUP = 2.0


def elapsed() -> float:
    """Seconds since the command started."""
    return time.perf_counter() - STARTED


def process_start() -> float:
    """When this process started, on the perf_counter clock: the interpreter's start and the
    imports count in a command's time (Linux's /proc, to 10 ms; elsewhere: now). A shell runs
    its last command in its own process (``bash -c 'pip install . && tinfit …'`` execs tinfit
    without a fork), whose start is then the shell's: a start more than PLAUSIBLE_STARTUP
    seconds before this module loaded is taken for that, and the load time used instead."""
    try:
        with open("/proc/self/stat") as f:
            ticks = int(f.read().rsplit(")", 1)[1].split()[19])  # field 22, starttime
        with open("/proc/uptime") as f:
            uptime = float(f.read().split()[0])
        start = time.perf_counter() - max(0.0, uptime - ticks / os.sysconf("SC_CLK_TCK"))
    except (OSError, ValueError, IndexError):
        return time.perf_counter()
    return start if LOADED - start <= PLAUSIBLE_STARTUP else LOADED


@contextlib.contextmanager
def as_flags(*keywords: str, paths=()):
    """The library names its keywords (``tile_size: expected …``), the command line its flags:
    a TinfitError raised in the block gets each of ``keywords`` it names — a whole word, or
    words joined by "/" — as the flag (``--tile-size``). A message that starts with one of
    ``paths`` (the file it is about) keeps that path as it is."""
    from tinfit.errors import TinfitError

    try:
        yield
    except TinfitError as exc:
        text = str(exc)
        lead = next((f"{p}: " for p in map(str, paths) if p and text.startswith(f"{p}: ")), "")
        exc.args = (lead + _flag_words(text[len(lead) :], keywords),)
        raise


def _flag_words(text: str, keywords) -> str:
    """``text`` with each whole-word keyword (or "a/b" run of them) spelt as its flag."""
    if not keywords:
        return text
    word = "|".join(sorted(map(re.escape, keywords), key=len, reverse=True))
    run = re.compile(rf"(?<![\w./-])(?:{word})(?:/(?:{word}))*(?![\w./-])")
    return run.sub(lambda m: "/".join("--" + k.replace("_", "-") for k in m.group(0).split("/")), text)


def version() -> str:
    from tinfit._core import __version__, build_profile

    return f"tinfit {__version__} ({build_profile()} build)"


class _Invalid(Exception):
    """A value outside its option's kind; the message says what was expected."""


def _real(v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise _Invalid(f"expected a number, got {v!r}")
    try:
        return float(v)
    except OverflowError:
        raise _Invalid(f"expected a number, got {v!r} (too large)") from None


def _positive(v) -> float:
    f = _real(v)
    if not (math.isfinite(f) and f > 0):
        raise _Invalid(f"expected a positive number, got {v!r}")
    return f


def _finite(v) -> float:
    f = _real(v)
    if not math.isfinite(f):
        raise _Invalid(f"expected a finite number, got {v!r}")
    return f


def _integer(low: int):
    def check(v) -> int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise _Invalid(f"expected an integer of at least {low}, got {v!r}")
        if v < low:
            raise _Invalid(f"expected an integer of at least {low}, got {v}")
        return v

    return check


def _flag(v) -> bool:
    if not isinstance(v, bool):
        raise _Invalid(f"expected true or false, got {v!r}")
    return v


def _text(v) -> str:
    if not isinstance(v, str) or not v:
        raise _Invalid(f"expected a string, got {v!r}")
    return v


def _choice(*names):
    def check(v) -> str:
        if v not in names:
            raise _Invalid(f"expected one of {', '.join(names)}, got {v!r}")
        return v

    return check


def _sizes(v):
    items = v if isinstance(v, (list, tuple)) else [v]
    if len(items) not in (1, 2):
        raise _Invalid(f"expected DX or DX DY, got {v!r}")
    return [_positive(x) for x in items]


def _point(v):
    if not isinstance(v, (list, tuple)) or len(v) != 2:
        raise _Invalid(f"expected X Y, got {v!r}")
    return [_finite(x) for x in v]


def _nodata(v) -> float:
    return _real(v)  # any number (NaN is nodata anyway)


@dataclass(frozen=True)
class Knob:
    """One option: its name (``fit()`` keyword, TOML key; flag ``--name-with-dashes``), the
    check of its value, its help, how argparse reads it, the default the help shows, and old
    names still accepted (as flags and keys)."""

    name: str
    check: Callable[[Any], Any]
    help: str
    arg: dict[str, Any] = field(default_factory=dict)
    default: str | None = None
    aliases: tuple[str, ...] = ()

    @property
    def flag(self) -> str:
        return "--" + self.name.replace("_", "-")


_YES = {"action": "store_true", "default": None}

KNOBS: dict[str, Knob] = {
    k.name: k
    for k in (
        Knob("tol", _positive, "maximum vertical error, in the heights' units", {"type": float, "metavar": "T"}, "required"),
        Knob("max_vertices", _integer(4), "stop refining at this many vertices", {"type": int, "metavar": "N"}, "no limit"),
        Knob("max_triangles", _integer(2), "stop refining at this many triangles", {"type": int, "metavar": "N"}, "no limit"),
        Knob("nodata", _nodata, "nodata sentinel (NaN is always nodata)", {"type": float, "metavar": "VALUE"}, "the file's"),
        Knob("channel", _text, "image channel holding the heights", {"metavar": "NAME"}, "Z, Y, R or the first"),
        Knob("z_scale", _finite, "factor on the heights written as Z", {"type": float, "metavar": "S"}, "1"),
        Knob("pixel_size", _sizes, "ground size of a sample, DX or DX DY", {"type": float, "nargs": "+", "metavar": "D"}, "the file's, else 1"),
        Knob(
            "origin", _point, "world position of the top-left sample", {"type": float, "nargs": 2, "metavar": ("X", "Y")},
            "the file's, else 0 and (H − 1)·DY",
        ),
        Knob(
            "features", _choice(*FEATURE_MODES),
            "Section 4.4 seeding: peaks and pits as vertices (extrema), and ridge/valley segments kept as TIN edges (ridges)",
            {"choices": FEATURE_MODES}, "none",
        ),
        Knob(
            "optimize", _choice(*OPTIMIZE_LEVELS),
            "after the greedy fit: none keeps its TIN; remove deletes every vertex whose hole, refilled Delaunay, still holds "
            "each sample within --tol; relocate also moves vertices to better samples (slower, fewer vertices). "
            "Tile borders, feature seeds and ridge edges stay",
            {"choices": OPTIMIZE_LEVELS}, DEFAULT_OPTIMIZE,
        ),
        Knob(
            "fixed_border", _flag,
            "seam-compatible border: each side's vertices from its own samples and --tol alone, so rasters sharing a row or column meet exactly",
            _YES, "off", aliases=("lock_border",),
        ),
        Knob("threads", _integer(1), "threads scanning big triangles (the TIN is the same for any number)", {"type": int, "metavar": "N"}, "all cores"),
        Knob("strict", _flag, "run the invariant checker on the TIN", _YES, "off"),
        Knob("normals", _flag, "area-weighted vertex normals (seamless across tiles)", _YES, "off"),
        Knob("uv", _flag, "texture coordinates, 0–1 across the whole raster", _YES, "off"),
        Knob(
            "texture", _text, "hillshade, elevation, or FILE.png covering the raster (implies --uv; .obj or .glb)",
            {"metavar": "KIND"}, "none",
        ),
        Knob("format", _text, "tile format: obj, ply, stl or glb; tinfit tiles also: terrain", {"metavar": "FMT"}, "obj"),
        Knob("tile_size", _integer(2), "samples per tile side (tiles share a row/column); not for --format terrain", {"type": int, "metavar": "S"}),
        Knob("workers", _integer(1), "local worker processes", {"type": int, "metavar": "N"}, "the number of cores"),
        Knob("scheduler", _text, "run on a Dask cluster: tcp://HOST:PORT", {"metavar": "URL"}, "a local pool"),
        Knob("min_zoom", _integer(0), "coarsest zoom (CesiumJS loads the root tiles first)", {"type": int, "metavar": "Z"}, "0"),
        Knob("max_zoom", _integer(0), "finest zoom", {"type": int, "metavar": "Z"}, "the first whose tile grids are as fine as the raster"),
        Knob("tol_factor", _positive, "each zoom's tolerance = this × metres per grid sample, unless --tol", {"type": float, "metavar": "F"}, "0.5"),
    )
}
ALIASES = {a: k.name for k in KNOBS.values() for a in k.aliases}

# The knobs of each command, as flags and as TOML keys (``format`` is a key only for tinfit fit:
# the -o suffix says it).
DISPLAY_OPTIONS = ("normals", "uv", "texture")
_COMMON = ("tol", "max_vertices", "max_triangles", "nodata", "channel", "z_scale")
FIT_KEYS = (*_COMMON, "pixel_size", "origin", "features", "optimize", "fixed_border", "threads", "strict", *DISPLAY_OPTIONS, "format")
BATCH_KEYS = (
    *_COMMON, "pixel_size", "origin", "features", "optimize", "fixed_border", "threads", "strict", *DISPLAY_OPTIONS, "format", "workers", "scheduler",
)
TERRAIN_KEYS = ("min_zoom", "max_zoom", "tol_factor")
TILE_KEYS = (
    *_COMMON, "pixel_size", "origin", "tile_size", "features", "optimize", "fixed_border", "threads", "strict", *DISPLAY_OPTIONS, "format",
    "workers", "scheduler", *TERRAIN_KEYS,
)
# The options of tile and batch tasks that the library names by keyword.
TASK_OPTIONS = (
    "tile_size", "format", "features", "optimize", "max_vertices", "max_triangles", "pixel_size", "origin", "fixed_border", "threads", "strict",
    *DISPLAY_OPTIONS,
)


def add_knobs(parser, names, helps: dict[str, str] | None = None) -> None:
    """The flags of ``names`` (each with its aliases), the default the help shows appended."""
    for name in names:
        k = KNOBS[name]
        text = (helps or {}).get(name, k.help)
        if k.default == "required" and name in (helps or {}):
            pass  # the command's own help says when
        elif k.default == "required":
            text += " (required)"
        elif k.default is not None and "default" not in text:
            text += f" (default: {k.default})"
        parser.add_argument(k.flag, dest=name, help=text.replace("%", "%%"), **k.arg)
        for alias in k.aliases:  # old spellings: accepted, not shown
            parser.add_argument("--" + alias.replace("_", "-"), dest=name, help=argparse.SUPPRESS, **k.arg)


def _option_kinds() -> dict:
    return {name: k.check for name, k in KNOBS.items()}


def preset_names() -> list[str]:
    """The presets shipped with tinfit (``tinfit/presets/NAME.toml``)."""
    folder = resources.files("tinfit") / "presets"
    return sorted(p.name[: -len(".toml")] for p in folder.iterdir() if p.name.endswith(".toml"))


def preset_path(name: str) -> str:
    """The file of a shipped preset, or a one-line error naming the ones there are."""
    from tinfit.errors import TinfitError

    if name in preset_names():
        return str(resources.files("tinfit") / "presets" / f"{name}.toml")
    raise TinfitError(f"--preset: no preset {name!r} (there are: {', '.join(preset_names())}; or give a file with --config)")


def options(args, known, flags=None) -> dict:
    """A command's options: its --preset, then its --config file over it, then the flags
    given (of ``flags``, default ``known``) over both, each checked."""
    opts: dict = {}
    if getattr(args, "preset", None):
        opts.update(load_config(preset_path(args.preset), known))
    if getattr(args, "config", None):
        opts.update(load_config(args.config, known))
    opts.update(checked(given(args, known if flags is None else flags)))
    return opts


def add_preset_options(p, example: str) -> None:
    p.add_argument("--preset", metavar="NAME", help=f"a preset shipped with tinfit: {', '.join(preset_names())}")
    p.add_argument("--config", metavar="FILE.toml", help=f"a TOML preset of your own (keys as these flags), e.g. {example}; flags override it")


def checked(opts: dict, where: str | None = None) -> dict:
    """Every option checked against its kind: one line naming the flag (``--max-vertices``),
    and for a value from a TOML file (``where``), the file too."""
    from tinfit.errors import TinfitError

    kinds = _option_kinds()
    out = {}
    for k, v in opts.items():
        try:
            out[k] = kinds[k](v) if k in kinds else v
        except _Invalid as exc:
            flag = "--" + k.replace("_", "-")
            raise TinfitError(f"{flag}: {exc}" + (f" (in {where})" if where else "")) from None
    return out


def read_toml(path: str, what: str) -> dict:
    """A TOML file as a dict; a missing, unreadable, non-UTF-8 or non-TOML file is one line."""
    import tomllib

    from tinfit.errors import TinfitError

    try:
        with open(path, "rb") as f:
            raw = f.read()
    except FileNotFoundError:
        raise TinfitError(f"{path}: no such {what}") from None
    except OSError as exc:
        raise TinfitError(f"{path}: cannot read {what} ({exc.strerror})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise TinfitError(f"{path}: {what} is not UTF-8 text (byte {raw[exc.start]:#04x} at offset {exc.start})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise TinfitError(f"{path}: {what} is not valid TOML ({' '.join(str(exc).split())})") from None


def load_config(path: str, known=FIT_KEYS) -> dict:
    """A TOML preset: keys = fit() keyword arguments = CLI flags (with - or _), each checked
    against its kind. A texture file is relative to the preset's folder."""
    from tinfit.display.outputs import KINDS
    from tinfit.errors import TinfitError

    data = read_toml(path, "config file")
    out = {}
    for key, value in data.items():
        k = key.replace("-", "_")
        k = ALIASES.get(k, k)
        if k not in known:
            raise TinfitError(f"{path}: unknown config key {key!r} (known: {', '.join(known)})")
        out[k] = value
    out = checked(out, path)
    texture = out.get("texture")
    if isinstance(texture, str) and texture not in KINDS and not os.path.isabs(texture):
        out["texture"] = os.path.join(os.path.dirname(os.path.abspath(path)), texture)
    return out


def _same_file(a: str, b: str) -> bool:
    """Whether two paths name one file: the same path once symlinks and ``..`` are resolved,
    or (both existing) one inode — a hard link."""
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def distinct(outputs: list[tuple[str, str]], inputs: list[tuple[str, str]]) -> None:
    """No output may be another output or an input, whatever the spelling: (flag, path) pairs."""
    from tinfit.errors import TinfitError

    for i, (flag, path) in enumerate(outputs):
        for other_flag, other in outputs[:i]:
            if _same_file(path, other):
                raise TinfitError(f"{flag} {path}: the same file as {other_flag} {other}; give each output its own name")
        for in_flag, inp in inputs:
            if inp and _same_file(path, inp):
                raise TinfitError(f"{flag} {path}: would overwrite the {in_flag} {inp}; choose another output name")


def output_folders_exist(paths) -> None:
    from tinfit.errors import TinfitError

    for target in paths:
        folder = os.path.dirname(os.path.abspath(target))
        if not os.path.isdir(folder):
            raise TinfitError(f"{target}: output directory {folder} does not exist")


def check_placement(opts: dict) -> None:
    """--pixel-size and --origin alone (before any input is read)."""
    from tinfit.io.transform import world_transform

    with as_flags("pixel_size", "origin"):
        world_transform(None, 2, pixel_size=opts.get("pixel_size"), origin=opts.get("origin"))


def given(args, keys) -> dict:
    """The options given on the command line (argparse's None and False mean not given)."""
    return {k: v for k in keys if (v := getattr(args, k, None)) is not None and v is not False}


def transform_of(raster, opts: dict):
    """The world transform: the file's georeference (or DESIGN §2's default), with
    --pixel-size and --origin applied (as ``tinfit.fit`` applies them)."""
    from tinfit.io.transform import world_transform

    with as_flags("pixel_size", "origin"):
        return world_transform(
            raster.transform,
            (raster.shape_full or raster.shape)[0],
            offset=raster.offset,
            pixel_size=opts.get("pixel_size"),
            origin=opts.get("origin"),
        )


def placed_heights(raster, opts: dict, path: str, z_scale: float):
    """The raster's world transform (``transform_of``), once it is known that some sample is
    valid and that every world coordinate and scaled height is finite."""
    from tinfit.errors import TinfitError
    from tinfit.io.nodata import valid_mask
    from tinfit.io.transform import check_world_range

    tf = transform_of(raster, opts)
    valid = valid_mask(raster.z, raster.nodata)
    if not valid.any():
        raise TinfitError(f"{path}: every sample is nodata")
    with as_flags("pixel_size", "origin", "z_scale"):
        check_world_range(tf, raster.z, valid, z_scale)
    return tf


def finite_z_scale(v) -> float:
    import math

    from tinfit.errors import TinfitError

    if v is None:
        return 1.0
    if not (math.isfinite(v) and v != 0):
        raise TinfitError(f"--z-scale: expected a finite non-zero number, got {v!r}")
    return float(v)


def check_tol(tol):
    from tinfit.errors import TinfitError
    from tinfit.validate import positive

    if tol is None:
        raise TinfitError("--tol: a vertical tolerance is required (e.g. --tol 2.0)")
    return positive("tol", tol)


