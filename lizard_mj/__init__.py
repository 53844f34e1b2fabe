"""lizard-mj: a MuJoCo testbed for the biomechanics of bipedal running lizards.

Reimplements Kim, Kim, Park & Seo, "Effects of body movement on yaw motion in bipedal running
lizard by dynamic simulation", PLOS ONE 15(12): e0243798 (2020).
"""

__version__ = "0.1.0"
