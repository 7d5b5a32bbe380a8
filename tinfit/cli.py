"""The ``tinfit`` command line. Every user error is one line on stderr and exit status 2."""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import re
import sys
import time

USAGE_ERROR = 2
INTERNAL_ERROR = 1


@contextlib.contextmanager
def _as_flags(*keywords: str, paths=()):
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


def _version() -> str:
    from tinfit._core import __version__, build_profile

    return f"tinfit {__version__} ({build_profile()} build)"


def _cmd_delaunay(args) -> int:
    import numpy as np

    from tinfit.errors import TinfitError
    from tinfit.triangulation import delaunay

    if args.output:
        if os.path.splitext(args.output)[1].lower() != ".npy":
            raise TinfitError(f"{args.output}: the triangles are written as .npy; name the output accordingly")
        _distinct([("-o", args.output)], [("input", args.input)])
        _output_folders_exist([args.output])
    if args.seed < 0:
        raise TinfitError(f"--seed: expected a non-negative integer, got {args.seed}")
    if args.input is not None:
        try:
            pts = np.load(args.input, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise TinfitError(f"{args.input}: cannot read points ({' '.join(str(exc).split())})") from None
    elif args.uniform is not None:
        if not 3 <= args.uniform < 2**31:
            raise TinfitError(f"--uniform: expected from 3 to 2^31 − 1 points, got {args.uniform}")
        pts = np.random.default_rng(args.seed).random((args.uniform, 2))
    else:
        raise TinfitError("delaunay: give an INPUT .npy file of (N, 2) points or --uniform N")
    t0 = time.perf_counter()
    tri = delaunay(pts, method=args.method, strict=args.strict)
    dt = time.perf_counter() - t0
    if args.output:
        from tinfit.io.atomic import atomic_write

        with atomic_write(args.output, "wb") as f:
            np.save(f, tri.triangles)
    if not args.quiet:
        checked = ", invariants checked" if args.strict else ""
        print(
            f"{len(pts)} points ({tri.n_duplicates} duplicates) -> {len(tri.triangles)} triangles "
            f"by {args.method} in {dt:.3f} s{checked}"
        )
    return 0


FIT_KEYS = ("tol", "max_vertices", "max_triangles", "nodata", "channel", "z_scale", "pixel_size", "origin", "strict", "features", "optimize")
# Display outputs (normals, UVs, a texture) and the output format a preset asks for.
DISPLAY_OPTIONS = ("normals", "uv", "texture")
DISPLAY_KEYS = (*DISPLAY_OPTIONS, "format")
# The options of tile and batch tasks that the library names by keyword.
TASK_OPTIONS = ("tile_size", "format", "features", "optimize", *DISPLAY_OPTIONS)
# What a preset may set for tinfit tiles / batch.
TILE_KEYS = ("tol", "nodata", "channel", "z_scale", "tile_size", "features", "optimize", *DISPLAY_KEYS)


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


def _option_kinds() -> dict:
    from tinfit.fitting.fit import OPTIMIZE_LEVELS
    from tinfit.fitting.seeding import FEATURE_MODES

    return {
        "tol": _positive, "tol_factor": _positive, "max_vertices": _integer(4), "max_triangles": _integer(2),
        "nodata": _nodata, "channel": _text, "z_scale": _finite, "pixel_size": _sizes, "origin": _point,
        "strict": _flag, "features": _choice(*FEATURE_MODES), "optimize": _choice(*OPTIMIZE_LEVELS),
        "normals": _flag, "uv": _flag, "texture": _text, "format": _text, "tile_size": _integer(2),
        "min_zoom": _integer(0), "max_zoom": _integer(0), "workers": _integer(1),
    }


def _checked(opts: dict, where: str | None = None) -> dict:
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


def _read_toml(path: str, what: str) -> dict:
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


def _load_config(path: str, known=FIT_KEYS + DISPLAY_KEYS) -> dict:
    """A TOML preset: keys = fit() keyword arguments = CLI flags (with - or _), each checked
    against its kind. A texture file is relative to the preset's folder."""
    from tinfit.display.outputs import KINDS
    from tinfit.errors import TinfitError

    data = _read_toml(path, "config file")
    out = {}
    for key, value in data.items():
        k = key.replace("-", "_")
        if k not in known:
            raise TinfitError(f"{path}: unknown config key {key!r} (known: {', '.join(known)})")
        out[k] = value
    out = _checked(out, path)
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


def _distinct(outputs: list[tuple[str, str]], inputs: list[tuple[str, str]]) -> None:
    """No output may be another output or an input, whatever the spelling: (flag, path) pairs."""
    from tinfit.errors import TinfitError

    for i, (flag, path) in enumerate(outputs):
        for other_flag, other in outputs[:i]:
            if _same_file(path, other):
                raise TinfitError(f"{flag} {path}: the same file as {other_flag} {other}; give each output its own name")
        for in_flag, inp in inputs:
            if inp and _same_file(path, inp):
                raise TinfitError(f"{flag} {path}: would overwrite the {in_flag} {inp}; choose another output name")


def _output_folders_exist(paths) -> None:
    from tinfit.errors import TinfitError

    for target in paths:
        folder = os.path.dirname(os.path.abspath(target))
        if not os.path.isdir(folder):
            raise TinfitError(f"{target}: output directory {folder} does not exist")


def _check_placement(opts: dict) -> None:
    """--pixel-size and --origin alone (before any input is read)."""
    from tinfit.io.transform import world_transform

    with _as_flags("pixel_size", "origin"):
        world_transform(None, 2, pixel_size=opts.get("pixel_size"), origin=opts.get("origin"))


def _flags(args, keys) -> dict:
    """The options given on the command line (argparse's None and False mean not given)."""
    return {k: v for k in keys if (v := getattr(args, k, None)) is not None and v is not False}


def _transform(raster, opts: dict):
    """The world transform: the file's georeference (or DESIGN §2's default), with
    --pixel-size and --origin applied (as ``tinfit.fit`` applies them)."""
    from tinfit.io.transform import world_transform

    with _as_flags("pixel_size", "origin"):
        return world_transform(
            raster.transform,
            (raster.shape_full or raster.shape)[0],
            offset=raster.offset,
            pixel_size=opts.get("pixel_size"),
            origin=opts.get("origin"),
        )


def _cmd_fit(args) -> int:
    import json

    from tinfit.display.outputs import Display, dress, make_texture, sidecar_paths
    from tinfit.display.stats import mesh_stats
    from tinfit.display.texture import pad_halo
    from tinfit.errors import TinfitError
    from tinfit.fitting.fit import fit
    from tinfit.io.atomic import atomic_write, sweep, together
    from tinfit.io.mesh import export, writer_for
    from tinfit.io.mesh.origin import check_storable
    from tinfit.io.nodata import filled, valid_mask, valid_range
    from tinfit.io.raster import read
    from tinfit.io.transform import check_world_range

    # Everything is checked before the input is read, and the input before anything is written.
    opts = _load_config(args.config) if args.config else {}
    opts.update(_checked(_flags(args, FIT_KEYS + DISPLAY_KEYS)))
    opts["tol"] = _check_tol(opts.get("tol"))
    writer_for(args.output)  # an unknown suffix fails before any work
    suffix = os.path.splitext(args.output)[1].lower()
    if "format" in opts and "." + str(opts["format"]).lower() != suffix:
        raise TinfitError(f"{args.output}: the preset writes .{opts['format']}; name the output accordingly")
    with _as_flags(*DISPLAY_OPTIONS, paths=[args.output]):
        display = Display.parse(normals=opts.get("normals", False), uv=opts.get("uv", False), texture=opts.get("texture"))
        display.check_output(suffix, args.output)
    outputs = [("-o", args.output), *(("sidecar", p) for p in sidecar_paths(args.output, display)), *([("--report", args.report)] if args.report else [])]
    _distinct(outputs, [("input", args.input), ("config file", args.config), ("texture", display.texture_file)])
    _output_folders_exist(p for _, p in outputs)
    _check_placement(opts)
    raster = read(args.input, channel=opts.get("channel"), nodata=opts.get("nodata"))
    tf = _transform(raster, opts)
    z_scale = opts.get("z_scale", 1.0)
    valid = valid_mask(raster.z, raster.nodata)
    if not valid.any():
        raise TinfitError(f"{args.input}: every sample is nodata")
    with _as_flags("pixel_size", "origin", "z_scale"):
        check_world_range(tf, raster.z, valid, z_scale)
    del valid
    tin = fit(
        raster,
        tol=opts["tol"],
        max_vertices=opts.get("max_vertices"),
        max_triangles=opts.get("max_triangles"),
        z_scale=z_scale,
        transform=tf,
        strict=bool(opts.get("strict", False)),
        progress=not args.quiet and sys.stderr.isatty(),
        features=opts.get("features") or "none",
        **({"optimize": opts["optimize"]} if "optimize" in opts else {}),
    )
    h, w = raster.shape
    texture = span = None
    if display.texture is not None:
        halo = None if display.texture_file else pad_halo(filled(raster.z, raster.nodata))
        whole = (0, h - 1, 0, w - 1)
        texture, span = make_texture(display, halo, whole, (h, w), transform=tf, z_scale=z_scale, elevation_range=valid_range(raster.z, raster.nodata))
    tin = dress(tin, display, full_shape=(h, w), span=span)
    check_storable(tin.vertices, args.output)
    r = tin.report
    report = None
    if args.report:
        doc = {"input": args.input, "output": args.output, "options": opts, **r.as_dict()}
        doc["display"] = display.record()
        doc["stats"] = mesh_stats(tin.vertices, tin.triangles)
        report = json.dumps(doc, indent=2).encode()
    for folder in {os.path.dirname(os.path.abspath(p)) for _, p in outputs}:
        sweep(folder)  # what killed runs left
    with together():  # the mesh, its sidecars and its report appear together, or none of them
        export(tin, args.output, texture=texture)
        if report is not None:
            with atomic_write(args.report, "wb") as f:
                f.write(report)
    if not args.quiet:
        moves = ""
        if r.optimize != "none":
            moves = f"; optimize {r.optimize}: {r.greedy_vertices} greedy vertices, {r.removed} removed, {r.relocated} relocated"
        print(
            f"{args.output}: {r.vertices} vertices, {r.triangles} triangles; max error {r.max_error:.6g} "
            f"(tol {r.tol:g}), rms {r.rms_error:.4g}; stopped by {r.stop_reason}{moves}; {r.seconds:.2f} s",
            file=sys.stderr,
        )
    return 0


def build_fit_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="tinfit",
        description="Fit a TIN to a heightfield with a guaranteed vertical error. "
        "Other commands: tinfit tiles, tinfit batch, tinfit features, tinfit stats, tinfit preview, tinfit delaunay (each with --help).",
    )
    p.add_argument("--version", action="version", version=_version())
    p.add_argument("input", help="heightfield: .exr .tif .png .hgt .asc .npy")
    p.add_argument("-o", "--output", required=True, help="mesh: .obj .ply .stl .glb")
    p.add_argument("--tol", type=float, help="maximum vertical error, in height units")
    p.add_argument("--max-vertices", dest="max_vertices", type=int)
    p.add_argument("--max-triangles", dest="max_triangles", type=int)
    p.add_argument("--nodata", type=float, help="nodata sentinel (NaN is always nodata)")
    p.add_argument("--channel", help="image channel holding the heights (default Z, Y, R or the first)")
    p.add_argument("--z-scale", dest="z_scale", type=float)
    p.add_argument("--pixel-size", dest="pixel_size", type=float, nargs="+", metavar="D")
    p.add_argument("--origin", type=float, nargs=2, metavar=("X", "Y"), help="world position of the top-left sample")
    p.add_argument(
        "--features",
        choices=("none", "extrema", "ridges"),
        help="Section 4.4 seeding: peaks and pits as vertices (extrema), and ridge/valley segments kept as TIN edges (ridges); default none",
    )
    _add_optimize_option(p)
    _add_display_options(p)
    p.add_argument("--config", help="TOML preset (keys as these flags), e.g. configs/flightsim-glb.toml")
    p.add_argument("--report", help="write the fit report (with mesh statistics) as JSON")
    p.add_argument("--strict", action="store_true", default=None, help="run the invariant checker")
    p.add_argument("--quiet", action="store_true")
    p.add_argument("--debug", action="store_true", help="show Python tracebacks")
    p.set_defaults(run=_cmd_fit)
    return p


