"""The notebook phase: nbval executes every notebook once per language, in its own folder, and
scripts/book/nbval_cache.py puts what it executed into the jupyter-cache that the book build reads; the
build's lookup of a zh page finds the zh outputs, not the en ones; unchanged notebooks are not executed
again; a failing cell fails the run with pytest's report naming the notebook and the cell.

Each test runs pytest in a subprocess on a small course made in a temporary folder (the real command line,
with the plugin loaded by ``-p`` as the repository's conftest.py loads it)."""
from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest
from jupyter_cache import get_cache
from myst_nb.core.read import read_myst_markdown_notebook

REPO_ROOT = Path(__file__).resolve().parents[2]
SCRIPTS = REPO_ROOT / "scripts" / "book"
spec = importlib.util.spec_from_file_location("book_execute", SCRIPTS / "execute.py")
execute = importlib.util.module_from_spec(spec)
spec.loader.exec_module(execute)
import nbval_cache  # noqa: E402  (scripts/book is on sys.path: execute.py puts it there)

KERNELS = {"en": "Python 3", "zh": "Python 3 (zh)"}
# Each execution of the page appends a line to runs.txt beside the course, so a test can count them.
CODE = "from pathlib import Path\nprint('ran in', Path.cwd().name)\nwith open('../../runs.txt', 'a') as f:\n" \
       "    f.write(Path.cwd().name + '\\n')"


def page(language: str, code: str) -> str:
    return ("---\njupytext:\n  text_representation:\n    extension: .md\n    format_name: myst\n"
            f"kernelspec:\n  display_name: {KERNELS[language]}\n  language: python\n  name: python3\n---\n\n"
            f"# A page\n\n```{{code-cell}} ipython3\n{code}\n```\n\n```{{code-cell}} ipython3\nprint('second cell')\n```\n")


def make_course(root: Path, code: str = CODE, kernels=KERNELS) -> None:
    """A course with one chapter in both languages: book/LANG/page.md and notebooks/LANG/page.ipynb."""
    (root / "_config.yml").write_text("execute:\n  cache: _build/.jupyter_cache\n  timeout: 60\n")
    (root / "spinup_lite").mkdir(exist_ok=True)
    (root / "spinup_lite" / "code.py").write_text("VERSION = 1\n")
    for language in ("en", "zh"):
        for folder in ("book", "notebooks"):
            (root / folder / language).mkdir(parents=True, exist_ok=True)
        text = page(language, code).replace(KERNELS[language], kernels[language])
        (root / "book" / language / "page.md").write_text(text)
        nbformat.write(read_myst_markdown_notebook(text), root / "notebooks" / language / "page.ipynb")


def run_notebooks(root: Path, *extra: str, folder: str = "notebooks") -> subprocess.CompletedProcess:
    """The command scripts/test.sh runs, on the notebooks under ``root / folder``."""
    command = execute.pytest_command([root / folder], workers=1, timeout=60)
    command[3:3] = ["-p", "nbval_cache", "--rootdir", str(root)]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(SCRIPTS), os.environ.get("PYTHONPATH", "")]))
    # These pages import nothing heavy: a warm kernel server (one import of torch) would cost more than it saves,
    # except in the test of the server itself, which sets the variable.
    env.setdefault("SPINUP_LITE_FORK_KERNELS", "0")
    return subprocess.run(command + list(extra), cwd=root, capture_output=True, text=True, env=env, timeout=300)


def printed(notebook) -> str:
    return "".join(output.get("text", "") for cell in notebook.cells if cell.cell_type == "code"
                   for output in cell.outputs)


PROSE_PAGE = read_myst_markdown_notebook(page("en", "x = 1").split("```{code-cell}")[0] + "Only prose and $x^2$.\n")


@pytest.fixture(scope="module")
def executed_course(tmp_path_factory):
    """One run of the notebook phase on a small course, for the three tests below that only read what it left:
    the chapter in both languages (its first cell also sleeps 1.5 s, for the summary's timing) and an en page
    with no code. Returns ``(course root, CompletedProcess)``."""
    root = tmp_path_factory.mktemp("course")
    make_course(root, code=CODE + "\nimport time\ntime.sleep(1.5)")
    nbformat.write(PROSE_PAGE, root / "notebooks" / "en" / "prose.ipynb")
    return root, run_notebooks(root)


def test_each_language_runs_once_in_its_folder_and_the_build_finds_its_own_outputs(executed_course):
    root, result = executed_course
    assert result.returncode == 0, result.stdout + result.stderr
    assert "4 passed" in result.stdout, result.stdout   # two cells in each of two notebooks
    assert (root / "runs.txt").read_text().split() == ["en", "zh"]
    cache = get_cache(str(root / "_build" / ".jupyter_cache"))
    assert len(cache.list_cache_records()) == 3   # the two twins, and the page without code
    # What myst-nb does for a page in cache mode: read the Markdown, match it, merge the cached outputs.
    for language in ("en", "zh"):
        source = read_myst_markdown_notebook((root / "book" / language / "page.md").read_text())
        _, merged = cache.merge_match_into_notebook(source)
        assert printed(merged) == f"ran in {language}\nsecond cell\n"
        assert [cell.execution_count for cell in merged.cells if cell.cell_type == "code"] == [1, 2]
    assert "2 notebook(s) executed" in result.stdout


def test_a_page_without_code_is_cached_as_it_is_so_the_build_executes_nothing(executed_course):
    root, result = executed_course
    assert result.returncode == 0, result.stdout + result.stderr
    cache = get_cache(str(root / "_build" / ".jupyter_cache"))
    cache.match_cache_notebook(PROSE_PAGE)   # the build's lookup finds it: raises KeyError otherwise


