"""The paper's claims (docs/numerics.md Sec. 6), each measured on data just computed.

Every function returns a fixed list of :class:`Claim` (the statement, what was measured, the measured value, the
expected value, whether it holds), whatever the data: a claim the model, the range or a failed step cannot support
is reported "not measurable" with the reason, so "N of M hold" always has the same M. Every label is built from
the values used (reference level, probe oscillator, fit ranges and the number of levels fitted).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import xarray as xr

from .. import theory as th
from ..errors import InputError

NOT_MEASURABLE = "not measurable"


@dataclass(frozen=True)
class Claim:
    claim: str
    quantity: str
    measured: float | str
    expected: str
    holds: bool
    source: str

    @property
    def measurable(self) -> bool:
        return self.quantity != NOT_MEASURABLE

    def as_dict(self) -> dict:
        d = asdict(self)
        if isinstance(d["measured"], float | np.floating):
            d["measured"] = float(d["measured"])
        d["holds"] = bool(d["holds"])
        d["measurable"] = self.measurable
        return d


def not_measurable(claim: str, reason: object, source: str) -> Claim:
    return Claim(claim=claim, quantity=NOT_MEASURABLE, measured=f"n/a: {reason}",
                 expected="the data the claim needs", holds=False, source=source)


def _ref(ds: xr.Dataset | None) -> str:
    return f"{ds.attrs.get('reference_db', 30.0):g}" if ds is not None else "ref"


def _side(r: float) -> str:
    return "LSS" if r < 1 else "HSS"


def fig2_claims(ds: xr.Dataset | None, ratios=(0.125, 8.0), min_suppression_db: float = 1.0,
                missing: str = "Fig. 2 was not computed") -> list[Claim]:
    """Claim 1 (Fig. 2), per ratio: the suppression domain lies behind the probe place for LSS, in front of it
    for HSS (the oscillator of strongest suppression at every level with more than ``min_suppression_db``
    suppression), and the oscillator just in front of / behind the probe place is suppressed more than the other."""
    out = []
    for r in ratios:
        lss = r < 1
        tag = f"Fig. 2{'A' if lss else 'B'} (r = {r:g})"
        domain = f"{tag}: suppression is strongest {'behind' if lss else 'in front of'} the probe place"
        near, other = ("behind", "in front") if lss else ("in front of", "behind")
        neighbours = f"{tag}: the oscillator just {near} the probe place is suppressed more than the one just {other}"
        if ds is None or not np.any(np.isclose(ds.sup_ratio.values, r)):
            reason = missing if ds is None else f"r = {r:g} is not in the data"
            out += [not_measurable(domain, reason, "fig2"), not_measurable(neighbours, reason, "fig2")]
            continue
        jp = int(ds.probe_place)
        s = ds.probe_rel_db.sel(sup_ratio=r)
        ref = _ref(ds)
        active = s.min("oscillator") < -min_suppression_db
        strongest = s.idxmin("oscillator").where(active, drop=True).values.astype(int)
        ok_all = bool(np.all(strongest > jp)) if lss else bool(np.all(strongest < jp))
        rng = f"{int(strongest.min())}..{int(strongest.max())}" if strongest.size else "none"
        out.append(Claim(
            claim=f"{domain} (j {'>' if lss else '<'} {jp})",
            quantity=f"oscillators of strongest suppression over the levels with > {min_suppression_db:g} dB "
                     f"suppression (10 log10(A_j/A_j,{ref}dB), paper convention)",
            measured=rng, expected=f"all {'>' if lss else '<'} {jp}", holds=ok_all and strongest.size > 0,
            source="fig2"))
        if not {jp - 1, jp + 1} <= set(int(j) for j in s.oscillator.values):
            out.append(not_measurable(neighbours, f"the probe place {jp} has no neighbour on one side", "fig2"))
            continue
        top = float(ds.sup_db.max())
        front, behind = float(s.sel(oscillator=jp - 1, sup_db=top)), float(s.sel(oscillator=jp + 1, sup_db=top))
        out.append(Claim(
            claim=neighbours,
            quantity=f"10 log10(A_j/A_j,{ref}dB) at {top:g} dB SPL, j = {jp - 1} minus j = {jp + 1} (dB)",
            measured=front - behind, expected="> 0" if lss else "< 0",
            holds=(front - behind > 0) if lss else (front - behind < 0), source="fig2"))
    return out


def _ordering_and_decay(a: xr.DataArray | None, ratios, fit_lo: float, fit_hi: float | None, fig: str, source: str,
                        ref: str, missing: str) -> list[Claim]:
    """Closer ratios suppress more (per side); every HSS slope is shallower than every LSS slope."""
    hss = sorted(r for r in ratios if r > 1)
    lss = sorted((r for r in ratios if r < 1), reverse=True)
    decay = f"{fig}: the probe response decays much more slowly with suppressor level for HSS than LSS"
    out = []
    for side, group in (("HSS", hss), ("LSS", lss)):
        claim = f"{fig} ({side}): suppression is stronger when the suppressor is closer to the probe"
        if a is None:
            out.append(not_measurable(claim, missing, source))
            continue
        if len(group) < 2:
            out.append(not_measurable(claim, f"needs two {side} ratios, the data has {len(group)}", source))
            continue
        near, far = group[0], group[-1]
        top = float(a.sup_db.max())
        d = float(a.sel(sup_ratio=near, sup_db=top) - a.sel(sup_ratio=far, sup_db=top))
        out.append(Claim(
            claim=f"{claim} (r = {near:g} vs {far:g})",
            quantity=f"10 log10(A/A_{ref}dB) at {top:g} dB SPL, r = {near:g} minus r = {far:g} (dB)",
            measured=d, expected="< 0", holds=d < 0, source=source))
    if a is None or not (hss and lss):
        out.append(not_measurable(decay, missing if a is None else "needs both HSS and LSS ratios", source))
        return out
    lev = a.sup_db.values
    hi = float(lev.max()) if fit_hi is None else fit_hi
    try:
        fits = {r: th.fit_slope_db(lev, a.sel(sup_ratio=r).values, fit_lo, hi) for r in hss + lss}
    except InputError as exc:  # too few levels in the fit range: say so instead of failing the report
        out.append(not_measurable(decay, exc, source))
        return out
    slopes = {r: f["slope"] for r, f in fits.items()}
    used = fits[hss[0]]
    shallow_h, steep_h = max(slopes[r] for r in hss), min(slopes[r] for r in hss)
    shallow_l, steep_l = max(slopes[r] for r in lss), min(slopes[r] for r in lss)
    out.append(Claim(
        claim=decay,
        quantity=f"fitted slopes of 10 log10(A/A_{ref}dB) over {used['range'][0]:g}-{used['range'][1]:g} dB SPL "
                 f"({used['n_points']} levels; dB/dB, paper convention; amplitude-dB (20 log10) slopes are twice "
                 f"these: HSS {2 * steep_h:.3f}..{2 * shallow_h:.3f}, LSS {2 * steep_l:.3f}..{2 * shallow_l:.3f})",
        measured=f"HSS {steep_h:.3f}..{shallow_h:.3f}, LSS {steep_l:.3f}..{shallow_l:.3f}",
        expected="every HSS slope shallower than every LSS slope", holds=steep_h > shallow_l, source=source))
    return out


def fig3_claims(ds: xr.Dataset | None, ratios=(8.0, 4.0, 0.25, 0.125), fit_lo: float = 80.0,
                fit_hi: float | None = None, b_fit_hi: float = 60.0,
                missing: str = "Fig. 3 was not computed") -> list[Claim]:
    """Claims 2 and 3 at the probe place: closer ratios suppress more; HSS decays more slowly than LSS
    (Fig. 3A); the suppressor response grows differently for LSS and HSS (Fig. 3B). Paper convention."""
    out = _ordering_and_decay(None if ds is None else ds.probe_rel_db, ratios, fit_lo, fit_hi, "Fig. 3A", "fig3",
                              _ref(ds), missing)
    claim = "Fig. 3B: the suppressor response at the probe place grows differently for LSS and HSS"
    hss = [r for r in ratios if r > 1]
    lss = [r for r in ratios if r < 1]
    if ds is None or not (hss and lss):
        return out + [not_measurable(claim, missing if ds is None else "needs both HSS and LSS ratios", "fig3")]
    lev = ds.sup_db.values
    try:
        fits = {r: th.fit_slope_db(lev, ds.sup_rel_db.sel(sup_ratio=r).values, float(lev.min()), b_fit_hi)
                for r in ratios}
    except InputError as exc:
        return out + [not_measurable(claim, exc, "fig3")]
    bh, bl = np.mean([fits[r]["slope"] for r in hss]), np.mean([fits[r]["slope"] for r in lss])
    lo, hi = fits[ratios[0]]["range"]
    out.append(Claim(
        claim=f"{claim} (LSS passes the suppressor linearly, HSS receives it compressed by the CF_sup oscillator)",
        quantity=f"mean fitted slope of 10 log10(B/B_{_ref(ds)}dB) at oscillator {ds.attrs['probe_oscillator']} over "
                 f"{lo:g}-{hi:g} dB SPL ({fits[ratios[0]]['n_points']} levels; dB/dB, paper convention; linear growth "
                 f"= 0.5, cube-root compression = 1/6; amplitude dB: LSS {2 * bl:.3f}, HSS {2 * bh:.3f})",
        measured=f"LSS {bl:.3f}, HSS {bh:.3f}", expected="LSS within 0.05 of 0.5, HSS below 0.35",
        holds=bool(abs(bl - 0.5) < 0.05 and bh < 0.35), source="fig3"))
    return out


#: Rhode & Cooper (1993): LSS suppression rate of the basilar-membrane response, about -0.9 dB/dB. Their
#: responses are in dB re displacement, i.e. the amplitude (20 log10) convention.
RHODE_COOPER_LSS_SLOPE = -0.9


def theory_claims(fig5_ds: xr.Dataset | None, fig3_ds: xr.Dataset | None = None, span_db: float = 20.0,
                  missing: str = "the theory step was not computed",
                  missing_chain: str = "Fig. 3 was not computed") -> list[Claim]:
    """Claim 4: the approximations' asymptotic slopes (-1 LSS, -1/3 HSS, paper convention), fitted over the
    top ``span_db`` of the theory levels; the Rhode & Cooper comparison (amplitude convention) for the theory and
    for the full chain."""
    out = []
    slopes = {}
    for side in ("LSS", "HSS"):
        expect = th.THEORY_SLOPES[side]
        claim = f"Theory ({side}): the probe response decays asymptotically at {expect:.3g} dB/dB (paper convention)"
        rs = [] if fig5_ds is None else [float(r) for r in fig5_ds.sup_ratio.values if _side(r) == side]
        if not rs:
            out.append(not_measurable(claim, missing if fig5_ds is None else f"no {side} ratio", "fig5"))
            continue
        s = th.asymptotic_slope(fig5_ds.sel(sup_ratio=rs[0]), "probe_approx", span_db)
        slopes[side] = s
        out.append(Claim(
            claim=f"{claim}, r = {rs[0]:g}",
            quantity=f"fitted slope of 10 log10 A_probe (paper approximation) over {s['range'][0]:g}-"
                     f"{s['range'][1]:g} dB SPL ({s['n_points']} levels); amplitude convention {s['amplitude']:.4f}",
            measured=s["paper"], expected=f"{expect:.4f} +- 0.01", holds=abs(s["paper"] - expect) <= 0.01,
            source="fig5"))
    rc = "Theory: the LSS slope -1 is close to Rhode & Cooper's measured -0.9 dB/dB"
    if "LSS" in slopes:
        s = slopes["LSS"]
        out.append(Claim(
            claim=rc,
            quantity="theory LSS slope in the amplitude (20 log10) convention, which Rhode & Cooper's BM data use "
                     "(the paper's -1 is in 10 log10 and equals -2 in amplitude dB)",
            measured=s["amplitude"], expected=f"{RHODE_COOPER_LSS_SLOPE} +- 0.2",
            holds=abs(s["amplitude"] - RHODE_COOPER_LSS_SLOPE) <= 0.2, source="fig5"))
    else:
        out.append(not_measurable(rc, missing if fig5_ds is None else "no LSS ratio", "fig5"))
    chain = "Full chain: the LSS suppression rate at the probe place is close to Rhode & Cooper's -0.9 dB/dB"
    lss = [] if fig3_ds is None else [float(r) for r in fig3_ds.sup_ratio.values if r < 1]
    if not lss:
        return out + [not_measurable(chain, missing_chain if fig3_ds is None else "no LSS ratio", "fig3")]
    lev = fig3_ds.sup_db.values
    hi = float(lev.max())
    j = int(fig3_ds.attrs["probe_oscillator"])
    try:
        fits = [th.fit_slope(lev, fig3_ds.probe_amplitude.sel(sup_ratio=r, oscillator=j).values,
                             max(float(lev.min()), hi - span_db), hi, "amplitude") for r in lss]
    except InputError as exc:
        return out + [not_measurable(chain, exc, "fig3")]
    vals = [f["slope"] for f in fits]
    out.append(Claim(
        claim=chain,
        quantity=f"fitted slope of 20 log10 A_{j} over {fits[0]['range'][0]:g}-{fits[0]['range'][1]:g} dB SPL "
                 f"({fits[0]['n_points']} levels; amplitude convention), r = {', '.join(f'{r:g}' for r in lss)}",
        measured=", ".join(f"{v:.3f}" for v in vals), expected=f"{RHODE_COOPER_LSS_SLOPE} +- 0.2",
        holds=all(abs(v - RHODE_COOPER_LSS_SLOPE) <= 0.2 for v in vals), source="fig3"))
    return out


def theory_shape_claims(fig6_ds: xr.Dataset | None, ratios=(8.0, 4.0, 0.25, 0.125), fit_lo: float = 80.0,
                        missing: str = "the theory step was not computed") -> list[Claim]:
    """Paper Sec. IV: the two-oscillator curves reproduce Fig. 3A qualitatively (same ordering in r, HSS
    decaying more slowly than LSS), measured on the paper's approximations (Fig. 6)."""
    return _ordering_and_decay(None if fig6_ds is None else fig6_ds.rel_approx, ratios, fit_lo, None,
                               "Fig. 6 (theory)", "fig6", _ref(fig6_ds), missing)