def _cmd_features(args) -> int:
    from tinfit.errors import TinfitError
    from tinfit.io.nodata import valid_mask
    from tinfit.io.raster import read
    from tinfit.io.transform import check_world_range
    from tinfit.landforms.extract import extract as extract_features

    if os.path.splitext(args.output)[1].lower() not in (".geojson", ".json"):
        raise TinfitError(f"{args.output}: features are written as GeoJSON: use a .geojson (or .json) output")
    _distinct([("-o", args.output)], [("input", args.input)])
    _output_folders_exist([args.output])
    placed = _checked(_flags(args, ("z_scale", "pixel_size", "origin")))
    _check_placement(placed)
    z_scale = placed.get("z_scale", 1.0)
    options = {k: getattr(args, k) for k in FEATURE_KEYS if getattr(args, k) is not None}
    for k, v in options.items():
        if k != "filter" and not math.isfinite(v):
            raise TinfitError(f"--{k.replace('_', '-')}: expected a finite number, got {v!r}")
    raster = read(args.input, channel=args.channel, nodata=args.nodata)
    tf = _transform(raster, placed)  # as `tinfit fit` places the TIN
    valid = valid_mask(raster.z, raster.nodata)
    if not valid.any():
        raise TinfitError(f"{args.input}: every sample is nodata")
    with _as_flags("pixel_size", "origin", "z_scale"):
        check_world_range(tf, raster.z, valid, z_scale)
    del valid
    # The Gaussian reaches 4σ samples each way (and pads the raster by as much): no further
    # than the raster's larger side, which it then averages whole.
    widest = max(raster.shape) / 4
    if options.get("sigma", 0) > widest:
        raise TinfitError(f"--sigma: expected at most a quarter of the raster's larger side ({widest:g} samples), got {options['sigma']!r}")
    t0 = time.perf_counter()
    features = extract_features(raster, transform=tf, **options)
    features.write_geojson(args.output, z_scale=z_scale)
    if not args.quiet:
        c = features.counts()
        segments = sum(len(p) - 1 for p in features.ridges + features.valleys)
        print(
            f"{args.output}: {c['peaks']} peaks, {c['pits']} pits, {c['ridges']} ridges, {c['valleys']} valleys, "
            f"{segments} segments; {time.perf_counter() - t0:.2f} s",
            file=sys.stderr,
        )
    return 0


