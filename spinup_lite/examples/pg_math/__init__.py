"""The two policy-gradient programs of "Introduction to policy optimisation" (book chapter rl_intro3).

``simple_pg`` weights every log-probability by the return of its whole episode; ``rtg_pg`` is the same
program with one change, the weights: the reward-to-go from each step on. ``toy_mdp`` is a tiny tabular
problem with exact answers, used by the book to check the identities of the proof pages numerically.
"""
