"""Helpers for the MCAP read-back tests (test_mcap.py, test_rerun.py).

Runs `upsps-twin` (the binary named by UPSPS_BIN, else target/release/upsps-twin) and decodes a
run's MCAP with the pinned `mcap`, `mcap-protobuf-support` and `mcap-ros2-support` packages. An
import error is a test failure, never a skip.

No robot name is restated here: the axis, joint and link names are read from the recording
itself (`axes`, `joint_names`, `Urdf`), which writes them from the twin's one list of names.
"""

from __future__ import annotations

import json
import os
import subprocess
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory
from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory

ROOT = Path(__file__).resolve().parent.parent

# Every channel a run writes, as the recorder's table lists them (models/channels.json, written
# by `upsps-twin models` and kept fresh by tests/models_fresh.rs): nothing is restated here.
CHANNEL_LIST = json.loads((ROOT / "models" / "channels.json").read_text())["channels"]
# topic -> (schema name, schema encoding, message encoding).
CHANNELS = {c["topic"]: (c["schema"], c["schema_encoding"], c["message_encoding"])
            for c in CHANNEL_LIST}
# Channels with one message per recorded period; the control ones lack the final sample.
PER_PERIOD = [c["topic"] for c in CHANNEL_LIST if c["cadence"] == "period"]
CONTROL = [c["topic"] for c in CHANNEL_LIST
           if c["cadence"] == "control" and c["interval_ns"] is None]
# Copies for Rerun's automatic plots, decimated in simulated time (periods with control only).
PLOTS = [c["topic"] for c in CHANNEL_LIST
         if c["cadence"] == "control" and c["interval_ns"] is not None]
(PLOT_PERIOD_NS,) = {c["interval_ns"] for c in CHANNEL_LIST if c["topic"] in PLOTS}
# One message per plant event ([[event]]): none in a run without events.
EVENTS = [c["topic"] for c in CHANNEL_LIST if c["cadence"] == "event"]
# The online estimate's channels, in a run with an [estimator] only (docs/online.md).
ESTIMATE = [c["topic"] for c in CHANNEL_LIST if c["cadence"] == "estimate"]


def binary() -> Path:
    b = Path(os.environ.get("UPSPS_BIN", ROOT / "target" / "release" / "upsps-twin"))
    assert b.is_file(), f"{b}: the upsps-twin binary is missing (cargo build --release)"
    return b


