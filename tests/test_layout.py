"""The package's layout (docs/layout): rooms by concept, arrows downward. Drawn from the source's own relative
imports (every one, including those inside functions): no import circle, no import from a lower floor to a
higher one, at most 16 modules at the top level."""

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"

#: Floors, lowest first: a module may import only from its own floor or below.
FLOORS = [
    ("_version", "errors", "status", "units"),
    ("model", "linear", "stimulus"),
    ("solvers",),
    ("dataset", "io"),
    ("steady", "exact", "theory"),
    ("protocols", "sound"),
    ("experiments", "sweep"),
    ("cli",),
]


def _modules() -> dict[str, Path]:
    out = {}
    for p in (SRC / "hopfcochlea").rglob("*.py"):
        name = ".".join(p.relative_to(SRC).with_suffix("").parts)
        out[name.removesuffix(".__init__")] = p
    return out


def _edges() -> dict[str, set[str]]:
    mods = _modules()
    edges = {m: set() for m in mods}
    for m, p in mods.items():
        package = m if p.name == "__init__.py" else m.rsplit(".", 1)[0]
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level:
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
                hits = [f"{target}.{a.name}" for a in node.names if f"{target}.{a.name}" in mods]
                edges[m].update(h for h in (hits or ([target] if target in mods else [])) if h != m)
    return edges


def _floor(module: str) -> int | None:
    parts = module.split(".")
    if len(parts) < 2:
        return None  # the package itself: its public names, imported on first use
    for k, names in enumerate(FLOORS):
        if parts[1] in names:
            return k
    raise AssertionError(f"{module}: on no floor (add it to FLOORS)")


def test_no_import_circle():
    edges = _edges()
    seen, stack, cycles = {}, [], []

    def visit(v):
        seen[v] = "open"
        stack.append(v)
        for w in sorted(edges[v]):
            if seen.get(w) == "open":
                cycles.append(stack[stack.index(w):] + [w])
            elif w not in seen:
                visit(w)
        stack.pop()
        seen[v] = "done"

    for v in sorted(edges):
        if v not in seen:
            visit(v)
    assert cycles == []


def test_imports_run_downward():
    upward = [(m, t) for m, ts in _edges().items() for t in ts
              if _floor(m) is not None and _floor(t) is not None and _floor(t) > _floor(m)]
    assert upward == []


def test_at_most_16_top_level_modules():
    top = [p for p in (SRC / "hopfcochlea").glob("*.py")]
    assert len(top) <= 16, sorted(p.name for p in top)
