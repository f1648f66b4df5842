"""Settings a user may want to change for their own machine.

Edit this file, or set the environment variables named below, to change where results are saved and how
experiment names are built.
"""
import os
import os.path as osp

# Where results go when --data_dir is not given. The default is ./data under the directory you run from,
# which keeps the results of a course exercise next to the exercise. SPINUP_LITE_DATA_DIR overrides it.
DEFAULT_DATA_DIR = os.environ.get("SPINUP_LITE_DATA_DIR", osp.join(os.getcwd(), "data"))

# Always put a date and time in the name of a run folder, as if --datestamp were given every time.
FORCE_DATESTAMP = False

# Build a shorthand for each hyperparameter that has no user-given one (clip_ratio -> cli). With False,
# the full name is used in folder names instead.
DEFAULT_SHORTHAND = True

# Seconds to wait, after printing the list of experiments, before launching a grid (time to press Ctrl-C).
# SPINUP_LITE_WAIT=SECONDS overrides it (the book's pages set it to 0).
WAIT_BEFORE_LAUNCH = 5
