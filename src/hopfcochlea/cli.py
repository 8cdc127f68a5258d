"""Command line: ``hopfcochlea steady | reproduce | theory``.

Every failure the user can cause (bad arguments, mu > 0, a non-converged solve, an unwritable folder)
ends with one line on stderr and a non-zero exit code: 2 for bad input, 3 for a solve that did not
converge (whatever was computed is still printed or written).
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from .errors import HopfCochleaError, NotConvergedError
from .model import Cochlea
from .steady import METHODS, require_quiescent, steady_state
from .stimulus import TwoTone

app = typer.Typer(add_completion=False, pretty_exceptions_enable=False,
                  help="Feed-forward Hopf cochlea (Ouchi & Nakao): steady states, theory, the paper's figures.")

EXIT_INTERNAL = 1
EXIT_USAGE = 2
EXIT_NOT_CONVERGED = 3


class CliError(Exception):
    """A one-line error with an exit code."""

    def __init__(self, message: str, code: int = EXIT_USAGE) -> None:
        super().__init__(message)
        self.code = code


def _cochlea(n: int, mu: float, cf1: float, gamma: float, coupling: float) -> Cochlea:
    return Cochlea.geometric(n, cf1, gamma, mu, coupling)


def _method(method: str) -> str:
    if method not in METHODS:
        raise CliError(f"--method must be one of {', '.join(METHODS)}, got {method!r}")
    return method


N_OPT = Annotated[int, typer.Option("--n", help="number of oscillators N")]
MU_OPT = Annotated[float, typer.Option("--mu", help="bifurcation parameter mu (< 0: quiescent)")]
CF1_OPT = Annotated[float, typer.Option("--cf1", help="CF of oscillator 1, rad/s")]
GAMMA_OPT = Annotated[float, typer.Option("--gamma", help="CF ratio of neighbours, w_j = w_1 gamma^-(j-1)")]
COUPLING_OPT = Annotated[float, typer.Option("--coupling", help="feed-forward gain kappa")]
PROBE_OSC_OPT = Annotated[int, typer.Option("--probe-oscillator", help="oscillator whose CF is the probe (1-based)")]
METHOD_OPT = Annotated[str, typer.Option("--method", help="auto | hb | time")]


@app.command()
def steady(
    probe_db: Annotated[float, typer.Option("--probe-db", help="probe level, dB SPL")] = 30.0,
    sup_ratio: Annotated[float, typer.Option("--sup-ratio", help="suppressor / probe frequency ratio r")] = 8.0,
    sup_db: Annotated[float, typer.Option("--sup-db", help="suppressor level, dB SPL")] = 60.0,
    n: N_OPT = 10,
    mu: MU_OPT = -0.05,
    cf1: CF1_OPT = 1e5,
    gamma: GAMMA_OPT = 2.0,
    probe_oscillator: PROBE_OSC_OPT = 5,
    coupling: COUPLING_OPT = 1.0,
    method: METHOD_OPT = "auto",
    rtol: Annotated[float, typer.Option("--rtol", help="relative tolerance")] = 1e-6,
    as_json: Annotated[bool, typer.Option("--json", help="print one JSON object")] = False,
) -> None:
    """Two-tone steady state of every oscillator (probe and suppressor amplitudes A_j, B_j)."""
    cochlea = _cochlea(n, mu, cf1, gamma, coupling)
    stim = TwoTone(probe_db, sup_db, sup_ratio, probe_oscillator=probe_oscillator)
    ds = steady_state(cochlea, stim, method=_method(method), rtol=rtol, strict=False)
    dp = ds.spectrum.sel(component=-1)  # both solvers keep K >= 1 harmonics
    record = {
        "method": ds.attrs["method"],
        "probe_db": probe_db, "sup_db": sup_db, "sup_ratio": sup_ratio,
        "probe_rad_s": float(ds.probe_rad_s), "sup_rad_s": float(ds.sup_rad_s),
        "oscillator": ds.oscillator.values.tolist(),
        "cf_rad_s": ds.cf_rad_s.values.tolist(),
        "probe_amplitude": ds.probe_amplitude.values.tolist(),
        "suppressor_amplitude": ds.suppressor_amplitude.values.tolist(),
        "dp_2fp_minus_fs_amplitude": np.abs(dp.values).tolist(),
        "converged": ds.converged.values.astype(bool).tolist(),
        "tolerance_reached": ds.attrs["tolerance_reached"],
    }
    if "stable" in ds:
        record["stable"] = ds.stable.values.astype(bool).tolist()
    if as_json:
        typer.echo(json.dumps(record))
    else:
        from rich.console import Console
        from rich.table import Table

        table = Table(title=f"{ds.attrs['method']}: probe {probe_db:g} dB SPL at {float(ds.probe_rad_s):g} rad/s, "
                            f"suppressor {sup_db:g} dB SPL, r = {sup_ratio:g}")
        for col in ("j", "CF (rad/s)", "A_j (probe)", "B_j (suppressor)", "DP 2wp-ws", "ok"):
            table.add_column(col, justify="right")
        for i, j in enumerate(record["oscillator"]):
            table.add_row(str(j), f"{record['cf_rad_s'][i]:.6g}", f"{record['probe_amplitude'][i]:.7e}",
                          f"{record['suppressor_amplitude'][i]:.7e}", f"{record['dp_2fp_minus_fs_amplitude'][i]:.3e}",
                          "yes" if record["converged"][i] else "NO")
        Console().print(table)
    if not all(record["converged"]):
        raise CliError(ds.attrs["problems"], EXIT_NOT_CONVERGED)


def _check_writable(out: Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=out, prefix=".write-test-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise CliError(f"cannot write to output folder {str(out)!r}: {exc.strerror or exc}") from None


@app.command()
def reproduce(
    out: Annotated[Path, typer.Option("--out", help="output folder")] = Path("figures"),
    levels: Annotated[str, typer.Option("--levels", help="suppressor levels START:STOP:STEP, dB SPL")] = "30:100:1",
    method: METHOD_OPT = "auto",
    probe_db: Annotated[float, typer.Option("--probe-db", help="probe level, dB SPL (paper: 30)")] = 30.0,
    n: N_OPT = 10,
    mu: MU_OPT = -0.05,
    cf1: CF1_OPT = 1e5,
    gamma: GAMMA_OPT = 2.0,
    probe_oscillator: PROBE_OSC_OPT = 5,
    coupling: COUPLING_OPT = 1.0,
) -> None:
    """Recompute the paper's figures and claims; write PNG + netCDF files, report.md and claims.json."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from .experiments import reproduce as rep
    from .experiments.common import check_reference, parse_levels
    from .experiments.render import Renderer

    lev = parse_levels(levels)
    check_reference(lev)
    method = _method(method)
    cochlea = _cochlea(n, mu, cf1, gamma, coupling)
    require_quiescent(cochlea)
    if probe_oscillator > cochlea.n:
        raise CliError(f"--probe-oscillator {probe_oscillator} exceeds --n {cochlea.n}")
    _check_writable(out)
    if not np.isfinite(probe_db):
        raise CliError("--probe-db must be finite")
    failures = []
    with Renderer(workers=1 if (os.cpu_count() or 1) > 1 else 0) as renderer, \
            Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                     TimeElapsedColumn(), transient=False, redirect_stdout=False) as progress:
        solves = progress.add_task("steady states (time domain)", total=None, visible=False)

        def follow(done: int, total: int) -> None:
            progress.update(solves, completed=done, total=total, visible=done < total)

        steps = rep.steps(cochlea, lev, method, probe_oscillator, probe_db, progress=follow)
        task = progress.add_task("reproducing", total=len(steps) + 1)
        results: dict = {}
        for step in steps:
            progress.update(task, description=f"computing {step.name}")
            try:
                written = step.run(results, out, renderer.submit)
            except NotConvergedError as exc:
                failures.append(f"{step.name}: {exc}")
                written = []
            for path in written:
                progress.console.print(f"wrote {path}")
            progress.advance(task)
        progress.update(task, description="drawing figures")
        for path in renderer.done():
            progress.console.print(f"wrote {path}")
        progress.advance(task)
    if failures:
        raise CliError(f"{len(failures)} step(s) did not converge; first: {failures[0]}", EXIT_NOT_CONVERGED)


