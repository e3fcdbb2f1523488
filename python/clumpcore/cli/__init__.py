"""Command line: ``clumpcore measure | clump | library | specimen | shear | study | export | demo``.
User errors print one line, never a traceback. One module per command (``grains``: measure and
clump), ``options`` declares every argument, ``parser`` builds them, ``common`` holds what the
commands share."""
from __future__ import annotations

import signal
import sys
import warnings

from ..settings import validate
from ..shear import TestStopped
from .parser import build_parser

__all__ = ["main", "build_parser"]


def main(argv=None) -> int:
    if getattr(signal.getsignal(signal.SIGINT), "__name__", "") == "_quiet_interrupt":
        signal.signal(signal.SIGINT, signal.default_int_handler)    # KeyboardInterrupt from here on
    try:
        parser = build_parser()
        a = parser.parse_args(argv)
    except KeyboardInterrupt:
        print("clumpcore: interrupted", file=sys.stderr)
        return 130
    def one_line(message, category, filename, lineno, file=None, line=None):
        # a warning is one line like every other message, without the source line that raised it
        print(f"clumpcore {a.cmd}: warning: {message}", file=sys.stderr)

    try:
        validate(a, parser)      # every value against its declaration, before any work
        with warnings.catch_warnings():
            warnings.showwarning = one_line
            return a.func(a)
    except (ValueError, OSError, RuntimeError, KeyError, OverflowError) as e:
        # OSError covers missing, unwritable and full outputs (PermissionError, IsADirectoryError,
        # FileExistsError, ENOSPC): one line naming the problem, no traceback
        msg = str(e) if not isinstance(e, KeyError) else str(e.args[0]) if e.args else "key error"
        print(f"clumpcore {a.cmd}: error: {msg}", file=sys.stderr)
        return 2
    except MemoryError:
        print(f"clumpcore {a.cmd}: error: out of memory (the job is too large for this machine)", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"clumpcore {a.cmd}: interrupted", file=sys.stderr)
        return 130
    except Exception as e:
        if not isinstance(e, TestStopped):
            raise
        print(f"clumpcore {a.cmd}: {e}", file=sys.stderr)
        return 3

