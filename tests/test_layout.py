"""The package tree follows the pipeline: imports flow one way, the public face re-exports."""

import ast
import pathlib

import pytest

import jaxbearing as jb


PACKAGE = pathlib.Path(jb.__file__).resolve().parent

# What each stage may import from (besides itself and the shared `SHARED` modules).
ALLOWED = {
    "dynamics": set(),
    "data": set(),
    "signal": {"dynamics"},
    "diagnosis": {"dynamics", "signal"},
    "identification": {"dynamics", "signal"},
    "prognosis": {"dynamics", "signal"},
    "plot": {"dynamics", "signal", "diagnosis", "identification", "prognosis", "data"},
    "cli": {"dynamics", "signal", "diagnosis", "identification", "prognosis", "data", "plot"},
}
SHARED = {"_checks", "_custom_types", "_outputs"}


def _imported_stages(path: pathlib.Path, stage: str, package=PACKAGE) -> set[str]:
    """Top-level parts of `jaxbearing` that the module at `path` imports (relative or not)."""
    tree = ast.parse(path.read_text())
    depth = len(path.relative_to(package).parts) - 1  # 1 inside a stage folder
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level == 0:
                parts = (node.module or "").split(".")
                if parts[0] != "jaxbearing":
                    continue
                parts = parts[1:]
            elif node.level <= depth:
                parts = [stage]  # within the stage
            else:
                parts = (node.module or "").split(".") if node.module else []
                if not parts:  # `from .. import x`
                    parts = [alias.name for alias in node.names]
            if parts and parts[0]:
                found.add(parts[0])
        elif isinstance(node, ast.Import):
            for alias in node.names:
                parts = alias.name.split(".")
                if parts[0] == "jaxbearing" and len(parts) > 1:
                    found.add(parts[1])
    return found - {stage} - SHARED


def test_every_module_lives_in_a_stage():
    loose = sorted(
        p.name
        for p in PACKAGE.glob("*.py")
        if p.name not in ("__init__.py", "__main__.py") and p.stem not in SHARED
    )
    assert loose == []
    assert {p.name for p in PACKAGE.iterdir() if p.is_dir() and p.name != "__pycache__"} == set(
        ALLOWED
    )


@pytest.mark.parametrize("stage", sorted(ALLOWED))
def test_imports_flow_one_way(stage):
    for path in sorted((PACKAGE / stage).rglob("*.py")):
        bad = _imported_stages(path, stage) - ALLOWED[stage]
        assert not bad, f"{path.relative_to(PACKAGE)} imports later stage(s) {sorted(bad)}"


def test_layout_checker_sees_a_backward_import(tmp_path):
    # The checker itself must catch a dynamics module that imports from prognosis.
    fake = tmp_path / "jaxbearing"
    (fake / "dynamics").mkdir(parents=True)
    module = fake / "dynamics" / "_bad.py"
    module.write_text("from ..prognosis._paris import paris_crack\nfrom ._model import X\n")
    assert _imported_stages(module, "dynamics", fake) == {"prognosis"}


@pytest.mark.parametrize("stage", sorted(ALLOWED))
def test_stage_init_only_re_exports(stage):
    tree = ast.parse((PACKAGE / stage / "__init__.py").read_text())
    for node in tree.body:
        is_doc = isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant)
        assert is_doc or isinstance(node, ast.ImportFrom), ast.dump(node)[:80]


def test_top_level_names_come_from_the_stages():
    from jaxbearing import diagnosis, dynamics, identification, prognosis

    assert jb.simulate is dynamics.simulate
    assert jb.diagnose is diagnosis.diagnose
    assert jb.run_pso is identification.run_pso
    assert jb.run_nuts is prognosis.run_nuts
    assert jb.decimate is jb.signal.decimate
