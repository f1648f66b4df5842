"""The benchmark scripts of bench/ as modules, for the tests of their functions (bench/ is no package)."""
import importlib.util
import os.path as osp

REPO = osp.dirname(osp.dirname(osp.dirname(osp.abspath(__file__))))


def load_bench_script(name):
    """``bench/NAME.py`` imported as a fresh module called ``NAME``."""
    spec = importlib.util.spec_from_file_location(name, osp.join(REPO, "bench", name + ".py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
