"""Command line and files: JSON output, one-line errors with exit code 2, netCDF round trips."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from hopfcochlea import Cochlea, TwoTone, steady_state
from hopfcochlea.cli import main
from hopfcochlea.io import open_dataset, to_netcdf


def run(argv, capsys):
    with pytest.raises(SystemExit) as info:
        main(argv)
    out = capsys.readouterr()
    return info.value.code, out.out, out.err


def test_steady_json_matches_api(capsys):
    code, out, err = run(["steady", "--probe-db", "30", "--sup-ratio", "8", "--sup-db", "60", "--json"], capsys)
    assert code == 0, err
    rec = json.loads(out)
    for key in ("oscillator", "cf_rad_s", "probe_amplitude", "suppressor_amplitude", "converged"):
        assert key in rec
    ds = steady_state(Cochlea.paper(), TwoTone(30, 60, 8))
    np.testing.assert_allclose(rec["probe_amplitude"], ds.probe_amplitude.values, rtol=1e-14)
    assert rec["oscillator"] == list(range(1, 11)) and all(rec["converged"])


def test_steady_time_method_and_model_options(capsys):
    code, out, err = run(["steady", "--n", "4", "--cf1", "2e4", "--gamma", "1.5", "--mu", "-0.1", "--probe-oscillator",
                          "2", "--sup-ratio", "0.5", "--sup-db", "70", "--method", "time", "--json"], capsys)
    assert code == 0, err
    rec = json.loads(out)
    ref = steady_state(Cochlea.geometric(4, 2e4, 1.5, -0.1), TwoTone(30, 70, 0.5, probe_oscillator=2))
    np.testing.assert_allclose(rec["probe_amplitude"], ref.probe_amplitude.values, rtol=2e-6)


@pytest.mark.parametrize(
    "argv",
    [
        ["steady", "--mu", "0.1"],
        ["steady", "--mu", "nan"],
        ["steady", "--sup-ratio", "1"],
        ["steady", "--sup-ratio", "-3"],
        ["steady", "--n", "0"],
        ["steady", "--n", "3"],
        ["steady", "--bogus"],
        ["steady", "--sup-db", "loud"],
        ["steady", "--method", "rk4"],
        ["reproduce", "--levels", "40:100:5"],
        ["reproduce", "--levels", "30:100:5:1"],
        ["reproduce", "--levels", "30"],
        ["steady", "--method", "HB", "--rtol", "0"],
        ["steady", "--max-time", "5"],
        ["steady", "--cf1", "1e5", "--cf1-hz", "1e4"],
        ["steady", "--probe-oscillator", "11"],
        ["reproduce", "--levels", "30:100:-5"],
        ["reproduce", "--mu", "0.2"],
        ["theory", "--ratio", "1"],
        [],
    ],
)
def test_bad_input_one_line_exit_2(argv, capsys, tmp_path):
    if argv[:1] == ["reproduce"]:
        argv = [*argv, "--out", str(tmp_path / "out")]
    code, out, err = run(argv, capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hopfcochlea: error:"), err
    assert "Traceback" not in err
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_mu_positive_message(capsys):
    code, _, err = run(["steady", "--mu", "0.05"], capsys)
    assert code == 2 and "self-oscillate" in err


def test_unwritable_output(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code, _, err = run(["reproduce", "--out", str(blocker / "sub"), "--levels", "30:100:35"], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1


def test_reproduce_writes_everything(tmp_path, capsys):
    out = tmp_path / "figs"
    code, _, err = run(["reproduce", "--out", str(out), "--levels", "30:100:10"], capsys)
    assert code == 0, err
    for name in ("fig1b", "fig2", "fig3"):
        assert (out / f"{name}.png").stat().st_size > 10_000
        assert (out / f"{name}.nc").stat().st_size > 1_000
    ds = open_dataset(out / "fig3.nc")
    assert ds.probe_amplitude.dims == ("sup_ratio", "sup_db", "oscillator")
    assert ds.suppressor_amplitude.shape == (4, 8, 10)
    ref = steady_state(Cochlea.paper(), TwoTone(30.0, np.arange(30.0, 101.0, 10.0), [8, 4, 0.25, 0.125]))
    np.testing.assert_allclose(ds.probe_amplitude.values, ref.probe_amplitude.values, rtol=1e-13)
    assert np.iscomplexobj(ds.spectrum.values)
    rec = json.loads((out / "claims.json").read_text())
    assert isinstance(rec, list) and rec
    for c in rec:
        assert {"claim", "measured", "expected", "holds"} <= set(c)
    assert not [p for p in os.listdir(out) if p.startswith(".")]


def test_netcdf_roundtrip(tmp_path):
    ds = steady_state(Cochlea.paper(), TwoTone(30.0, [40.0, 80.0], [8.0, 0.25]))
    path = to_netcdf(ds, tmp_path / "x.nc")
    back = open_dataset(path)
    np.testing.assert_array_equal(back.spectrum.values, ds.spectrum.values)
    np.testing.assert_array_equal(back.converged.values, ds.converged.values)
    assert back.probe_amplitude.attrs["units"] == ds.probe_amplitude.attrs["units"]


def test_console_script_runs():
    exe = os.path.join(os.path.dirname(sys.executable), "hopfcochlea")
    res = subprocess.run([exe, "steady", "--json"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["method"] == "hb"


def test_reproduce_keeps_flagged_data_and_exits_3(tmp_path, capsys):
    """Probe and suppressor both at 150 dB SPL need more than 256 harmonics: flagged, saved, exit code 3."""
    out = tmp_path / "figs"
    code, _, err = run(["reproduce", "--out", str(out), "--levels", "30:150:120", "--probe-db", "150"], capsys)
    assert code == 3
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "did not converge" in lines[0] and "fig3.nc" in lines[0]
    ds = open_dataset(out / "fig3.nc")
    assert not bool(ds.converged.all()) and bool(ds.converged.sel(sup_db=30.0).all())
    assert (out / "fig1b.png").exists() and (out / "claims.json").exists()
    assert not (out / "fig3.png").exists()


@pytest.mark.parametrize("probe_oscillator", ["1", "10"])
def test_reproduce_with_the_probe_at_either_end(tmp_path, capsys, probe_oscillator):
    """No neighbour on one side of the probe place: the claim says 'not measurable', the run completes."""
    out = tmp_path / "figs"
    code, _, err = run(["reproduce", "--out", str(out), "--levels", "30:100:35", "--probe-oscillator",
                        probe_oscillator], capsys)
    assert code == 0, err
    rec = json.loads((out / "claims.json").read_text())
    assert any(str(c["measured"]).startswith("n/a") for c in rec)


def test_internal_errors_are_one_line(monkeypatch, capsys):
    import hopfcochlea.cli as cli

    def boom(*args, **kwargs):
        raise KeyError("simulated bug")

    monkeypatch.setattr(cli, "steady_state", boom)
    monkeypatch.delenv("HOPFCOCHLEA_DEBUG", raising=False)
    code, _, err = run(["steady"], capsys)
    assert code == 1 and len(err.strip().splitlines()) == 1 and "internal error" in err
