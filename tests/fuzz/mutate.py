"""Mutations of a valid heightfield file: generic byte-level damage plus, per format, edits of the
header fields a reader has to trust (TIFF IFD entries, PNG chunks with their CRC recomputed so
libpng reads on, EXR header attributes, .npy header dictionaries, ESRI ASCII header values).

``mutate(data, kind, rng)`` applies one to four mutations drawn from ``rng`` (a
``random.Random``); the same seed gives the same bytes, so every case is reproducible from
(format, seed file, case index).
"""

from __future__ import annotations

import math
import random
import re
import struct
import zlib

INTERESTING_INTS = [0, 1, 2, 3, 7, 8, 15, 16, 255, 256, 0x7FFF, 0x8000, 0xFFFF, 0x10000, 0x7FFFFFFF, 0x80000000, 0xFFFFFFFF, 131081, 1 << 20]
INTERESTING_FLOATS = [0.0, -0.0, -1.0, -30.0, 1e-300, 5e-324, 1e300, 1.7e308, float("inf"), float("-inf"), float("nan")]
ASC_TOKENS = ["0", "-1", "-10", "nan", "NaN", "inf", "-inf", "1e308", "1e400", "-1e400", "99999999999999999999", "3.5", "1e9", "x", "", "0x10", "2", "1"]


def mutate(data: bytes, kind: str, rng: random.Random) -> bytes:
    buf = bytearray(data)
    for _ in range(rng.choice((1, 1, 1, 2, 2, 3, 4))):
        structured = STRUCTURED.get(kind)
        if structured is not None and rng.random() < 0.5:
            buf = structured(buf, rng)
        else:
            buf = rng.choice(GENERIC)(buf, rng)
    return bytes(buf)


# --- generic byte-level mutations --------------------------------------------------------------


def _pos(buf, rng, end_ok=False):
    n = len(buf) + (1 if end_ok else 0)
    if n <= 0:
        return 0
    # Half the time near the start, where the headers are.
    return rng.randrange(min(n, 256)) if rng.random() < 0.5 else rng.randrange(n)


def bit_flips(buf, rng):
    for _ in range(rng.randint(1, 8)):
        if buf:
            i = _pos(buf, rng)
            buf[i] ^= 1 << rng.randrange(8)
    return buf


def byte_sets(buf, rng):
    for _ in range(rng.randint(1, 4)):
        if buf:
            buf[_pos(buf, rng)] = rng.choice((0x00, 0xFF, 0x7F, 0x80, 0x01, 0x20, 0x0A, rng.randrange(256)))
    return buf


def int_set(buf, rng):
    size = rng.choice((2, 4, 8))
    if len(buf) < size:
        return buf
    value = rng.choice(INTERESTING_INTS) + rng.choice((0, 0, 0, -1, 1))
    order = rng.choice("<>")
    raw = (value % (1 << (8 * size))).to_bytes(size, "little" if order == "<" else "big")
    i = min(_pos(buf, rng), len(buf) - size)
    i -= i % rng.choice((1, 2, 4))
    buf[i : i + size] = raw
    return buf


def float_set(buf, rng):
    code = rng.choice("fd")
    size = struct.calcsize(code)
    if len(buf) < size:
        return buf
    i = min(_pos(buf, rng), len(buf) - size)
    buf[i : i + size] = _pack_float(rng.choice("<>") + code, rng.choice(INTERESTING_FLOATS))
    return buf


def _pack_float(fmt: str, value: float) -> bytes:
    if fmt.endswith("f") and math.isfinite(value) and abs(value) > 3.4e38:
        value = math.copysign(3.4e38, value)  # beyond float32: its largest
    return struct.pack(fmt, value)


def truncate(buf, rng):
    if len(buf) < 2:
        return buf
    return buf[: rng.randrange(len(buf)) if rng.random() < 0.7 else len(buf) - rng.randint(1, min(64, len(buf)))]


def duplicate_chunk(buf, rng):
    if not buf:
        return buf
    a = rng.randrange(len(buf))
    chunk = buf[a : a + rng.randint(1, 256)]
    b = _pos(buf, rng, end_ok=True)
    return buf[:b] + chunk * rng.choice((1, 1, 2, 8)) + buf[b:]


def insert_bytes(buf, rng):
    b = _pos(buf, rng, end_ok=True)
    n = rng.choice((1, 2, 4, 8, 64, 4096))
    fill = bytes([rng.randrange(256)]) * n if rng.random() < 0.5 else rng.randbytes(n)
    return buf[:b] + fill + buf[b:]


def delete_chunk(buf, rng):
    if not buf:
        return buf
    a = _pos(buf, rng)
    return buf[:a] + buf[a + rng.randint(1, 64) :]


