"""A run's MCAP read back with the pinned `mcap`, `mcap-protobuf-support` and `mcap-ros2-support`
packages: every channel decodes, counts and timestamps are right, the poses on /tf are the run's
state, the metadata and attachments say what ran and how it ended, a failed run's file carries its
error, a killed run's file is readable up to its last chunk, and the same inputs give the same
bytes."""

from __future__ import annotations

import hashlib
import io
import json
import math
import signal
import subprocess
import time
import tomllib

import numpy as np
import pytest
from mcap.exceptions import EndOfFile, RecordLengthLimitExceeded
from mcap.reader import NonSeekingReader

import mcap_util as u

RUN_EPOCH_NS = 1_717_200_000_000_000_000  # 2024-06-01T00:00:00Z, fixed (not wall clock)


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    """The embedded paper scenario, as `upsps-twin simulate` runs it with no file."""
    tmp = tmp_path_factory.mktemp("default")
    run = u.simulate(tmp)
    assert run.proc.returncode == 0, run.proc.stderr
    return run, u.decode(run.mcap)


def test_every_channel_has_its_schema_and_encoding(default_run):
    _, d = default_run
    # The paper setup has no plant events and no [estimator]: its file has neither's channels.
    absent = set(u.EVENTS) | set(u.ESTIMATE)
    assert set(d.channels) == set(u.CHANNELS) - absent
    for topic, (schema, schema_enc, msg_enc) in u.CHANNELS.items():
        if topic in absent:
            continue
        assert d.schemas[topic].name == schema, topic
        assert d.schemas[topic].encoding == schema_enc, topic
        assert d.channels[topic].message_encoding == msg_enc, topic
        assert d.channels[topic].metadata.get("description"), f"{topic} has no description"


def test_message_counts_and_timestamps(default_run):
    run, d = default_run
    steps = run.summary["steps"]
    assert steps == 10_000
    n = steps + 1  # every period plus the final state (decimation 1)
    for topic in u.PER_PERIOD:
        assert len(d.messages[topic]) == n, topic
    for topic in u.CONTROL:
        assert len(d.messages[topic]) == n - 1, topic
    for topic in u.PLOTS:
        assert len(d.messages[topic]) == steps // 5, topic  # every 5th period, 0..9995
    assert len(d.messages["/robot_description"]) == 1
    assert len(d.messages["/scene"]) == 11  # t = 0, 1, ..., 10 s
    assert d.statistics.message_count == sum(len(m) for m in d.messages.values())

    expected = RUN_EPOCH_NS + np.arange(n, dtype=np.int64) * 1_000_000  # 1 ms period
    for topic in u.PER_PERIOD + u.CONTROL:
        lt = np.array(d.log_times[topic], dtype=np.int64)
        assert np.all(np.diff(lt) > 0), f"{topic}: log times not strictly increasing"
        np.testing.assert_array_equal(lt, expected[: len(lt)], err_msg=topic)
        # The timestamp field equals the log time (the Foxglove 3D panel places by it).
        for t, m in zip(lt[::997], d.messages[topic][::997]):
            if topic == "/tf":
                assert all(u.stamp_ns(tf.timestamp) == t for tf in m.transforms)
            elif topic == "/joint_states":
                assert u.stamp_ns(m.header.stamp) == t
            else:
                assert u.stamp_ns(m.timestamp) == t, topic


