"""The surface laws' part of the harness (002, 003): a run's outputs start at the motion
coordinates of the object's start pose on the surface and f_n = 0."""
from __future__ import annotations

import numpy as np

from ...harness import surface
from ...harness.lawharness import LawHarness
from ...harness.plants import surface_coordinates

__all__ = ["HARNESS"]


class SurfaceHarness(LawHarness):
    law_words = "the sliding-mode law"
    figure_source = "002's Figs. 3-10"

    def plant_note(self, system) -> str:
        return surface.plant_note(system)

    def figure(self, system, result, path=None, *, title="", perturbation=None):
        # motion, force, their errors, s, 003's estimates, torques (002's Figs. 3-10)
        return surface.figure(system, result, path, title=title, perturbation=perturbation)

    def start_output(self, system, q0) -> np.ndarray:
        # the motion coordinates of the start pose, and f_n = 0 (its offset is the force's start)
        return np.r_[surface_coordinates(system, system.simulation.object_pose)[1:], 0.0]


HARNESS = SurfaceHarness
