"""The documentation against the code: the generated reference is current, the README stays a
product page, links resolve, nothing points outside the repository, and every probe says how to
run it and what its positive control is."""

import importlib.util
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
PROBES = sorted(p for p in (ROOT / "scripts" / "probes").glob("*.py") if p.name != "common.py")


def _gen_reference():
    spec = importlib.util.spec_from_file_location(
        "gen_reference", ROOT / "scripts/gen_reference.py"
    )
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_reference_is_generated_from_the_current_code() -> None:
    fresh = _gen_reference().render()
    on_disk = (ROOT / "docs" / "reference.md").read_text()
    assert on_disk == fresh, "docs/reference.md is stale: run `python scripts/gen_reference.py`"


def test_the_reference_lists_every_config_key_with_its_docstring() -> None:
    from vaimitate.config import EvalConfig, FitConfig

    gen = _gen_reference()
    text = gen.render()
    for cls, prefix in ((FitConfig, ""), (EvalConfig, "")):
        docs = gen.field_docs(cls)
        for name in docs:
            assert f"`{prefix}{name}" in text, name
        assert docs, cls  # the docstrings were found at all


def test_the_readme_is_a_product_page() -> None:
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 250
    assert len(text) <= 25_000
    assert "round " not in text.lower(), "research history goes to docs/nav-study.md"


def test_no_document_points_outside_the_repository() -> None:
    for doc in DOCS:
        text = doc.read_text()
        assert "DESIGN.md" not in text and "../shared" not in text, doc


def test_relative_links_resolve() -> None:
    link = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")
    for doc in DOCS:
        for target in link.findall(doc.read_text()):
            if "://" in target or target.startswith("mailto:"):
                continue
            assert (doc.parent / target).exists(), f"{doc.name}: {target}"


def test_every_setting_the_product_docs_name_exists() -> None:
    """``--set KEY=V`` and ``nav.KEY=`` in the README, results, design and the study script name
    keys of today's configs (the research log quotes old keys with their commit, and is not
    checked)."""
    from vaimitate import config as C

    named = re.compile(r"--set[ =]+([a-z_][a-z_.]*)=|PART=\w+|\b(nav\.[a-z_.]*[a-z_])=")
    classes = (C.FitConfig, C.EvalConfig, C.CollectConfig)
    files = ["README.md", "docs/results.md", "docs/design.md"]
    files += ["scripts/nav_study", "scripts/quickstart", "scripts/reproduce"]
    for name in files:
        for m in named.finditer((ROOT / name).read_text()):
            key = m.group(1) or m.group(2)
            if not key or key == "key":  # the generic `--set key=value`
                continue
            known = False
            for cls in classes:
                try:
                    C.from_dict(cls, C.parse_overrides([f"{key}=0"]))
                    known = True
                except C.ConfigError as e:
                    known = known or "unknown config key" not in str(e)
            assert known, f"{name}: `{key}` is not a config key (see docs/reference.md)"


def test_probes_are_few_and_each_says_how_to_run_it_and_its_control() -> None:
    assert 0 < len(PROBES) <= 12
    for probe in PROBES:
        head = probe.read_text().split('"""')[1]
        assert "python scripts/probes/" in head or f"python {probe.name}" in head, probe.name
        assert "positive control" in head.lower(), probe.name
