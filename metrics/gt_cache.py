"""A cache of decoded ground truth, so re-scoring against the same GT only decodes the predictions.

One uncompressed ``.npz`` per frame holding the sparse GT maps (flat indices + values) and the
foreground bit of each pixel, named by a digest of the frame's GT file hashes: a changed GT file
gives a new name, so a stale entry can never be served. Entries are written atomically.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import zipfile
from pathlib import Path

import numpy as np

from metrics.frame_data import FrameGroundTruth, SparseMap

FORMAT_VERSION = "1"


def cache_key(file_hashes: dict[str, str]) -> str:
    digest = hashlib.sha256(f"monosf-gt-cache/{FORMAT_VERSION}\n".encode())
    for name, value in sorted(file_hashes.items()):
        digest.update(f"{name.split('/')[0]}\0{value}\n".encode())
    return digest.hexdigest()


class GroundTruthCache:
    def __init__(self, directory: str | os.PathLike) -> None:
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)

    def _path(self, file_hashes: dict[str, str]) -> Path:
        return self.directory / f"{cache_key(file_hashes)}.npz"

    def load(self, file_hashes: dict[str, str]) -> FrameGroundTruth | None:
        """The cached frame for these GT file hashes, or None."""
        path = self._path(file_hashes)
        if not path.is_file():
            return None
        try:
            with np.load(path) as data:
                shape = tuple(int(v) for v in data["shape"])
                maps = {
                    name[len("index/") :]: SparseMap(data[name], data["values/" + name[len("index/") :]])
                    for name in data.files
                    if name.startswith("index/")
                }
                obj_map = None
                if "foreground" in data.files:
                    bits = np.unpackbits(data["foreground"], count=shape[0] * shape[1])
                    obj_map = bits.reshape(shape)
        except (OSError, ValueError, KeyError, zipfile.BadZipFile):
            return None  # unreadable entry: rebuild it
        return FrameGroundTruth(shape, maps, obj_map, dict(file_hashes))

    def store(self, frame: FrameGroundTruth) -> None:
        arrays = {"shape": np.array(frame.shape, dtype=np.int64)}
        for name, sparse in frame.maps.items():
            arrays[f"index/{name}"] = sparse.index.astype(np.int32)
            arrays[f"values/{name}"] = sparse.values
        if frame.obj_map is not None:
            arrays["foreground"] = np.packbits(frame.obj_map.reshape(-1) > 0)
        path = self._path(frame.file_hashes)
        fd, tmp = tempfile.mkstemp(prefix=".entry-", suffix=".npz", dir=self.directory)
        try:
            with os.fdopen(fd, "wb") as handle:
                np.savez(handle, **arrays)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
