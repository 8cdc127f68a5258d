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


def test_steady_json_agrees_with_the_other_solver(capsys):
    """The CLI (harmonic balance) against the API's time-domain engine, an independent solver, to 1e-6."""
    code, out, err = run(["steady", "--probe-db", "30", "--sup-ratio", "8", "--sup-db", "60", "--json"], capsys)
    assert code == 0, err
    rec = json.loads(out)
    ds = steady_state(Cochlea.paper(), TwoTone(30, 60, 8), method="time", rtol=1e-7)
    np.testing.assert_allclose(rec["probe_amplitude"], ds.probe_amplitude.values, rtol=1e-6)
    np.testing.assert_allclose(rec["cf_rad_s"], [1e5 / 2**k for k in range(10)], rtol=1e-15)
    np.testing.assert_allclose(rec["cf_hz"], np.array(rec["cf_rad_s"]) / (2 * np.pi), rtol=1e-15)
    assert rec["oscillator"] == list(range(1, 11)) and all(rec["converged"])
    assert rec["status"] == [["ok"] * 10] and rec["hopfcochlea_version"]
    assert rec["units"]["cf_hz"] == "Hz" and rec["model"]["probe_oscillator"] == 5
    # suppression re the probe alone (exact cascade), amplitude convention
    alone = steady_state(Cochlea.paper(), TwoTone(30, -np.inf, 8), method="hb").probe_amplitude.values
    np.testing.assert_allclose(rec["probe_alone"], alone, rtol=1e-12)
    np.testing.assert_allclose(rec["suppression_db"], 20 * np.log10(np.array(rec["probe_amplitude"]) / alone),
                               rtol=1e-9)


def test_steady_sweeps_a_level_and_shows_hz(capsys):
    code, out, err = run(["steady", "--sup-db", "40:60:10", "--cf1-hz", "15915.494309189535"], capsys)
    assert code == 0, err
    assert "994.718 Hz" in out and "sup_db" in out and out.count(" ok ") + out.count(" ok│") >= 3
    code, out, err = run(["steady", "--sup-db", "40:60:10", "--json"], capsys)
    rec = json.loads(out)
    assert rec["dims"] == ["sup_db", "oscillator"] and len(rec["probe_amplitude"]) == 3


def test_failed_points_print_nan_and_the_reason(capsys):
    code, out, err = run(["steady", "--method", "time", "--sup-ratio", "1.0000001", "--json"], capsys)
    assert code == 3
    rec = json.loads(out)  # strict JSON: a failed point is null
    assert rec["probe_amplitude"] == [None] * 10
    assert rec["status"] == [["time_budget"] + ["input_not_converged"] * 9]
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "beat period" in lines[0] and "--method hb" in lines[0] and "--max-time" in lines[0]
    code, out, err = run(["steady", "--method", "time", "--sup-ratio", "1.0000001"], capsys)
    assert code == 3 and "nan" in out and "r = 1.0000001" in out


def test_version(capsys):
    from hopfcochlea import __version__

    code, out, _ = run(["--version"], capsys)
    assert code == 0 and out.strip() == f"hopfcochlea {__version__}"