def test_tf_poses_are_the_run_state(default_run):
    _, d = default_run
    robot = tomllib.loads((u.ROOT / "models" / "robot.toml").read_text())
    b = np.array([leg["base"] for leg in robot["legs"]])
    a = np.array([leg["platform"] for leg in robot["legs"]])
    actual = u.fields(d.messages["/state/actual"], u.axes(d))
    q = np.array([m.position for m in d.messages["/joint_states"]])
    tree = u.urdf(d)
    parents = tree.parent
    worst = 0.0
    for k in range(0, len(actual), 101):
        tfs = d.messages["/tf"][k].transforms
        rel = {t.child_frame_id: u.transform(t) for t in tfs}
        world = {link: u.compose(parents, rel, link) for link in tree.links}
        x = actual[k]
        r = u.rotation(*x[1:])
        p = np.array([0.0, 0.0, x[0]])
        pl = world["platform"]
        worst = max(worst, np.abs(pl[:3, 3] - p).max(), np.abs(pl[:3, :3] - r).max())
        worst = max(worst, abs(world["central_piston"][2, 3] - x[0]))
        assert abs(q[k][0] - x[0]) < 1e-15  # q0 = z
        for i in range(3):
            cyl, pis = world[f"leg{i + 1}_cylinder"], world[f"leg{i + 1}_piston"]
            bc, ap = cyl[:3, 3], pis[:3, 3]
            worst = max(worst, np.abs(bc - b[i]).max(), np.abs(ap - (p + r @ a[i])).max())
            # The leg's z axis points from B_i to A_i and the distance is its length q_i.
            w = (ap - bc) / np.linalg.norm(ap - bc)
            worst = max(worst, np.abs(cyl[:3, 2] - w).max(),
                        abs(np.linalg.norm(ap - bc) - q[k][i + 1]))
    assert worst < 1e-12, f"largest pose discrepancy {worst:.3e}"


def _joint_origin(joint) -> np.ndarray:
    """A URDF joint's <origin> as a 4x4 matrix (R = Rz(yaw) Ry(pitch) Rx(roll))."""
    o = joint.find("origin")
    xyz = [float(v) for v in o.get("xyz", "0 0 0").split()]
    roll, pitch, yaw = (float(v) for v in o.get("rpy", "0 0 0").split())
    m = np.eye(4)
    m[:3, :3] = u.rotation(roll, pitch, yaw)
    m[:3, 3] = xyz
    return m


def _joint_coordinate(joint, rel: np.ndarray) -> tuple[float, float]:
    """The coordinate of `joint` whose motion gives the transform `rel` (parent from child), and
    how far `rel` is from origin * motion(coordinate): 0 when /tf holds a motion of that joint."""
    kind = joint.get("type")
    local = np.linalg.inv(_joint_origin(joint)) @ rel
    axis = np.array([float(v) for v in joint.find("axis").get("xyz").split()]) \
        if joint.find("axis") is not None else np.array([1.0, 0.0, 0.0])
    motion = np.eye(4)
    if kind == "revolute":
        rm = local[:3, :3]
        s = 0.5 * np.array([rm[2, 1] - rm[1, 2], rm[0, 2] - rm[2, 0], rm[1, 0] - rm[0, 1]])
        theta = math.atan2(axis @ s, 0.5 * (np.trace(rm) - 1.0))
        k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        motion[:3, :3] = np.eye(3) + math.sin(theta) * k + (1 - math.cos(theta)) * k @ k
    elif kind == "prismatic":
        theta = float(axis @ local[:3, 3])
        motion[:3, 3] = theta * axis
    else:
        assert kind == "fixed", kind
        theta = 0.0
    return theta, float(np.abs(local - motion).max())


def test_tf_is_the_urdf_tree_and_its_forward_kinematics(default_run, tmp_path):
    """Every /tf transform is its URDF joint's origin times the joint's motion, each child has
    exactly its URDF parent, and the composed chain is yourdfpy's forward kinematics of the URDF
    at the recorded joint configuration."""
    import yourdfpy  # pinned in validation/requirements.txt: an ImportError fails the test

    _, d = default_run
    tree = u.urdf(d)
    assert tree.root == "base"
    path = tmp_path / "recorded.urdf"
    path.write_text(tree.text)
    model = yourdfpy.URDF.load(str(path), build_scene_graph=True, load_meshes=False)
    actual = u.fields(d.messages["/state/actual"], u.axes(d))
    q = np.array([m.position for m in d.messages["/joint_states"]])
    names = u.joint_names(d)
    # The actuated URDF joints, in q order: the prismatic ones, by their position in the file.
    prismatic = [c for c, j in tree.joints.items() if j.get("type") == "prismatic"]
    assert [tree.joints[c].get("name") for c in prismatic] == [f"{n}_prismatic" for n in names]
    worst_motion = worst_fk = worst_q = 0.0
    for k in range(0, len(d.messages["/tf"]), 997):
        tfs = d.messages["/tf"][k].transforms
        children = [t.child_frame_id for t in tfs]
        assert len(children) == len(set(children)), "a child with two parents"
        parents = {t.child_frame_id: t.parent_frame_id for t in tfs}
        assert parents == tree.parent  # every link but the root, under its URDF parent
        rel = {t.child_frame_id: u.transform(t) for t in tfs}
        cfg = {}
        for child, joint in tree.joints.items():
            theta, residual = _joint_coordinate(joint, rel[child])
            worst_motion = max(worst_motion, residual)
            if joint.get("type") != "fixed":
                cfg[joint.get("name")] = theta
        # The prismatic coordinates are the limb lengths' offsets from the home pose.
        for i, child in enumerate(prismatic):
            joint = tree.joints[child]
            home = _joint_origin(joint)[2, 3]
            worst_q = max(worst_q, abs(home + cfg[joint.get("name")] - q[k][i]))
        model.update_cfg(cfg)
        for link in tree.links:
            fk = model.get_transform(frame_to=link, frame_from=tree.root)
            worst_fk = max(worst_fk, np.abs(u.compose(tree.parent, rel, link) - fk).max())
        # And the platform is where the measured state puts it.
        x = actual[k]
        pl = u.compose(tree.parent, rel, "platform")
        worst_fk = max(worst_fk, np.abs(pl[:3, :3] - u.rotation(*x[1:])).max(),
                       np.abs(pl[:3, 3] - [0.0, 0.0, x[0]]).max())
    assert worst_motion < 1e-9, f"a transform is not its joint's motion: {worst_motion:.3e}"
    assert worst_q < 1e-12, f"prismatic coordinate vs /joint_states: {worst_q:.3e}"
    assert worst_fk < 1e-9, f"composed /tf vs yourdfpy forward kinematics: {worst_fk:.3e}"


