"""A cache of decoded ground truth, so re-scoring against the same GT only decodes the predictions.

One file per frame holding the sparse GT maps (flat indices + values) and the foreground bit of each
pixel, named by a digest of the frame's GT file hashes: a changed GT file gives a new name, so a stale
entry can never be served. Layout: an 8-byte little-endian header length, a JSON header naming each
array's dtype, shape and byte offset, then the raw arrays; one read and zero-copy views to load it.
Entries are written atomically.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path

import numpy as np

from metrics.frame_data import FrameGroundTruth, SparseMap

FORMAT_VERSION = "2"


def cache_key(file_hashes: dict[str, str]) -> str:
    digest = hashlib.sha256(f"monosf-gt-cache/{FORMAT_VERSION}\n".encode())
    for name, value in sorted(file_hashes.items()):
        digest.update(f"{name.split('/')[0]}\0{value}\n".encode())
    return digest.hexdigest()


def _pack(arrays: dict[str, np.ndarray]) -> bytes:
    header, blobs, offset = {}, [], 0
    for name, array in arrays.items():
        array = np.ascontiguousarray(array)
        header[name] = {"dtype": array.dtype.str, "shape": list(array.shape), "offset": offset}
        blobs.append(array.tobytes())
        offset += array.nbytes
    head = json.dumps(header).encode()
    return len(head).to_bytes(8, "little") + head + b"".join(blobs)


def _unpack(data: bytes) -> dict[str, np.ndarray]:
    length = int.from_bytes(data[:8], "little")
    header = json.loads(data[8 : 8 + length])
    base = 8 + length
    out = {}
    for name, entry in header.items():
        dtype = np.dtype(entry["dtype"])
        count = int(np.prod(entry["shape"], dtype=np.int64))
        start = base + entry["offset"]
        out[name] = np.frombuffer(data, dtype=dtype, count=count, offset=start).reshape(entry["shape"])
    return out


class GroundTruthCache:
    def __init__(self, directory: str | os.PathLike) -> None:
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)

    def _path(self, file_hashes: dict[str, str]) -> Path:
        return self.directory / f"{cache_key(file_hashes)}.gt"

    def load(self, file_hashes: dict[str, str]) -> FrameGroundTruth | None:
        """The cached frame for these GT file hashes, or None."""
        path = self._path(file_hashes)
        try:
            arrays = _unpack(path.read_bytes())
            shape = tuple(int(v) for v in arrays["shape"])
            maps = {
                name[len("index/") :]: SparseMap(arrays[name], arrays["values/" + name[len("index/") :]])
                for name in arrays
                if name.startswith("index/")
            }
            obj_map = None
            if "foreground" in arrays:
                obj_map = np.unpackbits(arrays["foreground"], count=shape[0] * shape[1]).reshape(shape)
        except (OSError, ValueError, KeyError):
            return None  # missing or unreadable entry: rebuild it
        return FrameGroundTruth(shape, maps, obj_map, dict(file_hashes))

    def store(self, frame: FrameGroundTruth) -> None:
        arrays = {"shape": np.array(frame.shape, dtype=np.int64)}
        for name, sparse in frame.maps.items():
            arrays[f"index/{name}"] = sparse.index.astype(np.int32)
            arrays[f"values/{name}"] = sparse.values
        if frame.obj_map is not None:
            arrays["foreground"] = np.packbits(frame.obj_map.reshape(-1) > 0)
        fd, tmp = tempfile.mkstemp(prefix=".entry-", suffix=".gt", dir=self.directory)
        try:
            with os.fdopen(fd, "wb") as handle:
                handle.write(_pack(arrays))
            os.replace(tmp, self._path(frame.file_hashes))
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
