"""The CSV trace of a run (`upsps-twin simulate --trace`), read by the forward check and the
bench's MuJoCo side."""

from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass
class Trace:
    t: np.ndarray  # n
    x: np.ndarray  # n x 4
    xd: np.ndarray  # n x 4
    tau: np.ndarray  # n x 4, held over [t_k, t_k+1); the last row is zero
    axes: tuple[str, ...]  # the axis names, as the trace's header gives them

    @property
    def period(self) -> float:
        return float(self.t[1] - self.t[0])


def read_trace(path: Path) -> Trace:
    """A `simulate --trace` CSV: t, the four axes, their rates (`d` + axis), tau0..tau3. The axis
    names are the twin's own, read from the header rather than restated here."""
    with open(path) as f:
        cols = f.readline().strip().split(",")
    axes = tuple(cols[1:5])
    expected = ["t", *axes, *(f"d{a}" for a in axes), *(f"tau{i}" for i in range(4))]
    if cols != expected:
        raise ValueError(f"{path}: header is {','.join(cols)!r}; expected {','.join(expected)!r}")
    a = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    tr = Trace(t=a[:, 0], x=a[:, 1:5], xd=a[:, 5:9], tau=a[:, 9:13], axes=axes)
    if len(tr.t) < 2 or np.max(np.abs(np.diff(tr.t) - tr.period)) > 1e-9:
        raise ValueError(f"{path}: rows are not one per control period (record.decimation must be 1)")
    return tr
