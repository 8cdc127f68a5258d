"""The paper's claims (DESIGN Sec. 6), each measured on data just computed.

Every function returns a list of :class:`Claim`: the statement, what was measured, the measured value,
the expected value and whether it holds. Nothing here is typed in: change the model and the numbers move.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import xarray as xr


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


def fit_slope(x: np.ndarray, y: np.ndarray, lo: float, hi: float) -> float:
    """Least-squares slope of y(x) over lo <= x <= hi (dB/dB)."""
    m = (x >= lo) & (x <= hi) & np.isfinite(y)
    if m.sum() < 2:
        raise ValueError(f"slope fit: fewer than two levels in [{lo:g}, {hi:g}] dB SPL")
    return float(np.polyfit(x[m], y[m], 1)[0])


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
        front, behind = float(s.sel(oscillator=jp - 1, sup_db=top)), float(s.sel(oscillator=jp + 1, sup_db=top))
        rng = f"{int(strongest.min())}..{int(strongest.max())}" if strongest.size else "none"
        out.append(Claim(
            claim=f"Fig. 2{'A' if lss else 'B'} (r = {r:g}): suppression is strongest {place} the probe place",
            quantity=f"oscillators of strongest suppression over the levels with > {min_suppression_db:g} dB "
                     f"suppression (paper convention)",
            measured=rng, expected=f"all {'>' if lss else '<'} {jp}", holds=ok_all and strongest.size > 0,
            source="fig2"))
        out.append(Claim(
            claim=f"Fig. 2{'A' if lss else 'B'} (r = {r:g}): the oscillator just {'behind' if lss else 'in front of'}"
                  f" the probe place is suppressed more than the one just {'in front' if lss else 'behind'}",
            quantity=f"10 log10(A_j/A_j,30dB) at {top:g} dB SPL, j = {jp - 1} minus j = {jp + 1} (dB)",
            measured=front - behind, expected="> 0" if lss else "< 0",
            holds=(front - behind > 0) if lss else (front - behind < 0), source="fig2"))
    return out


def fig3_claims(ds: xr.Dataset, fit_lo: float = 80.0, fit_hi: float | None = None) -> list[Claim]:
    """Claims 2 and 3 at the probe place: closer ratios suppress more; HSS decays more slowly than LSS;
    the suppressor response grows differently (fitted slopes, paper convention and amplitude dB)."""
    fit_hi = float(ds.sup_db.max()) if fit_hi is None else fit_hi
    top = float(ds.sup_db.max())
    lev = ds.sup_db.values
    a = ds.probe_rel_db
    b = ds.sup_rel_db
    ratios = [float(r) for r in ds.sup_ratio.values]
    out = []
    hss = sorted([r for r in ratios if r > 1])
    lss = sorted([r for r in ratios if r < 1], reverse=True)
    for side, group in (("HSS", hss), ("LSS", lss)):
        if len(group) < 2:
            continue
        near, far = group[0], group[-1]
        d = float(a.sel(sup_ratio=near, sup_db=top) - a.sel(sup_ratio=far, sup_db=top))
        out.append(Claim(
            claim=f"Fig. 3A ({side}): suppression is stronger when the suppressor is closer to the probe "
                  f"(r = {near:g} vs {far:g})",
            quantity=f"10 log10(A/A_30dB) at {top:g} dB SPL, r = {near:g} minus r = {far:g} (dB)",
            measured=d, expected="< 0", holds=d < 0, source="fig3"))
    slopes = {r: fit_slope(lev, a.sel(sup_ratio=r).values, fit_lo, fit_hi) for r in ratios}
    if hss and lss:
        s_h = max(slopes[r] for r in hss)
        s_l = min(slopes[r] for r in lss)
        shallow_h = min(slopes[r] for r in hss)
        steep_l = max(slopes[r] for r in lss)
        out.append(Claim(
            claim="Fig. 3A: the probe response decays much more slowly with suppressor level for HSS than LSS",
            quantity=f"fitted slopes of 10 log10(A/A_30dB) over {fit_lo:g}-{fit_hi:g} dB SPL (dB/dB, paper "
                     f"convention): steepest HSS / shallowest LSS",
            measured=f"HSS {shallow_h:.3f}..{s_h:.3f}, LSS {s_l:.3f}..{steep_l:.3f}",
            expected="every HSS slope shallower than every LSS slope", holds=shallow_h > steep_l, source="fig3"))
        bs = {r: fit_slope(lev, b.sel(sup_ratio=r).values, ds.sup_db.values.min(), 60.0) for r in ratios}
        bh, bl = np.mean([bs[r] for r in hss]), np.mean([bs[r] for r in lss])
        out.append(Claim(
            claim="Fig. 3B: the suppressor response at the probe place grows differently for LSS and HSS "
                  "(LSS passes the suppressor linearly, HSS receives it compressed by the CF_sup oscillator)",
            quantity="mean fitted slope of 10 log10(B/B_30dB) over 30-60 dB SPL (dB/dB, paper convention; "
                     "linear growth = 0.5, cube-root compression = 1/6)",
            measured=f"LSS {bl:.3f}, HSS {bh:.3f}", expected="LSS near 0.5, HSS well below it",
            holds=bool(abs(bl - 0.5) < 0.05 and bh < 0.35), source="fig3"))
    return out
