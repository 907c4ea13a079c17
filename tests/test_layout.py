"""The package layout is the flow: imports run one way, and a pre-move checkpoint still loads."""

from __future__ import annotations

import ast
from pathlib import Path

import torch

from vaimitate.learn.checkpoint import load_system

PKG = Path(__file__).resolve().parents[1] / "vaimitate"
# cli -> navigate -> learn -> {models, data} -> sim, config under everything
RANK = {"config": 0, "sim": 1, "data": 2, "models": 2, "learn": 3, "navigate": 4, "cli": 5}
FIXTURE = Path(__file__).parent / "fixtures" / "pre-move-ours-d8.ckpt"


def _layer(module: str) -> str | None:
    """'vaimitate.learn.fit' -> 'learn'; None for the package root and non-vaimitate modules."""
    parts = module.split(".")
    if parts[0] != "vaimitate" or len(parts) < 2:
        return None
    return parts[1] if parts[1] in RANK else None


def _imports(path: Path) -> set[str]:
    """Every vaimitate module a file imports, at top level or inside functions."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return {m for m in out if m.startswith("vaimitate")}


def _rank_of(layer: str) -> int:
    return RANK[layer]


def test_imports_run_one_way() -> None:
    bad = []
    for path in PKG.rglob("*.py"):
        rel = path.relative_to(PKG.parent).with_suffix("")
        own = _layer(".".join(rel.parts))
        if own is None:
            continue
        for mod in _imports(path):
            other = _layer(mod)
            if other is None or other == own:
                continue
            # a lower layer may never import a higher one, and data and models stay apart
            if _rank_of(other) >= _rank_of(own):
                bad.append(f"{rel} imports {mod}")
    assert not bad, "imports against the flow:\n" + "\n".join(sorted(bad))


def test_nothing_imports_cli_and_sim_never_imports_torch() -> None:
    for path in PKG.rglob("*.py"):
        mods = _imports(path)
        assert path.name == "__main__.py" or "vaimitate.cli" not in mods, path
        if path.parent.name == "sim":
            tree = ast.parse(path.read_text())
            names = {
                a.name.split(".")[0]
                for n in ast.walk(tree)
                if isinstance(n, ast.Import)
                for a in n.names
            }
            names |= {
                n.module.split(".")[0]
                for n in ast.walk(tree)
                if isinstance(n, ast.ImportFrom) and n.module
            }
            assert "torch" not in names, path


def test_the_layer_check_can_fail() -> None:
    """Positive control: the rule flags a lower layer importing a higher one."""
    assert _rank_of(_layer("vaimitate.navigate.evaluate")) >= _rank_of(_layer("vaimitate.learn"))
    assert _rank_of(_layer("vaimitate.data.frames")) >= _rank_of(_layer("vaimitate.models"))


def test_a_checkpoint_from_before_the_move_loads() -> None:
    """tests/fixtures/pre-move-ours-d8.ckpt: a 1-epoch tiny Ours fit (dim 8) written by the flat
    layout (vaimitate/system.py, train.py) before the learn/ and navigate/ packages existed."""
    system = load_system(FIXTURE)
    assert system.cfg.dim == 8 and system.cfg.model == "ours"
    obs = torch.zeros(2, 1, 42, 42, dtype=torch.uint8)
    assert system.encode(obs).shape == (2, 8)
    assert float(system.stop_threshold) > 0
