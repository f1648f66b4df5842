"""One folder per algorithm: ``<algo>/<algo>.py`` holds the training function, ``<algo>/core.py`` the networks."""