FEATURE_KEYS = ("filter", "sigma", "prominence", "separation", "segment_tol", "min_length", "ridge_strength", "min_accumulation")


def _add_features_parser(sub) -> None:
    f = sub.add_parser("features", help="peaks, pits, ridge and valley lines of a heightfield, as GeoJSON")
    f.add_argument("input", help="heightfield: .exr .tif .png .hgt .asc .npy")
    f.add_argument("-o", "--output", required=True, help="GeoJSON file (.geojson)")
    f.add_argument("--nodata", type=float, help="nodata sentinel (NaN is always nodata)")
    f.add_argument("--channel", help="image channel holding the heights (default Z, Y, R or the first)")
    f.add_argument("--pixel-size", dest="pixel_size", type=float, nargs="+", metavar="D")
    f.add_argument("--origin", type=float, nargs=2, metavar=("X", "Y"), help="world position of the top-left sample")
    f.add_argument("--z-scale", dest="z_scale", type=float, help="factor on the heights written as Z")
    f.add_argument("--filter", choices=["gaussian", "wiener", "none"], help="smoothing before extraction (default gaussian)")
    f.add_argument("--sigma", type=float, help="feature scale in samples (default 1.5)")
    f.add_argument("--prominence", type=float, help="minimum prominence of a peak / depth of a pit (default: from the data)")
    f.add_argument("--separation", type=float, help="minimum distance between two peaks or two pits, in samples (default 5)")
    f.add_argument("--segment-tol", dest="segment_tol", type=float, help="polyline simplification tolerance, in samples (default 1)")
    f.add_argument("--min-length", dest="min_length", type=float, help="shortest ridge or valley, in samples (default 10)")
    f.add_argument("--ridge-strength", dest="ridge_strength", type=float, help="minimum ridge-ness, in height units (default: from the data)")
    f.add_argument("--min-accumulation", dest="min_accumulation", type=float, help="samples that must climb through a ridge sample")
    f.add_argument("--quiet", action="store_true")
    f.add_argument("--debug", action="store_true", help="show Python tracebacks")
    f.set_defaults(run=_cmd_features)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="tinfit", description="Terrain TINs with a guaranteed vertical error.")
    p.add_argument("--version", action="version", version=_version())
    p.add_argument("--debug", action="store_true", help="show Python tracebacks")
    sub = p.add_subparsers(dest="command")
    d = sub.add_parser("delaunay", help="exact Delaunay triangulation of a point set")
    d.add_argument("input", nargs="?", help=".npy file holding an (N, 2) array")
    d.add_argument("--uniform", type=int, help="triangulate N uniform random points instead")
    d.add_argument("--seed", type=int, default=0)
    d.add_argument("--method", choices=["tribuild", "divide-conquer"], default="tribuild")
    d.add_argument("--strict", action="store_true", help="run the invariant checker on the result")
    d.add_argument("-o", "--output", help="write the (M, 3) triangles as .npy")
    d.add_argument("--quiet", action="store_true")
    d.add_argument("--debug", action="store_true", help="show Python tracebacks")
    d.set_defaults(run=_cmd_delaunay)
    t = sub.add_parser("tiles", help="cut a raster into watertight, independently fitted tiles")
    t.add_argument("input", help="heightfield file")
    t.add_argument("--tile-size", dest="tile_size", type=int, help="samples per tile side (tiles share a row/column); not for --format terrain")
    _add_batch_options(t)
    _add_terrain_options(t)
    t.set_defaults(run=_cmd_tiles)
    b = sub.add_parser("batch", help="fit many DEMs (or a TOML job file) with matching shared borders")
    b.add_argument("inputs", nargs="+", help="heightfield files, or one job.toml")
    _add_batch_options(b)
    b.set_defaults(run=_cmd_batch)
    st = sub.add_parser("stats", help="counts and triangle angles of a mesh, beside Miles' Poisson–Delaunay density")
    st.add_argument("mesh", help="mesh: .obj .ply .stl .glb")
    st.add_argument("--json", action="store_true", help="print the statistics as JSON")
    st.add_argument("--debug", action="store_true", help="show Python tracebacks")
    st.set_defaults(run=_cmd_stats)
    pv = sub.add_parser("preview", help="picture of a mesh over its DEM: hillshade with edges, error map, angles")
    pv.add_argument("mesh", help="mesh: .obj .ply .stl .glb (a tile, or a whole fit)")
    pv.add_argument("--dem", required=True, help="the heightfield the mesh was fitted to (a tile's whole raster)")
    pv.add_argument("-o", "--output", required=True, help="preview image, .png (1800×600)")
    pv.add_argument("--tol", type=float, help="tolerance to mark (default: the one the mesh file records)")
    pv.add_argument("--nodata", type=float)
    pv.add_argument("--channel")
    pv.add_argument("--z-scale", dest="z_scale", type=float, help="as used for the fit")
    pv.add_argument("--pixel-size", dest="pixel_size", type=float, nargs="+", metavar="D", help="as used for the fit")
    pv.add_argument("--origin", type=float, nargs=2, metavar=("X", "Y"), help="as used for the fit")
    pv.add_argument("--quiet", action="store_true")
    pv.add_argument("--debug", action="store_true", help="show Python tracebacks")
    pv.set_defaults(run=_cmd_preview)
    _add_features_parser(sub)
    return p


