"""Readers of the files `wallflow` writes, written from the formats' specifications
(independent of the C++ code under test): Middlebury .flo, single-channel float
OpenEXR (uncompressed or ZIP), and the CSV files."""

import csv
import struct
import zlib

import numpy as np


def read_flo(path):
    """A Middlebury .flo file: (H, W, 2) float32 in pixels (unknown: > 1e9)."""
    with open(path, "rb") as f:
        magic, width, height = struct.unpack("<fii", f.read(12))
        assert magic == 202021.25, f"{path}: not a .flo file"
        data = np.frombuffer(f.read(), dtype="<f4")
    assert data.size == width * height * 2, f"{path}: {data.size} values for {width}x{height}"
    return data.reshape(height, width, 2)


def _exr_attributes(data):
    """The header's attributes {name: (type, bytes)} and the offset after it."""
    assert data[:4] == b"\x76\x2f\x31\x01", "not an OpenEXR file"
    pos, attrs = 8, {}
    while data[pos] != 0:
        name_end = data.index(b"\x00", pos)
        type_end = data.index(b"\x00", name_end + 1)
        (size,) = struct.unpack_from("<i", data, type_end + 1)
        value_at = type_end + 5
        attrs[data[pos:name_end].decode()] = (data[name_end + 1:type_end].decode(),
                                             data[value_at:value_at + size])
        pos = value_at + size
    return attrs, pos + 1


def _unzip_block(block):
    """OpenEXR ZIP: zlib, then undo the byte predictor and the two-half interleave."""
    t = np.frombuffer(zlib.decompress(block), dtype=np.uint8).astype(np.int64)
    t[1:] -= 128  # the predictor: t[i] = t[i-1] + t[i] - 128 (mod 256)
    t = np.cumsum(t) % 256
    t = t.astype(np.uint8)
    half = (t.size + 1) // 2
    out = np.empty_like(t)
    out[0::2] = t[:half]
    out[1::2] = t[half:]
    return out.tobytes()


def read_exr_float(path):
    """A scan-line OpenEXR file with one FLOAT channel: (H, W) float32."""
    with open(path, "rb") as f:
        data = f.read()
    attrs, pos = _exr_attributes(data)
    chlist = attrs["channels"][1]
    assert chlist.count(b"\x00") >= 2 and struct.unpack_from("<i", chlist, chlist.index(b"\x00") + 1)[0] == 2, \
        f"{path}: not one FLOAT channel"
    compression = attrs["compression"][1][0]
    lines_per_block = {0: 1, 2: 1, 3: 16}[compression]  # NONE, ZIPS, ZIP
    x0, y0, x1, y1 = struct.unpack("<iiii", attrs["dataWindow"][1])
    width, height = x1 - x0 + 1, y1 - y0 + 1
    blocks = (height + lines_per_block - 1) // lines_per_block
    offsets = struct.unpack_from(f"<{blocks}Q", data, pos)
    image = np.empty((height, width), dtype="<f4")
    for offset in offsets:
        y, size = struct.unpack_from("<ii", data, offset)
        block = data[offset + 8:offset + 8 + size]
        lines = min(lines_per_block, y1 + 1 - y)
        raw_size = lines * width * 4
        raw = block if (compression == 0 or size == raw_size) else _unzip_block(block)
        image[y - y0:y - y0 + lines] = np.frombuffer(raw, dtype="<f4").reshape(lines, width)
    return image


def read_csv_columns(path):
    """A CSV file with a header row: {column: list of str}."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return {name: [r[i] for r in rows[1:]] for i, name in enumerate(rows[0])}
