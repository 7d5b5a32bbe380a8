"""tinfit's outputs in the clients people open them with, not only in our own readers:

- every GLB variant (plain, normals, UVs, the three textures, tiles sharing one local origin,
  large georeferenced coordinates, nodata holes, a flat raster, the flight-simulator preset)
  through the Khronos glTF-Validator: no error and no warning, and only the infos we know of;
- a quantized-mesh pyramid (``tinfit tiles --format terrain``) in CesiumJS, in headless
  Chromium, served from 127.0.0.1 as it is written and gzipped as the README advises: no
  console error or failed request, ``sampleTerrain`` heights at every zoom within the zoom's
  tolerance of the DEM at its grid points and equal to our own reading of the tiles elsewhere,
  and a Viewer (WebGL by SwiftShader) that renders the terrain without a render error;
- textured GLB tiles drawn by three.js (GLTFLoader, in the same Chromium): the textures take the
  files' CLAMP_TO_EDGE sampler and no seam line shows along the tile borders.

The clients are npm packages pinned in tests/clients/package-lock.json (``npm ci`` there) and
Debian's chromium. Where they are missing the tests skip, unless TINFIT_CLIENT_TESTS=required
(as .ci/run sets it, after installing them): then they fail.
"""

import contextlib
import functools
import gzip
import http.server
import io
import json
import os
import shutil
import subprocess
import threading

import numpy as np
import pytest

import tinfit
from data_synth import heightfields as hf
from quantized_mesh_decoder import decode
from tinfit.io.mesh import export

CLIENTS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "clients")
NODE_MODULES = os.path.join(CLIENTS, "node_modules")
REQUIRED = os.environ.get("TINFIT_CLIENT_TESTS") == "required"


def need(what: str, found, how: str):
    """``found``, or a skip saying how to get ``what`` (a failure where the clients are required)."""
    if found:
        return found
    message = f"{what} not found: {how}"
    if REQUIRED:
        pytest.fail(message + " (TINFIT_CLIENT_TESTS=required)")
    pytest.skip(message)


def node_with(*modules: str) -> str:
    node = need("node", shutil.which("node"), "install Node.js")
    for m in modules:
        need(f"npm package {m}", os.path.isdir(os.path.join(NODE_MODULES, m)), "run `npm ci` in tests/clients")
    return node


def chromium() -> str:
    found = shutil.which(os.environ.get("CHROMIUM") or "chromium") or shutil.which("chromium-browser")
    return need("chromium", found, "apt-get install chromium, or set CHROMIUM")


def cli(*args):
    """The command line in this process; exit status and stderr."""
    from tinfit.cli import main

    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in args])
        except SystemExit as exc:
            code = exc.code
    return code, err.getvalue()


def ok(*args):
    code, err = cli(*args)
    assert code == 0, err


# --- glTF-Validator ------------------------------------------------------------------------

# Infos the validator may give, where, and why they are fine. Anything else fails the test.
KNOWN_INFOS = {
    # One texture pixel per sample: a 2^k + 1 sample tile has an NPOT image. WebGL 2 and glTF
    # allow it (with mipmaps and CLAMP_TO_EDGE); a WebGL 1 viewer resizes it.
    ("IMAGE_NPOT_DIMENSIONS", "/images/0"),
    # --uv without --texture: texture coordinates for the user's own image, none embedded yet.
    ("UNUSED_OBJECT", "/meshes/0/primitives/0/attributes/TEXCOORD_0"),
}


