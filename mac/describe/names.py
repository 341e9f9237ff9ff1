"""The names a system file gives (the system, its arms) as parts of C symbols and file names."""
from __future__ import annotations

import keyword
from typing import Any

from ..schema import MAX_NAME_LENGTH


C_KEYWORDS = frozenset(
    # C89, C99, C11 and C23 keywords (the ones with a leading underscore are refused anyway)
    "auto break case char const continue default do double else enum extern float for goto if "
    "inline int long register restrict return short signed sizeof static struct switch typedef "
    "union unsigned void volatile while _Bool _Complex _Imaginary _Alignas _Alignof _Atomic "
    "_Generic _Noreturn _Static_assert _Thread_local alignas alignof bool constexpr false "
    "nullptr static_assert thread_local true typeof typeof_unqual".split())
C_RESERVED = frozenset("main".split())
"""Not keywords, but names a controller must not take."""
C_HEADERS = frozenset(
    # C11/C23 standard headers and common POSIX ones: <name>.h beside the user's code would
    # shadow <math.h> and friends once OUTDIR/c is on the include path
    "assert complex ctype errno fenv float inttypes iso646 limits locale math setjmp signal "
    "stdalign stdarg stdatomic stdbit stdbool stdckdint stddef stdint stdio stdlib stdnoreturn "
    "string tgmath threads time uchar wchar wctype alloca dirent dlfcn fcntl malloc memory "
    "poll pthread sched strings syslog termios unistd utime".split())
WINDOWS_DEVICES = frozenset(["con", "prn", "aux", "nul", *(f"com{i}" for i in range(1, 10)),
                             *(f"lpt{i}" for i in range(1, 10))])


def identifier_problem(name: Any, *, file_name: bool = False) -> str | None:
    """Why `name` cannot prefix the generated C symbols (None if it can).

    Every generated symbol is ``<name>_...`` beside the runtime's ``mac_*``/``MAC_*``, so a
    name may not start with ``mac_`` in any case; leading underscores and ``__`` are reserved
    by C; with `file_name` (the system name, which also names ``<name>.h``) standard header
    names and Windows device names are refused too, case-insensitively for case-insensitive
    file systems.
    """
    if not isinstance(name, str):
        return f"a {type(name).__name__}, not a string"
    if not name:
        return "it is empty"
    if len(name) > MAX_NAME_LENGTH:
        return f"it has {len(name)} characters"
    if not (name.isascii() and name.replace("_", "a").isalnum()):
        return "it has characters other than letters, digits and '_'"
    if name[0] == "_":
        return "a leading '_' is reserved by C"
    if not name[0].isalpha():
        return "it does not start with a letter"
    if "__" in name:
        return "'__' is reserved by C"
    if name.endswith("_"):
        return f"the symbols would read {name}_step ('__' is reserved by C)"
    low = name.lower()
    if low == "mac" or low.startswith("mac_"):
        return "'mac' and 'mac_*' (in any case) are the runtime's names"
    if name in C_KEYWORDS:
        return "it is a C keyword"
    if keyword.iskeyword(name):
        return "it is a Python keyword (the binding's attribute names)"
    if name in C_RESERVED:
        return "it is reserved in C"
    if file_name and low in C_HEADERS:
        return f"the controller's {name}.h would shadow the C header <{low}.h>"
    if file_name and low in WINDOWS_DEVICES:
        return "it is a reserved device name on Windows"
    return None
