"""The house rules of the package layout, checked by walking every module's imports (AST).

protocol (bottom) <- cell <- {world_sim, robot_agent, workcell_server} <- deploy: the onboard
computer and the workcell computer run on machines without a simulator, so they never import
``world_sim``; the three process packages never import each other; Zenoh is touched only by the
bus seam (``protocol.runtime``, ``protocol.session``), the process entry points and the harness.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("protocol", "cell", "world_sim", "robot_agent", "workcell_server", "deploy")
FORBIDDEN = {  # package -> top-level packages it must not import
    "protocol": {"cell", "world_sim", "robot_agent", "workcell_server", "deploy"},
    "cell": {"world_sim", "robot_agent", "workcell_server", "deploy"},
    "world_sim": {"robot_agent", "workcell_server", "deploy"},
    "robot_agent": {"world_sim", "workcell_server", "deploy"},
    "workcell_server": {"world_sim", "robot_agent", "deploy"},
}
ZENOH_ALLOWED = {"protocol/runtime.py", "protocol/session.py", "protocol/local.py"}  # local: key algebra only


def imports_of(path: Path) -> set[str]:
    """Top-level names of every module ``path`` imports, at any depth of the file."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            names.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def modules(package: str) -> list[Path]:
    return sorted((ROOT / package).rglob("*.py"))


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_package_imports_stay_in_their_layer(package: str) -> None:
    bad = {str(p.relative_to(ROOT)): sorted(imports_of(p) & FORBIDDEN[package]) for p in modules(package)}
    assert {k: v for k, v in bad.items() if v} == {}


def test_robot_agent_and_workcell_never_import_the_simulator() -> None:
    offenders = [str(p.relative_to(ROOT)) for pkg in ("robot_agent", "workcell_server")
                 for p in modules(pkg) if "world_sim" in imports_of(p)]
    assert offenders == []
    assert len(modules("robot_agent")) > 5 and len(modules("workcell_server")) > 5  # the walk saw them


def test_zenoh_only_at_the_seam() -> None:
    offenders = []
    for pkg in PACKAGES:
        if pkg == "deploy":
            continue
        for p in modules(pkg):
            rel = str(p.relative_to(ROOT))
            if "zenoh" in imports_of(p) and rel not in ZENOH_ALLOWED and p.name != "main.py":
                offenders.append(rel)
    assert offenders == []


def test_walker_sees_nested_imports(tmp_path: Path) -> None:
    f = tmp_path / "m.py"
    f.write_text("import os\ndef f():\n    from world_sim.world import World\n    import zenoh.handlers\n")
    assert imports_of(f) == {"os", "world_sim", "zenoh"}
