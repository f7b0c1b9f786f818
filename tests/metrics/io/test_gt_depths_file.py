"""gt_depths.npz: what monodepth2's loader sees, for one size and for mixed sizes."""

from __future__ import annotations

import numpy as np
import pytest
from monosf.metrics.errors import InputError
from monosf.metrics.io.gt_depths_file import load_gt_depths, save_gt_depths, stack_maps


def _monodepth2_load(path):
    return np.load(path, fix_imports=True, encoding="latin1", allow_pickle=True)["data"]


def test_equal_sizes_make_a_3d_float32_array(tmp_path):
    maps = [np.full((3, 4), float(i)) for i in range(2)]
    save_gt_depths(tmp_path / "gt.npz", maps, ["a", "b"], "lidar-x", [720.0, 721.0])
    data = _monodepth2_load(tmp_path / "gt.npz")
    assert data.shape == (2, 3, 4) and data.dtype == np.float32
    loaded = load_gt_depths(tmp_path / "gt.npz")
    assert loaded.frames == ["a", "b"] and loaded.depth_axis == "lidar-x" and loaded.fx == [720.0, 721.0]
    np.testing.assert_array_equal(loaded.maps[1], maps[1])


def test_mixed_sizes_make_an_object_array_of_maps(tmp_path):
    # Same height, different widths: np.array(list) in old numpy would have made an array of rows.
    maps = [np.ones((3, 4), np.float32), np.ones((3, 5), np.float32), np.ones((2, 4), np.float32)]
    assert stack_maps(maps).shape == (3,)
    save_gt_depths(tmp_path / "gt.npz", maps)
    data = _monodepth2_load(tmp_path / "gt.npz")
    assert data.dtype == object and [d.shape for d in data] == [(3, 4), (3, 5), (2, 4)]
    loaded = load_gt_depths(tmp_path / "gt.npz")
    assert loaded.frames is None and loaded.depth_axis is None and loaded.fx is None
    assert [m.dtype for m in loaded.maps] == [np.float32] * 3


def test_bad_gt_files(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_gt_depths(tmp_path / "none.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(InputError, match="junk.npz: not a readable npz"):
        load_gt_depths(tmp_path / "junk.npz")
    np.savez(tmp_path / "other.npz", depth=np.ones((2, 2)))
    with pytest.raises(InputError, match="no 'data'"):
        load_gt_depths(tmp_path / "other.npz")
    save_gt_depths(tmp_path / "short.npz", [np.ones((2, 2))] * 2, ["only-one-id", "x"], fx=[1.0])
    with pytest.raises(InputError, match="1 fx for 2 maps"):
        load_gt_depths(tmp_path / "short.npz")


def test_reader_streams_the_same_maps_as_a_full_load(tmp_path):
    from monosf.metrics.io.gt_depths_file import GtDepthsReader

    rng = np.random.default_rng(0)
    maps = [rng.random((5, 6)).astype(np.float32) for _ in range(4)]
    save_gt_depths(tmp_path / "one_size.npz", maps, list("abcd"), "camera-z", [1.0, 2.0, 3.0, 4.0])
    save_gt_depths(tmp_path / "mixed.npz", maps[:2] + [np.ones((3, 3), np.float32)])
    for name, count in (("one_size.npz", 4), ("mixed.npz", 3)):
        reader = GtDepthsReader(tmp_path / name)
        streamed = list(reader.iter_maps())
        loaded = load_gt_depths(tmp_path / name).maps
        assert reader.count == len(streamed) == count
        for a, b in zip(streamed, loaded, strict=True):
            np.testing.assert_array_equal(a, b)
    assert (
        GtDepthsReader(tmp_path / "one_size.npz").stacked
        and not GtDepthsReader(tmp_path / "mixed.npz").stacked
    )
    assert GtDepthsReader(tmp_path / "one_size.npz").frames == list("abcd")


def test_reader_reports_a_truncated_map(tmp_path):
    from monosf.metrics.io.gt_depths_file import GtDepthsReader

    # A header claiming 3 maps of 4 x 4 followed by data for two and a half.
    header = {"descr": "<f4", "fortran_order": False, "shape": (3, 4, 4)}
    import io
    import zipfile

    body = io.BytesIO()
    np.lib.format.write_array_header_1_0(body, header)
    body.write(np.ones(40, np.float32).tobytes())
    with zipfile.ZipFile(tmp_path / "cut.npz", "w") as archive:
        archive.writestr("data.npy", body.getvalue())
    reader = GtDepthsReader(tmp_path / "cut.npz")
    with pytest.raises(InputError, match="ends inside map 2"):
        list(reader.iter_maps())
