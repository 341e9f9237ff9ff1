"""Where mac's own files are (:data:`CSRC`), and output files written safely: a path checked
with a probe write before any work, and a file replaced atomically (a reader sees the old file
or the whole new one; ``mac report -o``, ``mac campaign --out`` and the campaign's results)."""
from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

__all__ = ["CSRC", "check_output_file", "write_atomic"]

#: the hand-written C runtime: inside the installed package (mac/csrc), or csrc/ of a checkout
CSRC = Path(__file__).resolve().parent / "csrc"
if not CSRC.is_dir():
    CSRC = Path(__file__).resolve().parent.parent / "csrc"


def check_output_file(out: str | os.PathLike, fail) -> Path:
    """`out` as a file :func:`write_atomic` can write (its symbolic links followed), checked
    before any work: an existing, writable folder where a probe file can be created, written
    and removed (/proc and read-only mounts fail here, not after a campaign), and not a
    folder, a device, a FIFO or a read-only file.  `fail(message)` returns the exception."""
    p = Path(out)
    try:
        p = p.resolve() if p.is_symlink() else p
        folder = p.parent
        if not folder.is_dir():
            raise fail(f"expected a path in an existing folder; '{folder}' is not one")
        if p.is_dir():
            raise fail(f"expected a file; '{out}' is a folder")
        if p.exists() and not p.is_file():
            raise fail(f"expected a regular file (written by a rename beside it); '{out}' is a "
                       "device, a FIFO or a socket")
        if p.exists() and not os.access(p, os.W_OK):
            raise fail(f"expected a writable file; '{out}' is not writable")
        fd, probe = tempfile.mkstemp(dir=folder, prefix=f".{p.name}.", suffix=".probe")
    except OSError as exc:
        raise fail(f"expected a path in a writable folder; cannot create a file in '{Path(out).parent}': "
                   f"{exc.strerror or exc}") from None
    try:
        os.write(fd, b"mac")
        os.fsync(fd)
    except OSError as exc:
        raise fail(f"expected a path in a writable folder; writing a file in '{p.parent}' failed: "
                   f"{exc.strerror or exc}") from None
    finally:
        os.close(fd)
        with contextlib.suppress(OSError):
            os.unlink(probe)
    return p


def write_atomic(out: Path, text: str) -> None:
    """Write `text` to a temporary file beside `out`, then rename it into place (a reader sees
    the old file or the whole new one; a failed write leaves no partial file)."""
    fd, tmp = tempfile.mkstemp(dir=out.parent, prefix=f".{out.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)
        os.replace(tmp, out)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
