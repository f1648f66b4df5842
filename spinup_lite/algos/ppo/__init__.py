"""PPO: the training function is in `ppo.py` (also `spinup_lite.ppo`), the networks in `core.py`."""