SUBCOMMANDS = ("delaunay", "tiles", "batch", "stats", "preview", "features")


def _cmd_stats(args) -> int:
    import json

    from tinfit.display.stats import format_stats, mesh_stats
    from tinfit.io.mesh.read import read_mesh

    mesh = read_mesh(args.mesh)
    stats = mesh_stats(mesh.vertices, mesh.triangles)
    print(json.dumps({"mesh": args.mesh, **stats}, indent=2) if args.json else format_stats(stats, args.mesh))
    return 0


def _cmd_preview(args) -> int:
    from tinfit.display.preview import preview

    if args.tol is not None:
        _check_tol(args.tol)
    _distinct([("-o", args.output)], [("mesh", args.mesh), ("--dem", args.dem)])
    _output_folders_exist([args.output])
    opts = _checked(_flags(args, ("pixel_size", "origin")))
    _check_placement(opts)
    with _as_flags("tol", "pixel_size", "origin", "z_scale", paths=[args.mesh, args.dem]):
        done = preview(
            args.mesh,
            args.dem,
            args.output,
            tol=args.tol,
            make_transform=lambda raster: _transform(raster, opts),
            z_scale=_finite_z_scale(args.z_scale),
            channel=args.channel,
            nodata=args.nodata,
        )
    if not args.quiet:
        r0, r1, c0, c1 = done["window"]
        print(f"{args.output}: {args.mesh} over {args.dem} rows {r0}–{r1}, columns {c0}–{c1} (tol {done['tol']:g})", file=sys.stderr)
    return 0


