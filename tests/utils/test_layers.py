"""The package's layers: ``spinup_lite.utils`` is below ``spinup_lite.algos`` and imports nothing from it.

The launcher's checks, the logger and the plotting tools must work without knowing the algorithms (and an
import that runs up the layers makes import cycles as soon as an algorithm imports utils). The test scans
the source files, so it also sees imports inside functions, which run only on some paths.
"""
import ast
import pathlib

import spinup_lite

UTILS = pathlib.Path(spinup_lite.__file__).resolve().parent / "utils"
ALGORITHMS = set(spinup_lite.ALGOS) | {"algos"}


def imports_from_algos(source):
    """The names of ``spinup_lite.algos`` (or of the lazily imported algorithms) that ``source`` imports, with
    ``import``, ``from ... import`` or ``importlib.import_module('...')`` of a literal string."""
    found = []
    for node in ast.walk(ast.parse(source)):
        modules = []
        if isinstance(node, ast.Import):
            modules = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            modules = [node.module] + (["spinup_lite." + alias.name for alias in node.names]
                                       if node.module == "spinup_lite" else [])
        elif (isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) ==
              "import_module" and node.args and isinstance(node.args[0], ast.Constant)):
            modules = [str(node.args[0].value)]
        for module in modules:
            parts = module.split(".")
            if parts[0] == "spinup_lite" and len(parts) > 1 and parts[1] in ALGORITHMS:
                found.append(module)
    return found


def test_the_scan_finds_every_kind_of_upward_import():
    source = ("import spinup_lite.algos.sac.sac\nfrom spinup_lite.algos import off_policy\n"
              "def f():\n    from spinup_lite import ppo\n    importlib.import_module('spinup_lite.algos.dqn.dqn')\n"
              "from spinup_lite.utils import logx\nfrom spinup_lite import user_config\n")
    assert imports_from_algos(source) == ["spinup_lite.algos.sac.sac", "spinup_lite.algos", "spinup_lite.ppo",
                                          "spinup_lite.algos.dqn.dqn"]


def test_utils_imports_nothing_from_the_algorithms():
    files = sorted(UTILS.rglob("*.py"))
    assert len(files) > 5
    offenders = {str(path.relative_to(UTILS)): imports_from_algos(path.read_text(encoding="utf-8"))
                 for path in files}
    assert {name: found for name, found in offenders.items() if found} == {}