def _worst_joint_drift(d, every: int = 7) -> float:
    """The largest entry of origin^-1 * transform - motion over every `every`-th /tf message."""
    tree = u.urdf(d)
    worst = 0.0
    for k in range(0, len(d.messages["/tf"]), every):
        for t in d.messages["/tf"][k].transforms:
            _, residual = _joint_coordinate(tree.joints[t.child_frame_id], u.transform(t))
            worst = max(worst, residual)
    return worst


def test_the_rapier_plants_joint_drift_is_what_viewing_md_says(default_run, tmp_path):
    """docs/viewing.md quotes the rapier plant's /tf joint drift on the paper's run, against
    rounding for the analytic plant."""
    import re

    rapier = u.simulate(tmp_path, '[plant]\nkind = "rapier"\n', name="rapier")
    assert rapier.proc.returncode == 0, rapier.proc.stderr
    drift = _worst_joint_drift(u.decode(rapier.mcap))
    exact = _worst_joint_drift(default_run[1])
    page = (u.ROOT / "docs" / "viewing.md").read_text().replace("\n", " ")
    quoted = re.search(r"over the run is ([0-9.e+-]+) \(metres or radians\)", page)
    assert quoted, "viewing.md no longer quotes the drift"
    assert f"{drift:.1e}".replace("e-0", "e-") == quoted.group(1), (drift, quoted.group(1))
    assert exact < 1e-14, exact


def test_channels_agree_with_each_other_and_the_summary(default_run):
    run, d = default_run
    s = run.summary
    axes = u.axes(d)
    desired = u.fields(d.messages["/state/desired"], axes)
    actual = u.fields(d.messages["/state/actual"], axes)
    err = u.fields(d.messages["/control/error"], axes)
    np.testing.assert_array_equal(err, desired - actual)  # e = x_d - x, bit for bit
    rates = [f"{a}_dot" for a in axes]
    np.testing.assert_array_equal(
        u.fields(d.messages["/control/error"], rates),
        u.fields(d.messages["/state/desired"], rates) - u.fields(d.messages["/state/actual"], rates))
    for i, axis in enumerate(axes):
        m = s[axis]
        assert math.isclose(m["rms_error"], np.sqrt(np.mean(err[:, i] ** 2)), rel_tol=1e-9)
        assert m["final_abs_error"] == abs(err[-1, i])
    tau = u.fields(d.messages["/control/tau"], ["tau0", "tau1", "tau2", "tau3"])
    assert s["max_abs_tau"] == np.abs(tau).max()
    effort = np.array([m.effort for m in d.messages["/joint_states"]])
    np.testing.assert_array_equal(effort[:-1], tau)  # effort = the commanded force
    cond = u.fields(d.messages["/diagnostics"], ["jacobian_condition"])
    assert s["max_jacobian_condition"] == cond.max()
    assert cond.min() >= 1.0
    gains = u.fields(d.messages["/control/gains"],
                     [f"k{k}_{a}" for k in "pd" for a in axes])
    assert np.all(gains[:, :4] == 5000.0) and np.all(gains[:, 4:] == 2000.0)
    # The disturbance is on (docs/model.md, Disturbance): f_z swings about +-2 N plus noise.
    fz = u.fields(d.messages["/plant/disturbance"], ["f_z"])
    assert 1.0 < np.abs(fz).max() < 10.0
    fr = u.fields(d.messages["/plant/friction"], u.joint_names(d))
    assert np.abs(fr).max() > 0.1


