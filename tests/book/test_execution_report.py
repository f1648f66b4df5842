"""The execution report (book/_ext/execution_report.py): a table per language from the pages' exec_data."""

from __future__ import annotations

import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO_ROOT / "book" / "_ext"))

import execution_report  # noqa: E402

METADATA = {
    "book/en/ppo": {"exec_data": {"runtime": 41.26, "mtime": 1766491200.0, "method": "cache"}},
    "book/en/about": {"exec_data": {"runtime": 0.0, "mtime": 1766487600.0}},
    "book/zh/ppo": {"exec_data": {"runtime": 3.5, "mtime": 1766491260.0}},
    "book/terminology": {},  # not a notebook: no exec_data
    "book/en/broken": {"exec_data": None},
}


def test_rows_are_the_languages_executed_chapters():
    assert execution_report.report_rows(METADATA, "en") == [("book/en/about", 0.0, 1766487600.0),
                                                            ("book/en/ppo", 41.26, 1766491200.0)]
    assert [row[0] for row in execution_report.report_rows(METADATA, "zh")] == ["book/zh/ppo"]


def test_the_table_has_a_row_per_chapter_a_total_and_the_versions():
    table, note = execution_report.report_table("book/zh/execution_report",
                                                execution_report.report_rows(METADATA, "zh"), "zh")
    text = table.astext()
    assert "执行时间（秒）" in text and "3.5" in text and "2025-12-23 12:01" in text
    assert "全部 1 章" in text
    assert note.astext().startswith("本次构建所用的软件包版本：spinup_lite ")
    en_table, _ = execution_report.report_table("book/en/execution_report",
                                                execution_report.report_rows(METADATA, "en"), "en")
    assert "All 2 chapters" in en_table.astext() and "41.3" in en_table.astext()


def test_both_languages_have_the_report_page():
    for language in ("en", "zh"):
        page = REPO_ROOT / "book" / language / "execution_report.md"
        assert "```{execution-report}" in page.read_text(encoding="utf-8")
        assert f"book/{language}/execution_report" in (REPO_ROOT / "_toc.yml").read_text(encoding="utf-8")
