"""The paper's claims (DESIGN Sec. 6), each measured on data just computed.

Every function returns a list of :class:`Claim`: the statement, what was measured, the measured value,
the expected value and whether it holds. Nothing here is typed in: change the model and the numbers move.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import xarray as xr

from .. import theory as th


@dataclass(frozen=True)
class Claim:
    claim: str
    quantity: str
    measured: float | str
    expected: str
    holds: bool
    source: str

    def as_dict(self) -> dict:
        d = asdict(self)
        if isinstance(d["measured"], float | np.floating):
            d["measured"] = float(d["measured"])
        d["holds"] = bool(d["holds"])
        return d


def _not_measured(claim: str, reason: Exception, source: str) -> Claim:
    return Claim(claim=claim, quantity="not measurable on this run", measured=f"n/a: {reason}",
                 expected="the data the claim needs", holds=False, source=source)


def fig2_claims(ds: xr.Dataset, min_suppression_db: float = 1.0) -> list[Claim]:
    """Claim 1: the suppression domain lies behind the probe place for LSS, in front of it for HSS.

    Measured: at every suppressor level where some oscillator is suppressed by more than
    ``min_suppression_db``, the oscillator of strongest suppression; and the suppression just in front
    (j_p - 1) vs just behind (j_p + 1) the probe place, at the highest level.
    """
    jp = int(ds.probe_place)
    out = []
    top = float(ds.sup_db.max())
    for r in ds.sup_ratio.values:
        s = ds.suppression_db.sel(sup_ratio=r)
        active = s.min("oscillator") < -min_suppression_db
        strongest = s.idxmin("oscillator").where(active, drop=True).values.astype(int)
        lss = r < 1
        place = f"behind (j > {jp})" if lss else f"in front of (j < {jp})"
        ok_all = bool(np.all(strongest > jp)) if lss else bool(np.all(strongest < jp))
        rng = f"{int(strongest.min())}..{int(strongest.max())}" if strongest.size else "none"
        out.append(Claim(
            claim=f"Fig. 2{'A' if lss else 'B'} (r = {r:g}): suppression is strongest {place} the probe place",
            quantity=f"oscillators of strongest suppression over the levels with > {min_suppression_db:g} dB "
                     f"suppression (paper convention)",
            measured=rng, expected=f"all {'>' if lss else '<'} {jp}", holds=ok_all and strongest.size > 0,
            source="fig2"))
        near, other = ("behind", "in front") if lss else ("in front of", "behind")
        neighbours = (f"Fig. 2{'A' if lss else 'B'} (r = {r:g}): the oscillator just {near} the probe place is "
                      f"suppressed more than the one just {other}")
        if not {jp - 1, jp + 1} <= set(int(j) for j in s.oscillator.values):
            out.append(_not_measured(neighbours, ValueError(f"the probe place {jp} has no neighbour on one side"),
                                     "fig2"))
            continue
        front, behind = float(s.sel(oscillator=jp - 1, sup_db=top)), float(s.sel(oscillator=jp + 1, sup_db=top))
        out.append(Claim(
            claim=neighbours,
            quantity=f"10 log10(A_j/A_j,30dB) at {top:g} dB SPL, j = {jp - 1} minus j = {jp + 1} (dB)",
            measured=front - behind, expected="> 0" if lss else "< 0",
            holds=(front - behind > 0) if lss else (front - behind < 0), source="fig2"))
    return out


def _ordering_and_decay(a: xr.DataArray, fit_lo: float, fit_hi: float, fig: str, source: str) -> list[Claim]:
    """Closer ratios suppress more (per side); every HSS slope is shallower than every LSS slope."""
    top = float(a.sup_db.max())
    lev = a.sup_db.values
    ratios = [float(r) for r in a.sup_ratio.values]
    hss = sorted([r for r in ratios if r > 1])
    lss = sorted([r for r in ratios if r < 1], reverse=True)
    out = []
    for side, group in (("HSS", hss), ("LSS", lss)):
        if len(group) < 2:
            continue
        near, far = group[0], group[-1]
        d = float(a.sel(sup_ratio=near, sup_db=top) - a.sel(sup_ratio=far, sup_db=top))
        out.append(Claim(
            claim=f"{fig} ({side}): suppression is stronger when the suppressor is closer to the probe "
                  f"(r = {near:g} vs {far:g})",
            quantity=f"10 log10(A/A_30dB) at {top:g} dB SPL, r = {near:g} minus r = {far:g} (dB)",
            measured=d, expected="< 0", holds=d < 0, source=source))
    if hss and lss:
        try:
            slopes = {r: th.fit_slope_db(lev, a.sel(sup_ratio=r).values, fit_lo, fit_hi) for r in ratios}
        except ValueError as exc:  # too few levels in the fit range: say so instead of failing the report
            out.append(_not_measured(f"{fig}: the probe response decays much more slowly for HSS than LSS", exc,
                                     source))
            return out
        shallow_h, steep_h = max(slopes[r] for r in hss), min(slopes[r] for r in hss)
        shallow_l, steep_l = max(slopes[r] for r in lss), min(slopes[r] for r in lss)
        out.append(Claim(
            claim=f"{fig}: the probe response decays much more slowly with suppressor level for HSS than LSS",
            quantity=f"fitted slopes of 10 log10(A/A_30dB) over {fit_lo:g}-{fit_hi:g} dB SPL (dB/dB, paper "
                     f"convention; amplitude-dB (20 log10) slopes are twice these: HSS {2 * steep_h:.3f}.."
                     f"{2 * shallow_h:.3f}, LSS {2 * steep_l:.3f}..{2 * shallow_l:.3f})",
            measured=f"HSS {steep_h:.3f}..{shallow_h:.3f}, LSS {steep_l:.3f}..{shallow_l:.3f}",
            expected="every HSS slope shallower than every LSS slope", holds=steep_h > shallow_l, source=source))
    return out


def fig3_claims(ds: xr.Dataset, fit_lo: float = 80.0, fit_hi: float | None = None) -> list[Claim]:
    """Claims 2 and 3 at the probe place: closer ratios suppress more; HSS decays more slowly than LSS
    (Fig. 3A); the suppressor response grows differently for LSS and HSS (Fig. 3B). Paper convention."""
    fit_hi = float(ds.sup_db.max()) if fit_hi is None else fit_hi
    lev = ds.sup_db.values
    b = ds.sup_rel_db
    ratios = [float(r) for r in ds.sup_ratio.values]
    hss = [r for r in ratios if r > 1]
    lss = [r for r in ratios if r < 1]
    out = _ordering_and_decay(ds.probe_rel_db, fit_lo, fit_hi, "Fig. 3A", "fig3")
    if hss and lss:
        try:
            bs = {r: th.fit_slope_db(lev, b.sel(sup_ratio=r).values, float(lev.min()), 60.0) for r in ratios}
        except ValueError as exc:
            out.append(_not_measured("Fig. 3B: the suppressor response grows differently for LSS and HSS", exc,
                                     "fig3"))
            return out
        bh, bl = np.mean([bs[r] for r in hss]), np.mean([bs[r] for r in lss])
        out.append(Claim(
            claim="Fig. 3B: the suppressor response at the probe place grows differently for LSS and HSS "
                  "(LSS passes the suppressor linearly, HSS receives it compressed by the CF_sup oscillator)",
            quantity=f"mean fitted slope of 10 log10(B/B_30dB) over 30-60 dB SPL (dB/dB, paper convention; "
                     f"linear growth = 0.5, cube-root compression = 1/6; amplitude dB: LSS {2 * bl:.3f}, "
                     f"HSS {2 * bh:.3f})",
            measured=f"LSS {bl:.3f}, HSS {bh:.3f}", expected="LSS near 0.5, HSS well below it",
            holds=bool(abs(bl - 0.5) < 0.05 and bh < 0.35), source="fig3"))
    return out


#: Rhode & Cooper (1993): LSS suppression rate of the basilar-membrane response, about -0.9 dB/dB. Their
#: responses are in dB re displacement, i.e. the amplitude (20 log10) convention.
RHODE_COOPER_LSS_SLOPE = -0.9


def theory_claims(fig5_ds: xr.Dataset, fig3_ds: xr.Dataset | None = None, span_db: float = 20.0) -> list[Claim]:
    """Claim 4: the approximations' asymptotic slopes (-1 LSS, -1/3 HSS, paper convention), fitted over the
    top ``span_db`` of the theory levels, and the Rhode & Cooper comparison with its convention stated."""
    out = []
    slopes = {}
    for r in fig5_ds.sup_ratio.values:
        side = "LSS" if r < 1 else "HSS"
        s = th.asymptotic_slope(fig5_ds.sel(sup_ratio=r), "probe_approx", span_db)
        slopes[side] = s
        expect = th.THEORY_SLOPES[side]
        out.append(Claim(
            claim=f"Theory ({side}, r = {r:g}): the probe response decays asymptotically at "
                  f"{expect:.3g} dB/dB (paper convention)",
            quantity=f"fitted slope of 10 log10 A_probe (paper approximation) over {s['range'][0]:g}-"
                     f"{s['range'][1]:g} dB SPL; amplitude convention {s['amplitude']:.4f}",
            measured=s["paper"], expected=f"{expect:.4f} +- 0.01", holds=abs(s["paper"] - expect) <= 0.01,
            source="fig5"))
    if "LSS" in slopes:
        s = slopes["LSS"]
        out.append(Claim(
            claim="Theory: the LSS slope -1 is close to Rhode & Cooper's measured -0.9 dB/dB",
            quantity="theory LSS slope in the amplitude (20 log10) convention, which Rhode & Cooper's BM data use "
                     "(the paper's -1 is in 10 log10 and equals -2 in amplitude dB)",
            measured=s["amplitude"], expected=f"{RHODE_COOPER_LSS_SLOPE} +- 0.2",
            holds=abs(s["amplitude"] - RHODE_COOPER_LSS_SLOPE) <= 0.2, source="fig5"))
    if fig3_ds is not None:
        lev = fig3_ds.sup_db.values
        hi = float(lev.max())
        lo = max(float(lev.min()), hi - span_db)
        lss = [float(r) for r in fig3_ds.sup_ratio.values if r < 1]
        if lss and np.sum((lev >= lo) & (lev <= hi)) >= 2:
            vals = [th.fit_slope(lev, fig3_ds.probe_amplitude.sel(sup_ratio=r, oscillator=int(
                fig3_ds.attrs["probe_oscillator"])).values, lo, hi, "amplitude") for r in lss]
            out.append(Claim(
                claim="Full chain: the LSS suppression rate at the probe place compared with Rhode & Cooper's -0.9",
                quantity=f"fitted slope of 20 log10 A_5 over {lo:g}-{hi:g} dB SPL (amplitude convention), "
                         f"r = {', '.join(f'{r:g}' for r in lss)}",
                measured=", ".join(f"{v:.3f}" for v in vals), expected=f"{RHODE_COOPER_LSS_SLOPE} +- 0.2",
                holds=all(abs(v - RHODE_COOPER_LSS_SLOPE) <= 0.2 for v in vals), source="fig3"))
    return out


def theory_shape_claims(fig6_ds: xr.Dataset, fit_lo: float = 80.0) -> list[Claim]:
    """Paper Sec. IV: the two-oscillator curves reproduce Fig. 3A qualitatively (same ordering in r, HSS
    decaying more slowly than LSS), measured on the paper's approximations (Fig. 6)."""
    return _ordering_and_decay(fig6_ds.rel_approx, fit_lo, float(fig6_ds.sup_db.max()), "Fig. 6 (theory)", "fig6")


