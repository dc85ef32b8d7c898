"""`hosm run --backend native`: the same result file as the default (pythonfmu) backend."""
import pytest

from hosm import cli

pytestmark = pytest.mark.fmus


@pytest.mark.parametrize("scenario", ["chain4", "car3"])
def test_run_backend_native_same_csv(scenario, fmu_dir, tmp_path, capsys):
    outs = {}
    for backend in ("python", "native"):
        out = tmp_path / backend
        rc = cli.main(["run", scenario, "--stop", "1.0", "--set", "window=0:1", "--out",
                       str(out), "--backend", backend, "--build-dir", str(fmu_dir), "--quiet"])
        assert rc == 0
        outs[backend] = (out / "result.csv").read_text()
    assert outs["native"] == outs["python"]
    assert len(outs["native"].splitlines()) > 100


def test_backend_choice_checked(capsys):
    with pytest.raises(SystemExit):
        cli.main(["run", "chain4", "--backend", "julia"])
    assert "invalid choice: 'julia'" in capsys.readouterr().err
