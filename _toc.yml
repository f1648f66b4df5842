# Table of contents. Every chapter exists twice, book/en/NAME.md and book/zh/NAME.md, and both must be
# listed here in the same order (tests/book/test_bilingual.py checks it). The sidebar of a language page
# shows only that language's parts (book/_static/language-sidebar.js).
format: jb-book
root: book/index
parts:
  - caption: User guide
    chapters:
      - file: book/en/about
      - file: book/en/installation
      - file: book/en/algorithms
      - file: book/en/running_experiments
      - file: book/en/experiment_outputs
      - file: book/en/plotting
  - caption: Introduction to RL
    chapters:
      - file: book/en/notation
      - file: book/en/rl_intro1
      - file: book/en/rl_intro2
      - file: book/en/rl_intro3
  - caption: Algorithms
    chapters:
      - file: book/en/vpg
      - file: book/en/trpo
      - file: book/en/ppo
      - file: book/en/dqn
      - file: book/en/ddpg
      - file: book/en/td3
      - file: book/en/sac
      - file: book/en/benchmarks
  - caption: Resources
    chapters:
      - file: book/en/spinning_up
      - file: book/en/debugging
      - file: book/en/key_papers
      - file: book/en/exercises
      - file: book/en/solutions
  - caption: Utilities
    chapters:
      - file: book/en/logger
      - file: book/en/plotter
      - file: book/en/parallel
      - file: book/en/run_utils
      - file: book/en/execution_report
  - caption: Extra material
    chapters:
      - file: book/en/extra_pg_proof1
      - file: book/en/extra_pg_proof2
  - caption: 用户指南
    chapters:
      - file: book/zh/about
      - file: book/zh/installation
      - file: book/zh/algorithms
      - file: book/zh/running_experiments
      - file: book/zh/experiment_outputs
      - file: book/zh/plotting
  - caption: 强化学习入门
    chapters:
      - file: book/zh/notation
      - file: book/zh/rl_intro1
      - file: book/zh/rl_intro2
      - file: book/zh/rl_intro3
  - caption: 算法
    chapters:
      - file: book/zh/vpg
      - file: book/zh/trpo
      - file: book/zh/ppo
      - file: book/zh/dqn
      - file: book/zh/ddpg
      - file: book/zh/td3
      - file: book/zh/sac
      - file: book/zh/benchmarks
  - caption: 资源
    chapters:
      - file: book/zh/spinning_up
      - file: book/zh/debugging
      - file: book/zh/key_papers
      - file: book/zh/exercises
      - file: book/zh/solutions
  - caption: 工具
    chapters:
      - file: book/zh/logger
      - file: book/zh/plotter
      - file: book/zh/parallel
      - file: book/zh/run_utils
      - file: book/zh/execution_report
  - caption: 附加材料
    chapters:
      - file: book/zh/extra_pg_proof1
      - file: book/zh/extra_pg_proof2
  - caption: Reference · 参考
    chapters:
      - file: book/terminology
