import numpy as np

from ilc import read_adaptive
from ilcbase.artifacts import read_artifact
from ilccli.main import main


def test_adaptive_writes_trajectories_norms_theta_and_torques(tmp_path, capsys):
    out = tmp_path / "adaptive.json"
    assert main(["-q", "adaptive", "--iterations", "3", "--period", "2", "--sat", "0.05", "-o", str(out)]) == 0
    result = read_adaptive(out)
    n = 501  # 2 s at 4 ms
    assert result.joints.shape == result.end_effector.shape == result.torques.shape == (3, n, 2)
    assert result.rms.shape == (3, 2) and result.theta.shape == (3, n, 2)
    assert result.config["sat"] == 0.05
    artifact = read_artifact(out)
    assert artifact.provenance["config"]["iterations"] == 3
    # the Cartesian reference travels with the trajectories: the circle of sec. 6.2
    xy = artifact.array(artifact.payload["reference_path"]["$array"])
    assert xy.shape == (n, 2)
    np.testing.assert_allclose(np.hypot(xy[:, 0] - 0.5, xy[:, 1]), 0.3, rtol=1e-12)
    assert np.all(result.rms[-1] < result.rms[0])
    assert "composite energy" in capsys.readouterr().out


def test_adaptive_bad_options_exit_2(tmp_path, capsys):
    out = tmp_path / "adaptive.json"
    assert main(["adaptive", "--iterations", "1", "--period", "1", "--cutoffs", "6", "-o", str(out)]) == 2
    assert "--cutoffs '6': expected two values" in capsys.readouterr().err
    assert main(["adaptive", "--iterations", "1", "--period", "1", "--noise", "-1", "-o", str(out)]) == 2
    assert "'noise' = -1.0" in capsys.readouterr().err
    assert not out.exists()
