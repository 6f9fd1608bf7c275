"""A run's MCAP through Rerun's own tooling (the pinned rerun-sdk: `rerun mcap convert` and its
Python readers): the link poses arrive as named-frame transforms, the URDF on /robot_description
as geometry attached to the links' frames, the joint states as named scalar series, and a file
cut short (a killed run) still converts with `--recover`. An ImportError fails the module."""

from __future__ import annotations

import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
import rerun as rr  # noqa: F401  (the package must be importable: no skip)
from rerun.chunk import RrdReader

import mcap_util as u

GEOMETRY = ("Cylinders3D:", "Boxes3D:", "Ellipsoids3D:", "Mesh3D:", "Asset3D:", "Capsules3D:")


def rerun_cli() -> Path:
    exe = Path(sys.executable).parent / "rerun"
    assert exe.is_file(), f"{exe}: the rerun CLI of rerun-sdk is missing"
    return exe


def convert(mcap: Path, rrd: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(rerun_cli()), "mcap", "convert", str(mcap), "-o", str(rrd),
                           *extra], capture_output=True, text=True, timeout=300, check=False)


def rows(rrd: Path) -> dict:
    """Every row of every chunk of the recording, as {entity: [row dict]}."""
    reader = RrdReader(rrd)
    out = defaultdict(list)
    for chunk in reader.stream():
        out[chunk.entity_path].extend(chunk.to_record_batch().to_pylist())
    return out


@pytest.fixture(scope="module")
def converted(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("rerun")
    run = u.simulate(tmp, u.short_scenario(2.0), "short")
    assert run.proc.returncode == 0, run.proc.stderr
    rrd = tmp / "short.rrd"
    proc = convert(run.mcap, rrd)
    assert proc.returncode == 0, proc.stderr
    return run, u.decode(run.mcap), rows(rrd)


def test_link_poses_arrive_as_transforms(converted):
    _, d, r = converted
    tree = u.urdf(d)
    tf_rows = [row for row in r["/tf"] if "Transform3D:child_frame" in row]
    by_child = defaultdict(list)
    for row in tf_rows:
        (child,) = row["Transform3D:child_frame"]
        (parent,) = row["Transform3D:parent_frame"]
        assert parent == tree.parent[child], (child, parent)  # the URDF's tree
        by_child[child].append((row["timestamp"], row["Transform3D:translation"][0],
                                row["Transform3D:quaternion"][0]))
    assert set(by_child) == set(tree.links) - {tree.root}
    n = len(d.messages["/tf"])
    assert all(len(v) == n for v in by_child.values()), {k: len(v) for k, v in by_child.items()}
    # The platform's pose, composed down the chain from the root, is the run's pose (Rerun
    # stores float32).
    series = {c: sorted(v, key=lambda x: x[0]) for c, v in by_child.items()}
    actual = u.fields(d.messages["/state/actual"], u.axes(d))
    for k in range(0, n, 157):
        rel = {}
        for child, rows_ in series.items():
            _, tr, (x, y, z, w) = rows_[k]
            m = np.eye(4)
            m[:3, :3] = u.quat_matrix(x, y, z, w)
            m[:3, 3] = tr
            rel[child] = m
        pl = u.compose(tree.parent, rel, "platform")
        np.testing.assert_allclose(pl[:3, 3], [0.0, 0.0, actual[k, 0]], atol=1e-6)
        np.testing.assert_allclose(pl[:3, :3], u.rotation(*actual[k, 1:]), atol=1e-6)


def test_urdf_arrives_as_geometry_on_the_link_frames(converted):
    _, d, r = converted
    tree = u.urdf(d)
    visual_links = tree.visual_links
    if not visual_links:
        pytest.fail("the URDF on /robot_description has no visual geometry: Rerun cannot draw "
                    "the robot")
    assert len(visual_links) == 10, visual_links
    # Rerun logs each visual under /<robot>/visual_geometries/<link>/..., with the link's name as
    # its coordinate frame and a geometry archetype.
    frames, shapes = {}, defaultdict(set)
    for entity, entity_rows in r.items():
        if "/visual_geometries/" not in entity:
            continue
        link = entity.split("/visual_geometries/")[1].split("/")[0]
        for row in entity_rows:
            if row.get("CoordinateFrame:frame"):
                frames[link] = row["CoordinateFrame:frame"][0]
            shapes[link] |= {k.split(":")[0] for k in row if k.startswith(GEOMETRY)}
    assert set(frames) == visual_links
    assert all(frames[link] == link for link in frames), frames
    assert all(shapes[link] for link in visual_links), dict(shapes)
    # Every frame of the URDF but the root is moved by /tf: no frame is missing from the tree.
    moved = {row["Transform3D:child_frame"][0] for row in r["/tf"]
             if "Transform3D:child_frame" in row}
    assert moved == set(tree.links) - {tree.root}


def test_joint_states_become_named_scalar_series(converted):
    _, d, r = converted
    q = np.array([m.position for m in d.messages["/joint_states"]])
    for part, values in [("position", q),
                         ("effort", np.array([m.effort for m in d.messages["/joint_states"]]))]:
        series = [row for row in r[f"/joint_states/{part}"] if "Scalars:scalars" in row]
        assert len(series) == len(q), part
        assert all(row["SeriesLines:names"] == u.joint_names(d)
                   for row in series if row.get("SeriesLines:names"))
        got = np.array([row["Scalars:scalars"] for row in
                        sorted(series, key=lambda row: row["message_log_time"])])
        np.testing.assert_array_equal(got, values)


def test_tracking_error_and_gains_become_named_scalar_series(converted):
    _, d, r = converted
    for topic in u.PLOTS:
        for part in ["position", "velocity", "effort"]:
            series = [row for row in r[f"{topic}/{part}"] if "Scalars:scalars" in row]
            assert len(series) == len(d.messages[topic]), (topic, part)
            assert all(len(row["Scalars:scalars"]) == 4 for row in series), (topic, part)
            assert all(row["SeriesLines:names"] == u.axes(d)
                       for row in series if row.get("SeriesLines:names"))


def test_typed_channels_decode_with_their_field_names(converted):
    _, d, r = converted
    for topic, schema in [("/control/error", "upsps.TrackingError"),
                          ("/control/tau", "upsps.ActuatorForces"),
                          ("/control/gains", "upsps.Gains")]:
        col = f"{schema}:message"
        msgs = [row[col][0] for row in r[topic] if col in row]
        assert len(msgs) == len(d.messages[topic]), topic
        first = msgs[0]
        ref = d.messages[topic][0]
        for name in [f.name for f in ref.DESCRIPTOR.fields if f.name != "timestamp"]:
            assert first[name] == getattr(ref, name), (topic, name)


def test_a_cut_file_converts_with_recover(converted, tmp_path):
    run, d, _ = converted
    data = run.mcap.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.6)])  # what a killed writer leaves
    # Without --recover Rerun gets nothing from a file without its summary section...
    plain = convert(cut, tmp_path / "plain.rrd")
    with pytest.raises(ValueError, match="No recording"):
        rows(tmp_path / "plain.rrd")
    # ...with it, everything up to the cut.
    proc = convert(cut, tmp_path / "cut.rrd", "--recover")
    assert proc.returncode == 0, proc.stderr
    r = rows(tmp_path / "cut.rrd")
    n = len([row for row in r["/tf"] if row.get("Transform3D:child_frame") == ["platform"]])
    assert 0 < n < len(d.messages["/tf"])
