"""The README's Python tour runs as written, and its findings are those of the default reproduction."""

import json
import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
DOCS = README.parent / "docs"


def test_readme_python_tour_runs(tmp_path, monkeypatch, capsys):
    """The README's short tour and the documentation's full one run as written."""
    text = README.read_text() + (DOCS / "tour.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) >= 2, "README or docs/tour.md has no python block"
    monkeypatch.chdir(tmp_path)
    for code in blocks:
        exec(compile(code, "README.md", "exec"), {})
    assert (tmp_path / "fig3.png").stat().st_size > 10_000
    from hopfcochlea.io import open_dataset

    heard = open_dataset(tmp_path / "tone.nc")  # the tour's streamed file: the whole sound, every oscillator
    assert heard.sizes["oscillator"] == 100 and heard.sizes["time"] == 4410 and heard.attrs["source"] == "tone.wav"
    out = capsys.readouterr().out.splitlines()
    hb, time = (line for line in out if line.startswith(("hb ", "time ")))
    assert hb.endswith("none") and time.endswith("none")  # both methods, the same code, no problem


def test_readme_findings_are_the_default_reproduction(tmp_path, capsys):
    """The block between the findings markers is ``claims.findings_markdown`` of a default ``reproduce``."""
    from hopfcochlea.cli import main
    from hopfcochlea.experiments.claims import Claim, findings_markdown

    with pytest.raises(SystemExit) as info:
        main(["reproduce", "--out", str(tmp_path)])
    assert info.value.code == 0
    recs = json.loads((tmp_path / "claims.json").read_text())
    found = [Claim(**{k: v for k, v in r.items() if k != "measurable"}) for r in recs]
    page = (DOCS / "reproduction.md").read_text()
    block = re.search(r"<!-- findings:start -->\n(.*?)<!-- findings:end -->", page, flags=re.S)
    assert block is not None
    assert block.group(1) == findings_markdown(found), "regenerate docs/reproduction.md's findings from claims.json"
    assert findings_markdown(found).splitlines()[0].rstrip(":") + "." in README.read_text()  # the README's count
    assert "all of the paper's" not in README.read_text().lower()


def test_example_runs(tmp_path):
    import runpy
    import sys

    path = README.parent / "examples" / "custom_cochlea.py"
    argv = sys.argv
    sys.argv = [str(path), str(tmp_path / "ex.nc")]
    try:
        runpy.run_path(str(path), run_name="__main__")
    finally:
        sys.argv = argv
    from hopfcochlea.io import open_dataset

    ds = open_dataset(tmp_path / "ex.nc")
    assert ds.probe_amplitude.dims == ("sup_ratio", "sup_db", "oscillator") and bool(ds.converged.all())


def test_readme_table_of_the_listen_default_cochlea():
    """The README's gain and I/O table of the default ``listen`` cochlea, recomputed with the exact cascade."""
    import numpy as np

    from hopfcochlea import Cochlea, single_tone_response

    c = Cochlea.greenwood(100, chains=10)
    rows = re.findall(r"\| (\d+) Hz \| oscillator (\d+) \(([\d.]+) Hz\) \| ([\d.]+) dB \| ([\d.]+) dB/dB \|",
                      (DOCS / "cli.md").read_text())
    assert len(rows) == 3
    lev = np.array([40.0, 50.0, 60.0])
    for tone, osc, cf, gain, slope in rows:
        j = int(np.argmin(np.abs(np.log(c.cf_hz / float(tone)))))
        assert j + 1 == int(osc) and round(float(c.cf_hz[j]), 1) == float(cf)
        assert round(float(c.small_signal_gain(c.cf_hz[j]).gain_db.values[0, j]), 1) == float(gain)
        a = single_tone_response(c, freq_hz=float(c.cf_hz[j]), level_db=lev).amplitude.values[:, j]
        assert round(float(np.polyfit(lev, 20 * np.log10(a), 1)[0]), 3) == float(slope)


def _block(name: str) -> str:
    """The block between the ``name`` markers, the same wherever the README and the docs pages hold it."""
    found = [m.group(1) for p in [README, *sorted(DOCS.glob("*.md"))]
             for m in re.finditer(rf"<!-- {name}:start -->\n(.*?)\n<!-- {name}:end -->", p.read_text(), flags=re.S)]
    assert found and len(set(found)) == 1, name
    return found[0]


def test_readme_robustness_block_is_the_example_study(tmp_path):
    """The README's robustness lines are ``examples/robustness.py``'s summary of its sweep, run here; the store
    holds every task and the figure is drawn."""
    import sys

    sys.path.insert(0, str(README.parent / "examples"))
    try:
        import robustness
    finally:
        sys.path.pop(0)
    res = robustness.main(tmp_path)
    assert res.sizes == {"mu": 8, "gamma": 4}
    assert _block("robustness") == robustness.summary(res)
    assert (tmp_path / "robustness.png").stat().st_size > 20_000


def test_corpus_example_runs(tmp_path):
    """Four sounds x two levels through the Greenwood cochlea: every cochleagram written (each one equals
    ``hopfcochlea.run`` on its file: tests/test_sweep.py)."""
    import sys

    import numpy as np

    sys.path.insert(0, str(README.parent / "examples"))
    try:
        import corpus
    finally:
        sys.path.pop(0)
    ds = corpus.main(tmp_path)
    assert ds.envelope_db.dims == ("file", "level_db", "time", "oscillator") and ds.sizes["file"] == 4
    assert bool(ds.done.all()) and set(np.unique(ds.task_status.values)) == {1}
    assert (tmp_path / "corpus.png").stat().st_size > 50_000

