"""VPG: the training function is in `vpg.py` (also `spinup_lite.vpg`), the networks in `core.py`."""
