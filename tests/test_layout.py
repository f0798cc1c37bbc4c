"""The pipeline runs one way: models <- design <- verify."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FORBIDDEN = {"models": {"design", "verify"}, "design": {"verify"}, "verify": set()}


def imported_packages(path):
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module.split(".")[0]


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_imports_follow_the_pipeline(package):
    sources = sorted((ROOT / package).rglob("*.py"))
    assert sources, f"{package}/ holds no Python files"
    for source in sources:
        wrong = FORBIDDEN[package] & set(imported_packages(source))
        assert not wrong, f"{source.relative_to(ROOT)} imports {sorted(wrong)}"


def test_the_scanner_sees_a_forbidden_import(tmp_path):
    source = tmp_path / "bad.py"
    source.write_text("import numpy\nfrom verify.simulate import simulate\n")
    assert set(imported_packages(source)) == {"numpy", "verify"}
