"""`upsps-twin replay` read back with the pinned MCAP packages: every channel decodes, the
residual is measured - predicted, and the JSON's RMS values are those of the messages."""

from __future__ import annotations

import json

import numpy as np
import pytest

import mcap_util as u

QUIET = "[friction]\nenabled = false\n[disturbance]\nenabled = false\n"


@pytest.fixture(scope="module")
def replayed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("replay")
    run = u.simulate(tmp, u.short_scenario(3.0, extra="[trajectory]\nduration = 3.0\n" + QUIET))
    assert run.proc.returncode == 0, run.proc.stderr
    out, js = tmp / "res.mcap", tmp / "res.json"
    proc = u.run_twin("replay", "--input", str(run.mcap), "--out", str(out), "--json", str(js))
    assert proc.returncode == 0, proc.stderr
    return u.decode(out), json.loads(js.read_text())


def test_residual_is_measured_minus_predicted_and_the_json_agrees(replayed):
    d, report = replayed
    names = list(d.messages["/plots/replay"][0].name)
    assert len(names) == 4
    m = u.fields(d.messages["/replay/measured"], names)
    p = u.fields(d.messages["/replay/predicted"], names)
    r = u.fields(d.messages["/replay/residual"], names)
    assert m.shape == p.shape == r.shape and len(m) == report["samples"]
    assert len(d.messages["/tf"]) == len(m)
    np.testing.assert_allclose(r, m - p, rtol=0, atol=1e-9 * np.abs(m).max())
    for i, limb in enumerate(report["limbs"]):
        assert limb["rms"] == pytest.approx(np.sqrt(np.mean(r[:, i] ** 2)), rel=1e-9)
        assert limb["worst"] == pytest.approx(np.abs(r[:, i]).max(), rel=1e-9)
    rel = np.sqrt((r ** 2).sum() / (m ** 2).sum())
    assert report["rms_relative"] == pytest.approx(rel, rel=1e-9)
    assert rel < 2e-3  # the matched plant: only the reader's filter and differences remain
    media, data = d.attachments["replay.json"]
    assert media == "application/json" and json.loads(data) == report
    assert d.metadata["status"]["status"] == "completed"