def test_rerun_plot_channels_copy_the_typed_ones(default_run):
    _, d = default_run
    axes = u.axes(d)
    err = u.fields(d.messages["/control/error"], axes)
    rate = u.fields(d.messages["/control/error"], [f"{a}_dot" for a in axes])
    gains = u.fields(d.messages["/control/gains"], [f"k{k}_{a}" for k in "pd" for a in axes])
    t_err = np.array(d.log_times["/control/error"])
    for topic in u.PLOTS:
        lt = np.array(d.log_times[topic])
        np.testing.assert_array_equal(np.diff(lt), u.PLOT_PERIOD_NS)
        assert all(m.name == axes for m in d.messages[topic])
    idx = np.searchsorted(t_err, d.log_times["/plots/tracking_error"])
    te = d.messages["/plots/tracking_error"]
    np.testing.assert_array_equal([m.position for m in te], err[idx])
    np.testing.assert_array_equal([m.velocity for m in te], rate[idx])
    kp, kd = gains[idx, :4], gains[idx, 4:]
    np.testing.assert_allclose([m.effort for m in te], kp * err[idx] + kd * rate[idx],
                               rtol=1e-12, atol=1e-12)
    g = d.messages["/plots/gains"]
    np.testing.assert_array_equal([m.position for m in g], kp)
    np.testing.assert_array_equal([m.velocity for m in g], kd)
    np.testing.assert_allclose([m.effort for m in g], kd / (2 * np.sqrt(kp)), rtol=1e-15)


def test_metadata_and_attachments_describe_the_run(default_run):
    run, d = default_run
    md = d.metadata
    assert md["run"]["plant"] == "analytic" and md["run"]["controller"] == "ctc"
    assert md["run"]["variant"] == "exact" and md["run"]["seed"] == "20240601"
    assert int(md["run"]["start_time_ns"]) == RUN_EPOCH_NS
    assert md["status"]["status"] == "completed" and "error" not in md["status"]
    assert json.loads(md["summary"]["json"]) == run.summary
    paper = (u.ROOT / "models" / "scenarios" / "paper.toml").read_text()
    assert md["scenario"]["source_toml"] == paper
    assert tomllib.loads(md["scenario"]["resolved_toml"])["name"] == "paper-section-4"
    robot_toml = (u.ROOT / "models" / "robot.toml").read_text()
    assert md["robot"]["toml"] == robot_toml
    att = d.attachments
    assert att["scenario.toml"][1].decode() == paper
    assert att["robot.toml"][1].decode() == robot_toml
    assert json.loads(att["summary.json"][1]) == run.summary
    # The URDF attached and on /robot_description is the one `upsps-twin models` writes.
    urdf = att["upsps.urdf"][1].decode()
    assert d.messages["/robot_description"][0].data == urdf
    out = run.mcap.parent / "models"
    proc = u.run_twin("models", "--out-dir", str(out))
    assert proc.returncode == 0, proc.stderr
    assert (out / "upsps.urdf").read_text() == urdf


def test_scene_draws_every_link_in_its_own_frame(default_run):
    _, d = default_run
    bodies = u.urdf(d).visual_links  # the URDF's links with geometry
    assert len(bodies) == 10
    for msg in d.messages["/scene"]:
        ents = {e.id: e for e in msg.entities}
        assert set(ents) == bodies
        for link, e in ents.items():
            assert e.frame_id == link and e.frame_locked
            assert len(e.cylinders) >= 1, link
            assert e.cylinders[0].size.z > 0 and e.cylinders[0].size.x > 0


