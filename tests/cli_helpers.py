"""Call a command's ``main(argv)`` in the test process instead of starting ``python -m ...``.

A subprocess costs ~2 s of interpreter start and Mitsuba/Dr.Jit import; the entry point itself is
``sys.exit(main())`` in each command's ``__main__`` block, so ``main(argv)``'s return value is the exit
code. Each command file keeps at least one real subprocess test of that entry point.

Isolation: ``main`` may call ``logging.basicConfig`` (a no-op under pytest's logging plugin, which
holds handlers on the root logger; without it, a handler bound to the captured stderr would leak
into later tests), so the root logger's handlers and level are restored afterwards. argparse
errors raise ``SystemExit``; its code is returned like a return value. The working folder and
``HOME`` are the caller's to set (``monkeypatch.chdir`` / ``monkeypatch.setenv``).

Dr.Jit's LLVM: the system LLVM aborts Dr.Jit here ("LLVM ERROR: Cannot select ... fmaximum"), and
a process keeps whichever LLVM drjit loaded first. Importing ``pipescan`` now points
``DRJIT_LIBLLVM_PATH`` at the pip LLVM before anything can load drjit (a config naming
``backend.variant`` made ``prepare()`` import mitsuba before the path was set: found by moving these
tests in process); :func:`call_main` still sets it first, as the session's ``variant`` fixture would.
"""

from __future__ import annotations

import gc
import logging


def call_main(main, argv, capsys):
    """Run ``main(argv)`` in this process; return ``(exit code, stdout, stderr)``."""
    from pipescan.backend import ensure_llvm_path

    ensure_llvm_path()
    root = logging.getLogger()
    handlers, level = list(root.handlers), root.level
    capsys.readouterr()  # drop what the test printed before
    rc = None
    try:
        rc = main([str(a) for a in argv])
    except SystemExit as exc:  # argparse: bad or missing arguments
        rc = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    finally:
        for h in root.handlers[:]:
            if h not in handlers:
                root.removeHandler(h)
        root.setLevel(level)
        if rc != 2:
            # After a render (or a crash), free its Mitsuba objects now (cycles): the next render's
            # kernels then dispatch over the same registry as in a fresh process and come from the
            # cache (measured: a second in-process render 1.7 s instead of 3.9 s). A refusal made
            # none, and a collection costs ~0.13 s here.
            gc.collect()
    out, err = capsys.readouterr()
    return rc, out, err


def render_main(argv, capsys):
    """``python -m pipescan.render ARGV``, in process."""
    from pipescan.render import main

    return call_main(main, argv, capsys)


def scene_main(argv, capsys):
    """``python -m pipescan.scene ARGV``, in process."""
    from pipescan.scene.__main__ import main

    return call_main(main, argv, capsys)