def faithful_range(comparison_ds: xr.Dataset, tolerance_db: float = 1.0) -> dict:
    """Per ratio, the lowest suppressor level (dB SPL) at which the exact two-mode solution or the paper's
    approximation departs from the full chain's 10 log10(A/A_ref) by more than ``tolerance_db`` (a NaN gap, a
    failed point, counts as departed); None where it never does."""
    out = {}
    for r in comparison_ds.sup_ratio.values:
        row = {}
        for var in ("gap_exact_db", "gap_approx_db"):
            gap = np.abs(comparison_ds[var].sel(sup_ratio=r)).values
            bad = comparison_ds.sup_db.values[~(gap <= tolerance_db)]
            row[var] = float(bad.min()) if bad.size else None
        out[float(r)] = row
    return out


def dp_claims(dp_ds: xr.Dataset | None, lo: float = 0.0, hi: float = 20.0,
              missing: str = "the distortion-product step was not computed") -> list[Claim]:
    """Physiology (Robles et al. 1997): the 2f1-f2 product grows ~2 dB/dB with f1 and ~1 dB/dB with f2 at low
    levels, amplitude (20 log10) convention; fitted over [lo, hi] dB SPL at the probe place."""
    out = []
    for var, name, expect in (("dp_vs_f1", "f1", 2.0), ("dp_vs_f2", "f2", 1.0)):
        claim = (f"Physiology: the 2f1-f2 distortion product grows about {expect:g} dB/dB with the {name} level "
                 f"at low levels (Robles et al. 1997)")
        if dp_ds is None:
            out.append(not_measurable(claim, missing, "dp_growth"))
            continue
        try:
            s = th.fit_slope(dp_ds.level_db.values, dp_ds[var].values, lo, hi, "amplitude")
        except InputError as exc:
            out.append(not_measurable(claim, exc, "dp_growth"))
            continue
        out.append(Claim(
            claim=claim,
            quantity=f"fitted slope of 20 log10|2f1-f2| at oscillator {dp_ds.attrs['probe_oscillator']} over "
                     f"{s['range'][0]:g}-{s['range'][1]:g} dB SPL ({s['n_points']} levels), other primary at "
                     f"{dp_ds.attrs['fixed_db']:g} dB SPL, f2/f1 = {dp_ds.attrs['ratio']:g} (amplitude convention)",
            measured=s["slope"], expected=f"{expect:g} +- 0.1", holds=abs(s["slope"] - expect) <= 0.1,
            source="dp_growth"))
    return out


