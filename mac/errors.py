"""The two exceptions every stage raises, in a module that imports nothing heavy, so that the
command line can catch them before NumPy, SymPy or CasADi are loaded (``mac --help`` stays
fast).  They are re-exported by :mod:`mac.describe` and :mod:`mac.build`, where they belong.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Sequence

__all__ = ["BuildError", "DescribeError", "MissingPrerequisite"]


class DescribeError(ValueError):
    """Bad input: names the file, the key path and what was expected.

    Parameters
    ----------
    file : str
        The file that holds the bad value.
    key : str
        Dotted key path inside the file (``arms[1].dh.links[0].m``).
    expected : str
        What the key should have held, and what it held.
    """

    def __init__(self, file: str | os.PathLike, key: str, expected: str) -> None:
        self.file, self.key, self.expected = str(file), key, expected
        super().__init__(f"{self.file}: {key or '<top level>'}: {expected}")


class BuildError(RuntimeError):
    """A failed compiler run: carries the command, the folder (kept) and stderr.

    Parameters
    ----------
    command : list
    folder : path
        Where the compiler ran.
    stderr : str
    note : str
        Appended to the first line (e.g. that the folder is kept for inspection).
    """

    def __init__(self, command: Sequence[str], folder: Path, stderr: str, note: str = "") -> None:
        self.command, self.folder, self.stderr = list(command), Path(folder), stderr
        super().__init__(f"build failed in {folder}{note}:\n$ {' '.join(map(str, command))}\n{stderr}")


class MissingPrerequisite(RuntimeError):
    """An optional feature's prerequisite (a package, a compiler, a toolchain) is not
    installed: the message says what is missing and gives the exact install line (the
    command line reports it as bad set-up, exit 2, not as an internal error)."""
