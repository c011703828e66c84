"""Peers: other methods hallsnap is benchmarked against (not library API)."""