def test_inspect_prints_channels_metadata_and_summary(default_run):
    run, d = default_run
    proc = u.run_twin("inspect", str(run.mcap))
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert "finalised yes" in out and "duration  10.000 s" in out
    for topic in set(u.CHANNELS) - set(u.ESTIMATE):
        line = next(ln for ln in out.splitlines() if ln.startswith(topic + " "))
        assert line.split()[-1] == str(len(d.messages.get(topic, []))), line
    assert "status = completed" in out and "plant = analytic" in out
    assert "paper-section-4" in out and "peak |tau|" in out


def test_decimation_and_same_inputs_same_bytes(tmp_path):
    scenario = tmp_path / "dec7.toml"
    scenario.write_text(u.short_scenario(1.0, decimation=7))
    digests = []
    for name in ["a", "b"]:
        out = tmp_path / f"{name}.mcap"
        proc = u.run_twin("simulate", "--scenario", str(scenario), "--out", str(out))
        assert proc.returncode == 0, proc.stderr
        digests.append(hashlib.sha256(out.read_bytes()).hexdigest())
    assert digests[0] == digests[1], "two runs of the same inputs wrote different files"
    d = u.decode(tmp_path / "a.mcap")
    # Periods 0, 7, ..., 994 and the final state at 1000.
    n = len(range(0, 1000, 7)) + 1
    assert len(d.messages["/tf"]) == n and len(d.messages["/control/tau"]) == n - 1
    lt = np.array(d.log_times["/state/actual"]) - RUN_EPOCH_NS
    np.testing.assert_array_equal(lt[:-1], np.arange(0, 1000, 7) * 1_000_000)
    assert lt[-1] == 1_000_000_000
    assert d.metadata["status"]["recorded_periods"] == str(n)
    # Every 7 ms is more than 5 ms apart: each period with control has its plot copy.
    assert len(d.messages["/plots/tracking_error"]) == n - 1


def test_failed_run_exits_nonzero_and_its_file_says_why(tmp_path):
    # A 5 kN disturbance pushes a leg past its stroke mid-run (a singular reference would be
    # refused before the run starts, with no file).
    text = '[disturbance]\nforce_amplitude = 5000.0\n'
    run = u.simulate(tmp_path, text, "pushed")
    assert run.proc.returncode != 0
    err = run.proc.stderr.strip()
    assert len(err.splitlines()) == 1 and "stroke" in err, err
    assert "panicked" not in run.proc.stderr
    d = u.decode(run.mcap)  # finalised: it has a summary section
    st = d.metadata["status"]
    assert st["status"] == "failed" and "stroke" in st["error"]
    summary = json.loads(d.metadata["summary"]["json"])
    assert summary["completed"] is False and "stroke" in summary["error"]
    assert summary == run.summary
    # Everything up to the failure is there: every completed step, and the state the failed
    # step started from.
    assert len(d.messages["/tf"]) == summary["steps"] + 1
    proc = u.run_twin("inspect", str(run.mcap))
    assert proc.returncode == 0 and "status = failed" in proc.stdout


def test_run_that_cannot_start_still_leaves_a_finalised_file(tmp_path):
    # The initial pose puts the central piston below its stroke: the plant refuses to build.
    text = '[plant]\nkind = "analytic"\n[initial]\nerror = [0.1, 0.0, 0.0, 0.0]\n'
    run = u.simulate(tmp_path, text, "nostart")
    assert run.proc.returncode != 0
    err = run.proc.stderr.strip()
    assert len(err.splitlines()) == 1 and "stroke" in err, err
    d = u.decode(run.mcap)
    assert d.metadata["status"]["status"] == "failed"
    assert d.metadata["status"]["error"] in err
    assert "summary" not in d.metadata and len(d.messages.get("/tf", [])) == 0