def _finite_z_scale(v) -> float:
    import math

    from tinfit.errors import TinfitError

    if v is None:
        return 1.0
    if not (math.isfinite(v) and v != 0):
        raise TinfitError(f"--z-scale: expected a finite non-zero number, got {v!r}")
    return float(v)


def _tile_progress(quiet: bool):
    if quiet or not sys.stderr.isatty():
        return None

    def show(done: int, total: int, label: str = "tiles") -> None:
        bar = "#" * int(30 * done / max(total, 1))
        sys.stderr.write(f"\r{label:<7} [{bar:<30}] {done}/{total}")
        if done == total:
            sys.stderr.write("\n")
        sys.stderr.flush()

    return show


def _run_batch(args, tasks, options, executor) -> int:
    """Runs the tasks into the output directory (created, locked and swept only now, every
    option and input having been checked) and reports how it went."""
    from tinfit.tiles.runner import run_folder
    from tinfit.tiles.tasks import run_tiles

    with executor:
        with run_folder(args.output):
            try:
                entries = run_tiles(tasks, options, args.output, executor, _tile_progress(args.quiet))
            except BaseException:
                executor.close(abort=True)  # the workers stop (and clean up) before the folder is tidied
                raise
    if _report_failures(args.output, entries, options, options.get("input") or "batch", "files" if "inputs" in options else "tiles"):
        return USAGE_ERROR
    if not args.quiet:
        ok = [e for e in entries if e.get("status") == "ok"]
        worst = max((e["max_error"] for e in ok), default=float("nan"))
        print(
            f"{args.output}: {len(ok)} of {len(entries)} done, {sum(e['vertices'] for e in ok)} vertices, "
            f"max error {worst:.6g}; manifest.json lists them",
            file=sys.stderr,
        )
    return 0


