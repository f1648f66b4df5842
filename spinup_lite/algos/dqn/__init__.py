"""DQN: ``dqn.py`` holds the training function and its targets, ``core.py`` the Q-network."""
