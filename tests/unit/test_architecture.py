"""The layer rules of docs/architecture.md, enforced on the imports the code makes.

Every ``import`` of ``src/<package>/<package>/**.py`` counts, at module level and inside
functions alike (``tools/architecture.py`` collects them with :mod:`ast`). A failure lists
every violation as ``file:line: importer imports target``. The last test checks that the
picture embedded in docs/architecture.md is the one the code gives now
(``python tools/architecture.py --write`` refreshes it).
"""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import pytest

REPO = Path(__file__).resolve().parents[2]


def _load_tool() -> ModuleType:
    spec = importlib.util.spec_from_file_location("architecture_tool", REPO / "tools" / "architecture.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up while the class is built
    spec.loader.exec_module(module)
    return module


architecture = _load_tool()

#: Third-party libraries suspension_core must never import: ROS, the simulator, the solvers,
#: the Riccati reference, plotting and the bag format.
CORE_FORBIDDEN_LIBRARIES = ("rclpy", "rcl_interfaces", "mujoco", "cvxpy", "clarabel", "control",
                            "matplotlib", "mcap")
#: The only third-party libraries suspension_core may import (besides the standard library).
CORE_ALLOWED_LIBRARIES = ("numpy", "scipy", "yaml")
#: ROS client libraries: only node modules and suspension_ros may import them.
ROS_CLIENT_LIBRARIES = ("rclpy", "rcl_interfaces")
#: The one exception: the demo's progress display subscribes to the controller status from inside a
#: function (it runs only when the demo shows progress; the demo itself starts every node
#: as a process).
ROS_CLIENT_EXCEPTIONS = ("suspension_control.cli.demo",)
#: The one exception to "suspension_control imports nothing of quarter_car_sim": the two modules of the
#: sweeps that run the plant (studies of many closed loops: the plant's 2-DOF backend and actuator with
#: the runtime in one process, without ROS, rather than a copy of the plant). The rest of the sweeps
#: (the engine the criterion grid of design/ runs on, the design sweep, the reports) does not.
PLANT_IMPORT_EXCEPTIONS = ("suspension_control.sweeps.closed_loop", "suspension_control.sweeps.monte_carlo")


@pytest.fixture(scope="module")
def imports() -> list:
    return architecture.collect_imports(REPO)


def _report(violations: list[str]) -> str:
    return f"{len(violations)} violation(s):\n" + "\n".join(violations)


def _line(item) -> str:
    where = " (inside a function)" if item.in_function else ""
    return f"{item.where}: {item.module} imports {item.target}{where}"


def _top(name: str) -> str:
    return name.split(".", 1)[0]


def _in(name: str, package: str) -> bool:
    return name == package or name.startswith(package + ".")


def _violations(imports: list, importer: str, forbidden: tuple[str, ...]) -> list[str]:
    return [_line(item) for item in imports
            if _in(item.module, importer) and any(_in(item.target, name) for name in forbidden)]


def test_core_imports_no_ros_simulator_solver_plotting_or_bag_library(imports) -> None:
    others = tuple(p for p in architecture.PACKAGES if p != "suspension_core")
    found = _violations(imports, "suspension_core", CORE_FORBIDDEN_LIBRARIES + others)
    assert not found, _report(found)


def test_core_imports_only_the_standard_library_numpy_scipy_and_yaml(imports) -> None:
    allowed = set(sys.stdlib_module_names) | set(CORE_ALLOWED_LIBRARIES) | {"suspension_core"}
    found = [_line(item) for item in imports
             if _in(item.module, "suspension_core") and _top(item.target) not in allowed]
    assert not found, _report(found)


def test_suspension_ros_imports_neither_the_plant_nor_the_control_package(imports) -> None:
    found = _violations(imports, "suspension_ros", ("quarter_car_sim", "suspension_control"))
    assert not found, _report(found)


def test_the_plant_package_imports_nothing_of_the_control_package(imports) -> None:
    found = _violations(imports, "quarter_car_sim", ("suspension_control",))
    assert not found, _report(found)


def test_the_control_package_imports_nothing_of_the_plant_package(imports) -> None:
    found = [_line(item) for item in imports
             if _in(item.module, "suspension_control") and _in(item.target, "quarter_car_sim")
             and not any(_in(item.module, allowed) for allowed in PLANT_IMPORT_EXCEPTIONS)]
    assert not found, _report(found)


def test_only_the_sweeps_plant_modules_import_the_plant_and_they_do(imports) -> None:
    # The exception is used (else it should go), and is these modules' alone: not the engine's, not a node's.
    importers = {item.module for item in imports
                 if _in(item.module, "suspension_control") and _in(item.target, "quarter_car_sim")}
    assert importers == set(PLANT_IMPORT_EXCEPTIONS), importers


def test_design_and_runtime_import_nothing_of_the_plant_running_modules(imports) -> None:
    # design/ runs its criterion grid on sweeps/engine.py; the plant-running modules import design/:
    # design importing them would make design and the plant one cycle.
    found = _violations(imports, "suspension_control.design", PLANT_IMPORT_EXCEPTIONS)
    found += _violations(imports, "suspension_control.runtime", PLANT_IMPORT_EXCEPTIONS)
    assert not found, _report(found)


def test_runtime_imports_nothing_of_design(imports) -> None:
    found = _violations(imports, "suspension_control.runtime", ("suspension_control.design",))
    assert not found, _report(found)


def _is_node_module(name: str) -> bool:
    parts = name.split(".")
    return (len(parts) == 3 and parts[1] == "nodes"
            and (parts[2].endswith("_node") or parts[2] == "responder"))


def test_node_modules_import_no_other_node_module(imports) -> None:
    nodes = {module for module in architecture.python_modules(REPO) if _is_node_module(module)}
    assert nodes, "no node module found: has src/*/*/nodes/ moved?"
    found = [_line(item) for item in imports
             if item.module in nodes and item.target in nodes and item.target != item.module]
    assert not found, _report(found)


def test_ros_client_libraries_only_in_nodes_and_suspension_ros(imports) -> None:
    def allowed(item) -> bool:
        parts = item.module.split(".")
        if parts[0] == "suspension_ros" or (len(parts) > 1 and parts[1] == "nodes"):
            return True
        return item.module in ROS_CLIENT_EXCEPTIONS and item.in_function

    found = [_line(item) for item in imports
             if _top(item.target) in ROS_CLIENT_LIBRARIES and not allowed(item)]
    assert not found, _report(found)


def test_architecture_doc_shows_the_current_import_graph() -> None:
    text = architecture.DOC.read_text(encoding="utf-8")
    assert architecture.embedded_block(text) == architecture.markdown_block(REPO), (
        "docs/architecture.md is not the code's picture: run python tools/architecture.py --write")


# The collector itself, on a small tree of its own.

def _tree(root: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def test_collector_resolves_relative_imports_and_sees_imports_inside_functions(tmp_path: Path) -> None:
    _tree(tmp_path, {
        "src/suspension_control/suspension_control/__init__.py": "",
        "src/suspension_control/suspension_control/design/__init__.py": "from . import lmi\n",
        "src/suspension_control/suspension_control/design/lmi.py": "import numpy as np\n",
        "src/suspension_control/suspension_control/design/study.py":
            "from .lmi import synthesize\nfrom ..runtime import loop\n\n\n"
            "def f():\n    import rclpy.node\n    from suspension_core import vehicle\n",
        "src/suspension_control/suspension_control/runtime/__init__.py": "",
        "src/suspension_control/suspension_control/runtime/loop.py": "",
        "src/suspension_control/setup.py": "import setuptools\n",
    })
    found = {(i.module, i.target, i.line, i.in_function) for i in architecture.collect_imports(tmp_path)}
    assert found == {
        ("suspension_control.design", "suspension_control.design.lmi", 1, False),
        ("suspension_control.design.lmi", "numpy", 1, False),
        ("suspension_control.design.study", "suspension_control.design.lmi", 1, False),
        ("suspension_control.design.study", "suspension_control.runtime.loop", 2, False),
        ("suspension_control.design.study", "rclpy.node", 6, True),
        ("suspension_control.design.study", "suspension_core", 7, True),
    }


def test_function_only_imports_are_drawn_dashed(tmp_path: Path) -> None:
    _tree(tmp_path, {
        "src/suspension_control/suspension_control/cli/demo.py": "def f():\n    import rclpy\n",
        "src/suspension_control/suspension_control/cli/bag.py": "import mcap\n",
        "src/suspension_control/suspension_control/analysis/kpis.py":
            "import mcap\n\n\ndef g():\n    import mcap.reader\n",
    })
    edges = architecture.unit_edges(architecture.collect_imports(tmp_path))
    assert edges == {("suspension_control.analysis", "mcap"): True, ("suspension_control.cli", "mcap"): True,
                     ("suspension_control.cli", "rclpy"): False}
    assert "suspension_control__cli -.-> rclpy" in architecture.mermaid_packages(
        architecture.collect_imports(tmp_path), tmp_path)