def all_claims(res: dict, missing: dict) -> list[Claim]:
    """Every claim of the report from the results of a ``reproduce`` run (``missing[name]`` says why a result is
    absent)."""
    def why(name):
        return missing.get(name, f"{name} was not computed")

    return (fig2_claims(res.get("fig2"), missing=why("fig2"))
            + fig3_claims(res.get("fig3"), missing=why("fig3"))
            + theory_claims(res.get("fig5"), res.get("fig3"), missing=why("theory"), missing_chain=why("fig3"))
            + theory_shape_claims(res.get("fig6"), missing=why("theory"))
            + dp_claims(res.get("dp_growth"), missing=why("dp_growth")))


def findings_markdown(found: list[Claim]) -> str:
    """The summary the README quotes: one line per claim with its verdict and measured value, the failing ones
    with what was measured (generated, so that it can never disagree with ``claims.json``)."""
    held = sum(c.holds for c in found)
    unmeasurable = sum(not c.measurable for c in found)
    lines = [f"{held} of {len(found)} claims hold on the computed data"
             + (f" ({unmeasurable} not measurable)" if unmeasurable else "") + ":", ""]
    for c in found:
        verdict = "holds" if c.holds else ("not measurable" if not c.measurable else "**does not hold**")
        line = f"- {verdict}: {c.claim}; measured {_fmt(c.measured)}, expected {c.expected}"
        if c.measurable and not c.holds:
            line += f" ({c.quantity})"
        lines.append(line + ".")
    return "\n".join(lines) + "\n"


def _fmt(v) -> str:
    return f"{v:.4g}" if isinstance(v, float | np.floating) else str(v)
