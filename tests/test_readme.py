"""The README's Python tour runs as written (keeps the README true)."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_tour_runs(tmp_path, monkeypatch):
    text = README.read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "README has no python block"
    monkeypatch.chdir(tmp_path)
    for code in blocks:
        exec(compile(code, "README.md", "exec"), {})
    assert (tmp_path / "fig3.png").stat().st_size > 10_000


def test_readme_commands_are_the_two_advertised():
    text = README.read_text()
    assert "hopfcochlea reproduce --out figures" in text
    assert "pytest -n 2 tests" in text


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