GENERIC = [bit_flips, byte_sets, int_set, float_set, truncate, duplicate_chunk, insert_bytes, delete_chunk]


# --- TIFF: IFD entries (tag, type, count, value/offset) ----------------------------------------


def _tiff_entries(buf):
    """(byte order, [(offset of entry, tag, type, count)]) of the first IFD of a classic TIFF."""
    if len(buf) < 8 or buf[:2] not in (b"II", b"MM"):
        return None, []
    e = "<" if buf[:2] == b"II" else ">"
    if struct.unpack(e + "H", buf[2:4])[0] != 42:
        return e, []
    ifd = struct.unpack(e + "I", buf[4:8])[0]
    if ifd + 2 > len(buf):
        return e, []
    n = struct.unpack(e + "H", buf[ifd : ifd + 2])[0]
    entries = []
    for k in range(min(n, 64)):
        at = ifd + 2 + 12 * k
        if at + 12 > len(buf):
            break
        tag, typ, count = struct.unpack(e + "HHI", buf[at : at + 8])
        entries.append((at, tag, typ, count))
    return e, entries


def tiff_field(buf, rng):
    e, entries = _tiff_entries(buf)
    if not entries:
        return bit_flips(buf, rng)
    geo = [x for x in entries if x[1] in (33550, 33922, 34264, 34735, 42113)]
    at, tag, typ, count = rng.choice(geo) if geo and rng.random() < 0.4 else rng.choice(entries)
    what = rng.randrange(5)
    if what == 0:  # another type: a short read as a double, a rational, an IFD…
        buf[at + 2 : at + 4] = struct.pack(e + "H", rng.choice((1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 16, 17, 18, 0, 99)))
    elif what == 1:  # another count
        new = rng.choice((0, 1, 2, 3, count - 1, count + 1, count * 2, 0xFFFF, 0x7FFFFFFF, 0xFFFFFFFF))
        buf[at + 4 : at + 8] = struct.pack(e + "I", max(new, 0) & 0xFFFFFFFF)
    elif what == 2:  # another inline value or offset
        buf[at + 8 : at + 12] = struct.pack(e + "I", rng.choice(INTERESTING_INTS) & 0xFFFFFFFF)
    elif what == 3 and typ == 12 and count >= 1:  # a double the entry points at: NaN, 0, negative…
        off = struct.unpack(e + "I", buf[at + 8 : at + 12])[0]
        k = rng.randrange(count)
        if off + 8 * (k + 1) <= len(buf):
            buf[off + 8 * k : off + 8 * (k + 1)] = _pack_float(e + "d", rng.choice(INTERESTING_FLOATS))
    else:  # another tag number: a duplicate, a missing one, an unknown one
        buf[at : at + 2] = struct.pack(e + "H", rng.choice([x[1] for x in entries] + [256, 257, 258, 259, 273, 277, 278, 279, 284, 317, 322, 323, 324, 325, 339, 50000, 65000]))
    return buf


# --- PNG: chunks, with the CRC recomputed -------------------------------------------------------


def _png_chunks(buf):
    chunks, at = [], 8
    while at + 12 <= len(buf):
        n = struct.unpack(">I", buf[at : at + 4])[0]
        if at + 12 + n > len(buf):
            break
        chunks.append((at, bytes(buf[at + 4 : at + 8]), n))
        at += 12 + n
    return chunks


def _png_chunk(kind: bytes, body: bytes) -> bytes:
    return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)


