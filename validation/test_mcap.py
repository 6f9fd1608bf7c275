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
    assert set(d.channels) == set(u.CHANNELS)
    for topic, (schema, schema_enc, msg_enc) in u.CHANNELS.items():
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
    actual = u.fields(d.messages["/state/actual"], u.AXES)
    q = np.array([m.position for m in d.messages["/joint_states"]])
    assert [m.name for m in d.messages["/joint_states"][:1]] == [u.JOINT_NAMES]
    worst = 0.0
    for k in range(0, len(actual), 101):
        tf = {t.child_frame_id: t for t in d.messages["/tf"][k].transforms}
        assert set(tf) == set(u.LINKS) - {u.ROOT_FRAME}
        assert all(t.parent_frame_id == u.ROOT_FRAME for t in tf.values())
        x = actual[k]
        r = u.rotation(*x[1:])
        p = np.array([0.0, 0.0, x[0]])
        pl = tf["platform"]
        tr = np.array([pl.translation.x, pl.translation.y, pl.translation.z])
        rq = u.quat_matrix(pl.rotation.x, pl.rotation.y, pl.rotation.z, pl.rotation.w)
        worst = max(worst, np.abs(tr - p).max(), np.abs(rq - r).max())
        cp = tf["central_piston"].translation
        worst = max(worst, abs(cp.z - x[0]))
        assert abs(q[k][0] - x[0]) < 1e-15  # q0 = z
        for i in range(3):
            cyl, pis = tf[f"leg{i + 1}_cylinder"], tf[f"leg{i + 1}_piston"]
            bc = np.array([cyl.translation.x, cyl.translation.y, cyl.translation.z])
            ap = np.array([pis.translation.x, pis.translation.y, pis.translation.z])
            worst = max(worst, np.abs(bc - b[i]).max(), np.abs(ap - (p + r @ a[i])).max())
            # The leg's z axis points from B_i to A_i and the distance is its length q_i.
            rc = u.quat_matrix(cyl.rotation.x, cyl.rotation.y, cyl.rotation.z, cyl.rotation.w)
            w = (ap - bc) / np.linalg.norm(ap - bc)
            worst = max(worst, np.abs(rc[:, 2] - w).max(),
                        abs(np.linalg.norm(ap - bc) - q[k][i + 1]))
    assert worst < 1e-12, f"largest pose discrepancy {worst:.3e}"


def test_channels_agree_with_each_other_and_the_summary(default_run):
    run, d = default_run
    s = run.summary
    desired = u.fields(d.messages["/state/desired"], u.AXES)
    actual = u.fields(d.messages["/state/actual"], u.AXES)
    err = u.fields(d.messages["/control/error"], u.AXES)
    np.testing.assert_array_equal(err, desired - actual)  # e = x_d - x, bit for bit
    rates = [f"{a}_dot" for a in u.AXES]
    np.testing.assert_array_equal(
        u.fields(d.messages["/control/error"], rates),
        u.fields(d.messages["/state/desired"], rates) - u.fields(d.messages["/state/actual"], rates))
    for i, axis in enumerate(u.AXES):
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
                     [f"k{k}_{a}" for k in "pd" for a in u.AXES])
    assert np.all(gains[:, :4] == 5000.0) and np.all(gains[:, 4:] == 2000.0)
    # The disturbance is on (MODEL.md 8): f_z swings about +-2 N plus noise.
    fz = u.fields(d.messages["/plant/disturbance"], ["f_z"])
    assert 1.0 < np.abs(fz).max() < 10.0
    fr = u.fields(d.messages["/plant/friction"], u.JOINT_NAMES)
    assert np.abs(fr).max() > 0.1


def test_rerun_plot_channels_copy_the_typed_ones(default_run):
    _, d = default_run
    err = u.fields(d.messages["/control/error"], u.AXES)
    rate = u.fields(d.messages["/control/error"], [f"{a}_dot" for a in u.AXES])
    gains = u.fields(d.messages["/control/gains"], [f"k{k}_{a}" for k in "pd" for a in u.AXES])
    t_err = np.array(d.log_times["/control/error"])
    for topic in u.PLOTS:
        lt = np.array(d.log_times[topic])
        np.testing.assert_array_equal(np.diff(lt), u.PLOT_PERIOD_NS)
        assert all(m.name == u.AXES for m in d.messages[topic])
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
    for msg in d.messages["/scene"]:
        ents = {e.id: e for e in msg.entities}
        assert set(ents) == set(u.LINKS)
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
    for topic in u.CHANNELS:
        line = next(ln for ln in out.splitlines() if ln.startswith(topic + " "))
        assert line.split()[-1] == str(len(d.messages[topic])), line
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
    # The trajectory ends at phi = 0, where cond(J) explodes (MODEL.md 2).
    text = '[trajectory]\nend = [0.313, 0.0, 0.0, 0.0]\n'
    run = u.simulate(tmp_path, text, "singular")
    assert run.proc.returncode != 0
    err = run.proc.stderr.strip()
    assert len(err.splitlines()) == 1 and "singular pose" in err, err
    assert "panicked" not in run.proc.stderr
    d = u.decode(run.mcap)  # finalised: it has a summary section
    st = d.metadata["status"]
    assert st["status"] == "failed" and "singular pose" in st["error"]
    summary = json.loads(d.metadata["summary"]["json"])
    assert summary["completed"] is False and "singular pose" in summary["error"]
    assert summary == run.summary
    # Everything up to the failure is there.
    assert len(d.messages["/tf"]) == summary["steps"]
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
    assert ins.returncode == 0, ins.stderr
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


def test_foxglove_layout_plots_fields_that_exist(default_run):
    _, d = default_run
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
    assert three_d["followTf"] == u.ROOT_FRAME and three_d["topics"]["/scene"]["visible"]
    n_paths = 0
    for pid, cfg in configs.items():
        if not pid.startswith("Plot!"):
            continue
        for p in cfg["paths"]:
            topic, _, fld = p["value"].partition(".")
            assert topic in d.messages, p["value"]
            assert hasattr(d.messages[topic][0], fld), p["value"]
            n_paths += 1
    assert n_paths >= 20
