"""The dependency direction of docs/architecture.md, checked on the source."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: The composition roots: the only autopilot modules that may plug the simulator in.
ROOTS = {"autopilot/cli.py", "autopilot/vehicle/cli.py"}


def imports(path: Path, module_level_only: bool = False) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    nodes = tree.body if module_level_only else list(ast.walk(tree))
    found: set[str] = set()
    for node in nodes:
        if isinstance(node, ast.Import):
            found.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module.split(".")[0])
    return found


def sources(package: str) -> list[Path]:
    return sorted((ROOT / package).rglob("*.py"))


def test_autopilot_imports_nothing_of_ours_outside_its_composition_roots():
    for path in sources("autopilot"):
        rel = path.relative_to(ROOT).as_posix()
        if rel in ROOTS:
            continue
        assert not imports(path) & {"sim", "rovgcs"}, rel


def test_simulator_never_imports_the_ground_station():
    for path in sources("sim"):
        assert "rovgcs" not in imports(path), path.name


def test_ground_station_loads_simulator_code_only_on_demand():
    # Scenario files and replay metrics come from sim, imported inside the function that needs them,
    # so the GCS starts (and flies a real vehicle) without touching the simulator.
    for path in sources("rovgcs"):
        assert "sim" not in imports(path, module_level_only=True), path.name
