"""The foraging arena; pybullet lives behind the seam in `physics.py`."""