def png_field(buf, rng):
    chunks = _png_chunks(buf)
    if not chunks:
        return bit_flips(buf, rng)
    what = rng.randrange(5)
    at, kind, n = rng.choice(chunks)
    if what == 0 and chunks[0][1] == b"IHDR":
        at, kind, n = chunks[0]
        body = bytearray(buf[at + 8 : at + 8 + n])
        field = rng.randrange(7)
        if field < 2 and len(body) >= 8:
            body[4 * field : 4 * field + 4] = struct.pack(">I", rng.choice(INTERESTING_INTS) & 0xFFFFFFFF)
        elif len(body) > field + 6:
            body[field + 6] = rng.choice((0, 1, 2, 3, 4, 6, 8, 16, 255))
    elif what <= 1:  # a damaged body with a good CRC: the decoder, not the CRC check, must cope
        body = bytearray(buf[at + 8 : at + 8 + n])
        if body:
            for _ in range(rng.randint(1, 4)):
                body[rng.randrange(len(body))] = rng.randrange(256)
    elif what == 2:  # an ancillary chunk libpng warns about (bad ICC profile, bad sRGB, bad gAMA…)
        extra = rng.choice(
            (
                _png_chunk(b"iCCP", b"bogus\x00\x00" + zlib.compress(b"not a profile")),
                _png_chunk(b"sRGB", b"\x09"),
                _png_chunk(b"gAMA", b"\x00\x00\x00\x00"),
                _png_chunk(b"tEXt", b"\x00"),
                _png_chunk(b"pHYs", b"\xff" * 9),
                _png_chunk(b"cHRM", b"\x00" * 32),
                _png_chunk(b"tIME", b"\x00" * 7),
            )
        )
        pos = chunks[1][0] if len(chunks) > 1 else len(buf)
        return buf[:pos] + extra + buf[pos:]
    elif what == 3:  # duplicate or drop a whole chunk
        whole = buf[at : at + 12 + n]
        return buf[:at] + buf[at + 12 + n :] if rng.random() < 0.5 else buf[:at] + whole + whole + buf[at + 12 + n :]
    else:  # recompress IDAT with damaged scanline filters
        idat = b"".join(bytes(buf[a + 8 : a + 8 + m]) for a, k, m in chunks if k == b"IDAT")
        try:
            raw = bytearray(zlib.decompress(idat))
        except zlib.error:
            return bit_flips(buf, rng)
        for _ in range(rng.randint(1, 4)):
            if raw:
                raw[rng.randrange(len(raw))] = rng.randrange(256)
        raw = raw[: rng.randrange(len(raw) + 1)] if rng.random() < 0.3 else raw
        first = next(a for a, k, m in chunks if k == b"IDAT")
        rest = b"".join(bytes(buf[a : a + 12 + m]) for a, k, m in chunks if k not in (b"IDAT",) and a > first)
        return buf[:first] + _png_chunk(b"IDAT", zlib.compress(bytes(raw))) + rest
    return buf[:at] + _png_chunk(kind, bytes(body)) + buf[at + 12 + n :]


# --- OpenEXR: header attributes (name\0type\0size value) ----------------------------------------


def _exr_attributes(buf):
    out, at = [], 8
    while at < len(buf) and buf[at] != 0:
        name_end = buf.find(b"\0", at)
        type_end = buf.find(b"\0", name_end + 1)
        if name_end < 0 or type_end < 0 or type_end + 5 > len(buf):
            break
        size = struct.unpack("<i", buf[type_end + 1 : type_end + 5])[0]
        if size < 0 or type_end + 5 + size > len(buf):
            break
        out.append((bytes(buf[at:name_end]), bytes(buf[name_end + 1 : type_end]), type_end + 1, size))
        at = type_end + 5 + size
    return out, at + 1


