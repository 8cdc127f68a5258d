"""The ``reproduce`` job: every figure, its netCDF data, ``report.md`` and ``claims.json``.

Each :class:`Step` computes into a shared ``results`` dict and writes its files atomically, so a failure
in a late step never loses (or half-writes) what earlier steps produced.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from .._version import __version__
from ..errors import NotConvergedError
from ..io import atomic_path, to_netcdf
from ..model import Cochlea
from . import claims as cl
from . import comparison, dp_growth, fig1b, fig2, fig3, fig5, fig6, reduction, schematics
from .common import PAPER_RATIOS, reference_level


@dataclass
class Step:
    name: str
    #: ``run(results, out, save_png)`` computes, writes data files and returns their paths; figures go to
    #: ``save_png(plot, args, path)`` (e.g. :func:`render.render_png`).
    run: Callable[[dict, Path, Callable], list[Path]]


def _write_text(path: Path, text: str) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return path


def _keep_solved(res: dict, name: str, ds: xr.Dataset, out: Path, what: str, plot: Callable,
                 save_png: Callable) -> list[Path]:
    """Write the solves of one step (even if flagged: nothing computed is lost); a flagged result is not drawn
    or used for claims, which then say why (``res["missing"]``), and the step raises :class:`NotConvergedError`."""
    path = to_netcdf(ds, out / f"{name}.nc")
    if ds.attrs.get("problems", "none") != "none":
        res.setdefault("missing", {})[name] = f"{what} did not converge ({ds.attrs['problems']})"
        raise NotConvergedError(f"{ds.attrs['problems']} (flagged data kept in {path.name})")
    res[name] = ds
    save_png(plot, (ds,), out / f"{name}.png")
    return [path]


def steps(cochlea: Cochlea, levels: np.ndarray, method: str, probe_oscillator: int = 5,
          probe_db: float = 30.0, progress: bool | Callable[[int, int], None] = False) -> list[Step]:
    """The ordered steps of the job (the CLI shows one progress tick per step; ``progress`` follows the
    long time-domain solve of Fig. 3, see :func:`steady.steady_state`)."""

    def do_fig1b(res: dict, out: Path, save_png: Callable) -> list[Path]:
        mu = float(cochlea.mu[probe_oscillator - 1])
        ds = fig1b.compute(mu=mu)
        res["fig1b"] = ds
        save_png(fig1b.plot, (ds,), out / "fig1b.png")
        return [to_netcdf(ds, out / "fig1b.nc")]

    def do_fig3(res: dict, out: Path, save_png: Callable) -> list[Path]:
        ds = fig3.compute(cochlea, levels, PAPER_RATIOS, probe_db=probe_db, probe_oscillator=probe_oscillator,
                          method=method, strict=False, progress=progress)
        return _keep_solved(res, "fig3", ds, out, "Fig. 3", fig3.plot, save_png)

    def do_fig2(res: dict, out: Path, save_png: Callable) -> list[Path]:
        if "fig3" not in res:
            res.setdefault("missing", {})["fig2"] = "Fig. 2 comes from the Fig. 3 solves, which did not converge"
            return []
        ds = fig2.from_steady(cochlea, res["fig3"])  # the same solves as Fig. 3 (r = 0.125 and 8)
        res["fig2"] = ds
        save_png(fig2.plot, (ds,), out / "fig2.png")
        return [to_netcdf(ds, out / "fig2.nc")]

    mu_p = float(cochlea.mu[probe_oscillator - 1])

    def do_theory(res: dict, out: Path, save_png: Callable) -> list[Path]:
        # the two-oscillator theory uses the probe place's mu (the paper: mu = -0.05 everywhere)
        d5 = fig5.compute(probe_db=probe_db, mu=mu_p)
        d6 = fig6.compute(levels, PAPER_RATIOS, probe_db=probe_db, mu=mu_p)
        res["fig5"], res["fig6"] = d5, d6
        save_png(fig5.plot, (d5,), out / "fig5.png")
        save_png(fig6.plot, (d6,), out / "fig6.png")
        paths = [to_netcdf(d5, out / "fig5.nc"), to_netcdf(d6, out / "fig6.nc")]
        if "fig3" in res:
            dc = comparison.compute(res["fig3"], d6)
            res["comparison"] = dc
            save_png(comparison.plot, (dc,), out / "theory_vs_chain.png")
            paths.append(to_netcdf(dc, out / "theory_vs_chain.nc"))
        dr = reduction.compute(levels, PAPER_RATIOS, probe_db=probe_db, mu=mu_p,
                               w_p=float(cochlea.cf_rad_s[probe_oscillator - 1]))
        res["reduction"] = dr
        paths.append(to_netcdf(dr, out / "two_mode_check.nc"))
        return paths

    def do_dp(res: dict, out: Path, save_png: Callable) -> list[Path]:
        ds = dp_growth.compute(cochlea, probe_oscillator=probe_oscillator, method=method, strict=False)
        return _keep_solved(res, "dp_growth", ds, out, "the distortion-product solves", dp_growth.plot, save_png)

    def do_schematics(res: dict, out: Path, save_png: Callable) -> list[Path]:
        save_png(schematics.fig1a, (cochlea,), out / "fig1a.png")
        save_png(schematics.fig4, (), out / "fig4.png")
        if "fig2" in res:
            save_png(schematics.fig7, (res["fig2"],), out / "fig7.png")
        return []

    def do_report(res: dict, out: Path, save_png: Callable) -> list[Path]:
        found = cl.all_claims(res, res.get("missing", {}))
        records = [c.as_dict() for c in found]
        paths = [_write_text(out / "claims.json", json.dumps(records, indent=2) + "\n")]
        paths.append(_write_text(out / "report.md", report_markdown(cochlea, levels, method, res, found,
                                                                         probe_oscillator, probe_db)))
        return paths

    return [Step("fig1b", do_fig1b), Step("fig3", do_fig3), Step("fig2", do_fig2), Step("theory", do_theory),
            Step("dp_growth", do_dp), Step("schematics", do_schematics), Step("report", do_report)]


def report_markdown(cochlea: Cochlea, levels: np.ndarray, method: str, res: dict, found: list,
                    probe_oscillator: int = 5, probe_db: float = 30.0) -> str:
    """Human-readable account of the run: model, solver diagnostics, each claim measured."""
    lines = ["# hopfcochlea reproduction of Ouchi & Nakao (arXiv:1812.08587)", ""]
    ref = res["fig3"].attrs["reference_db"] if "fig3" in res else reference_level(levels)
    mu = cochlea.mu
    lines += [
        f"Model: N = {cochlea.n}, mu = {mu[0]:g}" + (" (varies)" if np.ptp(mu) > 0 else "")
        + f", CF {cochlea.cf_rad_s[0]:g} .. {cochlea.cf_rad_s[-1]:g} rad/s, coupling {cochlea.coupling:g}.",
        f"Probe {probe_db:g} dB SPL at the CF of oscillator {probe_oscillator}; suppressor levels "
        f"{levels[0]:g}..{levels[-1]:g} dB SPL ({levels.size} levels); method `{method}`; hopfcochlea "
        f"{__version__}.",
        "",
        f"Relative responses use the paper's convention 10 log10(A / A_{ref:g}dB) against the 20 log10 level axis "
        "unless stated; slopes in the 20 log10 (amplitude-dB) convention are twice as large.",
        "",
    ]
    if "fig3" in res:
        ds = res["fig3"]
        lines += ["## Solver diagnostics (Fig. 3 grid)", "",
                  f"- method: {ds.attrs['method_long']}",
                  f"- all points converged: {bool(ds.converged.all())} ({ds.attrs['problems']})",
                  f"- harmonics per oscillator: {int(ds.n_harmonics.min())}..{int(ds.n_harmonics.max())}"]
        if ds.attrs["method"] == "hb":
            lines.append(f"- largest out-of-band estimate: {float(ds.truncation.max()):.2e}")
        else:
            lines.append(f"- largest change between the last two windows: {float(ds.change.max()):.2e}")
        if "stable" in ds:
            lines.append(f"- every state stable ({ds.attrs.get('stability', '')}): {bool(ds.stable.all())}, "
                         f"largest bound {float(ds.floquet_max_real.max()):.3g} 1/s")
        lines.append("")
    lines += ["## Claims", "", "| # | claim | measured | expected | holds |", "|---|---|---|---|---|"]
    for i, c in enumerate(found, 1):
        m = f"{c.measured:.4g}" if isinstance(c.measured, float) else str(c.measured)
        lines.append(f"| {i} | {c.claim}<br><sub>{c.quantity}</sub> | {m} | {c.expected} | "
                     f"{'yes' if c.holds else '**no**'} |")
    lines += ["", "## Summary", "", cl.findings_markdown(found)]
    if "comparison" in res:
        lines += ["## Where the two-oscillator reduction is faithful", "",
                  "Highest suppressor level (dB SPL) below which the theory stays within 1 dB of the full chain's "
                  f"10 log10(A_{probe_oscillator}/A_{probe_oscillator},{ref:g}dB) (`theory_vs_chain.png`; 'all' = "
                  "over the whole range):", "",
                  "| r | exact two-mode | paper approximation |", "|---|---|---|"]
        for r, row in cl.faithful_range(res["comparison"]).items():
            cells = ["all" if v is None else f"< {v:g}" for v in (row["gap_exact_db"], row["gap_approx_db"])]
            lines.append(f"| {r:g} | {cells[0]} | {cells[1]} |")
        lines.append("")
    if "reduction" in res:
        d = res["reduction"]
        lines += ["## The two-mode ansatz against harmonic balance of the same reduced model", "",
                  "The ansatz keeps only the probe and suppressor frequencies; the neglected intermodulation "
                  "components (largest shown relative to A) set its error:", "",
                  "| r | max neglected / A | max rel. error of A | max rel. error of B |", "|---|---|---|---|"]
        for r in d.sup_ratio.values:
            x = d.sel(sup_ratio=r)
            lines.append(f"| {r:g} | {float(x.im_over_a.max()):.3g} | {float(x.err_a.max()):.3g} | "
                         f"{float(x.err_b.max()):.3g} |")
        lines += ["", "For one oscillator (LSS) the error of A is second order in the neglected image component "
                  "2w_s - w_p: |dA/A| <= 3 (max neglected / A)^2 at every level (tested).", ""]
    for note in res.get("notes", []):
        lines.append(note)
    return "\n".join(lines) + "\n"