def run_twin(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([str(binary()), *args], capture_output=True, text=True,
                          timeout=timeout, check=False)


@dataclass
class Run:
    """One `simulate` invocation and its outputs."""

    proc: subprocess.CompletedProcess
    mcap: Path
    summary: dict | None


def simulate(tmp: Path, scenario: str | None = None, name: str = "run") -> Run:
    """Runs `simulate` (the embedded default scenario, or the TOML text `scenario`)."""
    out = tmp / f"{name}.mcap"
    summary = tmp / f"{name}.json"
    args = ["simulate", "--out", str(out), "--summary", str(summary)]
    if scenario is not None:
        path = tmp / f"{name}.toml"
        path.write_text(scenario)
        args += ["--scenario", str(path)]
    proc = run_twin(*args)
    data = json.loads(summary.read_text()) if summary.exists() else None
    return Run(proc, out, data)


@dataclass
class Decoded:
    """Every message of a file, decoded, grouped by topic, in log-time order per topic."""

    channels: dict = field(default_factory=dict)  # topic -> mcap Channel
    schemas: dict = field(default_factory=dict)  # topic -> mcap Schema
    log_times: dict = field(default_factory=dict)  # topic -> [ns]
    messages: dict = field(default_factory=dict)  # topic -> [decoded]
    metadata: dict = field(default_factory=dict)  # name -> {key: value}
    attachments: dict = field(default_factory=dict)  # name -> (media type, bytes)
    statistics: object = None


def decode(path: Path) -> Decoded:
    d = Decoded()
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[ProtobufDecoderFactory(),
                                                   Ros2DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None, f"{path}: no summary section"
        d.statistics = summary.statistics
        for schema, channel, message, decoded in reader.iter_decoded_messages(
                log_time_order=False):
            t = channel.topic
            d.channels[t] = channel
            d.schemas[t] = schema
            d.log_times.setdefault(t, []).append(message.log_time)
            d.messages.setdefault(t, []).append(decoded)
        for m in reader.iter_metadata():
            d.metadata[m.name] = dict(m.metadata)
        for a in reader.iter_attachments():
            d.attachments[a.name] = (a.media_type, a.data)
    return d


def stamp_ns(ts) -> int:
    """A protobuf Timestamp (seconds, nanos) or a ROS 2 Time (sec, nanosec) in ns."""
    if hasattr(ts, "seconds"):
        return ts.seconds * 1_000_000_000 + ts.nanos
    return ts.sec * 1_000_000_000 + ts.nanosec


def fields(msgs, names) -> np.ndarray:
    """The named fields of a list of protobuf messages as an (n, len(names)) array."""
    return np.array([[getattr(m, n) for n in names] for m in msgs], dtype=float)


def rotation(phi_x: float, phi_y: float, phi_z: float) -> np.ndarray:
    """R = Rz(phi_z) Ry(phi_y) Rx(phi_x) (paper Eq. 1)."""
    cx, sx = np.cos(phi_x), np.sin(phi_x)
    cy, sy = np.cos(phi_y), np.sin(phi_y)
    cz, sz = np.cos(phi_z), np.sin(phi_z)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return rz @ ry @ rx


def quat_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def short_scenario(duration: float, decimation: int = 1, extra: str = "") -> str:
    """The paper setup, shortened (a partial scenario file takes the defaults)."""
    return (f'name = "short"\nduration = {duration}\n{extra}\n'
            f"[record]\ndecimation = {decimation}\n")


def joint_names(d: Decoded) -> list[str]:
    """The actuated limbs, in q order: the names of the first /joint_states message."""
    return list(d.messages["/joint_states"][0].name)


def axes(d: Decoded) -> list[str]:
    """The generalised coordinates x, in order: the position fields of the `upsps.PlatformState`
    schema on /state/actual (its fields are timestamp, the axes, then the axes + `_dot`)."""
    names = [f.name for f in d.messages["/state/actual"][0].DESCRIPTOR.fields]
    rates = [n for n in names if n.endswith("_dot")]
    return [n[: -len("_dot")] for n in rates]


@dataclass
class Urdf:
    """The tree of the URDF published on /robot_description: links, the joint of each child."""

    text: str
    links: list  # link names, in file order
    visual_links: set  # links with geometry
    joints: dict  # child link -> the <joint> element whose child it is

    @property
    def parent(self) -> dict:
        return {c: j.find("parent").get("link") for c, j in self.joints.items()}

    @property
    def root(self) -> str:
        (root,) = [ln for ln in self.links if ln not in self.joints]
        return root


def urdf(d: Decoded) -> Urdf:
    text = d.messages["/robot_description"][0].data
    robot = ET.fromstring(text)
    links = [ln.get("name") for ln in robot.findall("link")]
    visual = {ln.get("name") for ln in robot.findall("link") if ln.find("visual") is not None}
    joints = {}
    for j in robot.findall("joint"):  # <loop_joint>s are not part of the tree
        child = j.find("child").get("link")
        assert child not in joints, f"URDF link {child} has two parent joints"
        joints[child] = j
    return Urdf(text, links, visual, joints)


def transform(t) -> np.ndarray:
    """A foxglove FrameTransform as a 4x4 matrix (parent from child)."""
    m = np.eye(4)
    m[:3, :3] = quat_matrix(t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w)
    m[:3, 3] = [t.translation.x, t.translation.y, t.translation.z]
    return m


def compose(parents: dict, rel: dict, link: str) -> np.ndarray:
    """A link's world pose: the transforms of /tf composed from the root down."""
    if link not in parents:
        return np.eye(4)
    return compose(parents, rel, parents[link]) @ rel[link]