def _report_failures(outdir: str, entries: list[dict], options: dict, subject: str, unit: str) -> bool:
    """One line on stderr if any task failed (the first failure, and how many); whether any did."""
    from tinfit.tiles.manifest import MANIFEST, load_manifest

    failed = [e for e in entries if e.get("status") != "ok"]
    if not failed:
        return False
    errors = {e.get("error") for e in failed}
    if len(failed) == len(entries) and len(errors) == 1:
        line = f"{subject}: all {len(entries)} {unit} failed: {failed[0].get('error')}"
    else:
        line = f"{outdir}: {len(failed)} of {len(entries)} {unit} failed, first {failed[0]['file']}: {failed[0].get('error')}"
    if (load_manifest(outdir) or {}).get("options") == options:  # (not an earlier run's, left alone)
        line += f" ({MANIFEST} lists them)"
    print(f"tinfit: {line}", file=sys.stderr)
    return True


def _batch_opts(args, known=TILE_KEYS) -> dict:
    """The options of tinfit tiles / batch: a --config preset, overridden by the flags, each
    checked."""
    opts = _load_config(args.config, known) if args.config else {}
    opts.update(_checked(_flags(args, known)))
    opts.setdefault("format", "obj")
    return opts


def _display_kw(opts: dict) -> dict:
    return {k: opts.get(k) for k in ("channel", "nodata", "z_scale", "normals", "uv", "texture", "features", "optimize")}


def _executor(args):
    """The executor of a run, made before any output: a bad --workers or an unreachable
    --scheduler fails here."""
    from tinfit.tiles.executors import make_executor

    with _as_flags("workers", "scheduler"):
        return make_executor(args.workers, args.scheduler)


def _cmd_tiles(args) -> int:
    from tinfit.errors import TinfitError
    from tinfit.tiles.runner import check_outdir
    from tinfit.tiles.tasks import tile_tasks

    opts = _batch_opts(args, TILE_KEYS + TERRAIN_KEYS)
    if any(getattr(args, k, None) is not None for k in ("tol", "tol_factor")):
        for k in ("tol", "tol_factor"):  # one tolerance rule: the command line's
            if getattr(args, k, None) is None:
                opts.pop(k, None)
    args.workers = opts.get("workers", args.workers)
    if opts["format"] == "terrain":
        if opts.get("uv") or opts.get("texture"):
            raise TinfitError("--uv/--texture: not for --format terrain (quantized-mesh carries heights and normals only)")
        if opts.get("features") not in (None, "none"):
            raise TinfitError("--features: not for --format terrain (each zoom is fitted on its own resampled grid)")
        for k in TILE_KEYS + TERRAIN_KEYS:
            setattr(args, k, opts.get(k))
        return _cmd_terrain(args)
    for k in ("tol_factor", "min_zoom", "max_zoom"):
        if k in opts:
            raise TinfitError(f"--{k.replace('_', '-')}: only for --format terrain")
    if opts.get("tile_size") is None:
        raise TinfitError("--tile-size: samples per tile side are required (e.g. --tile-size 1024), except with --format terrain")
    tol = _check_tol(opts.get("tol"))
    check_outdir(args.output)
    with _as_flags(*TASK_OPTIONS, paths=[args.input, args.output]):
        tasks, options = tile_tasks(args.input, args.output, tol, opts["tile_size"], opts["format"], **_display_kw(opts))
    return _run_batch(args, tasks, options, _executor(args))


# Keys of a `tinfit tiles --config` preset (configs/cesium-terrain.toml).
# What a preset may set for tinfit tiles --format terrain, beyond TILE_KEYS.
TERRAIN_KEYS = ("tol_factor", "min_zoom", "max_zoom", "workers")


def _add_terrain_options(p) -> None:
    g = p.add_argument_group("--format terrain (a Cesium quantized-mesh pyramid of a longitude/latitude raster)")
    g.add_argument("--min-zoom", dest="min_zoom", type=int, help="coarsest zoom (default 0: CesiumJS loads the root tiles)")
    g.add_argument("--max-zoom", dest="max_zoom", type=int, help="finest zoom (default: the first whose tile grids are as fine as the raster)")
    g.add_argument("--tol-factor", dest="tol_factor", type=float, help="each zoom's tolerance = this × metres per grid sample (default 0.5), unless --tol")
    # --normals (oct-encoded for terrain) and --config come with the batch options.


