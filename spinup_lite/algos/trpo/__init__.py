"""TRPO: the training function is in `trpo.py` (also `spinup_lite.trpo`), the networks in `core.py`."""
