"""Import ProxSuite's portable build, so that the same QP gives the same solution bit for bit.

ProxSuite ships three builds of its bindings and loads the widest one the CPU supports
(AVX-512, AVX2, else portable SSE2). The AVX builds are not bit-reproducible: their
vectorised loops peel a number of leading elements that depends on where the solver's
heap buffers happen to fall modulo 32 / 64 bytes, so two solver objects given identical
data can disagree in the last bits (measured: up to 1e-12 on a contact stack and 3e-10 on
a relaxed QP, two outcomes alternating with the heap history). The portable build works on
16-byte vectors, the alignment ``malloc`` always provides, and is as fast for the small QPs
of this library (``benchmarks/bench_reach.py``).

This module makes ProxSuite pick the portable build, if ProxSuite is not imported yet
(``osc`` imports it before anything else of the project does; ``QPOSC_PROXSUITE=native``
keeps ProxSuite's own choice). :data:`BUILD` names the build in use and
:data:`DETERMINISTIC` says whether it is the portable one.
"""

from __future__ import annotations

import os
import sys
import types

if "proxsuite" not in sys.modules and os.environ.get("QPOSC_PROXSUITE", "portable") != "native":
    # ProxSuite's loader asks ``proxsuite.instructionset`` which builds the CPU can run
    _stub = types.ModuleType("proxsuite.instructionset")
    _stub.has_AVX512F = lambda: False
    _stub.has_AVX2 = lambda: False
    sys.modules["proxsuite.instructionset"] = _stub
    try:
        import proxsuite
    finally:
        del sys.modules["proxsuite.instructionset"]

import proxsuite

_sub = getattr(proxsuite, "_submodule", None)
#: name of the ProxSuite bindings in use
BUILD: str = getattr(_sub, "__name__", "unknown").rsplit(".", 1)[-1]
#: the portable build (bit-reproducible) is in use
DETERMINISTIC: bool = BUILD == "proxsuite_pywrap"

__all__ = ["BUILD", "DETERMINISTIC", "proxsuite"]
