"""numba's disk cache keyed on what a kernel calls, not only on its own file.

numba (cache=True) finds a kernel's cached machine code by the kernel's own source file (its time stamp)
and its own bytecode. A kernel that calls compiled functions of *other* modules inlines them, and also
freezes the module-level numbers it reads (the packed-vector indices); when one of those changes, the
cache still matches and the process runs the old code. The compiled step loop (sim/compiled_loop.py) calls
the plant, the sensors, the corner and the central laws from four modules, so an edit of any of them would
be invisible there until its own file changed.

:func:`key_on_callees` adds to the kernel's cache key a digest of everything it was compiled from: the
bytecode and constants of the kernel and of every compiled function it reaches (through any module), and
the values of the plain numbers, strings, tuples and arrays they read as globals. A change anywhere gives a
cache miss, the kernel is compiled once more and saved under the new key.
"""
from __future__ import annotations

import hashlib
import types

import numpy as np


def _code_objects(code: types.CodeType):
    yield code
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            yield from _code_objects(const)


def _is_dispatcher(value) -> bool:
    return hasattr(value, "py_func") and hasattr(value, "signatures")


def callee_digest(dispatcher) -> str:
    """sha256 over the compiled function ``dispatcher`` and every compiled function it reaches: their
    bytecode, their constants and the globals they read (numbers, strings, tuples, arrays by value)."""
    digest = hashlib.sha256()
    seen: set[int] = set()
    stack = [dispatcher]
    while stack:
        d = stack.pop()
        if id(d) in seen:
            continue
        seen.add(id(d))
        func = d.py_func
        digest.update(f"{func.__module__}.{func.__qualname__}".encode())
        namespace = func.__globals__
        for code in _code_objects(func.__code__):
            digest.update(code.co_code)
            digest.update(repr([c for c in code.co_consts if not isinstance(c, types.CodeType)]).encode())
            for name in code.co_names:
                if name not in namespace:
                    continue
                value = namespace[name]
                if _is_dispatcher(value):
                    stack.append(value)
                elif isinstance(value, (bool, int, float, complex, str, bytes, tuple)):
                    digest.update(f"{name}={value!r}".encode())
                elif isinstance(value, np.ndarray):
                    digest.update(name.encode() + value.tobytes())
    return digest.hexdigest()


def key_on_callees(dispatcher):
    """Key ``dispatcher``'s disk cache (cache=True) on :func:`callee_digest` too; returns it. The digest is
    taken on the kernel's first compile or cache look-up, when every module it calls is imported."""
    cache = getattr(dispatcher, "_cache", None)
    original = getattr(cache, "_index_key", None)
    if original is None:   # caching off, or a numba without this hook: nothing to key
        return dispatcher
    digest: list[str] = []

    def index_key(sig, codegen):
        if not digest:
            digest.append(callee_digest(dispatcher))
        return (original(sig, codegen), digest[0])

    cache._index_key = index_key
    return dispatcher


__all__ = ["callee_digest", "key_on_callees"]
