# Jupyter Book 1.x configuration for the spinup-lite course (English + 简体中文).
# Build with `make book`; the site lands in _build/html/ (entry page: _build/html/index.html).

title: "Spinning Up Lite"
author: "spinup-lite contributors"
copyright: "2025"
logo: ""

# Only the pages listed in _toc.yml are part of the book: the repository root also holds the
# package, the tests and the generated notebooks/, none of which Sphinx should read.
only_build_toc_files: true
exclude_patterns:
  - ".*"          # hidden folders: .venv, .pytest_cache, .git, ...
  - notebooks
  - spinup_lite
  - tests
  - scripts
  - data
  - node_modules
  - "**/_vendor"
  - "**.ipynb_checkpoints"

execute:
  # scripts/book/execute.py runs every notebook once per language and fills this cache; the build then
  # reads each page's outputs from it. jupyter-cache keys on code cells and kernelspec: the zh pages name
  # their kernel "Python 3 (zh)" so that they get their own entries (their labels are Chinese).
  execute_notebooks: cache
  cache: _build/.jupyter_cache
  # A guard against a hung cell, not the pages' budget (about 60-90 s per page, measured and kept by hand).
  timeout: 300
  allow_errors: false
  raise_on_error: true   # any cell error stops the build (on top of -W turning warnings into errors)
  show_tb: true
  stderr_output: show
  run_in_temp: false

parse:
  myst_enable_extensions:
    - colon_fence
    - dollarmath
    - amsmath
    - substitution
  myst_dmath_double_inline: true

html:
  use_repository_button: false
  use_issues_button: false
  use_edit_page_button: false
  use_multitoc_numbering: false
  home_page_in_navbar: true
  extra_footer: ""
  comments:
    hypothesis: false
    utterances: false

# No launch service: the site must work offline, and readers open notebooks/ in their own Jupyter.
launch_buttons:
  binderhub_url: ""
  jupyterhub_url: ""
  colab_url: ""
  thebe: false

repository:
  url: ""
  path_to_book: ""
  branch: main

# One BibTeX file for the whole book: the key papers page lists it, chapters cite from it with
# {footcite} + {footbibliography} (a page's own references at its end).
bibtex_bibfiles:
  - book/references.bib

sphinx:
  # sphinx-proof gives the algorithm boxes (prf:algorithm) and the lemma/proof blocks (prf:lemma, prf:proof).
  # autodoc + napoleon render the English reference of each training function from its docstring.
  extra_extensions:
    - sphinx_proof
    - sphinx.ext.autodoc
    - sphinx.ext.napoleon
  # Merge the `config` below into what Jupyter Book generates instead of replacing whole settings
  # (html_theme_options in particular).
  recursive_update: true
  local_extensions:
    twin_links: book/_ext
    notebook_download: book/_ext
    # The theme's own interface text (search box, buttons, "Contents", previous/next) in Chinese on the
    # pages under book/zh/; the project's one `language` stays English.
    zh_interface: book/_ext
    # A Chinese page whose English twin's prose changed since its translation: a warning (an error under
    # -W) naming `python scripts/book/drift.py --renew PAGE`; with SPINUP_LITE_DRAFT=1 a note on the page.
    translation_drift: book/_ext
    # book/terminology.md as a glossary: the first use of a term on a page shows, on hover, the term in the
    # other language and its one-line definition.
    glossary: book/_ext
    # The search finds Chinese words too (each run of Chinese characters indexed as overlapping pairs);
    # registered as the "zh" search language, which html_search_language below selects.
    bilingual_search: book/_ext
    # {execution-report}: each chapter's execution time and when it last ran, from the nbval run's records.
    execution_report: book/_ext
    # {offline-files}: the landing page links the PDF and EPUB files that `make pdf epub` has built (copied
    # into the site's downloads/), and names that command for those not built.
    offline_files: book/_ext
    # The build runs Sphinx on two cores (scripts/book/jupyter_book_jobs.py): declares safe the two extensions
    # Jupyter Book loads that say nothing about parallel reading (Sphinx would read serially, and warn), and
    # gives sphinx_proof's domain the merge Sphinx asks for.
    parallel_reading: book/_ext
    # pybtex's plugin lookups, made for every citation, answered once per build (each read every package's
    # metadata again).
    bibtex_plugins: book/_ext
  config:
    # {footcite} makes footnote references that myst-parser does not see defined in the Markdown; it would
    # warn on every citation (undefined keys are still reported, by sphinxcontrib-bibtex). Without the
    # transition setting a page ending in its bibliography ends in a transition, which docutils rejects.
    suppress_warnings: ["myst.footnote"]
    # Docstrings are written for the terminal as much as for autodoc: napoleon turns their types
    # ("callable", "list of (x, y) pairs", torch.nn.Module) into references, and they name helpers no page
    # documents. Those Python cross-references are not checked; links between pages still are (-n).
    nitpick_ignore_regex:
      - ["py:(class|exc|func|meth|mod|data|attr|obj)", ".*"]
    myst_footnote_transition: false
    # Markdown that a cell displays (the benchmark page's tables) is parsed as MyST, which has tables;
    # myst-nb's default, CommonMark, has none.
    nb_render_markdown_format: myst
    # book/_ext/bilingual_search.py: English and Chinese in one index (the interface language stays English).
    html_search_language: zh
    # Serve MathJax 3 from the build itself (copied from the npm package by scripts/book/fetch_mathjax.sh):
    # the default CDN cannot be reached in CI. Relative to _static/.
    mathjax_path: mathjax/tex-chtml.js
    # The notation of the course, defined once for every page (Spinning Up's macros), and the cancel package.
    mathjax3_config:
      loader:
        load: ["[tex]/cancel"]
      tex:
        # noundefined would print an unknown macro in red instead of failing: the browser check counts
        # MathJax errors, so an undefined macro must be one.
        packages: {"[+]": ["cancel"], "[-]": ["noundefined"]}
        macros:
          E: "{\\mathrm{E}}"
          underE: ["\\underset{\\begin{subarray}{c}#1\\end{subarray}}{\\mathrm{E}}\\left[ #2 \\right]", 2]
          Var: "{\\mathrm{Var}}"
          KL: "{D_{\\mathrm{KL}}}"
          argmax: "\\mathop{\\mathrm{arg\\,max}}"
          argmin: "\\mathop{\\mathrm{arg\\,min}}"
          clip: "\\operatorname{clip}"
    html_static_path:
      - book/_static
      - book/_vendor/static
    # ipywidgets need a live kernel; the static page shows the default plot instead, so do not pull the
    # widget manager from a CDN.
    nb_ipywidgets_js: {}
    html_theme_options:
      use_download_button: true
      use_fullscreen_button: true
      use_sidenotes: false
      show_toc_level: 2
      navigation_with_keys: false
