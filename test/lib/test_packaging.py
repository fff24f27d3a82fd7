"""Packaging: the installed metadata (setup.py ``install_requires``) and package.xml name every
third-party package that the package imports at run time."""

import ast
import re
import sys
from importlib.metadata import distribution, packages_distributions
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[2] / "cdpr_reconfig_ros"
PACKAGE_XML = PACKAGE.parent / "package.xml"
#: rosdep keys of the pip requirements that have one (package.xml lists them as exec_depend).
ROSDEP_KEYS = {
    "numpy": "python3-numpy",
    "scipy": "python3-scipy",
    "pyyaml": "python3-yaml",
    "rtree": "python3-rtree",
    "matplotlib": "python3-matplotlib",
    "tqdm": "python3-tqdm",
}


def canonical(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def imported_modules() -> set[str]:
    """Top-level names of every absolute import in the package (also those inside functions)."""
    names = set()
    for path in PACKAGE.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names.update(alias.name.split(".")[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names.add(node.module.split(".")[0])
    return names - set(sys.stdlib_module_names) - {"__future__", PACKAGE.name}


def install_requires() -> set[str]:
    """The run-time requirements of the installed distribution (extras left out)."""
    found = distribution(PACKAGE.name).requires or []
    return {canonical(re.split(r"[ ;<>=!~\[]", r)[0]) for r in found if "extra ==" not in r}


def third_party() -> tuple[set[str], set[str]]:
    """(pip distributions, ROS packages) that the package imports."""
    owners = packages_distributions()
    pip, ros = set(), set()
    for module in imported_modules():
        dists = [canonical(d) for d in owners.get(module, [])]
        if module == "cdpr_reconfig_interfaces" or any(d.startswith("ros-") for d in dists):
            ros.add(module)
        else:
            assert dists, f"{module} is imported but installed by no distribution"
            pip.update(dists)
    return pip, ros


def test_install_requires_lists_every_pip_distribution_imported():
    pip, _ = third_party()
    assert {"matplotlib", "tqdm", "mcap-ros2-support"} <= pip  # the report's imports are seen
    assert pip - install_requires() == set(), "missing from setup.py install_requires (then: make venv)"


def test_package_xml_depends_on_every_ros_package_and_rosdep_key():
    _, ros = third_party()
    xml = PACKAGE_XML.read_text(encoding="utf-8")
    declared = set(re.findall(r"<(?:exec_)?depend>([^<]+)</(?:exec_)?depend>", xml))
    assert ros - declared == set(), "missing from package.xml <depend>/<exec_depend>"
    assert set(ROSDEP_KEYS.values()) <= declared
    without_key = install_requires() - set(ROSDEP_KEYS)
    note = re.search(r"Not in rosdep: [^:]*: ([^>]+?) -->", xml)
    assert note and {canonical(n) for n in re.split(r",\s*", note[1].strip())} == without_key
