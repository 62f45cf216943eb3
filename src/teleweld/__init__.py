"""teleweld: manual remote robot welding with trajectory extrapolation.

The algorithm of Ebel et al., "Trajectory Extrapolation for Manual Robot Remote
Welding", Robotics 2021, 10(2), 77, as a pure library (:mod:`teleweld.extrapolation`)
with the welding cell built on top of it.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
