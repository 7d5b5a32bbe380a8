"""OpenEXR against OpenImageIO for what tinfit does with EXR: write and read a float32 heightfield
(one channel Z, ZIP) and carry a georeference as header attributes.

    python benchmarks/exr.py                  # 4097² float32, 3 repeats, best of each
    python benchmarks/exr.py --size 1025 --repeats 5
    python benchmarks/exr.py --threads 1      # both libraries on one thread

Prints wall seconds (best of the repeats) for each library's whole-image write and read, and
which attribute types each writes so that the other reads them back exactly: a float64 origin
(UTM northings need it: float32 rounds 4,200,000.3 to 4,200,000.25), a float, an int, a string.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np
import OpenEXR
import OpenImageIO as oiio

ORIGIN = (551000.3, 4183000.7)  # needs float64: float32's step is 0.03 m here, 0.25 m at 4.2e6 m


def oiio_write(path, z, attrs):
    spec = oiio.ImageSpec(z.shape[1], z.shape[0], 1, "float")
    spec.channelnames = ("Z",)
    spec.attribute("compression", "zip")
    for name, (typ, value) in attrs.items():
        spec.attribute(name, typ, value)
    out = oiio.ImageOutput.create(path)
    if not (out.open(path, spec) and out.write_image(z[..., None]) and out.close()):
        raise RuntimeError(oiio.geterror())


def oiio_read(path):
    inp = oiio.ImageInput.open(path)
    z = inp.read_image(0, 0, 0, 1, "float")
    attrs = {a.name: a.value for a in inp.spec().extra_attribs}
    inp.close()
    return z[..., 0], attrs


def exr_write(path, z, attrs):
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage, **{k: v for k, (_, v) in attrs.items()}}
    OpenEXR.File(header, {"Z": z}).write(path)


def exr_read(path):
    f = OpenEXR.File(path, separate_channels=True)
    return f.channels()["Z"].pixels, dict(f.header())


def best(fn, repeats):
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--size", type=int, default=4097)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--threads", type=int, default=0, help="worker threads of both libraries (0: their default, one per core)")
    a = p.parse_args()
    if a.threads:
        oiio.attribute("threads", a.threads)
        OpenEXR.set_global_thread_count(a.threads)
    rng = np.random.default_rng(0)
    # A smooth field with noise (compresses as a DEM does, not as constant or white noise).
    r, c = np.mgrid[0 : a.size, 0 : a.size].astype(np.float32)
    z = (300 + 80 * np.sin(r / 97) * np.cos(c / 61) + rng.normal(0, 0.5, r.shape)).astype(np.float32)
    print(f"{a.size}² float32, ZIP, best of {a.repeats}, threads {a.threads or 'default'}, OpenImageIO {oiio.__version__}, OpenEXR {OpenEXR.__version__}")
    with tempfile.TemporaryDirectory() as tmp:
        paths = {name: os.path.join(tmp, f"{name}.exr") for name in ("oiio", "openexr")}
        t_ow, _ = best(lambda: oiio_write(paths["oiio"], z, {}), a.repeats)
        t_ew, _ = best(lambda: exr_write(paths["openexr"], z, {}), a.repeats)
        t_or, (z1, _) = best(lambda: oiio_read(paths["openexr"]), a.repeats)
        t_er, (z2, _) = best(lambda: exr_read(paths["oiio"]), a.repeats)
        assert np.array_equal(z1, z) and np.array_equal(z2, z)
        mb = {k: os.path.getsize(v) / 1e6 for k, v in paths.items()}
        print(f"  write  OpenImageIO {t_ow:6.3f} s ({mb['oiio']:.1f} MB)   OpenEXR {t_ew:6.3f} s ({mb['openexr']:.1f} MB)")
        print(f"  read   OpenImageIO {t_or:6.3f} s                OpenEXR {t_er:6.3f} s   (each reading the other's file)")
        # Attributes: each library writes them, the other reads them back.
        small = z[:8, :8].copy()
        cases = {
            "float64 pair (V2d)": (("double[2]", ORIGIN), np.array(ORIGIN, dtype=np.float64)),
            "float64 scalar": (("double", ORIGIN[1]), np.float64(ORIGIN[1])),
            "float32 scalar": (("float", -9999.0), -9999.0),
            "int": (("int", 32610), 32610),
            "string": (("string", "EPSG:32610"), "EPSG:32610"),
        }
        for what, ((typ, value), exr_value) in cases.items():
            want = np.atleast_1d(np.asarray(value, dtype=object))
            oiio_write(paths["oiio"], small, {"tinfit:a": (typ, value)})
            _, got = exr_read(paths["oiio"])
            ok_oiio = "tinfit:a" in got and list(np.atleast_1d(got["tinfit:a"])) == list(want)
            exr_write(paths["openexr"], small, {"tinfit:a": (None, exr_value)})
            _, got = oiio_read(paths["openexr"])
            ok_exr = "tinfit:a" in got and list(np.atleast_1d(np.asarray(got["tinfit:a"], dtype=object))) == list(want)
            print(f"  attribute {what:20s} written exactly by OpenImageIO: {'yes' if ok_oiio else 'no'}   by OpenEXR: {'yes' if ok_exr else 'no'}")


if __name__ == "__main__":
    main()