def test_help_is_fast_and_plain():
    """``hopfcochlea --help`` imports neither numba nor xarray; flags are not shown with a <bool> type."""
    res = subprocess.run([sys.executable, "-c", "import sys; from hopfcochlea.cli import main\n"
                          "try:\n    main(['steady', '--help'])\nexcept SystemExit: pass\n"
                          "print('numba' in sys.modules, 'xarray' in sys.modules)"], capture_output=True, text=True)
    assert res.stdout.strip().splitlines()[-1] == "False False", res.stdout
    assert "<bool>" not in res.stdout and "--json" in res.stdout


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
        ["steady", "--mu", "0.1", "--method", "time", "--max-time", "-1"],
        ["steady", "--mu", "nan"],
        ["steady", "--sup-ratio", "1"],
        ["steady", "--sup-ratio", "-3"],
        ["steady", "--n", "0"],
        ["steady", "--n", "3"],
        ["steady", "--bogus"],
        ["steady", "--sup-db", "loud"],
        ["steady", "--method", "rk4"],
        ["reproduce", "--levels", "30:100:0"],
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
    """mu > 0: harmonic balance reports the entrained states and, where none is found, says so (exit 3); the
    paper's figures refuse (exit 2), naming the sections."""
    code, out, err = run(["steady", "--mu", "0.05"], capsys)
    assert code == 3 and "newton_failed" in err and err.count("\n") == 1 and "newton_failed" in out
    code, _, err = run(["reproduce", "--mu", "0.05"], capsys)
    assert code == 2 and "mu > 0 at oscillator(s) 1, 2" in err and err.count("\n") == 1
    code, _, err = run(["steady", "--mu-at", "5=0.02"], capsys)
    assert code == 0, err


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
    assert np.iscomplexobj(ds.spectrum.values)
    # provenance: version, every model and stimulus parameter, per-oscillator mu, status flags
    from hopfcochlea import __version__

    assert ds.attrs["hopfcochlea_version"] == __version__ and ds.attrs["probe_oscillator"] == 5
    np.testing.assert_array_equal(ds.mu.values, -0.05)
    assert ds.status.attrs["flag_meanings"].split()[:2] == ["ok", "newton_failed"]
    rec = json.loads((out / "claims.json").read_text())
    assert len(rec) == 17 and all(c["measurable"] for c in rec)
    held = {c["claim"].split(":")[0] for c in rec if c["holds"]}
    assert {"Fig. 2A (r = 0.125)", "Fig. 2B (r = 8)", "Fig. 3B"} <= held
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
    code, _, err = run(["reproduce", "--out", str(out), "--levels", "30:100:10", "--probe-oscillator",
                        probe_oscillator], capsys)
    assert code == 0, err
    rec = json.loads((out / "claims.json").read_text())
    missing = [c["claim"] for c in rec if not c["measurable"]]
    assert len(rec) == 17 and len(missing) == 2, missing  # the neighbour claim of each Fig. 2 panel
    assert all("the probe place is suppressed more" in m for m in missing)
    j = probe_oscillator
    assert f"20 log10 A_{j} over" in [c for c in rec if c["claim"].startswith("Full chain")][0]["quantity"]


@pytest.mark.parametrize("exc", [KeyError("simulated bug"), ValueError("a bug, not a validation")])
def test_internal_errors_are_one_line(monkeypatch, capsys, exc):
    """Only the package's InputError means bad input (exit 2); any other exception is a bug (exit 1)."""
    import hopfcochlea.steady as steady

    def boom(*args, **kwargs):
        raise exc

    monkeypatch.setattr(steady, "steady_state", boom)
    monkeypatch.delenv("HOPFCOCHLEA_DEBUG", raising=False)
    code, _, err = run(["steady"], capsys)
    assert code == 1 and len(err.strip().splitlines()) == 1 and "internal error" in err


def test_reproduce_labels_follow_the_levels_used(tmp_path, capsys):
    """Levels without 30 dB SPL: the reference is the lowest level, and every label says so."""
    out = tmp_path / "figs"
    code, _, err = run(["reproduce", "--out", str(out), "--levels", "40:100:10", "--probe-db", "35"], capsys)
    assert code == 0, err
    rec = json.loads((out / "claims.json").read_text())
    assert len(rec) == 17
    text = " ".join(c["quantity"] for c in rec)
    assert "A_40dB" in text and "A_30dB" not in text
    report = (out / "report.md").read_text()
    assert "Probe 35 dB SPL" in report and "suppressor levels 40..100 dB SPL" in report


def test_tables_never_cut_a_number(capsys, monkeypatch):
    """At 80 columns (a terminal of that width, or any pipe) every number of a table is printed whole: the table
    grows wider instead, and text wraps between words."""
    monkeypatch.setenv("COLUMNS", "80")
    code, out, err = run(["steady", "--json"], capsys)
    rec = json.loads(out)
    code, out, err = run(["steady"], capsys)
    assert code == 0 and "…" not in out
    for a in rec["probe_amplitude"]:
        assert format(a, ".7e") in out
    code, out, err = run(["distortion", "--l1", "0:80:10", "--l2", "0:80:10"], capsys)
    assert code == 0 and "…" not in out and "-92.6" in out
