"""The MJCF models of lizard-mj, shipped as package data ``lizard_mj.mjcf`` (see README.md)."""
