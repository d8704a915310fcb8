"""pipescan: physically based sensor rendering for small in-pipe inspection robots.

Units in code are SI (metres, seconds, watts, radians) unless a name says otherwise
(``_mm``, ``_deg``, ``_mW``). Spec and preset files state their units in their key names.
"""

__version__ = "0.1.0"

# Before anything imports drjit: left alone, Dr.Jit loads the system LLVM, which aborts on these
# machines (pipescan.backend). Any import path into pipescan (a config naming backend.variant, a
# test that imports mitsuba first) then gets the pip-installed one.
from .backend import ensure_llvm_path as _ensure_llvm_path

_ensure_llvm_path()