def exr_field(buf, rng):
    attrs, header_end = _exr_attributes(buf)
    if not attrs:
        return bit_flips(buf, rng)
    what = rng.randrange(4)
    if what == 3 and header_end + 8 <= len(buf):  # a line offset table entry
        k = rng.randrange(max(1, min(32, (len(buf) - header_end) // 8)))
        at = header_end + 8 * k
        if at + 8 <= len(buf):
            buf[at : at + 8] = struct.pack("<q", rng.choice((0, -1, 1, len(buf), len(buf) - 1, 1 << 40, 1 << 62)))
        return buf
    name, kind, size_at, size = rng.choice(attrs)
    value_at = size_at + 4
    if what == 0:  # the size field itself
        buf[size_at : size_at + 4] = struct.pack("<i", rng.choice((0, 1, size - 1, size + 1, -1, 0x7FFFFFFF)))
    elif kind in (b"box2i", b"v2i", b"int", b"box2f", b"v2f", b"float") and size >= 4:
        k = rng.randrange(size // 4)
        code = "<i" if kind.endswith(b"i") or kind == b"int" else "<f"
        value = rng.choice(INTERESTING_INTS + [-1, -2, -0x7FFFFFFF, -0x80000000]) if code == "<i" else rng.choice(INTERESTING_FLOATS)
        if code == "<i":
            value = (value + 2**31) % 2**32 - 2**31
        buf[value_at + 4 * k : value_at + 4 * k + 4] = _pack_float(code, value) if code == "<f" else struct.pack(code, value)
    elif kind == b"chlist" and size > 0:  # pixel type, sampling
        body = bytearray(buf[value_at : value_at + size])
        i = rng.randrange(len(body))
        body[i] = rng.choice((0, 1, 2, 3, 0xFF, rng.randrange(256)))
        buf[value_at : value_at + size] = body
    elif size > 0:  # compression, lineOrder, tiledesc…
        buf[value_at + rng.randrange(size)] = rng.choice((0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 0xFF))
    return buf


# --- .npy: the header dictionary, the header length, the version -------------------------------

_NPY_SHAPES = ["()", "(0, 5)", "(5, 0)", "(-1, 3)", "(3,)", "(2, 3, 4)", "(1, 1)", "(2, 2)", "(4294967296, 2)", "(2**40, 2)", "(1 << 62, 4)", "(9223372036854775807, 9223372036854775807)", "(5, 'a')", "(5.0, 3)", "(None, 3)", "(131081, 13)", "(10, 9", "[10, 9]"]
_NPY_DESCRS = ["'<f8'", "'>f4'", "'<f2'", "'|u1'", "'|b1'", "'<i8'", "'|O'", "'<c16'", "'|V8'", "'<U3'", "'<M8[s]'", "'S5'", "[('a', '<f4')]", "'<f4", "'xx'", "None", "'<f16'", "'>u8'"]


def npy_field(buf, rng):
    if len(buf) < 10 or not buf.startswith(b"\x93NUMPY"):
        return bit_flips(buf, rng)
    what = rng.randrange(5)
    if what == 0:  # version
        buf[6] = rng.choice((0, 1, 2, 3, 4, 255))
        buf[7] = rng.choice((0, 0, 1, 255))
        return buf
    if what == 1:  # header length
        new = rng.choice((0, 1, 10, len(buf), 0xFFFF, struct.unpack("<H", buf[8:10])[0] + rng.choice((-1, 1, 16))))
        buf[8:10] = struct.pack("<H", new & 0xFFFF)
        return buf
    text = buf[10:].split(b"\n", 1)
    if len(text) != 2:
        return bit_flips(buf, rng)
    header, rest = text[0].decode("latin-1"), text[1]
    if what == 2:
        header = re.sub(r"'shape': \([^)]*\)", "'shape': " + rng.choice(_NPY_SHAPES), header)
    elif what == 3:
        header = re.sub(r"'descr': '[^']*'", "'descr': " + rng.choice(_NPY_DESCRS), header)
    else:
        header = header.replace(rng.choice(("False", "True", "{", "}", ":", ",", "'")), rng.choice(("True", "1", "None", "", "(", "\\", "'''", "#", "\x00")), 1)
    new = header.encode("latin-1", errors="replace")
    keep_length = rng.random() < 0.7  # pad to the old length, as np.save aligns it
    if keep_length and len(new) <= len(text[0]):
        new = new.ljust(len(text[0]))
        return buf[:10] + new + b"\n" + rest
    return buf[:8] + struct.pack("<H", (len(new) + 1) & 0xFFFF) + new + b"\n" + rest


# --- ESRI ASCII grid: header values and data tokens ---------------------------------------------


def asc_field(buf, rng):
    lines = bytes(buf).split(b"\n")
    header = [i for i, ln in enumerate(lines) if re.match(rb"\s*[A-Za-z_]+\s", ln)]
    what = rng.randrange(4)
    if what <= 1 and header:
        i = rng.choice(header)
        key = lines[i].split()[0]
        lines[i] = key + b" " + rng.choice(ASC_TOKENS).encode()
    elif what == 2 and header:  # drop, duplicate or add a header line
        i = rng.choice(header)
        choice = rng.randrange(3)
        if choice == 0:
            del lines[i]
        elif choice == 1:
            lines.insert(i, lines[i])
        else:
            lines.insert(i, rng.choice((b"xllcenter 1e308", b"dx 5", b"dy -1", b"byteorder msbfirst", b"cellsize 0", b"nodata_value nan")))
    else:  # a data token
        data = [i for i in range(len(lines)) if i not in header and lines[i].strip()]
        if data:
            i = rng.choice(data)
            tokens = lines[i].split()
            k = rng.randrange(len(tokens) + 1)
            tok = rng.choice(ASC_TOKENS).encode()
            choice = rng.randrange(3)
            if choice == 0 and k < len(tokens):
                tokens[k] = tok
            elif choice == 1:
                tokens.insert(k, tok)
            elif tokens:
                del tokens[min(k, len(tokens) - 1)]
            lines[i] = b" ".join(tokens)
    return bytearray(b"\n".join(lines))


# --- SRTM .hgt: extreme samples (the size decides the shape, the generic mutations change it) ---


def hgt_field(buf, rng):
    n = len(buf) // 2
    for _ in range(rng.randint(1, 16)):
        if n:
            k = rng.randrange(n)
            buf[2 * k : 2 * k + 2] = struct.pack(">h", rng.choice((-32768, 32767, -32767, 0, 8848, -430)))
    return buf


STRUCTURED = {"tiff": tiff_field, "png": png_field, "exr": exr_field, "npy": npy_field, "asc": asc_field, "hgt": hgt_field}