@pytest.fixture(scope="module")
def glb_variants(tmp_path_factory):
    """Every kind of GLB tinfit writes: {name: path}."""
    from PIL import Image

    d = tmp_path_factory.mktemp("glb")
    z = hf.fbm(65, seed=11)
    np.save(d / "dem.npy", z)
    out = {}

    tin = tinfit.fit(z, tol=3.0)
    for name, mesh in {
        "plain": tin,
        "normals": tin.with_normals(),
        "uv": tin.with_uv(),
        "normals_uv": tin.with_normals().with_uv(),
    }.items():
        export(mesh, d / f"{name}.glb")
        out[name] = d / f"{name}.glb"

    for kind in ("hillshade", "elevation"):
        ok(d / "dem.npy", "--tol", 3, "--normals", "--texture", kind, "-o", d / f"{kind}.glb")
        out[kind] = d / f"{kind}.glb"
    cols, rows = np.meshgrid(np.arange(130), np.arange(97))  # a user's image, not the raster's size
    Image.fromarray(np.dstack([cols * 255 // 129, rows * 255 // 96, np.full_like(cols, 128)]).astype(np.uint8)).save(d / "photo.png")
    ok(d / "dem.npy", "--tol", 3, "--texture", d / "photo.png", "-o", d / "photo.glb")
    out["users_png"] = d / "photo.glb"

    ok(d / "dem.npy", "--config", os.path.join(CLIENTS, "..", "..", "configs", "flightsim-glb.toml"), "--tol", 3, "-o", d / "preset.glb")
    out["flightsim_preset"] = d / "preset.glb"

    # Tiles of one run: one shared local origin, normals combined across seams, cropped textures.
    ok("tiles", d / "dem.npy", "--tol", 4, "--tile-size", 33, "--format", "glb", "--normals", "--texture", "hillshade", "--workers", 1, "-o", d / "tiles")
    for name in sorted(os.listdir(d / "tiles")):
        if name.endswith(".glb"):
            out[f"tile {name}"] = d / "tiles" / name

    # UTM-sized coordinates: float32 positions relative to the origin, placed by the node.
    utm = tinfit.fit(z, tol=3.0, transform=(500000.0, 4100000.0, 30.0, 30.0), z_scale=2.0).with_normals().with_uv()
    export(utm, d / "utm.glb")
    out["utm_own_origin"] = d / "utm.glb"
    export(utm, d / "utm_origin.glb", local_origin=(499000.0, 4101000.0, 0.0))
    out["utm_given_origin"] = d / "utm_origin.glb"

    holes = z.copy()
    holes[20:40, 10:30] = np.nan
    holes[:, 60:] = np.nan
    np.save(d / "holes.npy", holes)
    ok(d / "holes.npy", "--tol", 3, "--normals", "--texture", "elevation", "-o", d / "holes.glb")
    out["nodata_holes"] = d / "holes.glb"

    export(tinfit.fit(hf.flat(17), tol=0.5).with_normals().with_uv(), d / "flat.glb")
    out["flat"] = d / "flat.glb"
    return out


def test_every_glb_variant_passes_the_gltf_validator(glb_variants):
    node = node_with("gltf-validator")
    paths = [str(p) for p in glb_variants.values()]
    r = subprocess.run([node, os.path.join(CLIENTS, "validate_gltf.js"), *paths], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    reports = json.loads(r.stdout)
    assert sorted(reports) == sorted(paths)
    seen, problems = {}, []
    for name, path in glb_variants.items():
        rep = reports[str(path)]
        assert not rep["truncated"]
        for m in rep["messages"]:
            seen.setdefault((m["severity"], m["code"]), []).append(name)
            if m["severity"] in ("error", "warning") or (m["code"], m["pointer"]) not in KNOWN_INFOS:
                problems.append(f"{name}: {m['severity']} {m['code']} at {m['pointer']}: {m['message']}")
        assert rep["numErrors"] + rep["numWarnings"] == sum(m["severity"] in ("error", "warning") for m in rep["messages"])
    # (Shown with -rA or on failure: what the validator said, by message and variant.)
    for (severity, code), names in sorted(seen.items()):
        print(f"glTF-Validator {severity} {code}: {len(names)} file(s), e.g. {names[0]}")
    assert not problems, "\n".join(problems)
    # The validator saw the textures: the known info is about their images.
    assert ("info", "IMAGE_NPOT_DIMENSIONS") in seen
    # A textured mesh's UVs are used by its texture.
    assert not set(seen.get(("info", "UNUSED_OBJECT"), ())) & {"hillshade", "elevation", "users_png", "flightsim_preset"}


# --- CesiumJS over a quantized-mesh pyramid ------------------------------------------------

WEST, NORTH, STEP, SIZE = 10.0, 46.0, 1.0 / 60.0, 61  # a 1°×1° raster of 1′ samples
TOL, MAX_ZOOM = 5.0, 8  # metres at every zoom; two zooms past the raster's own, 2×2 tiles at 8


def geographic_dem():
    return hf.fbm(SIZE, seed=5, beta=2.2, relief=2000.0).astype(np.float32)


def write_geotiff(path, z):
    """A geographic (EPSG:4326) GeoTIFF, PixelIsPoint: sample (0, 0) at (WEST, NORTH)."""
    import tifffile

    keys = [1, 1, 0, 3, 1024, 0, 1, 2, 1025, 0, 1, 2, 2048, 0, 1, 4326]
    tags = [(33550, "d", 3, (STEP, STEP, 0.0)), (33922, "d", 6, (0.0, 0.0, 0.0, WEST, NORTH, 0.0)), (34735, "H", len(keys), keys)]
    tifffile.imwrite(path, z, extratags=tags)


def dem_height(lon, lat):
    """The DEM between its samples as tinfit's terrain grids define it (bilinear, 0 outside),
    computed here from the array."""
    d = geographic_dem().astype(np.float64)
    c, r = (np.asarray(lon) - WEST) / STEP, (NORTH - np.asarray(lat)) / STEP
    inside = (c > -1e-9) & (c < SIZE - 1 + 1e-9) & (r > -1e-9) & (r < SIZE - 1 + 1e-9)
    c, r = np.clip(c, 0, SIZE - 1), np.clip(r, 0, SIZE - 1)
    c0, r0 = np.minimum(c.astype(int), SIZE - 2), np.minimum(r.astype(int), SIZE - 2)
    fc, fr = c - c0, r - r0
    top = d[r0, c0] * (1 - fc) + d[r0, c0 + 1] * fc
    bottom = d[r0 + 1, c0] * (1 - fc) + d[r0 + 1, c0 + 1] * fc
    return np.where(inside, top * (1 - fr) + bottom * fr, 0.0)


def tile_of(zoom, lon, lat):
    size = 180.0 / 2**zoom
    return int((lon + 180.0) // size), int((lat + 90.0) // size)


def tiles_touching(zoom, lon, lat):
    """The tiles (x, y) that hold a point: two or four where it lies on tile borders."""
    size = 180.0 / 2**zoom

    def holding(f):
        k = round(f)
        return {k - 1, k} if abs(f - k) < 1e-9 else {int(f)}

    return {(x, y) for x in holding((lon + 180.0) / size) for y in holding((lat + 90.0) / size)}


def tin_height(tile, zoom, x, y, lon, lat):
    """Our own reading of a decoded tile: the height of its TIN at (lon, lat), linear in (u, v)
    on the triangle holding the point."""
    size = 180.0 / 2**zoom
    pu = (lon - (-180.0 + x * size)) / size * 32767.0
    pv = (lat - (-90.0 + y * size)) / size * 32767.0
    u, v, h = tile["u"].astype(float), tile["v"].astype(float), tile["heights"]
    a, b, c = tile["triangles"].T
    det = (v[b] - v[c]) * (u[a] - u[c]) + (u[c] - u[b]) * (v[a] - v[c])
    wa = ((v[b] - v[c]) * (pu - u[c]) + (u[c] - u[b]) * (pv - v[c])) / det
    wb = ((v[c] - v[a]) * (pu - u[c]) + (u[a] - u[c]) * (pv - v[c])) / det
    wc = 1.0 - wa - wb
    inside = np.flatnonzero((wa >= -1e-12) & (wb >= -1e-12) & (wc >= -1e-12))
    assert inside.size, (zoom, x, y, lon, lat)
    k = inside[0]
    return wa[k] * h[a[k]] + wb[k] * h[b[k]] + wc[k] * h[c[k]]


@pytest.fixture(scope="module")
def pyramid(tmp_path_factory):
    d = tmp_path_factory.mktemp("cesium")
    write_geotiff(d / "dem.tif", geographic_dem())
    ok("tiles", d / "dem.tif", "-o", d / "terrain", "--format", "terrain", "--normals", "--tol", TOL, "--max-zoom", MAX_ZOOM, "--workers", 1)
    manifest = json.loads((d / "terrain" / "manifest.json").read_text())
    tiles = {(e["zoom"], e["x"], e["y"]): decode((d / "terrain" / e["file"]).read_bytes()) for e in manifest["tiles"]}
    zooms = {zm["zoom"]: zm for zm in manifest["options"]["zooms"]}
    return d, tiles, zooms


def queries(tiles, zooms):
    """Points CesiumJS is asked for, with what it must answer: per zoom, grid samples of its
    tiles that lie in the raster (corners and borders among them), which must be within the
    zoom's tolerance (plus the format's height step) of the DEM; and random points between
    samples, which must equal our own reading of the tile."""
    rng = np.random.default_rng(7)
    out = []
    for z, zm in sorted(zooms.items()):
        n = zm["n"]
        step = 180.0 / 2**z / n
        for x, y in [(x, y) for (zz, x, y) in sorted(tiles) if zz == z]:
            t = tiles[(z, x, y)]
            slack = (t["max_height"] - t["min_height"]) / 65534 + 1e-6
            lon, lat = -180.0 + (x * n + np.arange(n + 1)) * step, -90.0 + (y * n + n - np.arange(n + 1)) * step
            js = np.flatnonzero((lon >= WEST) & (lon <= WEST + (SIZE - 1) * STEP))
            rows = np.flatnonzero((lat <= NORTH) & (lat >= NORTH - (SIZE - 1) * STEP))
            if js.size and rows.size:
                # The grid samples nearest the raster's corners (the tile's own corners and
                # borders where the raster covers them), and random ones.
                i = np.concatenate([rows[[0, 0, -1, -1]], rng.choice(rows, 10)])
                j = np.concatenate([js[[0, -1, 0, -1]], rng.choice(js, 10)])
                for lo, la in zip(lon[j], lat[i]):
                    if not all((z, *xy) in tiles for xy in tiles_touching(z, lo, la)):
                        continue  # (on the raster's border, shared with a tile not written: CesiumJS may ask for that one)
                    out.append(dict(level=z, lon=float(lo), lat=float(la), grid=True, want=float(dem_height(lo, la)), tol=zm["tol"] + slack))
            size = 180.0 / 2**z
            for _ in range(4):
                lo, la = -180.0 + (x + rng.uniform(0.05, 0.95)) * size, -90.0 + (y + rng.uniform(0.05, 0.95)) * size
                # (CesiumJS interpolates the decoded heights linearly in (u, v), in float64 as we do.)
                out.append(dict(level=z, lon=float(lo), lat=float(la), grid=False, want=float(tin_height(t, z, x, y, lo, la)), tol=1e-6))
    # The most detailed tiles: what an application asks without naming a zoom.
    for lo, la in rng.uniform([WEST, NORTH - 1.0], [WEST + 1.0, NORTH], size=(16, 2)):
        x, y = tile_of(MAX_ZOOM, lo, la)
        out.append(dict(level=None, lon=float(lo), lat=float(la), grid=False, want=float(tin_height(tiles[(MAX_ZOOM, x, y)], MAX_ZOOM, x, y, lo, la)), tol=1e-6))
    return out


class StaticFiles(http.server.SimpleHTTPRequestHandler):
    """Serves URL prefixes from folders (``roots``: [(prefix, folder, gzip_terrain)]) as a plain
    static server would: .terrain as application/vnd.quantized-mesh, gzipped with
    ``Content-Encoding: gzip`` under a gzip prefix (the README's advice), as written elsewhere."""

    extensions_map = {
        **http.server.SimpleHTTPRequestHandler.extensions_map,
        ".terrain": "application/vnd.quantized-mesh",
        ".json": "application/json",
        ".js": "text/javascript",
        ".wasm": "application/wasm",
    }

    def __init__(self, *args, roots, log, **kwargs):
        self.roots, self.log, self.gzip_terrain = roots, log, False
        super().__init__(*args, **kwargs)

    def translate_path(self, path):
        for prefix, folder, gz in self.roots:
            if path.startswith(prefix):
                self.directory, self.gzip_terrain = folder, gz
                return super().translate_path("/" + path[len(prefix) :])
        return ""  # no such file: a 404

    def send_head(self):
        path = self.translate_path(self.path)
        if not (self.gzip_terrain and path.endswith(".terrain") and os.path.isfile(path)):
            return super().send_head()
        with open(path, "rb") as f:
            body = gzip.compress(f.read(), mtime=0)
        self.send_response(200)
        self.send_header("Content-Type", self.extensions_map[".terrain"])
        self.send_header("Content-Encoding", "gzip")
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        return io.BytesIO(body)

    def log_message(self, format, *args):
        self.log.append(format % args)


@contextlib.contextmanager
def serving(roots):
    """An HTTP server on 127.0.0.1 (a free port) in a thread; yields (base URL, request log)."""
    log = []
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(StaticFiles, roots=roots, log=log))
    server.daemon_threads = True
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}", log
    finally:
        server.shutdown()
        server.server_close()
        thread.join(timeout=10)


def test_cesiumjs_samples_and_renders_the_pyramid_within_tolerance(pyramid, tmp_path):
    node = node_with("cesium", "puppeteer-core")
    browser = chromium()
    d, tiles, zooms = pyramid
    asked = queries(tiles, zooms)
    assert {q["level"] for q in asked} == set(zooms) | {None}
    assert sum(q["grid"] for q in asked) >= 100
    render_points = [dict(lon=float(lo), lat=float(la)) for lo, la in np.random.default_rng(3).uniform([WEST + 0.1, NORTH - 0.9], [WEST + 0.9, NORTH - 0.1], size=(8, 2))]
    roots = [
        ("/terrain/", str(d / "terrain"), False),
        ("/terrain-gzip/", str(d / "terrain"), True),
        ("/cesium/", os.path.join(NODE_MODULES, "cesium", "Build", "Cesium"), False),
        ("/", CLIENTS, False),
    ]
    with serving(roots) as (base, log):
        job = {
            "url": f"{base}/cesium_terrain.html",
            "chromium": browser,
            "profile": str(tmp_path / "profile"),
            "normals": True,
            "samples": [{"terrain": t, "queries": [{k: q[k] for k in ("level", "lon", "lat")} for q in asked]} for t in ("/terrain/", "/terrain-gzip/")],
            "render": {
                "terrain": "/terrain/",
                "view": {"west": WEST, "south": NORTH - 1.0, "east": WEST + 1.0, "north": NORTH},
                "points": render_points,
                "screenshot": str(tmp_path / "cesium.png"),
            },
        }
        r = subprocess.run([node, os.path.join(CLIENTS, "cesium_terrain.js")], input=json.dumps(job), capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-4000:]
    seen = json.loads(r.stdout)
    assert "error" not in seen, json.dumps({k: seen[k] for k in ("error", "console", "pageErrors", "failedRequests", "blocked")})[:6000]
    errors = [m["text"] for m in seen["console"] if m["type"] in ("error", "assert")]
    assert not errors and not seen["pageErrors"], errors + seen["pageErrors"]
    assert not seen["failedRequests"], seen["failedRequests"]
    assert not seen["blocked"], f"the page asked for something other than the test's server: {seen['blocked'][:5]}"
    assert any("/terrain-gzip/" in line and ".terrain" in line for line in log)

    worst = 0.0
    for served, sample in zip(("as written", "gzipped"), seen["samples"]):
        assert sample["hasVertexNormals"], served
        bad = []
        for q, h in zip(asked, sample["heights"]):
            if q["grid"] and h is not None:
                worst = max(worst, abs(h - q["want"]))
            if h is None or not abs(h - q["want"]) <= q["tol"]:
                bad.append(f"zoom {q['level']} ({q['lon']:.6f}, {q['lat']:.6f}) {'grid' if q['grid'] else 'between'}: CesiumJS {h}, expected {q['want']:.4f} ± {q['tol']:.3g}")
        assert not bad, f"{served}: {len(bad)} of {len(asked)} heights off:\n" + "\n".join(bad[:20])

    render = seen["render"]
    assert not render["errors"], render["errors"]
    rendered = np.array([np.nan if h is None else h for h in render["heights"]], dtype=float)
    assert np.isfinite(rendered).all(), "the rendered globe has no terrain under some points"
    # The Viewer refines this view to the finest zoom. Its triangles are flat in ECEF while
    # sampleTerrain interpolates along the ellipsoid: they differ by at most the zoom's chord depth.
    finest = zooms[MAX_ZOOM]
    ours = [tin_height(tiles[(MAX_ZOOM, *tile_of(MAX_ZOOM, p["lon"], p["lat"]))], MAX_ZOOM, *tile_of(MAX_ZOOM, p["lon"], p["lat"]), p["lon"], p["lat"]) for p in render_points]
    off = np.abs(rendered - np.array(ours))
    assert off.max() <= finest["chord"] + 0.01, (rendered, ours)
    assert (tmp_path / "cesium.png").stat().st_size > 0
    print(f"CesiumJS: {len(asked)} sampled heights x2 (as written, gzipped), worst grid error {worst:.3f} m (tol {TOL}); "
          f"rendered in {render['seconds']:.1f} s, {off.max():.3f} m off our TIN (chord bound {finest['chord']:.3f} m)")


# --- three.js over textured GLB tiles ------------------------------------------------------


def border_steps(picture: np.ndarray, border: int, margin: int = 6):
    """The mean step between neighbouring pixels across the line between pixel columns
    border − 1 and border, and the same means across the lines away from it (and the edges)."""
    steps = np.abs(np.diff(picture.astype(float), axis=1)).mean(axis=0)  # steps[k]: columns k, k + 1
    away = np.r_[margin : border - 1 - margin, border + margin : len(steps) - margin]
    return steps[border - 1], steps[away]


def test_threejs_draws_textured_tiles_without_a_seam(tmp_path):
    """The finding behind the sampler: three.js wraps a texture with REPEAT unless the file says
    otherwise, and bilinear filtering then blends a tile's edge with its opposite edge — a line
    along every tile border. Drawn from above, unlit, the tiles' textures must meet as smoothly
    as any two texel columns meet inside a tile; forced to REPEAT, the same tiles show the line
    (so the measure sees one)."""
    import base64

    node = node_with("three", "puppeteer-core")
    browser = chromium()
    np.save(tmp_path / "dem.npy", hf.fbm(65, seed=11))
    ok("tiles", tmp_path / "dem.npy", "--tol", 4, "--tile-size", 32, "--format", "glb", "--texture", "hillshade", "--workers", 1, "-o", tmp_path / "tiles")
    names = sorted(n for n in os.listdir(tmp_path / "tiles") if n.endswith(".glb"))
    assert len(names) == 4
    size = 512  # 8 pixels per sample over X, Y in 0…64: the tile borders X = 32, Y = 32 fall between pixels 255 and 256
    roots = [("/tiles/", str(tmp_path / "tiles"), False), ("/three/", os.path.join(NODE_MODULES, "three"), False), ("/", CLIENTS, False)]
    with serving(roots) as (base, _):
        job = {
            "url": f"{base}/three_tiles.html",
            "chromium": browser,
            "profile": str(tmp_path / "profile"),
            "tiles": [f"/tiles/{n}" for n in names],
            "bounds": {"west": 0.0, "east": 64.0, "south": 0.0, "north": 64.0},
            "size": size,
        }
        r = subprocess.run([node, os.path.join(CLIENTS, "three_tiles.js")], input=json.dumps(job), capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-4000:]
    seen = json.loads(r.stdout)
    assert "error" not in seen, json.dumps({k: seen[k] for k in ("error", "console", "pageErrors", "failedRequests", "blocked")})[:6000]
    errors = [m["text"] for m in seen["console"] if m["type"] in ("error", "assert")]
    assert not errors and not seen["pageErrors"] and not seen["failedRequests"] and not seen["blocked"], seen

    as_filed = seen["renders"]["file"]
    k = as_filed["constants"]
    assert len(as_filed["textures"]) == 4
    for t in as_filed["textures"]:  # GLTFLoader took the files' sampler
        assert (t["wrapS"], t["wrapT"]) == (k["ClampToEdgeWrapping"],) * 2, t
        assert (t["magFilter"], t["minFilter"]) == (k["LinearFilter"], k["LinearMipmapLinearFilter"]), t

    pictures = {w: np.frombuffer(base64.b64decode(seen["renders"][w]["red"]), dtype=np.uint8).reshape(size, size) for w in ("file", "repeat")}
    assert pictures["file"].std() > 10, "the tiles' texture was not drawn"
    report = []
    for wrap, picture in pictures.items():
        for axis, p in (("X = 32", picture), ("Y = 32", picture.T)):
            at_border, elsewhere = border_steps(p, size // 2)
            report.append((wrap, axis, at_border, elsewhere))
            if wrap == "file":  # no larger than a typical step inside a tile
                assert at_border <= np.median(elsewhere), f"a seam along {axis}: {at_border:.2f}, median step elsewhere {np.median(elsewhere):.2f}"
            else:  # the largest step in the picture
                assert at_border > elsewhere.max(), f"REPEAT shows no seam along {axis} ({at_border:.2f} vs up to {elsewhere.max():.2f}): the measure is blind"
    print("three.js: mean pixel step across the tile border, median and largest elsewhere: " + "; ".join(f"{w} {a}: {b:.2f}, {np.median(e):.2f}, {e.max():.2f}" for w, a, b, e in report))
