"""The package list for setuptools; everything else is in pyproject.toml.

Every package under mac/ is found, so a new law's package (mac/laws/<law>/) ships without a
line of configuration, and the hand-written C runtime in csrc/ ships as mac.csrc
(pyproject.toml's ``packages.find`` cannot add a package that lives outside mac/, and its
explicit list cannot be combined with a search).
"""
from setuptools import find_packages, setup

setup(packages=find_packages(include=["mac", "mac.*"]) + ["mac.csrc"])
