"""Lets Sphinx read the book's pages in parallel (scripts/book/jupyter_book_jobs.py runs the build on two cores).

Sphinx reads in parallel only if every extension says it may, and merges what each reader process collected
through each domain's ``merge_domaindata``. Three of the extensions the book loads stop that; all three are
safe, and this module says so for them (leaving alone an extension, or a later version, that declares or
implements something itself):

* ``sphinx_multitoc_numbering`` (loaded by Jupyter Book) declares nothing: it only replaces
  ``TocTreeCollector.assign_section_numbers``, which Sphinx calls once, in the main process, after every page
  has been read and the readers' environments merged;
* ``sphinx_jupyterbook_latex`` (loaded by Jupyter Book) declares nothing: its read-time transforms only add
  attributes and nodes to the doctree of the page being read (its one setting on the environment is made for
  LaTeX builds, before reading starts);
* ``sphinx_proof``'s domain has no ``merge_domaindata``: it keeps nothing in its domain data (the proofs go
  into ``env.proof_list``, which sphinx_proof merges itself on ``env-merge-info``), so there is nothing to merge.

Without this, Sphinx would read serially with a warning (which the build's ``-W`` makes a failure), or stop
with ``NotImplementedError`` when it merges the first reader's results.
"""
from sphinx.domains import Domain
from sphinx.errors import ExtensionError

UNDECLARED_BUT_SAFE = ("sphinx_multitoc_numbering", "sphinx_jupyterbook_latex")


def declare_parallel_reading_safe(app, config):
    for name in UNDECLARED_BUT_SAFE:
        extension = app.extensions.get(name)
        if extension is not None and extension.parallel_read_safe is None:
            extension.parallel_read_safe = True


def merge_empty_domain_data(domain, docnames, otherdata):
    """``merge_domaindata`` for a domain that keeps no data of its own (only Sphinx's ``version`` entry)."""
    kept = sorted(set(otherdata) - {"version"})
    if kept:   # a later version of the extension keeps data here after all: merging nothing would lose it
        raise ExtensionError("the %s domain now keeps %s in its domain data, which book/_ext/parallel_reading.py "
                             "cannot merge; build with BOOK_BUILD_JOBS=1" % (domain.name, ", ".join(kept)))


def setup(app):
    app.connect("config-inited", declare_parallel_reading_safe)
    from sphinx_proof.domain import ProofDomain

    if ProofDomain.merge_domaindata is Domain.merge_domaindata:
        ProofDomain.merge_domaindata = merge_empty_domain_data
    return {"version": "1.0", "parallel_read_safe": True, "parallel_write_safe": True}