def test_a_second_run_with_unchanged_code_executes_nothing_and_changed_code_runs_again(tmp_path):
    make_course(tmp_path)
    assert run_notebooks(tmp_path).returncode == 0
    runs = tmp_path / "runs.txt"
    assert runs.read_text().split() == ["en", "zh"]
    again = run_notebooks(tmp_path)
    assert again.returncode == execute.NO_TESTS_RAN, again.stdout
    assert "4 deselected" in again.stdout and "2 notebook(s) unchanged since they last ran" in again.stdout
    assert runs.read_text().split() == ["en", "zh"]          # no kernel ran any cell
    # --nbval-rerun executes anyway, and a change to the package empties the cache: outputs of older code
    # are never served.
    assert run_notebooks(tmp_path, "--nbval-rerun").returncode == 0
    assert runs.read_text().split() == ["en", "zh"] * 2
    (tmp_path / "spinup_lite" / "code.py").write_text("VERSION = 2\n")
    assert run_notebooks(tmp_path).returncode == 0
    assert runs.read_text().split() == ["en", "zh"] * 3


def test_a_failing_cell_fails_the_run_naming_notebook_and_cell_and_nothing_is_cached(tmp_path):
    make_course(tmp_path, code="raise RuntimeError('this page is broken')")
    result = run_notebooks(tmp_path)
    assert result.returncode == 1
    assert "FAILED notebooks/en/page.ipynb::Cell 0" in result.stdout, result.stdout
    assert "FAILED notebooks/zh/page.ipynb::Cell 0" in result.stdout
    assert "this page is broken" in result.stdout
    # The cell after the broken one is skipped, not run against a half-executed kernel.
    assert "2 failed" in result.stdout and "2 skipped" in result.stdout, result.stdout
    assert get_cache(str(tmp_path / "_build" / ".jupyter_cache")).list_cache_records() == []


def test_twins_with_the_same_kernelspec_are_refused(tmp_path):
    make_course(tmp_path, kernels={"en": "Python 3", "zh": "Python 3"})
    result = run_notebooks(tmp_path)
    assert result.returncode == 4   # pytest's usage error
    assert "same kernelspec" in result.stderr and "Python 3 (zh)" in result.stderr, result.stderr
    assert not (tmp_path / "runs.txt").exists()


def test_an_interact_cell_keeps_its_figure_in_the_cell_outputs(tmp_path):
    """The static page shows what ``interact`` draws for the default values (nbval has no front end for
    the Output widget, so what the widget captures stays in the cell's own outputs)."""
    code = ("import ipywidgets as widgets\nimport matplotlib.pyplot as plt\n\n\n"
            "def draw(gamma):\n    plt.plot([0, 1], [0, gamma])\n    plt.show()\n\n\n"
            "widgets.interact(draw, gamma=widgets.FloatSlider(value=0.5, min=0.0, max=1.0));")
    make_course(tmp_path, code=code)
    result = run_notebooks(tmp_path, folder="notebooks/en")
    assert result.returncode == 0, result.stdout + result.stderr
    cache = get_cache(str(tmp_path / "_build" / ".jupyter_cache"))
    (record,) = cache.list_cache_records()
    code_cells = [cell for cell in cache.get_cache_bundle(record.pk).nb.cells if cell.cell_type == "code"]
    outputs = code_cells[0].outputs
    kinds = [key for output in outputs for key in output.get("data", {})]
    assert "image/png" in kinds and "application/vnd.jupyter.widget-view+json" in kinds, kinds


def test_the_summary_lists_each_notebook_with_its_slowest_cell(executed_course):
    _, result = executed_course
    assert result.returncode == 0, result.stdout + result.stderr
    lines = [line for line in result.stdout.splitlines() if "page.ipynb  (slowest: Cell 0" in line]
    assert len(lines) == 2, result.stdout
    assert all(float(line.split()[0]) >= 1.5 for line in lines)


def test_every_chinese_chapter_names_its_own_kernel():
    """The course's own pages: each zh twin's kernelspec differs from the en one (else one cache entry)."""
    notebooks = sorted((REPO_ROOT / "notebooks").rglob("*.ipynb"))
    assert len(notebooks) > 40, "no chapter notebooks found"
    nbval_cache.check_twins_have_distinct_kernelspecs(notebooks)
    for path in notebooks:
        spec_ = nbformat.read(path, as_version=4).metadata["kernelspec"]
        assert spec_["name"] == "python3" and spec_["display_name"] == KERNELS[path.parent.name], path


@pytest.mark.parametrize("fork", ["1", "0"])
def test_kernels_are_forked_from_a_warm_server_unless_switched_off(tmp_path, monkeypatch, fork):
    """Each page's kernel comes from scripts/book/forked_kernel.py's server, torch already imported, in the
    page's folder (tests/book/test_forked_kernel.py checks the rest); SPINUP_LITE_FORK_KERNELS=0 starts fresh
    kernels, which have imported nothing."""
    monkeypatch.setenv("SPINUP_LITE_FORK_KERNELS", fork)
    make_course(tmp_path, code="import sys\nfrom pathlib import Path\n"
                               "print('torch' in sys.modules, Path.cwd().name)")
    result = run_notebooks(tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr
    cache = get_cache(str(tmp_path / "_build" / ".jupyter_cache"))
    for language in ("en", "zh"):
        source = read_myst_markdown_notebook((tmp_path / "book" / language / "page.md").read_text())
        _, merged = cache.merge_match_into_notebook(source)
        assert printed(merged) == f"{fork == '1'} {language}\nsecond cell\n"


def test_execute_py_refuses_a_missing_notebook_in_one_line(capsys):
    with pytest.raises(SystemExit):
        execute.main(["notebooks/en/no_such_page.ipynb"])
    assert "no such notebook" in capsys.readouterr().err