def faithful_range(comparison_ds: xr.Dataset, tolerance_db: float = 1.0) -> dict:
    """Per ratio, the suppressor level (dB SPL) up to which the exact two-mode solution and the paper's
    approximation stay within ``tolerance_db`` of the full chain's 10 log10(A/A_30dB)."""
    out = {}
    for r in comparison_ds.sup_ratio.values:
        row = {}
        for var in ("gap_exact_db", "gap_approx_db"):
            gap = np.abs(comparison_ds[var].sel(sup_ratio=r)).values
            bad = comparison_ds.sup_db.values[gap > tolerance_db]
            row[var] = float(bad.min()) if bad.size else None
        out[float(r)] = row
    return out


def dp_claims(dp_ds: xr.Dataset, lo: float = 0.0, hi: float = 20.0) -> list[Claim]:
    """Physiology (Robles et al. 1997): the 2f1-f2 product grows ~2 dB/dB with f1 and ~1 dB/dB with f2 at low
    levels, amplitude (20 log10) convention; fitted over [lo, hi] dB SPL at the probe place."""
    lev = dp_ds.level_db.values
    out = []
    for var, name, expect in (("dp_vs_f1", "f1", 2.0), ("dp_vs_f2", "f2", 1.0)):
        try:
            s = th.fit_slope(lev, dp_ds[var].values, lo, hi, "amplitude")
        except ValueError as exc:
            out.append(_not_measured(f"Physiology: 2f1-f2 growth with the {name} level", exc, "dp_growth"))
            continue
        out.append(Claim(
            claim=f"Physiology: the 2f1-f2 distortion product grows about {expect:g} dB/dB with the {name} level "
                  f"at low levels (Robles et al. 1997)",
            quantity=f"fitted slope of 20 log10|2f1-f2| at oscillator {dp_ds.attrs['probe_oscillator']} over "
                     f"{lo:g}-{hi:g} dB SPL, other primary at {dp_ds.attrs['fixed_db']:g} dB SPL, f2/f1 = "
                     f"{dp_ds.attrs['ratio']:g} (amplitude convention)",
            measured=s, expected=f"{expect:g} +- 0.1", holds=abs(s - expect) <= 0.1, source="dp_growth"))
    return out
