"""Split files in both formats, the KITTI raw layout (raw_tiny) and per-date calibration files."""

from __future__ import annotations

import numpy as np
import pytest
from monosf.metrics.errors import InputError
from monosf.metrics.io import calib
from monosf.metrics.io.kitti_raw import (
    RawFrame,
    date_calib_path,
    list_drive_frames,
    list_drives,
    read_proj_depth,
)
from monosf.metrics.io.splits import parse_split_line, read_split

from tests.conftest import shared_path


def test_eigen_test_split_has_697_frames():
    frames = read_split(shared_path("kitti", "splits", "eigen_test_files.txt"))
    assert len(frames) == 697 and len(set(frames)) == 697
    assert frames[0] == RawFrame("2011_09_26", "2011_09_26_drive_0002_sync", 69, "l")
    assert frames[0].frame_id == "2011_09_26_drive_0002_sync_0000000069"
    assert {f.side for f in frames} == {"l"}
    dates = {f.date for f in frames}
    assert dates == {"2011_09_26", "2011_09_28", "2011_09_29", "2011_09_30", "2011_10_03"}
    assert sum(f.date == "2011_09_26" for f in frames) == 522


def test_selfmonosf_image_path_split_of_raw_tiny():
    root = shared_path("kitti", "raw_tiny")
    frames = read_split(root / "kitti_tiny.txt")
    assert [f.frame for f in frames] == [1, 2, 3, 4, 5]
    assert {(f.date, f.drive, f.side) for f in frames} == {("2011_09_26", "2011_09_26_drive_0023_sync", "l")}
    for frame in frames:
        assert frame.image_path(root).is_file()


def test_split_line_formats():
    right = parse_split_line("2011_09_26/2011_09_26_drive_0002_sync 0000000069 r")
    assert right.camera == 3 and right.frame_id == "2011_09_26_drive_0002_sync_0000000069_r"
    assert RawFrame.from_frame_id(right.frame_id) == right
    assert parse_split_line("2011_10_03/2011_10_03_drive_0047_sync/image_03/data/0000000005.jpg").side == "r"
    with pytest.raises(ValueError, match="same frame"):
        parse_split_line(
            "2011_09_26/2011_09_26_drive_0023_sync/image_02/data/0000000001.png "
            "2011_09_26/2011_09_26_drive_0023_sync/image_03/data/0000000002.png"
        )


def test_bad_split_files_name_the_line(tmp_path):
    bad = tmp_path / "split.txt"
    bad.write_text("2011_09_26/2011_09_26_drive_0002_sync 0000000069 l\n\nnot a frame\n")
    with pytest.raises(InputError, match=r"split.txt: line 3: 'not a frame'"):
        read_split(bad)
    bad.write_text("2011_09_26/2011_09_28_drive_0002_sync 5 l\n")
    with pytest.raises(InputError, match="does not belong to date"):
        read_split(bad)
    bad.write_text(
        "2011_09_26/2011_09_26_drive_0002_sync 5 l\n2011_09_26/2011_09_26_drive_0002_sync 0000000005 l\n"
    )
    with pytest.raises(InputError, match="already on line 1"):
        read_split(bad)
    bad.write_text("\n")
    with pytest.raises(InputError, match="no frames"):
        read_split(bad)
    with pytest.raises(InputError, match="cannot read"):
        read_split(tmp_path / "missing.txt")


def test_raw_tiny_layout():
    root = shared_path("kitti", "raw_tiny")
    assert list_drives(root) == [("2011_09_26", "2011_09_26_drive_0023_sync")]
    frames = list_drive_frames(root, "2011_09_26", "2011_09_26_drive_0023_sync")
    assert [f.frame for f in frames] == list(range(7))
    assert [
        f.frame for f in list_drive_frames(root, "2011_09_26", "2011_09_26_drive_0023_sync", "r")
    ] == list(range(7))
    cam_to_cam = date_calib_path(root, "2011_09_26")
    assert cam_to_cam == root / "2011_09_26" / "calib_cam_to_cam.txt"
    height, width = calib.rectified_size(cam_to_cam)
    assert (height, width) == (375, 1242)
    assert calib.focal_length(cam_to_cam) == 721.5377
    rotation, translation = calib.velo_to_cam(date_calib_path(root, "2011_09_26", "calib_velo_to_cam"))
    np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-5)  # a rotation
    assert translation[2] == pytest.approx(-0.2717806)
    # The velodyne scans are not in raw_tiny (no velodyne_points/), only PackNet's projections of them.
    assert not frames[0].velodyne_path(root).exists()
    depth = read_proj_depth(frames[0].proj_depth_path(root))
    assert depth.shape == (height, width) and depth.dtype == np.float32
    valid = depth > 0
    assert 0.03 < valid.mean() < 0.06 and depth[valid].min() > 0 and depth.max() < 100


def test_date_calib_path_reads_the_flat_per_date_folder():
    folder = shared_path("kitti", "raw_calib")
    path = date_calib_path(folder, "2011_09_28")
    assert path.name == "calib_cam_to_cam_2011_09_28.txt"
    assert calib.rectified_size(path) == (370, 1224) and calib.focal_length(path) == 707.0493
    with pytest.raises(InputError, match="calib_cam_to_cam"):
        date_calib_path(folder, "2011_01_01")


def test_kitti_2015_per_frame_calibration_equals_the_raw_date_file():
    frame_file = shared_path("kitti", "scene_flow_2015", "training", "calib_cam_to_cam", "000002.txt")
    date_file = date_calib_path(shared_path("kitti", "raw_calib"), "2011_09_26")
    np.testing.assert_array_equal(calib.projection_matrix(frame_file), calib.projection_matrix(date_file))
    np.testing.assert_array_equal(
        calib.rectification_matrix(frame_file), calib.rectification_matrix(date_file)
    )


def test_bad_raw_inputs(tmp_path):
    with pytest.raises(InputError, match="no <date>"):
        list_drives(tmp_path)
    with pytest.raises(InputError, match="not found"):
        list_drive_frames(tmp_path, "2011_09_26", "2011_09_26_drive_0001_sync")
    with pytest.raises(InputError, match="frame id"):
        RawFrame.from_frame_id("000002")
    with pytest.raises(InputError, match="side"):
        RawFrame("2011_09_26", "2011_09_26_drive_0001_sync", 1, "x")
    (tmp_path / "d.npz").write_bytes(b"junk")
    with pytest.raises(InputError, match="d.npz"):
        read_proj_depth(tmp_path / "d.npz")