@app.command()
def theory(
    ratio: Annotated[float, typer.Option("--ratio", help="suppressor / probe frequency ratio r")] = 0.125,
    sup_db: Annotated[str, typer.Option("--sup-db", help="suppressor levels START:STOP:STEP, dB SPL")] = "30:140:5",
    probe_db: Annotated[float, typer.Option("--probe-db", help="probe level, dB SPL")] = 30.0,
    mu: MU_OPT = -0.05,
    as_json: Annotated[bool, typer.Option("--json", help="print one JSON object")] = False,
) -> None:
    """Two-oscillator theory (paper Eqs. 7-20): probe response at the probe place, exact and approximate."""
    from . import theory as th
    from .experiments.common import parse_levels

    lev = parse_levels(sup_db)
    ds = th.probe_response(ratio, lev, probe_db=probe_db, mu=mu)
    slope = th.asymptotic_slope(ds)
    record = {
        "ratio": ratio, "side": ds.attrs["side"], "probe_db": probe_db, "mu": mu,
        "sup_db": lev.tolist(),
        "probe_amplitude_exact": ds.probe_exact.values.tolist(),
        "probe_amplitude_approx": ds.probe_approx.values.tolist(),
        "asymptotic_slope": slope["paper"],
        "asymptotic_slope_exact": th.asymptotic_slope(ds, "probe_exact")["paper"],
        "asymptotic_slope_amplitude_db": slope["amplitude"],
        "slope_fit_range_db": slope["range"],
        "approximation": ds.attrs["approximation"],
    }
    if as_json:
        typer.echo(json.dumps(record))
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"two-oscillator theory, r = {ratio:g} ({ds.attrs['side']}), probe {probe_db:g} dB SPL, "
                        f"mu = {mu:g}")
    for col in ("sup dB SPL", "A exact (Eqs. 7-8 / 12-15)", f"A approx ({ds.attrs['approximation']})"):
        table.add_column(col, justify="right")
    for i, L in enumerate(record["sup_db"]):
        table.add_row(f"{L:g}", f"{record['probe_amplitude_exact'][i]:.6e}",
                      f"{record['probe_amplitude_approx'][i]:.6e}")
    console = Console()
    console.print(table)
    console.print(f"asymptotic slope of 10 log10 A over {slope['range'][0]:g}-{slope['range'][1]:g} dB SPL: "
                  f"{slope['paper']:.4f} dB/dB (paper convention), {slope['amplitude']:.4f} dB/dB (20 log10)")


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def main(argv: list[str] | None = None) -> None:
    """Entry point: run the app, turn every expected failure into one stderr line and an exit code."""
    code = 0
    try:
        app(args=argv, prog_name="hopfcochlea", standalone_mode=False)
    except typer.Exit as exc:
        code = exc.exit_code
    except typer.Abort:
        print("hopfcochlea: aborted", file=sys.stderr)
        code = 130
    except CliError as exc:
        print(f"hopfcochlea: error: {_one_line(exc)}", file=sys.stderr)
        code = exc.code
    except NotConvergedError as exc:
        print(f"hopfcochlea: error: {_one_line(exc)}", file=sys.stderr)
        code = EXIT_NOT_CONVERGED
    except (HopfCochleaError, ValueError, OSError) as exc:
        print(f"hopfcochlea: error: {_one_line(exc)}", file=sys.stderr)
        code = EXIT_USAGE
    except Exception as exc:
        if hasattr(exc, "format_message") and hasattr(exc, "exit_code"):
            # click's usage errors (typer vendors click, so match by interface, not by class)
            lines = str(exc.format_message()).strip().splitlines() or [type(exc).__name__]
            print(f"hopfcochlea: error: {lines[0]}", file=sys.stderr)
            code = EXIT_USAGE
        elif os.environ.get("HOPFCOCHLEA_DEBUG"):
            raise
        else:  # a bug: still one line (HOPFCOCHLEA_DEBUG=1 shows the traceback)
            print(f"hopfcochlea: internal error: {type(exc).__name__}: {_one_line(exc)} "
                  "(set HOPFCOCHLEA_DEBUG=1 for the traceback; please report it)", file=sys.stderr)
            code = EXIT_INTERNAL
    sys.exit(code)


if __name__ == "__main__":  # pragma: no cover
    main()
