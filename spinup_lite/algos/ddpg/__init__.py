"""DDPG: ``ddpg.py`` holds the training function, ``core.py`` the networks."""
