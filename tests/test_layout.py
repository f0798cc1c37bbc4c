"""The house rules: the pipeline runs one way, privates stay private, every package installs."""

import ast
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ("models", "design", "verify")
FORBIDDEN = {"models": {"design", "verify"}, "design": {"verify"}, "verify": set()}


def imported_layers(path):
    """The layers (models, design, verify) a source file imports, by their aff. names."""
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        else:
            continue
        for name in names:
            parts = name.split(".")
            if parts[0] in LAYERS:
                yield f"top-level {parts[0]}"      # the old, un-namespaced import
            elif parts[0] == "aff" and len(parts) > 1:
                yield parts[1]


def private_reads(path):
    """Places where a source file reads a private name that is not its own.

    A private name is one with a single leading underscore. It may be read as
    ``self._x`` or ``cls._x``, but not imported from another module nor read
    as an attribute of any other object.
    """
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            for alias in node.names:
                if alias.name.startswith("_") and not alias.name.startswith("__"):
                    yield f"line {node.lineno}: imports {node.module}.{alias.name}"
        elif (isinstance(node, ast.Attribute) and node.attr.startswith("_")
              and not node.attr.startswith("__")
              and not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"))):
            yield f"line {node.lineno}: reads {ast.unparse(node)}"


def sources(*folders):
    return sorted(path for folder in folders for path in (ROOT / folder).rglob("*.py"))


@pytest.mark.parametrize("layer", LAYERS)
def test_imports_follow_the_pipeline(layer):
    found = sources(layer)
    assert found, f"{layer}/ holds no Python files"
    for source in found:
        imported = set(imported_layers(source))
        wrong = (FORBIDDEN[layer] & imported) | {name for name in imported
                                                 if name.startswith("top-level")}
        assert not wrong, f"{source.relative_to(ROOT)} imports {sorted(wrong)}"


def test_tests_import_the_aff_names():
    for source in sources("tests"):
        old = {name for name in imported_layers(source) if name.startswith("top-level")}
        assert not old, f"{source.relative_to(ROOT)} imports {sorted(old)}"


def test_no_module_reads_another_modules_private_names():
    for source in sources(*LAYERS, "tests"):
        reads = list(private_reads(source))
        assert not reads, f"{source.relative_to(ROOT)}: {'; '.join(reads)}"


def test_every_package_folder_is_installed():
    configured = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
                     ["packages"])
    folders = {"aff." + ".".join(init.parent.relative_to(ROOT).parts)
               for layer in LAYERS for init in (ROOT / layer).rglob("__init__.py")}
    assert configured == folders


def test_every_folder_of_code_is_a_package():
    for layer in LAYERS:
        for folder in [ROOT / layer, *(ROOT / layer).rglob("*")]:
            if folder.is_dir() and any(folder.glob("*.py")):
                assert (folder / "__init__.py").exists(), f"{folder.relative_to(ROOT)}"


def test_tests_mirror_the_layout():
    """tests/models/vessel/ tests models/vessel/, and so on; the file names are unique."""
    tests = [path for path in (ROOT / "tests").rglob("test_*.py")]
    for path in tests:
        folder = path.parent.relative_to(ROOT / "tests")
        if folder.parts:
            assert folder.parts[0] in LAYERS and (ROOT / folder).is_dir(), f"tests/{folder}"
    names = [path.name for path in tests]
    assert len(names) == len(set(names)), "two test files share a name"
    assert {path.parent for path in tests} > {ROOT / "tests"}


def test_the_scanners_see_what_they_look_for(tmp_path):
    source = tmp_path / "bad.py"
    source.write_text("import numpy\nfrom aff.verify.simulation import simulate\n"
                      "from design.dp import step\nfrom aff.design.dp.step import _select\n"
                      "value = observer._r + self._own\n")
    assert set(imported_layers(source)) == {"verify", "design", "top-level design"}
    reads = list(private_reads(source))
    assert len(reads) == 2 and "_select" in reads[0] and "observer._r" in reads[1]
