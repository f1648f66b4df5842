"""scripts/book/execute.py: every notebook runs once per language, in its own folder, into the jupyter-cache
that the book build reads; the build's lookup of a zh page finds the zh outputs, not the en ones."""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import nbformat
import pytest
from jupyter_cache import get_cache
from myst_nb.core.read import read_myst_markdown_notebook

REPO_ROOT = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("book_execute", REPO_ROOT / "scripts" / "book" / "execute.py")
execute = importlib.util.module_from_spec(spec)
sys.modules["book_execute"] = execute   # the worker processes find execute_one by its module's name
spec.loader.exec_module(execute)

KERNELS = {"en": "Python 3", "zh": "Python 3 (zh)"}
CODE = "from pathlib import Path\nprint('ran in', Path.cwd().name)"


def page(language: str, code: str) -> str:
    return ("---\njupytext:\n  text_representation:\n    extension: .md\n    format_name: myst\n"
            f"kernelspec:\n  display_name: {KERNELS[language]}\n  language: python\n  name: python3\n---\n\n"
            f"# A page\n\n```{{code-cell}} ipython3\n{code}\n```\n")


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


def printed(notebook) -> str:
    return "".join(output.get("text", "") for cell in notebook.cells if cell.cell_type == "code"
                   for output in cell.outputs)


def test_each_language_runs_once_in_its_folder_and_the_build_finds_its_own_outputs(tmp_path, capsys):
    make_course(tmp_path)
    assert execute.main(["--workers", "2"], repo_root=tmp_path) == 0
    assert "0 notebook(s) already in the cache, 2 to execute" in capsys.readouterr().out
    cache = get_cache(str(tmp_path / "_build" / ".jupyter_cache"))
    assert len(cache.list_cache_records()) == 2
    # What myst-nb does for a page in cache mode: read the Markdown, match it, merge the cached outputs.
    for language in ("en", "zh"):
        source = read_myst_markdown_notebook((tmp_path / "book" / language / "page.md").read_text())
        _, merged = cache.merge_match_into_notebook(source)
        assert printed(merged) == f"ran in {language}\n"
    # Nothing runs again while neither the notebooks nor the package change ...
    assert execute.main([], repo_root=tmp_path) == 0
    assert "2 notebook(s) already in the cache, 0 to execute" in capsys.readouterr().out
    # ... and everything does once the package's code changes: outputs of older code are never served.
    (tmp_path / "spinup_lite" / "code.py").write_text("VERSION = 2\n")
    assert execute.main([], repo_root=tmp_path) == 0
    assert "0 notebook(s) already in the cache, 2 to execute" in capsys.readouterr().out


def test_a_failing_cell_fails_the_command_with_its_error_and_is_not_cached(tmp_path, capsys):
    make_course(tmp_path, code="raise RuntimeError('this page is broken')")
    assert execute.main(["--workers", "1"], repo_root=tmp_path) == 1
    captured = capsys.readouterr()
    assert "this page is broken" in captured.out and "2 notebook(s) failed" in captured.err
    assert get_cache(str(tmp_path / "_build" / ".jupyter_cache")).list_cache_records() == []


def test_twins_with_the_same_kernelspec_are_refused(tmp_path):
    make_course(tmp_path, kernels={"en": "Python 3", "zh": "Python 3"})
    with pytest.raises(SystemExit, match="same kernelspec.*Python 3 \\(zh\\)"):
        execute.main([], repo_root=tmp_path)


def test_every_chinese_chapter_names_its_own_kernel():
    """The course's own pages: each zh twin's kernelspec differs from the en one (else one cache entry)."""
    notebooks = execute.chapter_notebooks()
    assert notebooks, "no chapter notebooks found"
    execute.check_twins_have_distinct_kernelspecs(notebooks)
    for path in notebooks:
        spec_ = nbformat.read(path, as_version=4).metadata["kernelspec"]
        assert spec_["name"] == "python3" and spec_["display_name"] == KERNELS[path.parent.name], path


def test_slowest_cell_is_named_and_the_timings_leave_the_notebook():
    notebook = nbformat.v4.new_notebook(cells=[
        nbformat.v4.new_markdown_cell("text"),
        nbformat.v4.new_code_cell("fast()"),
        nbformat.v4.new_code_cell("slow()"),
        nbformat.v4.new_code_cell("never_ran()"),
    ])
    for index, (busy, idle) in ((1, ("10:00:00.0", "10:00:02.5")), (2, ("10:00:03.0", "10:05:03.0"))):
        notebook.cells[index].metadata["execution"] = {"iopub.status.busy": "2026-12-20T%sZ" % busy,
                                                       "iopub.status.idle": "2026-12-20T%sZ" % idle}
    assert execute.slowest_cell(notebook) == "slowest cell 2: 300 s"
    assert all("execution" not in cell.metadata for cell in notebook.cells)
    assert execute.slowest_cell(notebook) == ""


def test_an_interact_cell_keeps_its_figure_in_the_cell_outputs(tmp_path):
    """The static page shows what ``interact`` draws for the default values, and nbclient's stand-in for the
    Output widget (which talks back to the kernel while the cell runs) is not used: see execute_one."""
    code = ("import ipywidgets as widgets\nimport matplotlib.pyplot as plt\n\n\n"
            "def draw(gamma):\n    plt.plot([0, 1], [0, gamma])\n    plt.show()\n\n\n"
            "widgets.interact(draw, gamma=widgets.FloatSlider(value=0.5, min=0.0, max=1.0));")
    make_course(tmp_path, code=code)
    execute.prepare_environment()
    path, error, text, seconds, _ = execute.execute_one(str(tmp_path / "notebooks" / "en" / "page.ipynb"), 60)
    assert error is None, error
    outputs = nbformat.reads(text, as_version=4).cells[1].outputs
    kinds = [key for output in outputs for key in output.get("data", {})]
    assert "image/png" in kinds and "application/vnd.jupyter.widget-view+json" in kinds, kinds
    assert 0 < seconds < 60


def test_a_notebooks_own_execution_metadata_overrides_the_settings(tmp_path):
    make_course(tmp_path, code="import time\ntime.sleep(3)")
    path = tmp_path / "notebooks" / "en" / "page.ipynb"
    notebook = nbformat.read(path, as_version=4)
    notebook.metadata["execution"] = {"timeout": 1}
    nbformat.write(notebook, path)
    execute.prepare_environment()
    _, error, _, _, _ = execute.execute_one(str(path), 60)
    assert error is not None and "1 seconds" in error, error