def _cmd_terrain(args) -> int:
    import contextlib

    from tinfit.cesium.pyramid import open_source, plan_zooms, pyramid_tasks, run_pyramid
    from tinfit.errors import TinfitError
    from tinfit.io.raster import probe
    from tinfit.tiles.manifest import optimize_option
    from tinfit.tiles.runner import check_outdir, run_folder

    if args.tile_size is not None:
        raise TinfitError("--tile-size: not used with --format terrain (each zoom's grid is chosen from the raster's resolution)")
    with _as_flags("optimize"):
        optimize = optimize_option(args.optimize)
    z_scale = 1.0 if args.z_scale is None else args.z_scale
    # Everything is checked before the output directory is touched: a refused input writes nothing.
    check_outdir(args.output)
    probe(args.input, channel=args.channel, nodata=args.nodata)
    src = open_source(args.input, channel=args.channel, nodata=args.nodata)
    with _as_flags("min_zoom", "max_zoom", "tol", "tol_factor", "z_scale"):
        zooms = plan_zooms(src, min_zoom=args.min_zoom, max_zoom=args.max_zoom, tol=args.tol, tol_factor=args.tol_factor, z_scale=z_scale)
    _executor(args).close()  # a bad --workers or an unreachable --scheduler fails here, before any output
    for zm in zooms:
        if zm.chord_exceeds_tol:
            print(
                f"tinfit: warning: zoom {zm.zoom}: flat triangles sink up to {zm.chord:.3g} (height units) below the curved globe, "
                f"more than half of --tol {zm.tol:g}; the tolerance holds on the grid only",
                file=sys.stderr,
            )
    with run_folder(args.output), contextlib.ExitStack() as executors:
        # One executor per phase (run_pyramid asks); all stop — and stop their workers — with the run.

        def new_executor():
            return executors.enter_context(_executor(args))

        entries = run_pyramid(
            src, zooms, args.output, normals=bool(args.normals), z_scale=z_scale, optimize=optimize,
            make_executor=new_executor, progress=_tile_progress(args.quiet),
        )
    pyramid_options = pyramid_tasks(src, zooms, args.output, normals=bool(args.normals), z_scale=z_scale, optimize=optimize)[1]
    if _report_failures(args.output, entries, pyramid_options, args.input, "tiles"):
        return USAGE_ERROR
    if not args.quiet:
        ok = [e for e in entries if e.get("status") == "ok"]
        print(
            f"{args.output}: {len(ok)} of {len(entries)} tiles, zooms {zooms[0].zoom}–{zooms[-1].zoom}, "
            f"{sum(e['vertices'] for e in ok)} vertices; layer.json written",
            file=sys.stderr,
        )
    return 0


def _cmd_batch(args) -> int:
    from tinfit.tiles.runner import check_outdir
    from tinfit.tiles.tasks import batch_tasks

    opts = _batch_opts(args, tuple(k for k in TILE_KEYS if k != "tile_size"))
    inputs, tol = list(args.inputs), opts.get("tol")
    if len(inputs) == 1 and inputs[0].endswith(".toml"):
        job = _load_job(inputs[0])
        inputs, tol = job["inputs"], job.get("tol", tol)
        if args.optimize is None and "optimize" in job:  # the flag, then the job, then a preset
            opts["optimize"] = job["optimize"]
    tol = _check_tol(tol)
    check_outdir(args.output)
    with _as_flags(*TASK_OPTIONS, paths=[*inputs, args.output]):
        tasks, options = batch_tasks(inputs, args.output, tol, opts["format"], **_display_kw(opts))
    return _run_batch(args, tasks, options, _executor(args))


def _load_job(path: str) -> dict:
    """A batch job file: inputs = [...] (relative to the file), tol = T, optimize = LEVEL."""
    from tinfit.errors import TinfitError

    job = _read_toml(path, "job file")
    unknown = set(job) - set(JOB_KEYS)
    if unknown:
        raise TinfitError(f"{path}: unknown job key {sorted(unknown)[0]!r} (known: {', '.join(JOB_KEYS)})")
    inputs = job.pop("inputs", None)
    if not isinstance(inputs, list) or not inputs or not all(isinstance(p, str) and p for p in inputs):
        raise TinfitError(f"{path}: expected inputs = [list of files]")
    job = _checked(job, path)
    base = os.path.dirname(os.path.abspath(path))
    job["inputs"] = [os.path.join(base, p) for p in inputs]
    return job


JOB_KEYS = ("inputs", "tol", "optimize")


def _check_tol(tol):
    from tinfit.errors import TinfitError
    from tinfit.validate import positive

    if tol is None:
        raise TinfitError("--tol: a vertical tolerance is required (e.g. --tol 2.0)")
    return positive("tol", tol)


