"""The README's Python tour runs as written, and its findings are those of the default reproduction."""

import json
import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_tour_runs(tmp_path, monkeypatch, capsys):
    text = README.read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "README has no python block"
    monkeypatch.chdir(tmp_path)
    for code in blocks:
        exec(compile(code, "README.md", "exec"), {})
    assert (tmp_path / "fig3.png").stat().st_size > 10_000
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
    block = re.search(r"<!-- findings:start -->\n(.*?)<!-- findings:end -->", README.read_text(), flags=re.S)
    assert block is not None
    assert block.group(1) == findings_markdown(found), "regenerate the README's findings from claims.json"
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
