"""``sea-hri replay``: a drive run's black box becomes a log the viewer and the plots take."""

from pathlib import Path

import numpy as np
import pytest

from sea_hri.app.cli import main
from sea_hri.core.errors import ConfigError
from sea_hri.drivers.canopen.cia402 import State, decode_state
from sea_hri.drivers.rt.blackbox import read_blackbox
from sea_hri.viz.log import load_log

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("drive")
    rc = main(["drive", str(ROOT / "drives" / "two_link_pd_emulated.toml"), "--dry-run", "--duration", "0.3",
               "--out", str(out)])  # fmt: skip
    assert rc == 0
    return out


def test_blackbox_has_raw_counts_statuswords_and_emcy(run_dir):
    bb = read_blackbox(run_dir / "blackbox.bin")
    for name in ("raw_statusword", "raw_position", "raw_velocity", "raw_spring", "raw_joint", "raw_emcy"):
        assert bb[name].shape == (bb.records, 2), name
    fresh = bb["fresh"][:, 0] > 0.5
    states = {decode_state(int(s)) for s in bb["raw_statusword"][fresh].ravel()}
    assert states == {State.OPERATION_ENABLED} and not bb["raw_emcy"].any()
    assert (bb["raw_spring"][fresh] > 0).all() and (bb["raw_position"][fresh] != 0).any()


def test_replay_gives_a_log_the_viewer_and_the_plots_take(run_dir, capsys):
    out = run_dir / "log.npz"
    rc = main(["replay", str(run_dir / "blackbox.bin"), "--out", str(out), "--plot", str(run_dir / "plots")])
    assert rc == 0, capsys.readouterr().err
    with np.load(out) as npz:
        data = {k: npz[k] for k in npz.files}
    log = load_log(data)  # what --html and the viewer take
    assert len(log["t"]) == 301 and log["q"].shape == (301, 2) and log["x_d"].shape == (301, 2)
    # Cartesian task: x = FK(q); the PD stand-in's joint sinusoid 0.3 sin(2 t) through the same kinematics
    from sea_hri import load_robot
    from sea_hri.model.kinematics import TaskKinematics

    kin = TaskKinematics(load_robot("two_link"))
    i = 150
    kin.update(log["q"][i], np.zeros(2))
    np.testing.assert_allclose(log["x"][i], kin.x)
    kin.update(np.full(2, 0.3 * np.sin(2.0 * log["t"][i])), np.zeros(2))
    np.testing.assert_allclose(log["x_d"][i], kin.x, atol=1e-12)
    assert (log["f_e"] == 0).all() and "f_e not measured" in capsys.readouterr().out
    assert (run_dir / "plots" / "task_space.png").exists() and (run_dir / "plots" / "torque.png").exists()
    assert data["raw_statusword"].shape == (301, 2)


def test_replay_of_a_file_that_is_no_black_box(tmp_path, capsys):
    p = tmp_path / "x.bin"
    p.write_bytes(b"nothing")
    assert main(["replay", str(p)]) == 2 and "not a sea-hri black box" in capsys.readouterr().err
    from sea_hri.app.replay import blackbox_to_log

    with pytest.raises(ConfigError):
        blackbox_to_log(p)