def _add_batch_options(p) -> None:
    p.add_argument("-o", "--output", required=True, help="output directory")
    p.add_argument("--tol", type=float, help="maximum vertical error")
    p.add_argument("--format", help="obj, ply, stl or glb (default obj); tinfit tiles also: terrain")
    p.add_argument("--workers", type=int, help="local worker processes (default: the number of cores)")
    p.add_argument("--scheduler", help="run on a Dask cluster: tcp://HOST:PORT")
    p.add_argument("--nodata", type=float)
    p.add_argument("--channel")
    p.add_argument("--z-scale", dest="z_scale", type=float)
    p.add_argument("--features", help="none, extrema or ridges: Section 4.4 seeding of each tile (features on tile borders are left out)")
    _add_optimize_option(p)
    _add_display_options(p)
    p.add_argument("--config", help="TOML preset (keys as these flags), e.g. configs/flightsim-glb.toml or configs/cesium-terrain.toml")
    p.add_argument("--quiet", action="store_true")
    p.add_argument("--debug", action="store_true", help="show Python tracebacks")


def _add_optimize_option(p) -> None:
    from tinfit.fitting.fit import DEFAULT_OPTIMIZE, OPTIMIZE_LEVELS

    p.add_argument(
        "--optimize",
        choices=OPTIMIZE_LEVELS,
        help="after the greedy fit: none keeps its TIN; remove deletes every vertex whose hole, refilled Delaunay, "
        "still holds each sample within --tol; relocate also moves vertices to better samples (slower, fewer vertices). "
        f"Tile borders, feature seeds and ridge edges stay; default {DEFAULT_OPTIMIZE}",
    )


def _add_display_options(p) -> None:
    p.add_argument("--normals", action="store_true", default=None, help="area-weighted vertex normals (seamless across tiles)")
    p.add_argument("--uv", action="store_true", default=None, help="texture coordinates, 0–1 across the whole raster")
    p.add_argument(
        "--texture", metavar="KIND", help="hillshade, elevation, or FILE.png covering the raster (implies --uv; .obj or .glb)"
    )


class _Parser(argparse.ArgumentParser):
    """argparse, but usage errors are one line (and exit status 2)."""


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    sub = bool(argv) and argv[0] in SUBCOMMANDS
    parser = build_parser() if sub else build_fit_parser()
    if not argv:
        parser.print_usage(sys.stderr)
        return USAGE_ERROR
    _one_line_errors(parser)
    args = parser.parse_args(argv)
    if not getattr(args, "run", None):
        parser.print_usage(sys.stderr)
        return USAGE_ERROR
    from tinfit.errors import InternalError, TinfitError
    from tinfit.tiles.executors import Terminated, raise_on_termination

    raise_on_termination()  # SIGTERM is stopped as Ctrl-C is: temporary files removed, one line
    try:
        return args.run(args)
    except InternalError as exc:
        if args.debug:
            raise
        print(f"tinfit: {exc}", file=sys.stderr)
        return INTERNAL_ERROR
    except TinfitError as exc:
        if args.debug:
            raise
        print(f"tinfit: {exc}", file=sys.stderr)
        return USAGE_ERROR
    except Terminated as exc:
        print(f"tinfit: stopped by {exc}", file=sys.stderr)
        return 128 + exc.signum
    except KeyboardInterrupt:
        print("tinfit: interrupted", file=sys.stderr)
        return 130
    except MemoryError:
        print("tinfit: out of memory", file=sys.stderr)
        return INTERNAL_ERROR
    except BrokenPipeError:
        # The reader went away (`tinfit stats m.obj | head`): not an error of ours. Point
        # stdout at /dev/null so the interpreter's final flush does not complain either.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as exc:
        if args.debug:
            raise
        if isinstance(exc, OSError) and exc.filename:  # the file system refused: not a bug of ours
            print(f"tinfit: {exc.filename}: {exc.strerror}", file=sys.stderr)
            return USAGE_ERROR
        # A bug: one line all the same (the traceback with --debug).
        detail = " ".join(str(exc).split())
        print(f"tinfit: internal error: {type(exc).__name__}{': ' + detail if detail else ''} (please report this; --debug shows where)", file=sys.stderr)
        return INTERNAL_ERROR


def _one_line_errors(parser: argparse.ArgumentParser) -> None:
    def error(message):
        parser.exit(USAGE_ERROR, f"tinfit: {message} (see tinfit --help)\n")

    parser.error = error
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for p in action.choices.values():
                _one_line_errors(p)


if __name__ == "__main__":
    sys.exit(main())
