"""TD3: ``td3.py`` holds the training function, ``core.py`` the networks."""