def test_killed_run_is_readable_up_to_its_last_chunk(tmp_path):
    scenario = tmp_path / "long.toml"
    scenario.write_text('name = "long"\nduration = 600.0\n')
    out = tmp_path / "killed.mcap"
    proc = subprocess.Popen([str(u.binary()), "simulate", "--scenario", str(scenario),
                             "--out", str(out)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if out.exists() and out.stat().st_size > 3_000_000:
                break
            time.sleep(0.05)
        assert proc.poll() is None, "the long run ended before it could be killed"
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait()
    data = out.read_bytes()
    assert not data.endswith(b"\x89MCAP0\r\n"), "a killed file cannot have its footer"

    ins = u.run_twin("inspect", str(out))
    assert ins.returncode == 3, ins.stderr  # unfinished (docs/viewing.md)
    assert "unfinished" in ins.stderr and len(ins.stderr.strip().splitlines()) == 1
    assert "finalised NO" in ins.stdout
    line = next(ln for ln in ins.stdout.splitlines() if ln.startswith("/state/actual "))
    n_actual = int(line.split()[-1])
    assert n_actual > 1000, ins.stdout

    # The plain streaming reader gets the same messages, in order, then hits the cut.
    reader = NonSeekingReader(io.BytesIO(data), decoder_factories=[
        u.ProtobufDecoderFactory(), u.Ros2DecoderFactory()])
    last, count = -1, 0
    # The chunk being written when the process died still has its placeholder length.
    with pytest.raises((RecordLengthLimitExceeded, EndOfFile)):
        for _, channel, msg, decoded in reader.iter_decoded_messages(log_time_order=False):
            if channel.topic == "/state/actual":
                assert msg.log_time > last
                assert u.stamp_ns(decoded.timestamp) == msg.log_time
                last = msg.log_time
                count += 1
    assert count == n_actual


def test_unwritable_output_is_a_one_line_error(tmp_path):
    proc = u.run_twin("simulate", "--out", str(tmp_path / "no" / "such" / "dir" / "r.mcap"))
    assert proc.returncode != 0
    err = proc.stderr.strip()
    assert len(err.splitlines()) == 1 and "r.mcap" in err and "panicked" not in err, err


def test_foxglove_layout_plots_fields_that_exist(default_run, tmp_path):
    _, d = default_run
    # The estimate's panels plot channels only a run with an [estimator] has.
    est = u.simulate(tmp_path, u.short_scenario(1.0, extra="[estimator]\n"), "estimator")
    assert est.proc.returncode == 0, est.proc.stderr
    d_est = u.decode(est.mcap)
    layout = json.loads((u.ROOT / "models" / "foxglove_layout.json").read_text())
    configs = layout["configById"]

    def panels(node):
        if isinstance(node, str):
            yield node
        else:
            yield from panels(node["first"])
            yield from panels(node["second"])

    placed = list(panels(layout["layout"]))
    assert sorted(placed) == sorted(configs), "every configured panel is placed once"
    three_d = configs["3D!robot"]
    assert three_d["followTf"] == u.urdf(d).root and three_d["topics"]["/scene"]["visible"]
    n_paths = 0
    for pid, cfg in configs.items():
        if not pid.startswith("Plot!"):
            continue
        for p in cfg["paths"]:
            topic, _, fld = p["value"].partition(".")
            run = d_est if topic in u.ESTIMATE else d
            assert topic in run.messages, p["value"]
            assert hasattr(run.messages[topic][0], fld), p["value"]
            n_paths += 1
    assert n_paths >= 20


def test_plant_events_are_decoded_at_the_steps_they_took_effect(tmp_path):
    # Decimated by 7: the events still come at their own steps (0.101 s, 0.3 s).
    events = ("[[event]]\ntime = 0.1004\npayload_mass = 1.0\n"
              "payload_position = [0.03, -0.02, 0.01]\n"
              "[[event]]\ntime = 0.3\npayload_mass = 0.0\n")
    run = u.simulate(tmp_path, u.short_scenario(0.5, decimation=7) + events)
    assert run.proc.returncode == 0, run.proc.stderr
    d = u.decode(run.mcap)
    (topic,) = u.EVENTS
    msgs = d.messages[topic]
    want = [RUN_EPOCH_NS + 101_000_000, RUN_EPOCH_NS + 300_000_000]
    assert [u.stamp_ns(m.timestamp) for m in msgs] == want
    assert d.log_times[topic] == [u.stamp_ns(m.timestamp) for m in msgs]
    got = u.fields(msgs, ["time", "payload_mass", "payload_x", "payload_y", "payload_z"])
    assert got.tolist() == [[0.1004, 1.0, 0.03, -0.02, 0.01], [0.3, 0.0, 0.0, 0.0, 0.0]]
    assert [e["applied_at"] for e in run.summary["events"]] == [0.101, 0.3]
