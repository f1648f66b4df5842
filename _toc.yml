# Table of contents. Every chapter exists twice, book/en/NAME.md and book/zh/NAME.md, and both must be
# listed here in the same order (tests/book/test_bilingual.py checks it).
format: jb-book
root: book/index
parts:
  - caption: English
    chapters:
      - file: book/en/about
      - file: book/en/installation
      - file: book/en/exercises
      - file: book/en/solutions
  - caption: 中文
    chapters:
      - file: book/zh/about
      - file: book/zh/installation
      - file: book/zh/exercises
      - file: book/zh/solutions
  - caption: Reference · 参考
    chapters:
      - file: book/terminology
