"""Shared helpers: logging, saving, parallel training, launching, watching and plotting."""
